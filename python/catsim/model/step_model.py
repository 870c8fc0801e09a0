"""The step model of method.md section 3 in scenario units, over the core's StepEvaluator.

One catheter on one extended path: the batch objective and distances of
candidate actions from a state, and the base pose after an applied action.
Lengths are in cm in and out (moments in N·m, headings in rad); the conversion
to the core's metres happens here and nowhere else in the step loop.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim import _core
from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.units import CM_PER_METRE, cm_to_m, m_to_cm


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
    """

    def __init__(
        self, catheter: Catheter, path: Centerline, gamma: float, base_motion: str
    ) -> None:
        self.n_actuators = catheter.n_actuators
        self._evaluator = _core.StepEvaluator(
            catheter.core_chain, path.core_polyline, float(gamma), base_motion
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
            ``objective``, ``d_tip``, ``d_body_mean``, ``d_body_max``, in cm.
        """
        n = self.n_actuators
        u = np.array(actions, dtype=np.float64, order="C", copy=True)
        if u.ndim != 2 or u.shape[1] != n + 1:
            raise ValueError(f"actions must have shape (K, {n + 1}), got {u.shape}")
        u[:, n] *= 1.0 / CM_PER_METRE
        r = self._evaluator.evaluate(
            moments,
            float(cm_to_m(depth)),
            np.asarray(cm_to_m(base)),
            heading,
            float(cm_to_m(target_arc)),
            np.asarray(cm_to_m(samples)),
            u,
        )
        return {k: v * CM_PER_METRE for k, v in r.items()}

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
