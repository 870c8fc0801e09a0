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

The body constraint is d_body <= body_threshold_cm (section 3) or, with the lumen
clearance of method.md section 8 (a motion built with a wall offset,
``model.lumen``), the wall excess w = max_j (b_j + r + m - rho(s*_j)) <= 0: the
constraint columns are then ("d_tip", "d_wall") (:func:`constraint_names`).

Scale-free search (issue 14 item 3): the moment bounds are also cut to what the
step can usefully do. For a straight catheter a curvature change dkappa of
section i moves the tip by l_i (l - c_i) dkappa (c_i: the section's middle), so
the change that moves the tip by the distance d_TN to the target is
u_i = E I d_TN / (l_i (l - c_i)). Each dM_i is searched in
[-max(F u_i, |M_i|), max(F u_i, |M_i|)] (F = :data:`USEFUL_FACTOR`; |M_i| keeps the
release of a large moment in one step, as the raw bounds do), intersected with
the raw bounds. A huge ``moment_step_max_Nm`` then searches the same box as any
value above F u_i, instead of a box where every sampled action curls the catheter.

The problem also carries ``gradient`` (:class:`~catsim.optimizers.StepGradient`):
the exact derivatives of the motion's ``evaluate_jacobian`` for gradient-based
optimisers, with one constraint piece per body sample when ``body_metric = "max"``;
and ``local``, the same values and derivatives in the unit box in one compiled call
per point (``StepModel.local_problem``); neither with the lumen clearance, whose
wall term (through rho(s*_j)) the Jacobian does not cover: gradient-based
optimisers then difference the values themselves.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from catsim import _core
from catsim.optimizers import BatchEvaluation, StepGradient, StepProblem
from catsim.optimizers.problem import CONSTRAINT_NAMES
from catsim.planning.records import TrackState
from catsim.units import m_to_cm

if TYPE_CHECKING:
    from catsim.planning.kinematics import Motion
    from catsim.scenario import TrackingSettings

__all__ = [
    "CONSTRAINTS",
    "LUMEN_CONSTRAINTS",
    "USEFUL_FACTOR",
    "Measure",
    "body_samples",
    "constraint_distances",
    "constraint_names",
    "moment_limit",
    "step_bounds",
    "step_problem",
    "step_samples",
    "step_seed",
    "thresholds",
    "useful_action_steps",
]

# The constraint names, in the order of StepProblem's constraint columns: one
# definition, the optimizers room's.
CONSTRAINTS = CONSTRAINT_NAMES
#: The constraint names with the lumen clearance: the body column is the wall excess.
LUMEN_CONSTRAINTS: tuple[str, ...] = (CONSTRAINT_NAMES[0], "d_wall")


def constraint_names(lumen: bool) -> tuple[str, ...]:
    """The constraint columns of a step: (d_tip, d_body), or (d_tip, d_wall) with the
    lumen clearance."""
    return LUMEN_CONSTRAINTS if lumen else CONSTRAINTS


USEFUL_FACTOR = 32.0
"""F: the search box of dM_i is F times the change u_i that moves the tip by d_TN."""

Measure = Callable[[NDArray[np.float64]], dict[str, NDArray[np.float64]]]
"""Full measurements of (K, n + 1) actions (n + 2 with roll): objective, d_tip,
d_body_mean, d_body_max and, with the lumen clearance, wall_excess (cm)."""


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


def useful_moment_steps(
    section_lengths: NDArray[np.float64], bending_stiffness: float, tip_to_target: float
) -> NDArray[np.float64]:
    """u_i = E I d_TN / (l_i (l - c_i)) in N·m: the moment change of section i that
    moves a straight catheter's tip by ``tip_to_target`` (lengths in cm, EI in N·m²)."""
    lever, total = _levers(tuple(np.asarray(section_lengths, dtype=np.float64).tolist()))
    reach = max(float(tip_to_target), 1e-6 * total)  # a tip on q_t still moves
    return float(bending_stiffness) * reach * float(m_to_cm(1.0)) / lever


@functools.lru_cache(maxsize=256)
def _levers(lengths: tuple[float, ...]) -> tuple[NDArray[np.float64], float]:
    """l_i (l - c_i) in cm² (read-only) and l, per catheter: the same every step."""
    arr = np.array(lengths, dtype=np.float64)
    middle = np.cumsum(arr) - 0.5 * arr
    lever = arr * (arr.sum() - middle)  # cm²
    lever.setflags(write=False)
    return lever, float(arr.sum())


def scale_free_bounds(
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    moments: NDArray[np.float64],
    useful: NDArray[np.float64],
) -> None:
    """Cut the moment bounds (the first n entries, in place) to +-max(F u_i, |M_i|)."""
    n = moments.size
    radius = np.maximum(USEFUL_FACTOR * useful, np.abs(moments))
    lower[:n] = np.maximum(lower[:n], -radius)
    upper[:n] = np.minimum(upper[:n], radius)


def useful_action_steps(
    model: Motion,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    tip_to_target: float,
) -> NDArray[np.float64] | None:
    """The useful change of every action variable (``StepProblem.useful_step``):
    u_i for the moments, the box width for the push and the roll (their boxes are
    already what a step can do); None for a motion without a catheter model."""
    catheter = getattr(model, "catheter", None)
    if catheter is None:
        return None
    n = model.n_actuators
    out = np.array(upper - lower, dtype=np.float64)
    out[:n] = useful_moment_steps(
        catheter.section_lengths, catheter.bending_stiffness, tip_to_target
    )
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


def thresholds(settings: TrackingSettings, lumen: bool = False) -> NDArray[np.float64]:
    """The limits of the constraints, in the order of :func:`constraint_names` (cm):
    the tip threshold, then the body threshold or, with the lumen clearance, 0."""
    return np.array([settings.tip_threshold_cm, 0.0 if lumen else settings.body_threshold_cm])


def constraint_distances(
    measured: Mapping[str, NDArray[np.float64]], settings: TrackingSettings, lumen: bool = False
) -> NDArray[np.float64]:
    """(K, 2) values the constraints bound: d_tip and the configured body metric, or
    with the lumen clearance the wall excess (cm)."""
    if lumen:
        return np.column_stack([measured["d_tip"], measured["wall_excess"]])
    body_key = "d_body_max" if settings.body_metric == "max" else "d_body_mean"
    return np.column_stack([measured["d_tip"], measured[body_key]])


def step_bounds(
    model: Motion,
    settings: TrackingSettings,
    state: TrackState,
    tip_to_target: float,
    strain_per_moment: float = math.nan,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The box (lower, upper) of the actions of the step after ``state``: the core's
    action bounds, the moments cut to what the step can usefully do
    (:func:`scale_free_bounds`); arguments as for :func:`step_problem`."""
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
    catheter = getattr(model, "catheter", None)
    if catheter is not None:
        useful = useful_moment_steps(
            catheter.section_lengths, catheter.bending_stiffness, tip_to_target
        )
        scale_free_bounds(lower, upper, np.asarray(state.moments), useful)
    upper[n] = max(upper[n], lower[n] + 1e-12)  # degenerate only if the tip already sits on q_t
    return lower, upper


def step_samples(
    settings: TrackingSettings, seed: int, n_actuators: int, step: int, catheter_length: float
) -> NDArray[np.float64]:
    """The body samples sigma_j (cm) of one step, drawn as :func:`step_problem` draws
    them (a function of the run seed, n and the step index only), read-only: a
    tracker keeps them for its searched and its replayed steps alike."""
    scheme, count = settings.sample_scheme, int(settings.body_samples)
    if scheme == "grid":  # no draw: the same midpoints at every step
        return _grid_samples(count, float(catheter_length))
    sample_seed = _step_child(seed, n_actuators, step, 1)
    sigma = body_samples(scheme, count, catheter_length, np.random.default_rng(sample_seed))
    sigma.setflags(write=False)
    return sigma


@functools.lru_cache(maxsize=64)
def _grid_samples(count: int, length: float) -> NDArray[np.float64]:
    """The grid samples (read-only, shared by every step of a design)."""
    sigma = body_samples("grid", count, length, np.random.default_rng(0))
    sigma.setflags(write=False)
    return sigma


def optimizer_rng(seed: int, n_actuators: int, step: int) -> np.random.Generator:
    """The optimiser's generator of one step (from :func:`optimizer_seed`)."""
    return np.random.default_rng(optimizer_seed(seed, n_actuators, step))


def optimizer_seed(seed: int, n_actuators: int, step: int) -> np.random.SeedSequence:
    """The seed of the optimiser's generator of one step: the first child of
    :func:`step_seed` (the body samples draw from the second)."""
    return _step_child(seed, n_actuators, step, 0)


def _step_child(seed: int, n_actuators: int, step: int, child: int) -> np.random.SeedSequence:
    """Child ``child`` of :func:`step_seed`, built directly: the same numbers as
    ``step_seed(seed, n, step).spawn(2)[child]`` without spawning both."""
    key = (int(n_actuators), int(step), int(child))
    return np.random.SeedSequence(entropy=int(seed), spawn_key=key)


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
    extra_hints: NDArray[np.float64] | None = None,
    samples: NDArray[np.float64] | None = None,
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
    extra_hints : numpy.ndarray, optional
        (h, k) further candidate actions handed to the optimiser as hints (clipped to
        the bounds), e.g. the mapped plan of a smaller design
        (:mod:`catsim.planning.monotone`).
    samples : numpy.ndarray, optional
        The step's body samples if already drawn (:func:`step_samples`, the same
        numbers); default: drawn here.
    """
    t = state.steps_done
    n = model.n_actuators
    lower, upper = step_bounds(model, settings, state, tip_to_target, strain_per_moment)
    if samples is None:
        samples = step_samples(settings, seed, n, t, catheter_length)
    lumen = bool(getattr(model, "lumen", False))
    limits = thresholds(settings, lumen)
    tip_limit, body_limit = float(limits[0]), float(limits[1])
    body_max = settings.body_metric == "max"
    # The state in the core's units, converted once for every call of this step.
    bound = model.bind(state, target_arc, samples)
    measure: Measure = bound.evaluate

    def evaluate(actions: NDArray[np.float64]) -> BatchEvaluation:
        r = bound.evaluate(actions)
        cons = constraint_distances(r, settings, lumen)
        cons -= limits
        return BatchEvaluation(objective=r["objective"], constraints=cons)

    body_grad = "d_body_max_grad" if body_max else "d_body_mean_grad"

    def gradient(x: NDArray[np.float64]) -> StepGradient:
        r = bound.evaluate_jacobian(x)
        body = r["d_body_max"] if body_max else r["d_body_mean"]
        if body_max:
            pieces = np.concatenate([[r["d_tip"] - tip_limit], r["body"] - body_limit])
            piece_jac = np.vstack([r["d_tip_grad"][None, :], r["body_jac"]])
        else:
            pieces = np.array([r["d_tip"] - tip_limit, body - body_limit])
            piece_jac = np.vstack([r["d_tip_grad"], r["d_body_mean_grad"]])
        owner = np.ones(pieces.size, dtype=np.int64)
        owner[0] = 0
        return StepGradient(
            objective=float(r["objective"]),
            objective_grad=np.asarray(r["objective_grad"]),
            constraints=np.array([r["d_tip"] - tip_limit, body - body_limit]),
            constraint_jac=np.vstack([r["d_tip_grad"], r[body_grad]]),
            pieces=pieces,
            piece_jac=piece_jac,
            piece_constraint=owner,
        )

    def local(margin: float) -> _core.StepLocalProblem:
        return bound.local_problem(
            problem.lower, problem.span, (tip_limit, body_limit), margin, body_max
        )

    k = model.n_variables
    warm = np.zeros(k)  # keep the moments (and the roll), push by d_TN
    warm[n] = tip_to_target
    np.clip(warm, lower, upper, out=warm)
    hints = []
    last = state.last_action
    if last is not None and last.size == k:
        hints.append(last)
        pushed = last.copy()
        pushed[n] = tip_to_target
        hints.append(pushed)
    if extra_hints is not None:
        hints.extend(np.asarray(extra_hints, dtype=np.float64).reshape(-1, k))
    hint_rows = np.array(hints, dtype=np.float64).reshape(-1, k)
    np.clip(hint_rows, lower, upper, out=hint_rows)
    # Releasing the moments (dM = -M) is the other end of what a step can do.
    release = np.concatenate([-np.asarray(state.moments, dtype=np.float64), warm[n:]])
    np.clip(release, lower, upper, out=release)
    # Built here from checked settings and states, so the problem skips the
    # user-facing checks of StepProblem (StepProblem.prevalidated).
    problem = StepProblem.prevalidated(
        useful_step=useful_action_steps(model, lower, upper, tip_to_target),
        release=release,
        lower=lower,
        upper=upper,
        warm_start=warm,
        evaluate=evaluate,
        # Built on first use: most steps never draw.
        rng=functools.partial(optimizer_rng, seed, n, t),
        max_evaluations=int(max_evaluations),
        hints=hint_rows,
        constraint_names=constraint_names(lumen),
        # The Jacobian covers d_tip and the body distances, not the wall excess.
        gradient=None if lumen else gradient,
        local=None if lumen else local,
    )
    return problem, measure
