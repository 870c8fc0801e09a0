"""Monotone selection by construction: a design with 2n sections embeds one with n.

A catheter whose sections are the halves of another's (2n sections, each pair
summing to one of the n sections) and whose bending directions repeat pairwise
(psi'_{2i-1} = psi'_{2i} = psi_i) reproduces every plan of the smaller one exactly:
the same moment on both halves of a section gives both the same curvature, hence
the same arc, the same shape, tip and body distances. The bounds of a step admit
the mapped action too: |dM_i| <= moment_step_max, |M_i| <= moment_limit and the
strain limit are per section and do not depend on n, and the insertion bound
depends on the tip-to-target distance, which is the same. (With ``sample_scheme =
"mc"`` the body samples of a step are drawn per design, so the mapped step is
measured on other samples; every mapped step is therefore re-checked, never
assumed.)

Which named patterns embed: ``planar`` into ``planar`` always. ``alternating``
(0, 90, 0, ...) and ``helical`` (0, 90, 180, 270, ...) never repeat a direction
pairwise, so nothing embeds into them, and they embed into no named pattern; a
scenario's explicit ``bending_directions_deg`` (``custom``) embeds when its 2n
list repeats the n list pairwise.

:func:`embeddings` finds, for each design of a run, the design it embeds (its
*source*); :func:`stages` orders the designs so that a source is finished before
the designs that embed it; :func:`mapped_plan` replays a source's plan on the
larger design (:func:`mapped_plans` the plans of many branches, their shared steps
once); :func:`better` keeps the better of the design's own search and the
mapped plan (success first, then more steps, then the lower discrepancy).
:func:`non_monotone` lists the pairs of counts where a branch tracked with fewer
actuators is lost with more.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from catsim.planning.designs import Design, design_directions
from catsim.planning.records import StepFailure, StepRecord, TrackResult

if TYPE_CHECKING:
    from catsim.planning.tracking import Tracker
    from catsim.planning.walk import WalkContext
    from catsim.scenario import CatheterSpec

__all__ = [
    "better",
    "embeddings",
    "embeds",
    "map_action",
    "mapped_hints",
    "mapped_plan",
    "mapped_plans",
    "non_monotone",
    "plan_actions",
    "source_label",
    "stages",
]


def _same_angle(a: float, b: float) -> bool:
    return math.isclose(((a - b + 180.0) % 360.0) - 180.0, 0.0, abs_tol=1e-9)


def embeds(spec: CatheterSpec, small: Design, large: Design) -> bool:
    """Whether ``large`` reproduces every plan of ``small`` exactly (module docstring):
    twice the sections, each pair of sections of ``large`` summing to a section of
    ``small`` and bending towards its direction."""
    n = int(small)
    if int(large) != 2 * n:
        return False
    halves = spec.sections_for(2 * n)
    whole = spec.sections_for(n)
    if not all(
        math.isclose(halves[2 * i] + halves[2 * i + 1], whole[i], rel_tol=1e-12)
        and math.isclose(halves[2 * i], halves[2 * i + 1], rel_tol=1e-12)
        for i in range(n)
    ):
        return False
    psi_small = design_directions(spec, small)
    psi_large = design_directions(spec, large)
    return all(
        _same_angle(psi_large[2 * i], psi_small[i])
        and _same_angle(psi_large[2 * i + 1], psi_small[i])
        for i in range(n)
    )


def embeddings(spec: CatheterSpec, designs: Sequence[Design]) -> dict[Design, Design]:
    """For each design of ``designs`` that embeds another of them, that one (the first
    in run order)."""
    out: dict[Design, Design] = {}
    for large in designs:
        for small in designs:
            if embeds(spec, small, large):
                out[large] = small
                break
    return out


def stages(designs: Sequence[Design], sources: Mapping[Design, Design]) -> list[list[Design]]:
    """The designs in stages, each after the stage of its source (run order inside a
    stage): stage 0 holds the designs without a source in the run."""
    level: dict[Design, int] = {}

    def depth(d: Design) -> int:
        if d not in level:
            level[d] = 0 if d not in sources else depth(sources[d]) + 1
        return level[d]

    out: list[list[Design]] = [[] for _ in range(1 + max((depth(d) for d in designs), default=0))]
    for d in designs:
        out[depth(d)].append(d)
    return out


def map_action(action: Sequence[float], n: int) -> NDArray[np.float64]:
    """The action of the 2n design that reproduces ``action`` of the n design: each
    dM_i on both halves of section i; the insertion (and roll) unchanged."""
    x = np.asarray(action, dtype=np.float64)
    return np.concatenate([np.repeat(x[:n], 2), x[n:]])


def step_action(record: StepRecord) -> list[float]:
    """The action of one step: (dM_1..dM_n, dd, droll in rad); droll is 0 in a run
    without roll (trim it to the tracker's width)."""
    return [*record.moment_change, record.insertion_step, math.radians(record.roll_change_deg)]


def plan_actions(track: TrackResult) -> NDArray[np.float64]:
    """The actions of a plan, one row per completed step (:func:`step_action`)."""
    rows = [step_action(s) for s in track.steps]
    return np.array(rows, dtype=np.float64).reshape(len(rows), int(track.n_actuators) + 2)


def mapped_hints(
    source: TrackResult, tracker: Tracker | None = None, width: int | None = None
) -> NDArray[np.float64]:
    """The source plan mapped to ``tracker``'s design, one row per step, as wide as
    its actions (``tracker.motion.n_variables``, or ``width`` without a tracker:
    the same for every branch of a design)."""
    acts = plan_actions(source)
    n = int(source.n_actuators)
    k = int(tracker.motion.n_variables) if width is None else int(width)
    if acts.shape[0] == 0:
        return np.empty((0, k))
    # map_action on every row at once: each dM_i on both halves, the rest unchanged.
    mapped = np.concatenate([np.repeat(acts[:, :n], 2, axis=1), acts[:, n:]], axis=1)
    if mapped.shape[1] > k:
        mapped = mapped[:, :k]
    elif mapped.shape[1] < k:
        mapped = np.hstack([mapped, np.zeros((mapped.shape[0], k - mapped.shape[1]))])
    return mapped


def source_label(source: Design) -> str:
    """The ``plan_source`` of a mapped plan: ``"mapped from 2"``, ``"mapped from 2/custom"``."""
    return f"mapped from {source}"


def mapped_plan(tracker: Tracker, source: TrackResult, label: str) -> TrackResult:
    """Replay ``source``'s plan on ``tracker``'s (larger) design, step by step, each
    step checked against its bounds and thresholds; stops at the first that fails."""
    result = tracker.new_result()
    result.plan_source = label
    state = tracker.initial_state()
    for action in mapped_hints(source, tracker):
        if state.steps_done >= tracker.n_targets:
            break
        outcome, state = tracker.apply_action(state, action)
        result.add(outcome)
        if isinstance(outcome, StepFailure):
            break
    return result


def mapped_plans(
    ctx: WalkContext, design: Design, branches: Sequence[int], label: str
) -> tuple[dict[int, TrackResult], dict[int, float]]:
    """:func:`mapped_plan` for several branches of ``design`` at once, each replaying
    the hints its tracker holds (``ctx.tracker(design, b).hint_actions``, the mapped
    plan of the source): the steps that branches share are replayed once
    (:func:`~catsim.planning.walk.replay_group`), every outcome the one a branch
    replayed alone gets. Returns the plans by branch index and each branch's share
    of the replay's time (a shared step's time split among the branches sharing it).
    """
    from catsim.planning.walk import replay_group

    group = tuple(sorted(int(b) for b in branches))
    if not group:
        return {}, {}
    steps = replay_group(ctx, design, group)
    sharing: dict[int, int] = {}
    for outcomes in steps.values():
        for o in outcomes:
            sharing[id(o)] = sharing.get(id(o), 0) + 1
    plans: dict[int, TrackResult] = {}
    shares: dict[int, float] = {}
    for b in group:
        result = ctx.tracker(design, b).new_result()
        result.plan_source = label
        for o in steps[b]:
            result.add(o)
        plans[b] = result
        shares[b] = float(sum(o.time_s / sharing[id(o)] for o in steps[b]))
    return plans, shares


def _rank(track: TrackResult) -> tuple[bool, int, float]:
    disc = track.discrepancy
    return (not track.success, -track.steps_completed, disc if math.isfinite(disc) else math.inf)


def better(search: TrackResult, mapped: TrackResult) -> TrackResult:
    """The better trajectory: success first, then more completed steps, then the lower
    discrepancy; the search on a tie."""
    return mapped if _rank(mapped) < _rank(search) else search


def non_monotone(
    tracks: Mapping[Design, Mapping[str, TrackResult]],
    designs: Sequence[Design],
    branch_ids: Sequence[str],
) -> list[dict[str, object]]:
    """The pairs of designs with the same pattern, fewer and more actuators, where a
    branch that the fewer track is lost with more: ``{"pattern", "fewer", "more",
    "branches"}`` (design texts, branch ids), in count order. Only designs whose every
    branch finished are compared."""
    done = [d for d in designs if len(tracks.get(d, {})) == len(branch_ids)]
    out: list[dict[str, object]] = []
    for small in done:
        for large in done:
            if large.pattern != small.pattern or int(large) <= int(small):
                continue
            lost = [
                b for b in branch_ids if tracks[small][b].success and not tracks[large][b].success
            ]
            if lost:
                out.append(
                    {
                        "pattern": small.pattern,
                        "fewer": str(small),
                        "more": str(large),
                        "branches": lost,
                    }
                )
    out.sort(
        key=lambda r: (
            str(r["pattern"]),
            int(str(r["fewer"]).split("/")[0]),
            int(str(r["more"]).split("/")[0]),
        )
    )
    return out
