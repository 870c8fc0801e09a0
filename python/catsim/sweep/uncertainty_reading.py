"""The two readings of a robustness study, per design and branch (issue 13, item 3).

**Open loop** (:func:`open_loop_sample`): the nominal plan of each branch and design
executed on one sample's perturbed catheter and vessel, without feedback. Step t
applies the plan's action with the sample's moment errors (the applied moments are
``M'_t = (1 + g_t) M_t + o_t``, :func:`~catsim.sweep.uncertainty.moment_errors`) and
is checked like a tracked step, by the core step evaluator: the tip distance to the
perturbed centerline's point at the plan's target arc length ``s_t`` (clipped to the
perturbed length), the body distance (or the wall excess with the lumen clearance)
against the perturbed vessel, and |M'_t| within the moment limit and the strain limit
of the perturbed catheter (``strain_max / (r' / (E' I'))``; relative tolerance 1e-9,
as for a replayed action). The per-step change limit bounds what the planner asks for
and is not checked. A branch succeeds when its nominal plan is complete and every
step passes; a branch the nominal plan fails fails in every sample.

**Re-planned**: each sample's perturbed scenario tracked with the optimiser, a whole
selection (:class:`~catsim.planning.selection.SelectionRun`) run like a nominal case
(:mod:`catsim.sweep.run`); its targets are the perturbed centerline's own nominal
points. The moment errors do not enter it (feedback re-plans from the state reached).

:func:`robust_record` counts the successes over the samples into per-branch success
probabilities with 95 % Wilson intervals and their mean over the branches.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from catsim.sweep.uncertainty import Uncertainty, moment_errors, perturbed_scenario, wilson_interval

if TYPE_CHECKING:
    from catsim.planning.records import TrackResult
    from catsim.planning.tracking import Tracker
    from catsim.scenario import Scenario

__all__ = ["execute_open_loop", "open_loop_sample", "robust_record"]

#: Relative tolerance on the moment limit (an action replayed, as ``apply_action``).
MOMENT_RTOL = 1e-9


def execute_open_loop(
    tracker: Tracker,
    track: TrackResult,
    gain: np.ndarray | None = None,
    offset: np.ndarray | None = None,
) -> bool:
    """Whether ``track``'s plan, with the moment errors ``gain``/``offset`` ((T, n)
    each, default none), passes every step on ``tracker``'s catheter and centerline
    (see the module docstring; ``tracker``'s targets are set to the plan's).

    Each step is one call of the core step evaluator with the step's body samples
    (those of the tracked step: grid, or drawn from the step's seed), the numbers the
    tracker's own check of a step computes.
    """
    from catsim.planning.monotone import plan_actions
    from catsim.planning.records import strain_per_moment
    from catsim.planning.step_problem import (
        constraint_distances,
        moment_limit,
        step_samples,
        thresholds,
    )

    if not track.success:
        return False
    steps = track.steps
    n = int(track.n_actuators)
    targets = np.array([s.target_arc for s in steps], dtype=np.float64)
    tracker.targets = np.minimum(targets, tracker.centerline.length)
    tracker.target_points = tracker.path.point(tracker.access + tracker.targets)
    actions = plan_actions(track)[:, : tracker.motion.n_variables]
    if gain is not None or offset is not None:
        moments = np.array([s.moments for s in steps], dtype=np.float64).reshape(len(steps), n)
        error = np.zeros_like(moments)
        if gain is not None:
            error = error + gain[: len(steps)] * moments
        if offset is not None:
            error = error + offset[: len(steps)]
        # The action that reaches M'_t from M'_{t-1}: dM_t + e_t - e_{t-1}.
        actions[:, :n] += np.diff(error, axis=0, prepend=np.zeros((1, n)))
    settings = tracker.settings
    lumen = tracker.motion.lumen
    limits = thresholds(settings, lumen)
    cat = tracker.catheter
    limit = moment_limit(settings, strain_per_moment(cat.radius, cat.bending_stiffness))
    state = tracker.initial_state()
    for t in range(len(steps)):
        x = actions[t]
        if np.any(np.abs(state.moments + x[:n]) > limit * (1.0 + MOMENT_RTOL)):
            return False
        # The step's own samples, as its search drew them.
        sigma = step_samples(settings, tracker.seed, n, t, cat.length)
        target_arc = tracker.path_arc(t)
        full = tracker.motion.evaluate(state, target_arc, sigma, x[None, :])
        if np.any(constraint_distances(full, settings, lumen)[0] > limits):
            return False
        state = tracker.motion.apply(state, x, target_arc)
    return True


def open_loop_sample(
    spec: Uncertainty,
    sample: int,
    scenario: Scenario,
    tracks: Mapping[Any, Mapping[str, TrackResult]],
) -> dict[str, list[bool]]:
    """Open-loop success of every branch (vessel order) for every design of
    ``tracks`` (the nominal plans, by design) on sample ``sample``, by design text."""
    from catsim.planning.designs import Design
    from catsim.planning.kinematics import branch_centerline
    from catsim.planning.tracking import Tracker

    moved = perturbed_scenario(spec, sample, scenario)
    branches = moved.vessel.branches
    centerlines: dict[int, Any] = {}
    out: dict[str, list[bool]] = {}
    for design, by_branch in tracks.items():
        d = Design(design)
        gain = offset = None
        longest = max((len(t.steps) for t in by_branch.values()), default=0)
        if spec.moves_moments and longest:
            gain, offset = moment_errors(spec, sample, int(d), longest)
        bits = []
        for b, branch in enumerate(branches):
            track = by_branch[branch.id]
            if not track.success:
                bits.append(False)
                continue
            if b not in centerlines:
                centerlines[b] = branch_centerline(moved, branch)
            tracker = Tracker.from_scenario(moved, d, branch, None, centerline=centerlines[b])
            bits.append(execute_open_loop(tracker, track, gain, offset))
        out[str(d)] = bits
    return out


def _reading(bits: Sequence[Sequence[bool]], branch_ids: Sequence[str]) -> dict[str, Any]:
    """Counts over the samples (rows) per branch (columns), intervals, and the mean."""
    trials = len(bits)
    per_branch = {}
    for b, bid in enumerate(branch_ids):
        k = sum(1 for row in bits if row[b])
        low, high = wilson_interval(k, trials)
        per_branch[bid] = {"successes": k, "samples": trials, "low": low, "high": high}
    probs = [v["successes"] / trials for v in per_branch.values()] if trials else []
    return {"p": float(np.mean(probs)) if probs else 0.0, "branches": per_branch}


def robust_record(
    spec: Uncertainty,
    branch_ids: Sequence[str],
    open_loop: Sequence[Mapping[str, Sequence[bool]]],
    replanned: Sequence[Mapping[str, Sequence[bool]]] | None,
) -> tuple[dict[str, Any], dict[str, dict[str, float | None]]]:
    """The ``robust`` record of a case summary and its ``robust_success``.

    ``open_loop`` and ``replanned`` hold one mapping per sample (design text ->
    success per branch); ``replanned`` None when the study does not re-plan.
    ``robust_success[design] = {"open_loop": p, "replanned": p or None}``, p the
    mean over the branches of the per-branch success probability.
    """
    designs = list(open_loop[0]) if open_loop else []
    record: dict[str, Any] = {"samples": spec.samples, "by_design": {}}
    success: dict[str, dict[str, float | None]] = {}
    for d in designs:
        entry = {"open_loop": _reading([s[d] for s in open_loop], branch_ids)}
        if replanned is not None:
            entry["replanned"] = _reading([s[d] for s in replanned], branch_ids)
        record["by_design"][d] = entry
        success[d] = {
            "open_loop": entry["open_loop"]["p"],
            "replanned": entry["replanned"]["p"] if replanned is not None else None,
        }
    return record, success
