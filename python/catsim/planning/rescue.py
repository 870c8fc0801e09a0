"""Near-miss rescue (issue 14): re-plan the last steps of a branch that the greedy
walk fails at its very end.

slsqp takes the exact local optimum of every step; on tree_b it walks a few branches
into a last step with no feasible action, failing it by a hair (d_tip 0.1001 cm against
0.1), where ga's noisier steps happen to go through (benchmarks/README.md, "parity" and
"parity2"). Seeds do not make slsqp diverse (it is nearly seed-independent); other
*objectives* do. So a branch whose greedy walk fails near its end is planned again:
each :class:`Attempt` re-solves the ``back`` steps before the failing one with another
step problem (a tighter body threshold, or another weight gamma of d_body_mean in
the objective), then goes on greedily to the end. The first attempt that reaches the
end is the plan.

*Near miss* (:func:`near_miss`): the failing step k of K has K - k <= ``near_steps``
and its best point breaks each limit by at most ``near_excess`` of the limit (with the
lumen clearance, a wall excess of at most ``near_excess`` tip thresholds). Other
failures are not attempted: a branch failing far from its end or by far is rarely
rescued by a few re-solved steps and costs the whole remaining walk per attempt.
(With the lumen clearance the body threshold is no constraint, so the attempt with a
tighter one differs from a plain re-solve only by its solver.)

A plan is a certificate: every re-solved action is applied with the branch's own
tracker (:meth:`~catsim.planning.tracking.Tracker.apply_action`, the run's bounds and
thresholds), and every later step is solved on the run's own step problem, so every
step of a rescued plan was checked like a greedy one. The rescue's solves use a
cheaper slsqp (no global fallback, fewer random starts: :data:`RESCUE_SOLVER`): an
attempt that fails, which is most of them, then costs ~10 ms instead of ~50.
Everything is deterministic (per-step seeds), so a result does not depend on the
number of workers. The rescued trajectory's ``plan_source`` names the attempt.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from catsim._checks import flag
from catsim.planning.monotone import plan_actions, step_action
from catsim.planning.records import StepFailure, StepRecord, TrackResult, TrackState
from catsim.planning.tracking import Tracker

if TYPE_CHECKING:
    from catsim.planning.designs import Design
    from catsim.planning.records import SelectionResult
    from catsim.planning.walk import WalkContext

__all__ = [
    "DEFAULT_RESCUE",
    "RESCUE_SOLVER",
    "Attempt",
    "Replayed",
    "RescuePlan",
    "Rescuer",
    "near_miss",
    "rescue_branch",
    "rescue_plan",
]

RESCUE_SOLVER: Mapping[str, Any] = {
    "fallback": "none",
    "random_starts": 16,
    "random_runs": 2,
    "random_evaluations_per_start": 40,
}
"""slsqp options of the rescue's solves, over the run's own (see the module docstring)."""


@dataclass(frozen=True)
class Attempt:
    """Re-solve the ``back`` steps before the failing one with the body threshold times
    ``body_factor`` and the objective weight ``gamma`` (None: the run's), then go on."""

    back: int
    body_factor: float = 1.0
    gamma: float | None = None

    @property
    def label(self) -> str:
        """``"rescue: last 1 step, body 0.8 thr"``: the ``plan_source`` of its plan."""
        parts = [f"last {self.back} step{'s' if self.back != 1 else ''}"]
        if self.body_factor != 1.0:
            parts.append(f"body {self.body_factor:g} thr")
        if self.gamma is not None:
            parts.append(f"gamma {self.gamma:g}")
        return "rescue: " + ", ".join(parts)


@dataclass(frozen=True)
class RescuePlan:
    """Which failures are attempted and how (module docstring); ``budget`` caps the
    step solves per branch."""

    attempts: tuple[Attempt, ...] = (
        Attempt(1, gamma=4.0),
        Attempt(1, body_factor=0.8),
        Attempt(8, gamma=0.25),
    )
    near_steps: int = 8
    near_excess: float = 0.15
    budget: int = 64


DEFAULT_RESCUE = RescuePlan()


def near_miss(track: TrackResult, tracker: Tracker, plan: RescuePlan) -> bool:
    """Whether ``track`` fails near its end by a hair (module docstring)."""
    f = track.failure
    if track.success or track.interrupted or f is None or f.impassable is not None:
        return False
    if "bounds" in f.broken or track.n_targets - f.step > plan.near_steps:
        return False
    s, slack = tracker.settings, 1.0 + plan.near_excess
    if f.d_tip > slack * s.tip_threshold_cm:
        return False
    if f.wall_excess is not None:  # the lumen clearance: the limit is 0
        return f.wall_excess <= plan.near_excess * s.tip_threshold_cm
    body = f.d_body_mean if str(s.body_metric.value) == "mean" else f.d_body_max
    return body <= slack * s.body_threshold_cm


def _solver(tracker: Tracker) -> Any:
    """The rescue's slsqp: the run's options with :data:`RESCUE_SOLVER` over them."""
    from catsim.optimizers.slsqp import Slsqp  # direct: no scan of the entry points

    options = getattr(tracker.optimizer, "options", None)
    own = dataclasses.asdict(options) if isinstance(tracker.optimizer, Slsqp) else {}
    return Slsqp(**{**own, **RESCUE_SOLVER})


def _variant(tracker: Tracker, solver: Any, attempt: Attempt | None) -> Tracker:
    """A tracker of the same branch solving with ``solver`` and, for ``attempt``, its
    step problem (body threshold, gamma); None: the run's step problem."""
    settings = tracker.settings
    if attempt is not None:
        changes: dict[str, float] = {}
        if attempt.body_factor != 1.0:
            changes["body_threshold_cm"] = attempt.body_factor * settings.body_threshold_cm
        if attempt.gamma is not None:
            changes["gamma"] = attempt.gamma
        settings = dataclasses.replace(settings, **changes)
    out = Tracker(
        tracker.centerline,
        tracker.catheter,
        settings,
        solver,
        tracker.seed,
        tracker.max_evaluations,
        tracker.branch,
        tracker.design.pattern,
    )
    out.hint_actions = tracker.hint_actions
    return out


Replayed = dict[int, tuple[StepRecord, TrackState]]
"""States after replayed records, by record id (the record kept alive with its state)."""


def _states(tracker: Tracker, greedy: TrackResult, replayed: Replayed) -> list[TrackState] | None:
    """The states before every step of ``greedy`` and after its last, from its plan
    replayed (no search); None if a step does not replay.

    Branches that share a prefix share its record objects (the selection's tracks), and
    a shared step was one computation from one state: the state after it is the same
    for all of them, so ``replayed`` keeps it by record and each is replayed once."""
    width = tracker.motion.n_variables
    state = tracker.initial_state()
    states = [state]
    for record, action in zip(greedy.steps, plan_actions(greedy)[:, :width], strict=True):
        known = replayed.get(id(record))
        if known is not None and known[0] is record:
            state = known[1]
        else:
            outcome, state = tracker.apply_action(state, action)
            if isinstance(outcome, StepFailure):  # the greedy path replays exactly
                return None
            replayed[id(record)] = (record, state)
        states.append(state)
    return states


def rescue_branch(
    tracker: Tracker, greedy: TrackResult, plan: RescuePlan, replayed: Replayed | None = None
) -> TrackResult | None:
    """A plan of ``tracker``'s branch from the first attempt of ``plan`` that reaches the
    end, or None (not a near miss, no attempt reaches the end, or the budget runs out).

    ``greedy`` is the branch's failed trajectory with ``tracker`` (its design and hints);
    ``replayed``: the states of replayed records of the same design (:func:`_states`),
    shared by the calls for one design's branches.
    """
    if not near_miss(greedy, tracker, plan):
        return None
    width = tracker.motion.n_variables
    states = _states(tracker, greedy, {} if replayed is None else replayed)
    if states is None:
        return None
    failing = len(states) - 1  # 0-based index of the failing step
    solver = _solver(tracker)
    onward = _variant(tracker, solver, None)
    solves = 0
    for attempt in plan.attempts:
        if attempt.back > failing:
            continue
        other = _variant(tracker, solver, attempt)
        state = states[failing - attempt.back]
        steps = list(greedy.steps[: failing - attempt.back])
        ok = True
        while ok and state.steps_done < tracker.n_targets:
            if solves >= plan.budget:
                return None
            solves += 1
            if state.steps_done < failing:  # a re-solved step: checked by the run's tracker
                found, _ = other.step(state)
                if isinstance(found, StepFailure):
                    break
                outcome, state = tracker.apply_action(state, step_action(found)[:width])
            else:
                outcome, state = onward.step(state)
            ok = not isinstance(outcome, StepFailure)
            if ok:
                steps.append(outcome)  # type: ignore[arg-type]
        if ok and state.steps_done == tracker.n_targets:
            result = tracker.new_result()
            result.steps = steps
            result.plan_source = attempt.label
            return result
    return None


def rescue_plan(rescue: bool | RescuePlan | None, optimizer: str) -> RescuePlan | None:
    """The rescue of a run: None (off) or its plan. ``None`` asks for the default: on
    with slsqp, whose exact local steps it is made for; off with the other optimisers,
    whose numbers stay as they were."""
    if isinstance(rescue, RescuePlan):
        return rescue
    if rescue is None:
        rescue = optimizer == "slsqp"
    return DEFAULT_RESCUE if flag(rescue, "rescue") else None


class Rescuer:
    """The rescue of one selection: each design's failing branches, re-planned when the
    design is final (:meth:`finish`), or earlier (:meth:`early`) as the pool's
    background work while the workers run, so that the rescue of a design that others
    wait on is mostly done when its last unit arrives. A branch's rescue depends only
    on its track and its tracker, so when it runs changes no number; :meth:`finish`
    uses an early result only for the very track that is final.
    """

    def __init__(
        self, ctx: WalkContext, result: SelectionResult, plan: RescuePlan, passable: Sequence[int]
    ) -> None:
        self.ctx, self.result, self.plan = ctx, result, plan
        self.passable = frozenset(int(b) for b in passable)
        self._replayed: dict[Design, Replayed] = {}  # per design: shared prefixes once
        #: (design, branch index) -> (the track rescued, its rescue or None, seconds)
        self._early: dict[tuple[Design, int], tuple[TrackResult, TrackResult | None, float]] = {}
        self._final: set[Design] = set()

    def _run(self, design: Design, b: int, track: TrackResult) -> tuple[TrackResult | None, float]:
        started = time.perf_counter()
        found = rescue_branch(
            self.ctx.tracker(design, b), track, self.plan, self._replayed.setdefault(design, {})
        )
        return found, time.perf_counter() - started

    def early(self, design: Design, group: Sequence[int]) -> None:
        """Rescue the branches of ``group`` as their tracks of ``design`` stand now."""
        if design in self._final:
            return
        tracks = self.result.tracks.get(design, {})
        for b in group:
            track = tracks.get(self.result.branch_ids[b])
            if b in self.passable and track is not None and not track.success:
                if (design, b) not in self._early:
                    self._early[(design, b)] = (track, *self._run(design, b, track))

    def finish(self, design: Design) -> None:
        """Re-plan every passable branch that ``design`` fails (in branch order) and keep
        a plan that tracks it; its time is added to the branch's time share."""
        self._final.add(design)
        ids = self.result.branch_ids
        mine = self.result.tracks.get(design, {})
        shares = self.result.time_share_s.setdefault(design, {})
        for b in sorted(self.passable):
            track = mine.get(ids[b])
            if track is None or track.success:
                continue
            known = self._early.pop((design, b), None)
            found, seconds = (
                known[1:]
                if known is not None and known[0] is track
                else (self._run(design, b, track))
            )
            shares[ids[b]] = shares.get(ids[b], 0.0) + seconds
            if found is not None:
                mine[ids[b]] = found
        self._replayed.pop(design, None)
        for key in [k for k in self._early if k[0] == design]:
            del self._early[key]
