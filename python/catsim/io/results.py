"""A run's results, typed: :class:`RunResults` to and from ``results.json``.

``results.json`` holds the scenario as loaded (:meth:`Scenario.to_dict`), the
catsim and dependency versions, the optimiser and its options, the seed and run
settings, the summary table (``by_actuators``), the selected design, and for every
design and branch the full per-step plan, the distances and the failure, if any.
Strict JSON: non-finite numbers are written as ``null`` and read back as NaN.
Everything the command line prints can be rebuilt from it alone.

Designs (method.md section 7) are an actuator count and a bending pattern. A run
whose designs are all planar writes the file as before patterns existed (``tracks``
keyed by the count, ``"2"``); a run with other patterns adds ``bending_patterns``
and ``designs`` (the table's designs, ``["2", "2/helical", "3/custom"]``), a
``pattern`` per ``by_actuators`` row and ``selected_pattern``, and keys its
``tracks`` by design (``"2"`` planar, ``"2/helical"``). Files without these keys
read as planar.

Units follow the scenario (method.md section 0): lengths in cm, moments in N·m,
angles in rad, times in s. They are also recorded under the ``units`` key.

(About 700 lines: the record, its two builders, its JSON form and the checks of a
file read back, types and meaning, stay together, so that a key is added in one place.)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import orjson

from catsim.errors import CatsimError
from catsim.io.encoding import (
    RecordFieldError,
    json_bytes,
    raw_track,
    read_float,
    read_int,
    record_from_dict,
    track_from_dict,
)
from catsim.io.memo import SaveMemo
from catsim.io.provenance import now, optimizer_record, versions
from catsim.io.tables import SUMMARY_KEYS_REQUIRED, summary_keys
from catsim.planning.designs import PLANAR, Design, check_patterns, simplest_design
from catsim.planning.records import TrackResult, strain_per_moment

if TYPE_CHECKING:
    from catsim.planning.records import ActuatorSummary, SelectionResult
    from catsim.scenario import Scenario

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "RESULTS_FILE",
    "UNITS",
    "ResultsError",
    "RunResults",
    "track_summary",
]

FORMAT = "catsim-results"
FORMAT_VERSION = 1
RESULTS_FILE = "results.json"

#: Units of the per-step fields of ``results.json``.
UNITS = {
    "length": "cm",
    "moment": "N·m",
    "angle": "rad",
    "time": "s",
    "objective": "cm (d_tip + gamma * d_body_mean)",
}

_REQUIRED = (
    "format",
    "format_version",
    "kind",
    "complete",
    "scenario",
    "optimizer",
    "seed",
    "actuator_counts",
    "branch_ids",
    "by_actuators",
    "selected_actuators",
    "tracks",
)

_JSON_KINDS = {bool: "boolean", dict: "object", list: "array"}
_TYPED_KEYS = (
    ("complete", bool),
    ("scenario", dict),
    ("optimizer", dict),
    ("actuator_counts", list),
    ("branch_ids", list),
    ("by_actuators", list),
    ("tracks", dict),
)


class ResultsError(CatsimError):
    """A results folder or ``results.json`` that cannot be read.

    The message names the file and, where there is one, the offending field
    (dotted path, e.g. ``tracks.2.01101.steps[3].d_tip``).
    """

    def __init__(self, file: str | Path, field: str | None, reason: str) -> None:
        super().__init__(reason, file=file, field=field)


def track_summary(track: TrackResult, per_moment: float = math.nan) -> ActuatorSummary:
    """The one-row summary of a single trajectory (``catsim track``); ``per_moment`` is
    r / (E I) in 1/(N·m), for its largest strain."""
    from catsim.planning.records import ActuatorSummary

    return ActuatorSummary(
        n=track.n_actuators,
        branches_passed=int(track.success),
        branches_total=1,
        mean_time_s=track.total_time_s,
        mean_full_time_s=track.total_time_s,
        mean_discrepancy_cm=track.discrepancy,
        steps_solved=track.steps_completed + (track.failure is not None),
        pattern=track.pattern,
        max_moment_Nm=track.max_moment_Nm,
        max_strain=track.max_moment_Nm * per_moment,
    )


@dataclasses.dataclass
class RunResults:
    """Everything ``results.json`` holds about one run (selection or single track).

    Attributes follow the JSON keys. ``tracks`` maps design -> branch id ->
    trajectory; ``time_share_s`` the same keys to the branch's share of the
    computation time. A design (:class:`~catsim.planning.designs.Design`) is the
    actuator count itself when planar, so ``tracks[2]`` is the planar design with 2
    actuators. ``selected_actuators`` is the selected design (a ``Design``, i.e. its
    count). ``folder`` is where the results were read from (not written).
    """

    kind: str  # "selection" or "track"
    complete: bool
    scenario: dict[str, Any]  # Scenario.to_dict()
    optimizer: dict[str, Any]  # name, options, resolved_options
    seed: int
    actuator_counts: tuple[int, ...]
    branch_ids: tuple[str, ...]
    by_actuators: list[ActuatorSummary]
    selected_actuators: int | None
    tracks: dict[int, dict[str, TrackResult]]
    time_share_s: dict[int, dict[str, float]]
    steps_solved: dict[int, int] = dataclasses.field(default_factory=dict)
    shared_prefixes: bool = True
    workers: int = 1
    wall_time_s: float = math.nan
    created: str | None = None
    command: list[str] | None = None
    versions: dict[str, str] = dataclasses.field(default_factory=dict)
    units: dict[str, str] = dataclasses.field(default_factory=lambda: dict(UNITS))
    patterns: tuple[str, ...] = (PLANAR,)
    #: The run's designs in table order; default each count with each pattern.
    designs: tuple[Design, ...] = ()
    #: Designs that embed a smaller one of the run (planning.monotone): larger -> smaller.
    embedded: dict[Design, Design] = dataclasses.field(default_factory=dict)
    #: The planner (``"greedy"`` or ``"beam:K"``) and, per design, the branches the
    #: greedy walk failed and the look-ahead tracked (planning.beam).
    plan: str = "greedy"
    look_ahead: dict[Design, list[str]] = dataclasses.field(default_factory=dict)
    folder: Path = dataclasses.field(default=Path("<results>"), compare=False)

    def __post_init__(self) -> None:
        if not self.designs:
            self.designs = tuple(Design(n, p) for n in self.actuator_counts for p in self.patterns)

    # ------------------------------------------------------------------ building

    @classmethod
    def from_selection(
        cls, result: SelectionResult, *, command: Sequence[str] | None = None
    ) -> RunResults:
        """The results of an actuator selection run (complete or partial)."""
        order = {b: i for i, b in enumerate(result.branch_ids)}
        rows = result.summary()  # once: each call walks every step of every track
        return cls(
            kind="selection",
            complete=bool(result.complete),
            scenario=result.scenario.to_dict(),
            optimizer=optimizer_record(result.optimizer, result.optimizer_options),
            seed=result.seed,
            actuator_counts=tuple(result.actuator_counts),
            branch_ids=tuple(result.branch_ids),
            by_actuators=rows,
            # SelectionResult.selected_design, from the rows at hand
            selected_actuators=simplest_design(rows) if result.complete else None,
            tracks={
                d: dict(sorted(result.tracks.get(d, {}).items(), key=lambda kv: order[kv[0]]))
                for d in result.designs
            },
            time_share_s={
                n: {b: result.time_share_s.get(n, {}).get(b, t.total_time_s) for b, t in ts.items()}
                for n, ts in result.tracks.items()
            },
            steps_solved=dict(result.steps_solved),
            shared_prefixes=result.shared_prefixes,
            workers=result.workers,
            wall_time_s=result.wall_time_s,
            created=now(),
            command=None if command is None else list(command),
            versions=versions(),
            patterns=tuple(result.patterns),
            designs=tuple(result.designs),
            embedded=dict(result.embedded),
            plan=result.plan,
            look_ahead={d: list(v) for d, v in result.look_ahead.items()},
        )

    @classmethod
    def from_track(
        cls,
        track: TrackResult,
        scenario: Scenario,
        *,
        optimizer: str,
        optimizer_options: Mapping[str, Any],
        seed: int,
        wall_time_s: float,
        complete: bool = True,
        command: Sequence[str] | None = None,
    ) -> RunResults:
        """The results of one trajectory (``catsim track``): a selection with one
        actuator count and one branch; ``kind`` is ``"track"``, no selected design."""
        spec = scenario.catheter
        summary = track_summary(
            track, strain_per_moment(spec.radius_cm, spec.bending_stiffness_nm2)
        )
        n = track.design
        return cls(
            kind="track",
            complete=bool(complete),
            scenario=scenario.to_dict(),
            optimizer=optimizer_record(optimizer, optimizer_options),
            seed=int(seed),
            actuator_counts=(n,),
            branch_ids=(track.branch,),
            by_actuators=[summary],
            selected_actuators=None,
            tracks={n: {track.branch: track}},
            time_share_s={n: {track.branch: track.total_time_s}},
            steps_solved={n: summary.steps_solved},
            shared_prefixes=False,
            workers=1,
            wall_time_s=wall_time_s,
            created=now(),
            command=None if command is None else list(command),
            versions=versions(),
            patterns=(track.pattern,),
            designs=(n,),
        )

    # ------------------------------------------------------------------- reading

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self.scenario.get("name", "scenario"))

    @property
    def patterned(self) -> bool:
        """Whether the run has designs with a pattern other than planar."""
        return any(not d.is_planar for d in self.designs)

    @property
    def strain_per_moment(self) -> float:
        """r / (E I) in 1/(N·m) of the run's catheter (NaN if the record lacks it)."""
        cat = self.scenario.get("catheter", {})
        try:
            r, e = float(cat["radius_cm"]), float(cat["youngs_modulus_pa"])
        except (KeyError, TypeError, ValueError):
            return math.nan
        return strain_per_moment(r, e * math.pi * (r / 100.0) ** 4 / 4.0)

    @property
    def default_actuators(self) -> int:
        """The design a figure or plan shows by default: the selected design, else the
        largest count tried (with the run's first pattern)."""
        if self.selected_actuators is not None:
            return self.selected_actuators
        top = max(int(n) for n in self.actuator_counts)
        return next((d for d in reversed(self.designs) if int(d) == top), Design(top))

    def design(self, n: int, pattern: str | None = None) -> Design:
        """The design with ``n`` actuators and ``pattern`` (default: the pattern of
        ``n`` when it is a design, else planar when the run has it, else the run's
        only pattern)."""
        if pattern is not None:
            return Design(int(n), pattern)
        if isinstance(n, Design):
            return n
        of_n = [d for d in self.designs if int(d) == int(n)]
        return Design(n) if Design(n) in of_n or len(of_n) != 1 else of_n[0]

    def track(self, n: int, branch: str, pattern: str | None = None) -> TrackResult:
        """One trajectory (design from ``n`` and ``pattern``, see :meth:`design`).

        Raises
        ------
        ResultsError
            When the run has no trajectory for (``n``, ``branch``); the message lists
            what there is.
        """
        file = self.folder / RESULTS_FILE
        n = self.design(n, pattern)
        by_branch = self.tracks.get(n)
        if by_branch is None:
            have = ", ".join(str(k) for k in self.tracks) or "none"
            what = "designs" if self.patterned else "actuator counts"
            raise ResultsError(
                file,
                "tracks",
                f"no trajectories with {n.label} ({what} here: {have})",
            )
        if branch not in by_branch:
            ids = list(by_branch)
            shown = ", ".join(repr(i) for i in ids[:12]) + (
                f", ... ({len(ids)} in all)" if len(ids) > 12 else ""
            )
            raise ResultsError(
                file,
                f"tracks.{n}",
                f"no branch {branch!r} (branches with {n.label}: {shown or 'none'})",
            )
        return by_branch[branch]

    def build_scenario(self) -> Scenario:
        """The :class:`~catsim.scenario.Scenario` the run used, rebuilt from its record."""
        from catsim.scenario import scenario_from_dict

        return scenario_from_dict(self.scenario)

    def to_selection(self) -> SelectionResult:
        """Rebuild a :class:`SelectionResult` (scenario included).

        Its :meth:`~SelectionResult.summary` recomputes the table from the
        trajectories, independently of the stored ``by_actuators``.
        """
        from catsim.planning.records import SelectionResult

        return SelectionResult(
            scenario=self.build_scenario(),
            optimizer=self.optimizer["name"],
            optimizer_options=dict(self.optimizer.get("options", {})),
            seed=self.seed,
            actuator_counts=self.actuator_counts,
            shared_prefixes=self.shared_prefixes,
            workers=self.workers,
            tracks=self.tracks,
            time_share_s=self.time_share_s,
            steps_solved=self.steps_solved,
            wall_time_s=self.wall_time_s,
            complete=self.complete,
            patterns=self.patterns,
            designs=self.designs,
            embedded=dict(self.embedded),
            plan=self.plan,
            look_ahead={d: list(v) for d, v in self.look_ahead.items()},
        )

    def non_monotone(self) -> list[dict[str, Any]]:
        """Pairs of designs of one pattern where a branch tracked with fewer actuators
        is lost with more (:func:`catsim.planning.monotone.non_monotone`)."""
        from catsim.planning.monotone import non_monotone

        return non_monotone(self.tracks, self.designs, self.branch_ids)

    # ---------------------------------------------------------------------- JSON

    def to_dict(self) -> dict[str, Any]:
        """The ``results.json`` content (strict JSON, keys in the file's order)."""
        return orjson.loads(self.to_json())

    def to_json(self, memo: SaveMemo | None = None) -> bytes:
        """``results.json`` as UTF-8 bytes: strict JSON, without indentation (a
        selection's file is tens of megabytes; every JSON tool reads it, ``python -m
        json.tool`` or ``jq`` indent it). ``memo``: the save's
        :class:`~catsim.io.memo.SaveMemo`, shared with the CSV files."""
        return json_bytes(self._raw_dict(SaveMemo() if memo is None else memo))

    def _raw_dict(self, memo: SaveMemo) -> dict[str, Any]:
        """:meth:`to_dict` with values as they are (tuples, NaN), for :func:`json_bytes`."""
        keys = summary_keys(self.patterned)
        per_moment = self.strain_per_moment
        patterns: dict[str, Any] = {}
        selected: dict[str, Any] = {}
        if self.patterned:
            patterns["bending_patterns"] = list(self.patterns)
            patterns["designs"] = [str(d) for d in self.designs]
            sel = self.selected_actuators
            selected["selected_pattern"] = None if sel is None else Design(sel).pattern
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "kind": self.kind,
            "complete": self.complete,
            "created": self.created,
            "command": self.command,
            "versions": self.versions,
            "units": self.units,
            "scenario": self.scenario,
            "optimizer": self.optimizer,
            "seed": self.seed,
            "actuator_counts": list(self.actuator_counts),
            **patterns,
            "shared_prefixes": self.shared_prefixes,
            "workers": self.workers,
            "wall_time_s": self.wall_time_s,
            "branch_ids": list(self.branch_ids),
            "by_actuators": [{k: getattr(r, k) for k in keys} for r in self.by_actuators],
            "selected_actuators": self.selected_actuators,
            **selected,
            **self._monotone_keys(),
            "tracks": {
                str(n): {
                    b: raw_track(t, self.time_share_s.get(n, {}).get(b), per_moment, memo)
                    for b, t in by_branch.items()
                }
                for n, by_branch in self.tracks.items()
            },
            "steps_solved": {str(n): v for n, v in self.steps_solved.items()},
        }

    def _monotone_keys(self) -> dict[str, Any]:
        """``embedded_designs`` (larger -> smaller design, monotone by construction)
        and ``non_monotone`` (counts where a branch was lost with more actuators), for
        a selection; with look-ahead also ``plan`` and ``look_ahead_tracked``."""
        if self.kind != "selection":
            return {}
        out: dict[str, Any] = {
            "embedded_designs": {str(k): str(v) for k, v in self.embedded.items()},
            "non_monotone": self.non_monotone(),
        }
        if self.plan != "greedy":  # the files of greedy runs stay as they were
            out["plan"] = self.plan
            out["look_ahead_tracked"] = {str(d): list(v) for d, v in self.look_ahead.items()}
        return out

    @classmethod
    def from_dict(cls, data: Any, file: str | Path = "<results>") -> RunResults:
        """Check and read a parsed ``results.json``; ``file`` names it in errors.

        Raises
        ------
        ResultsError
            Another format, a missing or ill-typed key, or a trajectory record that
            cannot be read; the message names the file and the field.
        """
        from catsim.planning.records import ActuatorSummary

        file = Path(file)
        _check_header(data, file)
        counts = _check_counts(data["actuator_counts"], file)
        patterns = _check_patterns(data.get("bending_patterns", [PLANAR]), file)
        designs = _check_designs(data, counts, patterns, file)
        branch_ids = _check_branch_ids(data["branch_ids"], file)
        _check_scenario(data["scenario"], file)
        by_actuators = []
        for i, row in enumerate(data["by_actuators"]):
            if not isinstance(row, dict):
                raise ResultsError(file, f"by_actuators[{i}]", "must be an object")
            for key in SUMMARY_KEYS_REQUIRED:
                if key not in row:
                    raise ResultsError(file, f"by_actuators[{i}].{key}", "missing required key")
            try:
                summary = record_from_dict(ActuatorSummary, row)
            except RecordFieldError as exc:
                raise ResultsError(file, f"by_actuators[{i}].{exc.path}", exc.reason) from None
            _check_summary(summary, designs, file, f"by_actuators[{i}]")
            by_actuators.append(summary)
        selected = _check_selected(data, designs, by_actuators, file)
        tracks: dict[int, dict[str, TrackResult]] = {}
        shares: dict[int, dict[str, float]] = {}
        for n_text, by_branch in data["tracks"].items():
            if not isinstance(by_branch, dict):
                raise ResultsError(file, f"tracks.{n_text}", "must be an object branch -> record")
            n = _design_key(n_text, designs, file, f"tracks.{n_text}")
            tracks[n], shares[n] = {}, {}
            for b, t in by_branch.items():
                if b not in branch_ids:
                    raise ResultsError(
                        file, f"tracks.{n_text}.{b}", "is not one of the run's branch_ids"
                    )
                try:
                    if not isinstance(t, dict):
                        raise TypeError(f"expected an object, got {t!r}")
                    tracks[n][b] = track_from_dict(t)
                    shares[n][b] = read_float(t.get("time_share_s"))
                except RecordFieldError as exc:
                    raise ResultsError(
                        file,
                        f"tracks.{n_text}.{b}.{exc.path}",
                        f"not a valid trajectory record: {exc.reason}",
                    ) from None
                except (KeyError, TypeError, IndexError, ValueError) as exc:
                    detail = f"missing key {exc}" if isinstance(exc, KeyError) else str(exc)
                    raise ResultsError(
                        file, f"tracks.{n_text}.{b}", f"not a valid trajectory record: {detail}"
                    ) from None
                if tracks[n][b].design != n or tracks[n][b].branch != b:
                    raise ResultsError(
                        file,
                        f"tracks.{n_text}.{b}",
                        f"holds the trajectory of branch {tracks[n][b].branch!r} with "
                        f"{tracks[n][b].design.label}",
                    )
        extras = _read_extras(data, designs, file)
        extras["embedded"] = _read_embedded(data.get("embedded_designs", {}), designs, file)
        extras["plan"], extras["look_ahead"] = _read_look_ahead(data, designs, branch_ids, file)
        return cls(
            kind=str(data["kind"]),
            complete=data["complete"],
            scenario=data["scenario"],
            optimizer=data["optimizer"],
            actuator_counts=counts,
            branch_ids=branch_ids,
            by_actuators=by_actuators,
            selected_actuators=selected,
            tracks=tracks,
            time_share_s=shares,
            patterns=patterns,
            designs=designs,
            folder=file.parent,
            **extras,
        )


def _check_header(data: Any, file: Path) -> None:
    """The format, version, required keys and their JSON types."""
    if not isinstance(data, dict):
        raise ResultsError(file, None, "must hold a JSON object")
    if data.get("format") != FORMAT:
        raise ResultsError(file, "format", f"must be {FORMAT!r}, got {data.get('format')!r}")
    if data.get("format_version") != FORMAT_VERSION:
        raise ResultsError(
            file,
            "format_version",
            f"this catsim reads version {FORMAT_VERSION}, got {data.get('format_version')!r}",
        )
    for key in _REQUIRED:
        if key not in data:
            raise ResultsError(file, key, "missing required key")
    for key, tp in _TYPED_KEYS:
        if not isinstance(data[key], tp):
            raise ResultsError(
                file, key, f"must be a JSON {_JSON_KINDS[tp]}, got {type(data[key]).__name__}"
            )
    sel = data["selected_actuators"]
    if sel is not None and (isinstance(sel, bool) or not isinstance(sel, int)):
        raise ResultsError(file, "selected_actuators", f"must be an integer or null, got {sel!r}")


_KINDS = ("selection", "track")


def _design_key(text: Any, designs: tuple[Design, ...], file: Path, field: str) -> Design:
    """A design written as a JSON key (``"2"``, ``"2/helical"``), one of the run's."""
    try:
        n: Design | None = Design.parse(str(text))
    except ValueError:
        n = None
    if n is None or n not in designs:
        if any(not d.is_planar for d in designs):
            what, shown = "designs", [str(d) for d in designs]
        else:  # the words of planar runs, as before designs had patterns
            what, shown = "actuator_counts", [int(d) for d in designs]
        raise ResultsError(file, field, f"must be one of the run's {what} {shown}, got {text!r}")
    return n


def _check_designs(
    data: dict[str, Any], counts: tuple[int, ...], patterns: tuple[str, ...], file: Path
) -> tuple[Design, ...]:
    """The run's designs: the ``designs`` key, else each count with each pattern."""
    raw = data.get("designs")
    if raw is None:
        return tuple(Design(n, p) for n in counts for p in patterns)
    if not isinstance(raw, list) or not raw:
        raise ResultsError(file, "designs", f"must be a non-empty JSON array, got {raw!r}")
    out = []
    for i, text in enumerate(raw):
        try:
            d = Design.parse(text)
        except ValueError as exc:
            raise ResultsError(file, f"designs[{i}]", str(exc)) from None
        if int(d) not in counts or d in out:
            raise ResultsError(
                file,
                f"designs[{i}]",
                f"must be a new design with one of the run's actuator_counts {list(counts)}, "
                f"got {text!r}",
            )
        out.append(d)
    return tuple(out)


def _check_patterns(raw: Any, file: Path) -> tuple[str, ...]:
    if not isinstance(raw, list):
        raise ResultsError(file, "bending_patterns", f"must be a JSON array, got {raw!r}")
    try:
        return check_patterns(raw, "bending_patterns")
    except (TypeError, ValueError) as exc:
        raise ResultsError(file, "bending_patterns", str(exc)) from None


def _check_counts(raw: list[Any], file: Path) -> tuple[int, ...]:
    from catsim.scenario.spec import MAX_ACTUATORS

    if not raw:
        raise ResultsError(file, "actuator_counts", "must not be empty")
    for i, n in enumerate(raw):
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ACTUATORS:
            raise ResultsError(
                file,
                f"actuator_counts[{i}]",
                f"must be an integer from 1 to {MAX_ACTUATORS}, got {n!r}",
            )
    if list(raw) != sorted(set(raw)):
        raise ResultsError(file, "actuator_counts", f"must be increasing, got {raw!r}")
    return tuple(raw)


def _check_branch_ids(raw: list[Any], file: Path) -> tuple[str, ...]:
    if not raw:
        raise ResultsError(
            file, "branch_ids", "must not be empty (a run tracks one branch at least)"
        )
    for i, b in enumerate(raw):
        if not isinstance(b, str):
            raise ResultsError(file, f"branch_ids[{i}]", f"must be a string, got {b!r}")
    if len(set(raw)) != len(raw):
        raise ResultsError(file, "branch_ids", "must not repeat a branch")
    return tuple(raw)


def _check_scenario(raw: dict[str, Any], file: Path) -> None:
    """The scenario record: its tables there, and its tracking settings valid (plans
    and figures read them); the vessel is checked when it is rebuilt."""
    from catsim.scenario.checker import Context, ScenarioError
    from catsim.scenario.parse import parse_tracking

    for key in ("catheter", "vessel", "tracking"):
        if key not in raw:
            raise ResultsError(file, f"scenario.{key}", "missing required table")
        if not isinstance(raw[key], dict):
            raise ResultsError(file, f"scenario.{key}", "must be a JSON object")
    ctx = Context(None, "<results>", file.parent, warn_old_keys=False)
    try:
        parse_tracking(ctx, raw)
    except ScenarioError as exc:
        raise ResultsError(file, f"scenario.{exc.field}", exc.reason) from None


def _check_summary(
    row: ActuatorSummary, designs: tuple[Design, ...], file: Path, field: str
) -> None:
    counts = sorted({int(d) for d in designs})
    if row.n not in counts:
        raise ResultsError(
            file,
            f"{field}.n",
            f"must be one of the run's actuator_counts {counts}, got {row.n}",
        )
    if row.design not in designs:
        patterns = sorted({d.pattern for d in designs})
        raise ResultsError(
            file,
            f"{field}.pattern",
            f"must be one of the run's bending_patterns {patterns}, got {row.pattern!r}",
        )
    if not 0 <= row.branches_passed <= row.branches_total:
        raise ResultsError(
            file,
            f"{field}.branches_passed",
            f"must be from 0 to branches_total = {row.branches_total}, got {row.branches_passed}",
        )


def _check_selected(
    data: dict[str, Any], designs: tuple[Design, ...], rows: list[ActuatorSummary], file: Path
) -> Design | None:
    """The selected design: null, or the simplest design whose row passed every branch
    (fewest actuators; among equal counts the lowest mean discrepancy)."""
    sel = data["selected_actuators"]
    pattern = data.get("selected_pattern", PLANAR if sel is not None else None)
    if sel is None:
        if pattern is not None:
            raise ResultsError(
                file,
                "selected_pattern",
                f"must be null when selected_actuators is, got {pattern!r}",
            )
        return None
    counts = sorted({int(d) for d in designs})
    if sel not in counts:
        raise ResultsError(
            file,
            "selected_actuators",
            f"must be null or one of the run's actuator_counts {counts}, got {sel}",
        )
    if not isinstance(pattern, str) or pattern not in {d.pattern for d in designs}:
        raise ResultsError(
            file, "selected_pattern", f"must be one of the run's bending_patterns, got {pattern!r}"
        )
    chosen = Design(sel, pattern)
    best = simplest_design(rows)
    if best != chosen:
        # Planar runs keep the words they had before designs had patterns.
        what = "design" if any(not d.is_planar for d in designs) else "count"
        said = (
            f"the {'simplest' if what == 'design' else 'smallest'} {what} that passed "
            f"every branch is {best}"
            if best is not None
            else f"no {what} passed every branch"
        )
        raise ResultsError(file, "selected_actuators", f"is {chosen}, but by_actuators says {said}")
    return chosen


def _read_extras(data: dict[str, Any], designs: tuple[Design, ...], file: Path) -> dict[str, Any]:
    """The keys with defaults: seed, steps_solved, run settings, provenance."""
    out: dict[str, Any] = {}
    if data["kind"] not in _KINDS:
        raise ResultsError(file, "kind", f"must be one of {list(_KINDS)}, got {data['kind']!r}")
    try:
        out["seed"] = read_int(data["seed"])
    except TypeError as exc:
        raise ResultsError(file, "seed", str(exc)) from None
    solved = data.get("steps_solved", {})
    if not isinstance(solved, dict):
        raise ResultsError(file, "steps_solved", "must be a JSON object count -> steps")
    out["steps_solved"] = {}
    for n_text, v in solved.items():
        n = _design_key(n_text, designs, file, f"steps_solved.{n_text}")
        try:
            out["steps_solved"][n] = read_int(v)
        except TypeError as exc:
            raise ResultsError(file, f"steps_solved.{n_text}", str(exc)) from None
    for key, default, tp in (
        ("shared_prefixes", True, bool),
        ("workers", 1, int),
        ("versions", {}, dict),
        ("units", UNITS, dict),
    ):
        value = data.get(key, default)
        if not isinstance(value, tp) or (tp is int and isinstance(value, bool)):
            raise ResultsError(
                file, key, f"must be a JSON {_JSON_KINDS.get(tp, 'integer')}, got {value!r}"
            )
        out[key] = dict(value) if tp is dict else value
    try:
        out["wall_time_s"] = read_float(data.get("wall_time_s"))
    except TypeError as exc:
        raise ResultsError(file, "wall_time_s", str(exc)) from None
    out["created"] = data.get("created")
    out["command"] = data.get("command")
    return out


def _read_embedded(raw: Any, designs: tuple[Design, ...], file: Path) -> dict[Design, Design]:
    """``embedded_designs``: an object design -> design, both of the run."""
    if not isinstance(raw, dict):
        raise ResultsError(file, "embedded_designs", f"must be a JSON object, got {raw!r}")
    out: dict[Design, Design] = {}
    for large, small in raw.items():
        field = f"embedded_designs.{large}"
        out[_design_key(large, designs, file, field)] = _design_key(small, designs, file, field)
    return out


def _read_look_ahead(
    data: dict[str, Any], designs: tuple[Design, ...], branch_ids: tuple[str, ...], file: Path
) -> tuple[str, dict[Design, list[str]]]:
    """``plan`` (default ``"greedy"``) and ``look_ahead_tracked`` (design -> branch ids)."""
    plan = data.get("plan", "greedy")
    if not isinstance(plan, str):
        raise ResultsError(file, "plan", f"must be a JSON string, got {plan!r}")
    raw = data.get("look_ahead_tracked", {})
    if not isinstance(raw, dict):
        raise ResultsError(file, "look_ahead_tracked", f"must be a JSON object, got {raw!r}")
    out: dict[Design, list[str]] = {}
    for key, ids in raw.items():
        field = f"look_ahead_tracked.{key}"
        if not isinstance(ids, list) or not all(b in branch_ids for b in ids):
            raise ResultsError(file, field, f"must be a list of the run's branch ids, got {ids!r}")
        out[_design_key(key, designs, file, field)] = list(ids)
    return plan, out
