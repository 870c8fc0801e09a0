"""Records of results files written before catsim recorded the base pose of a step.

Such files (same format version) read with a NaN ``base`` and ``base_heading`` in
every :class:`~catsim.planning.records.StepRecord`. The pose is a function of the
plan, so it is filled in by replaying the plan through the tracker's own step model
(:meth:`catsim.model.step_model.StepModel.base_after`): the numbers the tracker
computed when it wrote the file, not a second implementation of the base motion.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from catsim.planning.records import TrackResult
    from catsim.planning.tracking import Tracker

__all__ = ["has_base_poses", "with_base_poses"]


def has_base_poses(track: TrackResult) -> bool:
    """Whether every step of ``track`` records its base pose (3D steps always do)."""
    return all(s.base_frame is not None or math.isfinite(s.base_heading) for s in track.steps)


def with_base_poses(track: TrackResult, tracker: Tracker) -> TrackResult:
    """``track`` with the base pose of every step; unchanged when it has them.

    Parameters
    ----------
    track : TrackResult
        A trajectory read from a results file.
    tracker : Tracker
        The tracker of the same scenario, branch and actuator count (its optimiser
        is not used).
    """
    if has_base_poses(track):
        return track
    state = tracker.initial_state()
    moments, depth, base, heading = state.moments, state.depth, state.base, state.heading
    steps = []
    for s in track.steps:
        base, heading = tracker.model.base_after(
            moments, depth, base, heading, s.insertion_step, tracker.path_arc(s.step - 1)
        )
        steps.append(
            dataclasses.replace(s, base=(float(base[0]), float(base[1])), base_heading=heading)
        )
        moments, depth = np.asarray(s.moments, dtype=np.float64), s.depth
    return dataclasses.replace(track, steps=steps)
