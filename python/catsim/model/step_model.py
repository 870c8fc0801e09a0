"""The step model of method.md section 3 in scenario units, over the core's StepEvaluator
(2D) and StepEvaluator3 (3D, section 7).

One catheter on one extended path: the batch objective and distances of
candidate actions from a state, and the base pose after an applied action.
Lengths are in cm in and out (moments in N·m, headings in rad); the conversion
to the core's metres happens here and nowhere else in the step loop:
:class:`BoundStep` holds one step's state already in metres, so that a tracking
step converts it once, not once per call.

(Over 400 lines for a reason: the 2D and the 3D model and their bound step share
the unit conversions, which must live in one place.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim import _core
from catsim._checks import finite_scalar, flag
from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.units import CM_PER_METRE, cm_to_m, m_to_cm

_VALUES = ("objective", "d_tip", "d_body_mean", "d_body_max")
_GRADIENTS = ("objective_grad", "d_tip_grad", "d_body_mean_grad", "d_body_max_grad")


def _jacobian_in_cm(r: dict, n: int) -> dict:
    """The core's evaluate_jacobian dict (m, per N·m / m / rad) in scenario units:
    lengths in cm, gradients per N·m, per cm of push and per rad of roll."""
    out: dict = {k: float(r[k]) * CM_PER_METRE for k in _VALUES}
    out["body"] = np.asarray(r["body"]) * CM_PER_METRE
    out["body_max_sample"] = int(r["body_max_sample"])
    # d(cm)/d(N·m) and d(cm)/d(rad) scale by 100; d(cm)/d(cm of push) is d(m)/d(m).
    scale = np.full(np.asarray(r["objective_grad"]).size, CM_PER_METRE)
    scale[n] = 1.0
    for k in (*_GRADIENTS, "body_jac"):
        out[k] = np.asarray(r[k]) * scale
    return out


def _box_in_si(
    lower: ArrayLike, span: ArrayLike, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """An action box (lower, span) in scenario units with the push (column n) in metres."""
    lo = np.array(lower, dtype=np.float64, copy=True)
    sp = np.array(span, dtype=np.float64, copy=True)
    lo[n] *= 1.0 / CM_PER_METRE
    sp[n] *= 1.0 / CM_PER_METRE
    return lo, sp


class BoundStep:
    """One step of a :class:`StepModel` or :class:`StepModel3` (a state and its target
    and body samples) with the state already in the core's metres.

    A tracking step evaluates many batches, a local problem and a re-measurement
    from the same state: converting the state once per step, not once per call, is
    the point. Built by ``StepModel.bind`` / ``StepModel3.bind``; the numbers are
    those of the unbound methods, bit for bit.
    """

    __slots__ = ("_args", "_evaluator", "_k", "_n")

    def __init__(self, evaluator: object, args: tuple, n_actuators: int, n_variables: int) -> None:
        self._evaluator: Any = evaluator
        self._args = args  # the state arguments of the core's calls, SI
        self._n = n_actuators
        self._k = n_variables

    def evaluate(self, actions: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """As ``StepModel.evaluate`` for this step: (K, k) actions, values in cm."""
        u = np.array(actions, dtype=np.float64, order="C", copy=True)
        if u.ndim != 2 or u.shape[1] != self._k:
            raise ValueError(f"actions must have shape (K, {self._k}), got {u.shape}")
        u[:, self._n] *= 1.0 / CM_PER_METRE
        r = self._evaluator.evaluate(*self._args, u)
        return {k: v * CM_PER_METRE for k, v in r.items()}

    def evaluate_jacobian(self, action: ArrayLike) -> dict:
        """As ``StepModel.evaluate_jacobian`` for this step: one (k,) action."""
        u = np.array(action, dtype=np.float64, copy=True)
        if u.shape != (self._k,):
            raise ValueError(f"action must have shape ({self._k},), got {u.shape}")
        u[self._n] *= 1.0 / CM_PER_METRE
        return _jacobian_in_cm(self._evaluator.evaluate_jacobian(*self._args, u), self._n)

    def local_problem(
        self,
        lower: ArrayLike,
        span: ArrayLike,
        limits: tuple[float, float],
        margin: float,
        body_max: bool,
    ) -> _core.StepLocalProblem:
        """As ``StepModel.local_problem`` for this step."""
        lo, sp = _box_in_si(lower, span, self._n)
        return self._evaluator.local_problem(
            *self._args,
            lo,
            sp,
            CM_PER_METRE,
            float(limits[0]),
            float(limits[1]),
            float(margin),
            bool(body_max),
        )


class StepModel:
    """Evaluates tracking steps of ``catheter`` on the extended path ``path``.

    Parameters
    ----------
    catheter : Catheter
        The catheter design.
    path : Centerline
        The extended path (``centerline.with_access(catheter.length)``).
    gamma : float
        Weight of the insertion term in the objective (method.md section 3).
    base_motion : str
        ``"rail"`` (the base slides along the path) or ``"straight"``.
    wall_offset : float, optional
        Lumen clearance (method.md section 8): catheter radius + margin in cm. The
        path must carry radii; :meth:`evaluate` then also returns ``wall_excess``.
    """

    def __init__(
        self,
        catheter: Catheter,
        path: Centerline,
        gamma: float,
        base_motion: str,
        wall_offset: float | None = None,
    ) -> None:
        self.n_actuators = catheter.n_actuators
        self._evaluator = _core.StepEvaluator(
            catheter.core_chain,
            path.core_polyline,
            float(gamma),
            base_motion,
            _wall_offset_m(path, wall_offset),
        )

    def evaluate(
        self,
        moments: NDArray[np.float64],
        depth: float,
        base: ArrayLike,
        heading: float,
        target_arc: float,
        samples: NDArray[np.float64],
        actions: ArrayLike,
    ) -> dict[str, NDArray[np.float64]]:
        """Objective and distances of K candidate actions from one state.

        Parameters
        ----------
        moments : ndarray, shape (n,)
            Moments M_t (N·m).
        depth : float
            Insertion depth d_t (cm).
        base : array_like, shape (2,)
            Base point (cm).
        heading : float
            Base heading (rad).
        target_arc : float
            Target arc length on the extended path (cm).
        samples : ndarray, shape (S,)
            Body sample arc lengths sigma_j (cm from the base).
        actions : array_like, shape (K, n + 1)
            Candidates (dM_1..dM_n in N·m, dd in cm).

        Returns
        -------
        dict of (K,) arrays
            ``objective``, ``d_tip``, ``d_body_mean``, ``d_body_max`` and, with a
            wall offset, ``wall_excess`` = max_j (b_j + r + m - rho(s*_j)), in cm.
        """
        return self.bind(moments, depth, base, heading, target_arc, samples).evaluate(actions)

    def bind(
        self,
        moments: NDArray[np.float64],
        depth: float,
        base: ArrayLike,
        heading: float,
        target_arc: float,
        samples: NDArray[np.float64],
    ) -> BoundStep:
        """The step from this state (arguments as for :meth:`evaluate`), converted to
        the core's metres once: its ``evaluate``, ``evaluate_jacobian`` and
        ``local_problem`` take only the actions (and the box)."""
        args = (
            moments,
            float(cm_to_m(depth)),
            np.asarray(cm_to_m(base)),
            heading,
            float(cm_to_m(target_arc)),
            np.asarray(cm_to_m(samples)),
        )
        return BoundStep(self._evaluator, args, self.n_actuators, self.n_actuators + 1)

    def evaluate_jacobian(
        self,
        moments: NDArray[np.float64],
        depth: float,
        base: ArrayLike,
        heading: float,
        target_arc: float,
        samples: NDArray[np.float64],
        action: ArrayLike,
    ) -> dict:
        """Values and exact gradients of one action (n + 1,) (dM in N·m, dd in cm).

        As :meth:`evaluate` for one row, plus ``body`` (S,), ``body_max_sample``, the
        gradients ``objective_grad``, ``d_tip_grad``, ``d_body_mean_grad``,
        ``d_body_max_grad`` (n + 1,) and ``body_jac`` (S, n + 1): cm per N·m and
        cm per cm of push (``_core.StepEvaluator.evaluate_jacobian``).
        """
        step = self.bind(moments, depth, base, heading, target_arc, samples)
        return step.evaluate_jacobian(action)

    def local_problem(
        self,
        moments: NDArray[np.float64],
        depth: float,
        base: ArrayLike,
        heading: float,
        target_arc: float,
        samples: NDArray[np.float64],
        lower: ArrayLike,
        span: ArrayLike,
        limits: tuple[float, float],
        margin: float,
        body_max: bool,
    ) -> _core.StepLocalProblem:
        """The step as a local solver sees it: values and unit-box gradients in cm
        (``_core.StepEvaluator.local_problem``). ``lower``, ``span``: the action box
        (N·m, cm); ``limits``: the tip and body thresholds (cm); ``margin`` (cm) is
        added to every constraint piece."""
        step = self.bind(moments, depth, base, heading, target_arc, samples)
        return step.local_problem(lower, span, limits, margin, body_max)

    def base_after(
        self,
        moments: NDArray[np.float64],
        depth: float,
        base: ArrayLike,
        heading: float,
        insertion: float,
        target_arc: float,
    ) -> tuple[NDArray[np.float64], float]:
        """Base point (cm) and heading (rad) after pushing by ``insertion`` cm
        from the state (``moments``, ``depth``, ``base``, ``heading``) towards
        the target at ``target_arc`` cm of the extended path."""
        base_m, new_heading = self._evaluator.base_after(
            moments,
            float(cm_to_m(depth)),
            np.asarray(cm_to_m(base)),
            heading,
            float(cm_to_m(insertion)),
            float(cm_to_m(target_arc)),
        )
        return np.asarray(m_to_cm(base_m)), float(new_heading)


def _wall_offset_m(path: Centerline, wall_offset: float | None) -> float | None:
    """The wall offset (catheter radius + margin) in metres, checked: None for no wall term."""
    if wall_offset is None:
        return None
    offset = finite_scalar(wall_offset, "wall_offset")
    if offset < 0.0:
        raise ValueError(f"wall_offset must be >= 0 cm (catheter radius + margin), got {offset!r}")
    if path.radii is None:
        raise ValueError("wall_offset needs a path with lumen radii (Centerline(..., radii=...))")
    return float(cm_to_m(offset))


def needs_3d(catheter: Catheter, centerline: Centerline, roll: bool) -> bool:
    """Whether a run needs the 3D model: a 3D centerline, a catheter that bends out of
    its plane, or roll."""
    return centerline.dim == 3 or not catheter.is_planar or bool(roll)


class StepModel3:
    """Evaluates 3D tracking steps of ``catheter`` on the extended path ``path``
    (method.md sections 3 and 7), in scenario units.

    Parameters
    ----------
    catheter : Catheter
        The catheter design, with its bending directions.
    path : Centerline
        The extended path; a 2D one is taken in the plane z = 0 (``as_3d()``).
    gamma : float
        Weight of the mean body distance in the objective.
    base_motion : str
        ``"rail"`` or ``"straight"``.
    roll : bool
        Whether actions carry a roll change droll (rad) as their last column.
    wall_offset : float, optional
        As :class:`StepModel`: catheter radius + margin in cm, on a path with radii.
    """

    def __init__(
        self,
        catheter: Catheter,
        path: Centerline,
        gamma: float,
        base_motion: str,
        roll: bool,
        wall_offset: float | None = None,
    ) -> None:
        self.n_actuators = catheter.n_actuators
        self.roll = flag(roll, "roll")
        self.n_variables = self.n_actuators + (2 if self.roll else 1)
        self.path = path.as_3d()
        self._evaluator = _core.StepEvaluator3(
            catheter.core_chain,
            self.path.core_polyline,
            float(gamma),
            base_motion,
            self.roll,
            _wall_offset_m(self.path, wall_offset),
        )

    def evaluate(
        self,
        moments: NDArray[np.float64],
        depth: float,
        roll_angle: float,
        base_point: ArrayLike,
        base_frame: ArrayLike,
        target_arc: float,
        samples: NDArray[np.float64],
        actions: ArrayLike,
    ) -> dict[str, NDArray[np.float64]]:
        """Objective and distances (cm) of K candidate actions from one state.

        Parameters
        ----------
        moments : ndarray, shape (n,)
            Moments M_t (N·m).
        depth : float
            Insertion depth d_t (cm).
        roll_angle : float
            Accumulated roll alpha_t (rad).
        base_point : array_like, shape (3,)
            Base point (cm).
        base_frame : array_like, shape (3, 3)
            Base frame, columns [e1 e2 t], roll included.
        target_arc : float
            Target arc length on the extended path (cm).
        samples : ndarray, shape (S,)
            Body sample arc lengths (cm from the base).
        actions : array_like, shape (K, n_variables)
            dM_1..dM_n (N·m), dd (cm)[, droll (rad)].
        """
        step = self.bind(moments, depth, roll_angle, base_point, base_frame, target_arc, samples)
        return step.evaluate(actions)

    def bind(
        self,
        moments: NDArray[np.float64],
        depth: float,
        roll_angle: float,
        base_point: ArrayLike,
        base_frame: ArrayLike,
        target_arc: float,
        samples: NDArray[np.float64],
    ) -> BoundStep:
        """As :meth:`StepModel.bind`, for the 3D step (arguments as for :meth:`evaluate`)."""
        args = (
            moments,
            float(cm_to_m(depth)),
            float(roll_angle),
            np.asarray(cm_to_m(np.asarray(base_point, dtype=np.float64))),
            np.ascontiguousarray(base_frame, dtype=np.float64),
            float(cm_to_m(target_arc)),
            np.asarray(cm_to_m(samples)),
        )
        return BoundStep(self._evaluator, args, self.n_actuators, self.n_variables)

    def evaluate_jacobian(
        self,
        moments: NDArray[np.float64],
        depth: float,
        roll_angle: float,
        base_point: ArrayLike,
        base_frame: ArrayLike,
        target_arc: float,
        samples: NDArray[np.float64],
        action: ArrayLike,
    ) -> dict:
        """Values and exact gradients of one action (n_variables,): dM (N·m), dd (cm)
        [, droll (rad)]; as :meth:`StepModel.evaluate_jacobian`, gradients per N·m,
        per cm of push and per rad of roll."""
        step = self.bind(moments, depth, roll_angle, base_point, base_frame, target_arc, samples)
        return step.evaluate_jacobian(action)

    def local_problem(
        self,
        moments: NDArray[np.float64],
        depth: float,
        roll_angle: float,
        base_point: ArrayLike,
        base_frame: ArrayLike,
        target_arc: float,
        samples: NDArray[np.float64],
        lower: ArrayLike,
        span: ArrayLike,
        limits: tuple[float, float],
        margin: float,
        body_max: bool,
    ) -> _core.StepLocalProblem:
        """As :meth:`StepModel.local_problem`, for the 3D step (droll in rad)."""
        step = self.bind(moments, depth, roll_angle, base_point, base_frame, target_arc, samples)
        return step.local_problem(lower, span, limits, margin, body_max)

    def base_after(
        self,
        moments: NDArray[np.float64],
        depth: float,
        roll_angle: float,
        base_point: ArrayLike,
        base_frame: ArrayLike,
        insertion: float,
        droll: float,
        target_arc: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Base point (cm) and frame after pushing by ``insertion`` cm and rolling by
        ``droll`` rad from the state towards the target at ``target_arc`` cm."""
        point, frame = self._evaluator.base_after(
            moments,
            float(cm_to_m(depth)),
            float(roll_angle),
            np.asarray(cm_to_m(np.asarray(base_point, dtype=np.float64))),
            np.ascontiguousarray(base_frame, dtype=np.float64),
            float(cm_to_m(insertion)),
            float(droll),
            float(cm_to_m(target_arc)),
        )
        return np.asarray(m_to_cm(point)), np.asarray(frame)
