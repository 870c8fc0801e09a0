"""One tracking step as an optimisation problem (method.md section 3).

The action bounds, the warm start and hints, the per-step seeds, the body
samples and the constraints of the step after a state, handed to the
optimiser as a :class:`~catsim.optimizers.problem.StepProblem`. Scenario units
(cm, N·m, rad); the motion's step model (2D or 3D,
:mod:`catsim.planning.kinematics`) evaluates candidates.

Actions are (dM_1..dM_n, dd) and, with roll on (method.md section 7), a last
column droll in [-alpha_max, alpha_max] (rad). The physical limits of method.md
section 9 bound the moments after the action: |M_i| <= moment_limit_Nm and
r |M_i| / (E I) <= strain_max, i.e. |M_i| <= strain_max E I / r; both are box
bounds on M_i + dM_i, so they intersect the action bounds (the tighter wins) and
no candidate outside them is ever evaluated.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from catsim import _core
from catsim.optimizers import BatchEvaluation, StepProblem
from catsim.optimizers.problem import CONSTRAINT_NAMES
from catsim.planning.records import TrackState

if TYPE_CHECKING:
    from catsim.planning.kinematics import Motion
    from catsim.scenario import TrackingSettings

__all__ = [
    "CONSTRAINTS",
    "Measure",
    "body_samples",
    "constraint_distances",
    "moment_limit",
    "step_problem",
    "step_seed",
    "thresholds",
]

# The constraint names, in the order of StepProblem's constraint columns: one
# definition, the optimizers room's.
CONSTRAINTS = CONSTRAINT_NAMES

Measure = Callable[[NDArray[np.float64]], dict[str, NDArray[np.float64]]]
"""Full measurements of (K, n + 1) actions (n + 2 with roll): objective, d_tip,
d_body_mean, d_body_max (cm)."""


def moment_limit(settings: TrackingSettings, strain_per_moment: float) -> float:
    """The absolute limit on |M_i| after an action (N·m; inf when none is set).

    The smaller of ``moment_limit_Nm`` and ``strain_max / strain_per_moment`` (the
    moment at which the surface strain r |M| / (E I) reaches ``strain_max``,
    method.md section 9).
    """
    limit = settings.moment_limit_Nm
    out = math.inf if limit is None else float(limit)
    strain_max = getattr(settings, "strain_max", None)
    if strain_max is not None:
        out = min(out, float(strain_max) / float(strain_per_moment))
    return out


def body_samples(
    scheme: str, count: int, length: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Body sample arc lengths sigma_j (cm from the base), method.md section 3.

    ``grid``: midpoints (j - 1/2) l / S; ``mc``: uniform in (0, l], drawn from ``rng``.
    """
    if scheme == "grid":
        return (np.arange(count, dtype=np.float64) + 0.5) * (length / count)
    if scheme == "mc":
        return length * (1.0 - rng.random(count))  # (0, l]: 1 - U with U in [0, 1)
    raise ValueError(f"sample scheme must be 'grid' or 'mc', got {scheme!r}")


def step_seed(seed: int, n_actuators: int, step: int) -> np.random.SeedSequence:
    """The seed of one step: a function of (run seed, n, step index) only."""
    return np.random.SeedSequence(entropy=int(seed), spawn_key=(int(n_actuators), int(step)))


def thresholds(settings: TrackingSettings) -> NDArray[np.float64]:
    """The limits of the constraints, in the order of :data:`CONSTRAINTS` (cm)."""
    return np.array([settings.tip_threshold_cm, settings.body_threshold_cm])


def constraint_distances(
    measured: Mapping[str, NDArray[np.float64]], settings: TrackingSettings
) -> NDArray[np.float64]:
    """(K, 2) distances the constraints bound: d_tip and the configured body metric (cm)."""
    body_key = "d_body_max" if settings.body_metric == "max" else "d_body_mean"
    return np.column_stack([measured["d_tip"], measured[body_key]])


def step_problem(
    model: Motion,
    settings: TrackingSettings,
    state: TrackState,
    *,
    target_arc: float,
    tip_to_target: float,
    catheter_length: float,
    seed: int,
    max_evaluations: int,
    strain_per_moment: float = math.nan,
) -> tuple[StepProblem, Measure]:
    """The problem of the step after ``state``, and a function measuring candidates in full.

    Parameters
    ----------
    model : PlanarMotion or SpatialMotion
        The catheter on the extended path (:mod:`catsim.planning.kinematics`).
    settings : TrackingSettings
        Thresholds, moment bounds, sampling.
    state : TrackState
        The state before the step.
    target_arc : float
        The step's target arc length on the extended path (cm).
    tip_to_target : float
        Distance d_TN from the tip to the target (cm).
    catheter_length : float
        Catheter length l (cm), the range of the body samples.
    seed : int
        Run seed; the step draws from (seed, n, step index).
    max_evaluations : int
        The optimiser's evaluation budget.
    strain_per_moment : float
        r / (E I) in 1/(N·m), needed when ``settings`` sets ``strain_max``.
    """
    t = state.steps_done
    n = model.n_actuators
    limit = moment_limit(settings, strain_per_moment)
    if model.roll_step_max is None:
        lower, upper = _core.action_bounds(
            state.moments, tip_to_target, float(settings.moment_step_max_Nm), limit
        )
    else:
        lower, upper = _core.action_bounds(
            state.moments,
            tip_to_target,
            float(settings.moment_step_max_Nm),
            limit,
            roll_step_max=float(model.roll_step_max),
        )
    upper[n] = max(upper[n], lower[n] + 1e-12)  # degenerate only if the tip already sits on q_t
    optimizer_seed, sample_seed = step_seed(seed, n, t).spawn(2)
    sigma = body_samples(
        settings.sample_scheme,
        int(settings.body_samples),
        catheter_length,
        np.random.default_rng(sample_seed),
    )
    limits = thresholds(settings)

    def measure(actions: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        return model.evaluate(state, target_arc, sigma, actions)

    def evaluate(actions: NDArray[np.float64]) -> BatchEvaluation:
        r = measure(actions)
        return BatchEvaluation(
            objective=r["objective"], constraints=constraint_distances(r, settings) - limits
        )

    k = model.n_variables
    extra = np.zeros(k - n - 1)  # droll = 0 (no roll) in the warm start
    warm = np.concatenate([np.zeros(n), [tip_to_target], extra])
    warm = np.clip(warm, lower, upper)
    hints = []
    if state.last_action is not None and state.last_action.size == k:
        hints.append(np.clip(state.last_action, lower, upper))
        last = state.last_action
        hints.append(
            np.clip(np.concatenate([last[:n], [tip_to_target], last[n + 1 :]]), lower, upper)
        )
    problem = StepProblem(
        lower=lower,
        upper=upper,
        warm_start=warm,
        evaluate=evaluate,
        rng=np.random.default_rng(optimizer_seed),
        max_evaluations=max_evaluations,
        hints=np.array(hints, dtype=np.float64).reshape(-1, k),
        constraint_names=CONSTRAINTS,
    )
    return problem, measure
