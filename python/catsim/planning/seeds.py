"""Seed robustness of a selection (issue 14 item 6): the same selection for several seeds.

The search of a step is random (its generator is drawn from (seed, n, step)); a
design can track a branch with one seed and fail it with another. :func:`select_seeds`
runs :func:`~catsim.planning.selection.select` once per seed and
:class:`SeedsResult` reports, per design, the share of seeds that track each branch.

Selection over seeds. A plan that tracks a branch is a *certificate*: each of its
steps was checked against the thresholds and bounds when it was found, so the design
can track the branch whatever the seed that found it. A design therefore tracks a
branch when *some* seed's plan does (the union of the seeds' successes), and only
then: a branch that no seed tracked counts as lost. The selected design is the
simplest whose union covers every branch (fewest actuators; among equal counts the
lowest mean discrepancy of the certificate plans, each branch's first certifying
seed in seed order). Each seed's run is independent of the number of workers, hence
so is this result.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from catsim.planning.designs import Design, simplest_design
from catsim.planning.records import ActuatorSummary, SelectionResult, TrackResult

if TYPE_CHECKING:
    from catsim.scenario import Scenario

__all__ = ["MAX_SEEDS", "SeedsResult", "parse_seeds", "select_seeds"]

#: The most seeds one run takes (each is a whole selection).
MAX_SEEDS = 100


def parse_seeds(text: str, field: str = "--seeds") -> tuple[int, ...]:
    """Seeds written as a range ``0-4``, a list ``0,3,7`` or a mix (``0-2,9``).

    Raises
    ------
    ValueError
        Not integers >= 0, a range that runs backwards, a repeated seed, or more
        than :data:`MAX_SEEDS` seeds; the message names ``field`` and the value.
    """
    out: list[int] = []
    raw = str(text).strip()
    for part in raw.split(","):
        part = part.strip()
        lo, dash, hi = part.partition("-")
        try:
            if not (lo.isdigit() and (not dash or hi.isdigit())):
                raise ValueError
            first, last = int(lo), int(hi) if dash else int(lo)
        except ValueError:
            raise ValueError(
                f"{field}: expected seeds as a range 0-4 or a list 0,3,7 of integers >= 0, "
                f"got {text!r}"
            ) from None
        if last < first:
            raise ValueError(f"{field}: the range {part!r} runs backwards in {text!r}")
        if last - first + 1 + len(out) > MAX_SEEDS:
            raise ValueError(f"{field}: at most {MAX_SEEDS} seeds, got more in {text!r}")
        for s in range(first, last + 1):
            if s in out:
                raise ValueError(f"{field}: seed {s} is given twice in {text!r}")
            if s > 2**63 - 1:
                raise ValueError(f"{field}: seed {s} is above 2^63 - 1 in {text!r}")
            out.append(s)
    return tuple(out)


@dataclass
class SeedsResult:
    """The selections of several seeds (one :class:`SelectionResult` each, in seed order)."""

    seeds: tuple[int, ...]
    runs: list[SelectionResult]

    @property
    def designs(self) -> tuple[Design, ...]:
        return self.runs[0].designs

    @property
    def branch_ids(self) -> tuple[str, ...]:
        return self.runs[0].branch_ids

    @property
    def complete(self) -> bool:
        return len(self.runs) == len(self.seeds) and all(r.complete for r in self.runs)

    def shares(self, design: Design) -> dict[str, float]:
        """Per branch, the share of the seeds whose plan tracks it (0 to 1)."""
        runs = self.runs
        return {
            b: sum(_tracks(r, design, b) for r in runs) / len(runs) if runs else math.nan
            for b in self.branch_ids
        }

    def certificate(self, design: Design, branch: str) -> tuple[int, TrackResult] | None:
        """The first seed (in seed order) whose plan tracks ``branch``, with that plan."""
        for seed, run in zip(self.seeds, self.runs, strict=False):
            track = run.tracks.get(design, {}).get(branch)
            if track is not None and track.success:
                return seed, track
        return None

    def summary(self) -> list[ActuatorSummary]:
        """The selection table over the seeds: a branch passes when some seed's plan
        tracks it (module docstring); discrepancy, moment and strain of the
        certificate plans, times the mean over the seeds."""
        rows = []
        per_moment = self.runs[0].strain_per_moment
        by_seed = [{r.design: r for r in run.summary()} for run in self.runs]
        for d in self.designs:
            certs = [self.certificate(d, b) for b in self.branch_ids]
            plans = [c[1] for c in certs if c is not None]
            moment = max((t.max_moment_Nm for t in plans), default=math.nan)
            rows.append(
                ActuatorSummary(
                    n=int(d),
                    branches_passed=len(plans),
                    branches_total=len(self.branch_ids),
                    mean_time_s=_mean([s[d].mean_time_s for s in by_seed]),
                    mean_full_time_s=_mean([s[d].mean_full_time_s for s in by_seed]),
                    mean_discrepancy_cm=_mean([t.discrepancy for t in plans]),
                    steps_solved=sum(s[d].steps_solved for s in by_seed),
                    pattern=d.pattern,
                    max_moment_Nm=moment,
                    max_strain=moment * per_moment,
                )
            )
        return rows

    @property
    def selected_design(self) -> Design | None:
        """The simplest design whose seeds together track every branch, or None (also
        for an incomplete run)."""
        return simplest_design(self.summary()) if self.complete else None

    def per_seed_selected(self) -> list[Design | None]:
        """Each seed's own selected design."""
        return [r.selected_design for r in self.runs]

    def to_dict(self) -> dict[str, Any]:
        """The ``seeds.json`` content: per design the share of seeds tracking each
        branch, the certifying seed of each branch, and the selection (strict JSON
        values; NaN written as null)."""
        selected = self.selected_design
        return {
            "seeds": list(self.seeds),
            "complete": self.complete,
            "rule": (
                "a design tracks a branch when some seed's plan tracks it (a plan is a "
                "certificate: every step checked); selected: the simplest design whose "
                "seeds together track every branch"
            ),
            "selected": None if selected is None else str(selected),
            "per_seed_selected": [None if s is None else str(s) for s in self.per_seed_selected()],
            "designs": {
                str(d): {
                    "share_of_seeds": self.shares(d),
                    "certified_by_seed": {
                        b: (None if c is None else c[0])
                        for b, c in ((b, self.certificate(d, b)) for b in self.branch_ids)
                    },
                    "branches_passed_union": row.branches_passed,
                    "branches_passed_by_seed": [
                        sum(t.success for t in r.tracks.get(d, {}).values()) for r in self.runs
                    ],
                }
                for d, row in zip(self.designs, self.summary(), strict=True)
            },
        }


def _tracks(run: SelectionResult, design: Design, branch: str) -> bool:
    track = run.tracks.get(design, {}).get(branch)
    return track is not None and track.success


def _mean(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def select_seeds(
    scenario: Scenario,
    seeds: Sequence[int],
    *,
    run: Callable[[int], SelectionResult] | None = None,
    **select_options: Any,
) -> SeedsResult:
    """Run the selection once per seed (``select(scenario, seed=s, **select_options)``,
    or ``run(s)`` when given, e.g. to store each seed's run) and collect them; an
    interrupted seed's run ends the loop (the result is then incomplete).

    Raises
    ------
    ValueError
        No seeds, or a repeated one.
    """
    from catsim.planning.selection import select

    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("seeds: give one seed at least")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds: a seed is given twice in {list(seeds)}")
    runs: list[SelectionResult] = []
    for s in seeds:
        result = run(s) if run is not None else select(scenario, seed=s, **select_options)
        runs.append(result)
        if not result.complete:
            break
    return SeedsResult(seeds, runs)
