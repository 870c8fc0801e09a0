"""Look-ahead (issue 14 item 4): backtracking over several candidates per step.

A greedy step cannot prepare for the next corner: it takes the best action of the
step it solves, and a later step may find nothing feasible from there. With
``--plan beam:K`` a branch that the greedy walk fails is planned again by a
depth-first search over up to K feasible candidates per step: candidate 0 of a step
is the greedy solve (the run seed), candidate k > 0 the same step solved with the
k-th derived seed (:func:`candidate_seed`). The search starts on the greedy path
(replayed, not solved again); when a step has no feasible candidate left it
backtracks to the step before and tries that step's next candidate, and so on, never
more than ``depth`` steps behind the furthest step reached, and for at most
``budget`` step solves per branch. Every step of a plan it returns was checked
against the thresholds and bounds like a greedy one.

The search is deterministic (its seeds derive from the run seed), so a run's result
does not depend on workers or order; it runs in the process that assembles the
selection, after the greedy walk of a design, before the designs that embed it
(:mod:`catsim.planning.monotone`), so that their hints are the final plans.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from catsim.planning.monotone import plan_actions
from catsim.planning.records import StepFailure, StepRecord, TrackResult, TrackState

if TYPE_CHECKING:
    from catsim.planning.tracking import Tracker

__all__ = ["GREEDY", "BeamPlan", "candidate_seed", "look_ahead", "parse_plan"]

GREEDY = "greedy"
_MAX_WIDTH = 16


@dataclass(frozen=True)
class BeamPlan:
    """Look-ahead settings: ``width`` candidates per step (K), ``budget`` step solves
    per branch, backtracking at most ``depth`` steps behind the furthest step reached."""

    width: int
    budget: int
    depth: int = 8

    @property
    def label(self) -> str:
        """``"beam:K"`` (``"beam:K:B"`` when the budget is not the default)."""
        default = _default_budget(self.width)
        return f"beam:{self.width}" + ("" if self.budget == default else f":{self.budget}")


def _default_budget(width: int) -> int:
    return 25 * width


def parse_plan(text: str | BeamPlan | None, field: str = "--plan") -> BeamPlan | None:
    """``"greedy"`` (or None): no look-ahead; ``"beam:K"`` or ``"beam:K:B"``: K
    candidates per step (2 to 16), a budget of B step solves per branch (default 25 K).

    Raises
    ------
    ValueError
        Anything else, naming ``field`` and the value.
    """
    if text is None or isinstance(text, BeamPlan):
        return text
    raw = str(text).strip().lower()
    if raw == GREEDY:
        return None
    parts = raw.split(":")
    bad = ValueError(
        f"{field}: expected 'greedy', 'beam:K' or 'beam:K:B' (K candidates per step from 2 "
        f"to {_MAX_WIDTH}, B step solves per branch >= 1), got {text!r}"
    )
    if parts[0] != "beam" or len(parts) not in (2, 3) or not all(p.isdigit() for p in parts[1:]):
        raise bad
    width = int(parts[1])
    budget = int(parts[2]) if len(parts) == 3 else _default_budget(width)
    if not 2 <= width <= _MAX_WIDTH or not 1 <= budget <= 100_000:
        raise bad
    return BeamPlan(width, budget)


def candidate_seed(seed: int, k: int) -> int:
    """The seed of candidate ``k`` of a step: the run seed for k = 0, else one derived
    from (seed, k) alone."""
    if k == 0:
        return int(seed)
    words = np.random.SeedSequence(entropy=int(seed), spawn_key=(0xBEA, int(k))).generate_state(
        2, np.uint32
    )
    return (int(words[0]) << 31 | int(words[1]) >> 1) & (2**63 - 1)


def look_ahead(tracker: Tracker, greedy: TrackResult, plan: BeamPlan) -> TrackResult | None:
    """A plan of ``tracker``'s branch found by backtracking from where ``greedy``
    failed (module docstring), or None when the budget or the depth runs out first.

    The returned trajectory's ``plan_source`` is ``plan.label``.
    """
    if greedy.success:
        return None
    state = tracker.initial_state()
    # Each level: the state before the step, the candidate taken, its record, the state after.
    stack: list[tuple[TrackState, int, StepRecord, TrackState]] = []
    for action in plan_actions(greedy)[:, : tracker.motion.n_variables]:
        outcome, after = tracker.apply_action(state, action)
        if isinstance(outcome, StepFailure):  # the greedy path replays exactly
            return None
        stack.append((state, 0, outcome, after))
        state = after
    furthest = len(stack)
    k = 1  # candidate 0 of the frontier step is the greedy solve that failed
    solves = 0
    while True:
        if len(stack) == tracker.n_targets:
            result = tracker.new_result()
            result.steps = [level[2] for level in stack]
            result.plan_source = plan.label
            return result
        if k < plan.width:
            if solves >= plan.budget:
                return None
            solves += 1
            outcome, after = tracker.step(state, seed=candidate_seed(tracker.seed, k))
            if isinstance(outcome, StepFailure):
                k += 1
                continue
            stack.append((state, k, outcome, after))
            state, k = after, 0
            furthest = max(furthest, len(stack))
            continue
        if not stack or len(stack) <= furthest - plan.depth:
            return None
        before, taken, _, _ = stack.pop()
        state, k = before, taken + 1
