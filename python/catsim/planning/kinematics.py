"""The catheter on its path, in 2D or 3D: states, candidate evaluation, applying an action.

The tracker poses and solves steps the same way in the plane and in space; what
differs is the state (a base point and heading, or a base point, frame and roll),
the step model (``StepModel`` or ``StepModel3``, method.md sections 3 and 7) and
the pose a record keeps. :class:`PlanarMotion` is today's 2D tracker exactly;
:class:`SpatialMotion` is the 3D one, used when
:func:`catsim.model.needs_3d` says so (a 3D centerline, a non-planar catheter, or
roll). Scenario units throughout (cm, N·m, rad).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from catsim.model.centerline import Centerline
from catsim.model.step_model import BoundStep, StepModel, StepModel3, needs_3d
from catsim.planning.records import TrackState

if TYPE_CHECKING:
    from catsim.model.catheter import Catheter
    from catsim.scenario import Scenario, TrackingSettings
    from catsim.vessels.tree import Branch

__all__ = [
    "Motion",
    "PlanarMotion",
    "SpatialMotion",
    "branch_centerline",
    "motion_for",
    "roll_settings",
    "wall_offset",
]


def roll_settings(settings: TrackingSettings) -> tuple[bool, float]:
    """Whether the roll variable is on, and its step bound alpha_max in rad.

    Read with defaults (off, 45 degrees) so that settings without the 3D keys work.
    """
    on = bool(getattr(settings, "roll", False))
    return on, math.radians(float(getattr(settings, "roll_step_max_deg", 45.0)))


def _azimuth(t: NDArray[np.float64]) -> float:
    """atan2(t_y, t_x): the 2D heading of a tangent (exact for t in the plane z = 0)."""
    return float(np.arctan2(t[1], t[0]))


class PlanarMotion:
    """The 2D catheter of method.md sections 1-3 (today's tracker, unchanged).

    With ``wall_offset`` (catheter radius + margin, cm; the path carries radii) the
    step model also measures the wall excess of the lumen clearance (``lumen``).
    """

    dim = 2
    roll = False
    roll_step_max: float | None = None

    def __init__(
        self,
        catheter: Catheter,
        path: Centerline,
        settings: TrackingSettings,
        wall_offset: float | None = None,
    ) -> None:
        self.catheter = catheter
        self.path = path
        self.lumen = wall_offset is not None
        self.model: Any = StepModel(
            catheter, path, settings.gamma, settings.base_motion, wall_offset
        )
        self.n_actuators = catheter.n_actuators
        self.n_variables = self.n_actuators + 1

    def initial_state(self) -> TrackState:
        """Section 2: moments zero, catheter straight in the access vessel, tip at the start."""
        heading = _azimuth(self.path.tangent(0.0))
        return TrackState(np.zeros(self.n_actuators), 0.0, self.path.point(0.0), heading)

    def tip(self, state: TrackState) -> tuple[NDArray[np.float64], float]:
        """The tip point (cm) and heading (rad) of the catheter in ``state``."""
        return self.catheter.state_tip(state.moments, state.base, state.heading)

    def evaluate(
        self,
        state: TrackState,
        target_arc: float,
        samples: NDArray[np.float64],
        actions: NDArray[np.float64],
    ) -> dict[str, NDArray[np.float64]]:
        return self.model.evaluate(
            state.moments, state.depth, state.base, state.heading, target_arc, samples, actions
        )

    def bind(self, state: TrackState, target_arc: float, samples: NDArray[np.float64]) -> BoundStep:
        """The step after ``state`` in the core's units, converted once
        (:class:`~catsim.model.step_model.BoundStep`)."""
        return self.model.bind(
            state.moments, state.depth, state.base, state.heading, target_arc, samples
        )

    def apply(self, state: TrackState, x: NDArray[np.float64], target_arc: float) -> TrackState:
        """The state after applying the action ``x`` (target at ``target_arc`` cm)."""
        n = self.n_actuators
        base, heading = self.model.base_after(
            state.moments, state.depth, state.base, state.heading, x[n], target_arc
        )
        return TrackState(
            state.moments + x[:n], state.depth + float(x[n]), base, heading, state.steps_done + 1, x
        )

    def pose(self, state: TrackState, x: NDArray[np.float64]) -> dict[str, Any]:
        """The pose fields of the record of the step that ended in ``state``."""
        tip, tip_heading = self.catheter.state_tip(state.moments, state.base, state.heading)
        return {
            "base": tuple(state.base.tolist()),
            "base_heading": float(state.heading),
            "tip": tuple(tip.tolist()),
            "tip_heading": float(tip_heading),
        }


class SpatialMotion:
    """The 3D catheter of method.md section 7: bending directions, frames, optional roll."""

    dim = 3

    def __init__(
        self,
        catheter: Catheter,
        path: Centerline,
        settings: TrackingSettings,
        roll: bool,
        roll_step_max: float,
        wall_offset: float | None = None,
    ) -> None:
        self.catheter = catheter
        self.path = path
        self.roll = bool(roll)
        self.roll_step_max = float(roll_step_max) if self.roll else None
        self.lumen = wall_offset is not None
        self.model = StepModel3(
            catheter,
            path,
            settings.gamma,
            settings.base_motion,
            roll=self.roll,
            wall_offset=wall_offset,
        )
        self.n_actuators = catheter.n_actuators
        self.n_variables = self.n_actuators + 1 + int(self.roll)

    def initial_state(self) -> TrackState:
        """Section 2 in 3D: the base at the path start with its start frame, no roll."""
        frame = np.asarray(self.path.frame(0.0), dtype=np.float64).reshape(-1, 3, 3)[0]
        base = np.asarray(self.path.point(0.0), dtype=np.float64)
        return TrackState(
            np.zeros(self.n_actuators), 0.0, base, _azimuth(frame[:, 2]), roll=0.0, frame=frame
        )

    def _tip(self, state: TrackState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        assert state.frame is not None
        point, frame = self.catheter.state_tip(state.moments, state.base, 0.0, state.frame)
        return np.asarray(point, dtype=np.float64), np.asarray(frame, dtype=np.float64)

    def tip(self, state: TrackState) -> tuple[NDArray[np.float64], float]:
        """The tip point (cm) and the azimuth of the tip tangent (rad)."""
        point, frame = self._tip(state)
        return point, _azimuth(frame[:, 2])

    def evaluate(
        self,
        state: TrackState,
        target_arc: float,
        samples: NDArray[np.float64],
        actions: NDArray[np.float64],
    ) -> dict[str, NDArray[np.float64]]:
        return self.model.evaluate(
            state.moments,
            state.depth,
            state.roll,
            state.base,
            state.frame,
            target_arc,
            samples,
            actions,
        )

    def bind(self, state: TrackState, target_arc: float, samples: NDArray[np.float64]) -> BoundStep:
        """As :meth:`PlanarMotion.bind`, in 3D."""
        return self.model.bind(
            state.moments, state.depth, state.roll, state.base, state.frame, target_arc, samples
        )

    def apply(self, state: TrackState, x: NDArray[np.float64], target_arc: float) -> TrackState:
        n = self.n_actuators
        droll = float(x[n + 1]) if self.roll else 0.0
        base, frame = self.model.base_after(
            state.moments, state.depth, state.roll, state.base, state.frame, x[n], droll, target_arc
        )
        frame = np.asarray(frame, dtype=np.float64)
        return TrackState(
            state.moments + x[:n],
            state.depth + float(x[n]),
            np.asarray(base, dtype=np.float64),
            _azimuth(frame[:, 2]),
            state.steps_done + 1,
            x,
            roll=state.roll + droll,
            frame=frame,
        )

    def pose(self, state: TrackState, x: NDArray[np.float64]) -> dict[str, Any]:
        tip, tip_frame = self._tip(state)
        assert state.frame is not None
        droll = float(x[self.n_actuators + 1]) if self.roll else 0.0
        return {
            "base": tuple(float(v) for v in state.base),
            "base_heading": float(state.heading),
            "tip": tuple(float(v) for v in tip),
            "tip_heading": _azimuth(tip_frame[:, 2]),
            "base_frame": tuple(float(v) for v in state.frame.reshape(9)),
            "roll_deg": math.degrees(state.roll),
            "roll_change_deg": math.degrees(droll),
        }


Motion = PlanarMotion | SpatialMotion


def motion_for(
    catheter: Catheter, centerline: Centerline, settings: TrackingSettings
) -> tuple[Motion, Centerline]:
    """The motion of ``catheter`` along ``centerline`` and the centerline it runs on
    (the z = 0 embedding of a 2D one when the catheter or the roll needs 3D).

    The 3D model runs when :func:`catsim.model.needs_3d` says so: a 3D centerline, a
    catheter that bends out of its plane, or roll. The body constraint is the lumen
    clearance (method.md section 8) when the settings ask for it or leave it to a
    centerline with radii: the wall offset is the catheter radius + wall_margin_cm.
    """
    roll, roll_max = roll_settings(settings)
    offset = wall_offset(catheter, centerline, settings)
    if not needs_3d(catheter, centerline, roll):
        path2 = centerline.with_access(catheter.length)
        return PlanarMotion(catheter, path2, settings, offset), centerline
    spatial = centerline.as_3d()
    path = spatial.with_access(catheter.length)
    return SpatialMotion(catheter, path, settings, roll, roll_max, offset), spatial


def wall_offset(
    catheter: Catheter, centerline: Centerline, settings: TrackingSettings
) -> float | None:
    """r + m (cm) when the body constraint is the lumen clearance, else None."""
    uses = getattr(settings, "uses_lumen", None)
    if uses is None or not uses(centerline.radii is not None):
        return None
    if centerline.radii is None:
        raise ValueError(
            'tracking.clearance = "lumen" needs a centerline with lumen radii; this one has none'
        )
    return float(catheter.radius) + float(settings.wall_margin_cm)


def branch_centerline(scenario: Scenario, branch: Branch) -> Centerline:
    """The centerline of a branch of ``scenario.vessel``: in 3D with the vessel's
    ``reference_normal`` (e1 of the start frame, method.md section 7) when it sets one."""
    normal = getattr(scenario.vessel, "reference_normal", None)
    if normal is None or np.shape(branch.points)[-1] != 3:
        return Centerline(branch.points, radii=branch.radius_cm)
    return Centerline(branch.points, reference_normal=normal, radii=branch.radius_cm)
