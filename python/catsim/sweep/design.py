"""``catsim design``: CMA-ES over continuous design parameters, evaluated as sweep cases.

The study file gives the vessels (the cohort), the base design (its first design) and
the step optimiser; :class:`~catsim.sweep.design_space.DesignSpace` says what varies
and how a CMA-ES vector maps to a design. Each generation's candidates x the
cohort's (vessel, seed) cases are the cases of one in-memory
:class:`~catsim.sweep.study.Study`, run by :func:`catsim.sweep.run.run_sweep` (in
this process or on a Dask cluster) into the run's store; the equal-sections design
and the base design are evaluated with the first generation.

**Objective**, lexicographic (method.md sections 8-9): most branches tracked over the
whole cohort by the candidate's one design (read from the case summaries under its
design text, :func:`design_text`: ``"N"`` planar, ``"N/custom"`` with explicit bending
directions, ``"N/helical"`` for a base with that one pattern); then the highest robust
success probability when the study has an ``[uncertainty]`` table (the case summaries'
``robust_success`` of that design: the re-planned reading when there is one, else the
open loop; the mean over the cases); then the smallest largest strain. CMA-ES uses only
the *order* of the candidates of a generation (its recombination weights go by rank, its
step size by the path of the mean), so it is given each candidate's rank in that
lexicographic order: the order is kept exactly, with no weights between criteria to
tune. (Its f-value stopping rules are not used: the run has a fixed number of
generations.)

**Determinism and resume**: CMA-ES draws from NumPy's global generator; it is given a
stream of its own (seeded from ``--seed``, swapped in around every ``ask`` and
``tell``), so its candidates do not depend on anything else in the process. A resumed
run asks again from the seed: the same candidates, whose cases are in the store (a
replayed candidate is checked against the stored one).

(A little over 400 lines: the objective, the evaluator that turns candidates into
sweep cases, and the CMA-ES loop with its resume check are one run and belong together.)
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from catsim.sweep.design_space import DesignError, DesignSpace

if TYPE_CHECKING:
    from catsim.io.store import RunStore
    from catsim.sweep.study import Case, Study

__all__ = [
    "DesignOutcome",
    "DesignSettings",
    "Score",
    "base_cases",
    "check_cohort",
    "design_text",
    "rank",
    "run_design",
]

#: Step size of the first generation, in the space's coordinates (see its docstring).
SIGMA0 = 0.5
#: Largest seed (CMA-ES seeds NumPy's legacy generator with seed + 1, below 2^32).
MAX_SEED = 2**32 - 2


@dataclass(frozen=True)
class DesignSettings:
    """The outer optimiser: CMA-ES population, generations and seed."""

    space: DesignSpace
    population: int
    generations: int
    seed: int

    def to_dict(self) -> dict[str, Any]:
        import cma

        return {
            **self.space.to_dict(),
            "population": self.population,
            "generations": self.generations,
            "seed": self.seed,
            "sigma0": SIGMA0,
            "cma": cma.__version__,
        }


@dataclass(frozen=True)
class Score:
    """A design's objective over the cohort (see the module docstring)."""

    tracked: int
    total: int
    robust: float | None
    max_strain: float

    def key(self) -> tuple[float, float, float]:
        """Sort key: smaller is better, lexicographically."""
        strain = self.max_strain if math.isfinite(self.max_strain) else math.inf
        return (-self.tracked, -(self.robust if self.robust is not None else 0.0), strain)

    def to_dict(self) -> dict[str, Any]:
        return {
            "tracked": self.tracked,
            "total": self.total,
            "share": self.tracked / self.total if self.total else 0.0,
            "robust_success": self.robust,
            "max_strain": self.max_strain,
        }


def _robust(summary: Mapping[str, Any], design: str) -> float | None:
    entry = (summary.get("robust_success") or {}).get(design)
    if not entry:
        return None
    p = entry.get("replanned")
    return float(p if p is not None else entry["open_loop"])


def score(summaries: Sequence[Mapping[str, Any]], designs: str | Sequence[str]) -> Score:
    """The objective of one design from its case summaries (one per vessel and seed),
    each read under its case's design text (``designs``: one per summary, or one for all)."""
    keys = [designs] * len(summaries) if isinstance(designs, str) else list(designs)
    if len(keys) != len(summaries):
        raise ValueError(f"{len(summaries)} summaries but {len(keys)} design texts")
    rows = [s["by_count"][k] for s, k in zip(summaries, keys, strict=True)]
    robust = [_robust(s, k) for s, k in zip(summaries, keys, strict=True)]
    return Score(
        tracked=sum(int(r["passed"]) for r in rows),
        total=sum(int(r["total"]) for r in rows),
        robust=None if any(p is None for p in robust) else float(np.mean(robust)),
        max_strain=max(float(r["max_strain"]) for r in rows),
    )


def design_text(case: Case) -> str:
    """The key of a case's one design in its summary: ``"N"`` planar, ``"N/custom"``
    with explicit bending directions for N, ``"N/<pattern>"`` for one named pattern.

    Raises
    ------
    DesignError
        The case has several designs (a base with several bending patterns and no
        explicit directions): a design run optimises one catheter.
    """
    from catsim.planning.designs import Design

    designs = case.scenario.catheter.designs()
    if len(designs) != 1:
        patterns = [p for _, p in designs]
        raise DesignError(
            f"the base design has {len(designs)} designs for one count (bending patterns "
            f"{patterns}); a design run optimises one catheter: give one bending pattern "
            'in the study\'s design (bending_patterns = ["helical"], say)',
            field="catheter.bending_patterns",
            value=patterns,
        )
    n, pattern = designs[0]
    return str(Design(n, pattern))


def rank(scores: Sequence[Score]) -> list[int]:
    """Each score's rank in the lexicographic order (0 = best; ties share a rank)."""
    keys = [s.key() for s in scores]
    return [sum(other < k for other in keys) for k in keys]


@dataclass
class Evaluated:
    """One evaluated design: its values, vector (None for the baselines), score, cases."""

    id: str
    generation: int
    values: dict[str, Any]
    x: list[float] | None
    score: Score
    cases: list[dict[str, Any]]  # per (vessel, seed): passed, total, selected, max strain

    def to_dict(self) -> dict[str, Any]:
        return {
            "design": self.id,
            "generation": self.generation,
            "values": self.values,
            "x": self.x,
            "score": self.score.to_dict(),
            "vessels": self.cases,
        }


@dataclass
class DesignOutcome:
    """What a design run did (``stopped_by`` set when it stopped early)."""

    evaluated: list[Evaluated] = field(default_factory=list)
    best: Evaluated | None = None
    equal: Evaluated | None = None
    base: Evaluated | None = None
    computed_units: int = 0
    stopped_by: str | None = None

    def report(self, settings: DesignSettings) -> dict[str, Any]:
        """The machine-readable result (``design.json``)."""
        assert self.best is not None and self.equal is not None
        b, e = self.best.score, self.equal.score
        return {
            "kind": "design",
            "settings": settings.to_dict(),
            "evaluations": len(self.evaluated),
            "best": self.best.to_dict(),
            "equal_sections": self.equal.to_dict(),
            "base": None if self.base is None else self.base.to_dict(),
            "improvement_over_equal_sections": {
                "branches": b.tracked - e.tracked,
                "share": (b.tracked - e.tracked) / b.total if b.total else 0.0,
                "robust_success": None
                if b.robust is None or e.robust is None
                else b.robust - e.robust,
                "max_strain": b.max_strain - e.max_strain,
            },
            "history": [
                {"design": v.id, "generation": v.generation, **v.score.to_dict()}
                for v in self.evaluated
            ],
        }


def base_cases(study: Study) -> list[Case]:
    """The cases of the study's first design: one per (vessel, seed), the cohort."""
    first = study.designs[0].id
    return [c for c in study.cases if c.design.id == first]


class _Stopped(Exception):
    def __init__(self, why: str) -> None:
        super().__init__(why)
        self.why = why


@contextlib.contextmanager
def _own_stream(state: list[Any]) -> Iterator[None]:
    """Run with NumPy's global generator set to ``state[0]``; keep its new state.

    The legacy global generator because that is the one ``cma`` draws from.
    """
    outer = np.random.get_state()  # noqa: NPY002
    np.random.set_state(state[0])  # noqa: NPY002
    try:
        yield
    finally:
        state[0] = np.random.get_state()  # noqa: NPY002
        np.random.set_state(outer)  # noqa: NPY002


class _Evaluator:
    """Turns designs into the cases of one in-memory study and runs them."""

    def __init__(
        self, study: Study, store: RunStore, client: Any, on_case: Callable[..., Any] | None
    ) -> None:
        self.study = study
        self.cohort = base_cases(study)
        self.store = store
        self.client = client
        self.on_case = on_case
        self.resolved: dict[str, Any] = {}
        self.computed_units = 0

    def run(self, designs: Sequence[tuple[str, dict[str, Any]]]) -> list[Evaluated]:
        from catsim.sweep.run import run_sweep
        from catsim.sweep.study import Study, derived_case

        cases: dict[str, list[Case]] = {}
        for did, values in designs:
            cases[did] = [
                derived_case(self.study.file, c, did, values, "catsim design", self.resolved)
                for c in self.cohort
            ]
        every = [c for cs in cases.values() for c in cs]
        for c in every:  # one design per case, checked before anything runs
            design_text(c)
        sub = Study(
            self.study.name,
            self.study.description,
            self.study.file,
            tuple(cs[0].design for cs in cases.values()),
            self.study.vessels,
            self.study.seeds,
            tuple(every),
            uncertainty=self.study.uncertainty,
        )
        outcome = run_sweep(sub, self.store, client=self.client, on_case=self.on_case)
        self.computed_units += outcome.computed_units
        if not outcome.complete:
            raise _Stopped(outcome.stopped_by or "stopped")
        out = []
        for did, values in designs:
            keys = [design_text(c) for c in cases[did]]
            summaries = [outcome.summaries[c.key] for c in cases[did]]
            rows = [
                {
                    "vessel": c.vessel.id,
                    "seed": c.seed,
                    "design": k,
                    "passed": s["by_count"][k]["passed"],
                    "total": s["by_count"][k]["total"],
                    "selected": s["selected"],
                    "max_strain": s["by_count"][k]["max_strain"],
                    "robust_success": _robust(s, k),
                }
                for c, k, s in zip(cases[did], keys, summaries, strict=True)
            ]
            out.append(Evaluated(did, -1, values, None, score(summaries, keys), rows))
        return out


def fixed_values(space: DesignSpace, case: Case, equal: bool) -> dict[str, Any]:
    """The values every candidate shares: the count, and the base's (or equal) sections
    and explicit directions for it (replacing tables that name other counts)."""
    spec = case.scenario.catheter
    n = space.count
    sections = [space.length_cm / n] * n if equal else list(spec.sections_for(n))
    out: dict[str, Any] = {"actuator_counts": [n], "section_lengths_cm": {str(n): sections}}
    if spec.bending_directions_deg:
        given = spec.bending_directions_deg.get(n)
        if given is None:
            raise DesignError(
                f"the base design gives bending directions for other counts "
                f"({sorted(spec.bending_directions_deg)}) but not for {n}",
                field="catheter.bending_directions_deg",
                value=n,
            )
        out["bending_directions_deg"] = {str(n): list(given)}
    return out


def check_cohort(study: Study, space: DesignSpace) -> None:
    """Check, before anything runs, that every vessel's base design for ``space.count``
    is one design (:func:`design_text`) and that the base gives what the run needs.

    Raises
    ------
    DesignError
        As :func:`fixed_values` and :func:`design_text`.
    """
    from catsim.sweep.study import derived_case

    for case in base_cases(study):
        values = fixed_values(space, case, equal=False)
        design_text(derived_case(study.file, case, "check", values, "catsim design"))


def run_design(
    study: Study,
    settings: DesignSettings,
    store: RunStore,
    *,
    client: Any = None,
    on_generation: Callable[[int, list[Evaluated]], Any] | None = None,
    on_case: Callable[[str, dict[str, Any]], Any] | None = None,
) -> DesignOutcome:
    """Run the CMA-ES of ``settings`` over ``study``'s cohort, storing every case.

    Returns
    -------
    DesignOutcome
        With ``stopped_by`` set (SIGINT, SIGTERM, lost workers) when the sweep under
        it stopped early: what finished is in ``store``, and a resume continues it.

    Raises
    ------
    DesignError
        A resumed run whose stored candidates differ from those asked again.
    """
    import cma

    space = settings.space
    evaluator = _Evaluator(study, store, client, on_case)
    outcome = DesignOutcome()
    base_values = fixed_values(space, evaluator.cohort[0], equal=False)
    equal_values = fixed_values(space, evaluator.cohort[0], equal=True)
    start = {**_current(evaluator.cohort[0], space.count), **base_values}
    stored = store.units("candidate")
    baselines = [("equal", equal_values)]
    if base_values != equal_values:
        baselines.append(("base", base_values))
    options = {
        "seed": settings.seed + 1,  # cma: seed 0 would mean "from the clock"
        "popsize": settings.population,
        "bounds": list(space.cma_bounds()),
        "CMA_stds": space.cma_stds(),
        "verbose": -9,
    }
    stream = [np.random.RandomState(settings.seed + 1).get_state()]
    with _own_stream(stream):
        es = cma.CMAEvolutionStrategy(space.encode(start), SIGMA0, options)
    try:
        for g in range(settings.generations):
            with _own_stream(stream):
                xs = [np.asarray(x, dtype=np.float64) for x in es.ask()]
            designs = []
            for i, x in enumerate(xs):
                did = f"g{g}.{i}"
                values = {**base_values, **space.decode(x)}
                record = {"generation": g, "x": [float(v) for v in x], "values": values}
                if did in stored and stored[did] != record:
                    raise DesignError(
                        f"candidate {did} asked again differs from the stored one (another "
                        "cma or NumPy version?); start a new run with --out",
                        field="--resume",
                        value=did,
                    )
                store.put("candidate", did, record)
                designs.append((did, values))
            results = evaluator.run((baselines if g == 0 else []) + designs)
            if g == 0:
                outcome.equal = results[0]
                outcome.base = results[1] if len(baselines) > 1 else None
                for r in results[: len(baselines)]:
                    r.generation = 0
                    outcome.evaluated.append(r)
                results = results[len(baselines) :]
            for r, x in zip(results, xs, strict=True):
                r.generation, r.x = g, [float(v) for v in x]
            ranks = [float(k) for k in rank([r.score for r in results])]
            with _own_stream(stream):
                es.tell([x.copy() for x in xs], ranks)
            outcome.evaluated += results
            if on_generation is not None:
                on_generation(g, results)
    except _Stopped as stop:
        outcome.stopped_by = stop.why
    outcome.computed_units = evaluator.computed_units
    if outcome.evaluated and outcome.stopped_by is None:
        # Lexicographic best; the earliest among equals (the baselines come first).
        outcome.best = min(outcome.evaluated, key=lambda v: v.score.key())
    return outcome


def _current(case: Case, count: int) -> dict[str, Any]:
    """The base design's radius, modulus and bending directions for ``count`` (those of
    its one pattern when it gives none): the start of their coordinates."""
    spec = case.scenario.catheter
    patterns = spec.bending_patterns
    pattern = patterns[0] if len(patterns) == 1 else "planar"  # several: refused later
    if spec.bending_directions_deg and count in spec.bending_directions_deg:
        pattern = "custom"
    return {
        "radius_cm": spec.radius_cm,
        "youngs_modulus_pa": spec.youngs_modulus_pa,
        "bending_directions_deg": {str(count): list(spec.directions_for(count, pattern))},
    }
