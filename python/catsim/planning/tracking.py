"""The step loop: follow a centerline point by point (method.md sections 2-4).

Per step t the tracker computes the action bounds, hands a
:class:`~catsim.optimizers.base.StepProblem` to the optimiser, checks the
returned action against the thresholds and applies it. Everything here is in
scenario units (cm, N·m); the batch function converts the insertion column to
metres and the distances back to cm at the core boundary, nowhere else.

Randomness enters only through per-step generators seeded from
(run seed, actuator count, step index), so a step's outcome depends on its
state and path prefix alone, never on the order in which steps are computed.
That is what lets branches of a tree share the steps of a common prefix.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from catsim import _core
from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.optimizers.base import BatchEvaluation, Optimizer, OptimizerResult, StepProblem
from catsim.planning.records import StepFailure, StepRecord, TrackResult, TrackState
from catsim.units import CM_PER_METRE, cm_to_m, m_to_cm
from catsim.vessels.pieces import nominal_arc_lengths

if TYPE_CHECKING:
    from catsim.scenario import TrackingSettings

CONSTRAINTS = ("d_tip", "d_body")

__all__ = [
    "CONSTRAINTS",
    "StepFailure",
    "StepRecord",
    "TrackResult",
    "TrackState",
    "Tracker",
    "body_samples",
    "step_seed",
    "track",
]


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


class Tracker:
    """Tracks one centerline with one catheter design.

    Parameters
    ----------
    centerline : Centerline
        The vessel centerline (cm), starting where the access vessel ends.
    catheter : Catheter
        The catheter design.
    settings : TrackingSettings
        Thresholds, bounds, spacing, sampling and model options (scenario units).
    optimizer : Optimizer
        The per-step solver.
    seed : int
        Run seed; each step draws from (seed, n, step index).
    max_evaluations : int, optional
        Evaluation budget per step, default 5000 x (n + 1) (MATLAB ga's
        population 50 x 100 generations per variable).
    """

    def __init__(
        self,
        centerline: Centerline,
        catheter: Catheter,
        settings: TrackingSettings,
        optimizer: Optimizer,
        seed: int = 0,
        max_evaluations: int | None = None,
    ) -> None:
        self.centerline = centerline
        self.catheter = catheter
        self.settings = settings
        self.optimizer = optimizer
        self.seed = int(seed)
        n = catheter.n_actuators
        self.max_evaluations = int(max_evaluations or 5000 * (n + 1))
        self.path = centerline.with_access(catheter.length)
        self.access = catheter.length
        self.targets = nominal_arc_lengths(
            centerline.length, spacing_cm=settings.spacing_cm, n_points=settings.n_points
        )
        self.target_points = self.path.point(self.access + self.targets)
        self._evaluator = _core.StepEvaluator(
            catheter._chain, self.path._path, float(settings.gamma), settings.base_motion
        )
        limit = settings.moment_limit_nm
        self._moment_limit = math.inf if limit is None else float(limit)

    @property
    def n_targets(self) -> int:
        return int(self.targets.size)

    def initial_state(self) -> TrackState:
        """Section 2: moments zero, catheter straight in the access vessel, tip at the start."""
        n = self.catheter.n_actuators
        heading = float(np.arctan2(*self.path.tangent(0.0)[::-1]))
        return TrackState(np.zeros(n), 0.0, self.path.point(0.0), heading)

    def target_arc_m(self, step: int) -> float:
        """Target arc length of step ``step`` (0-based) on the extended path, in
        metres: the very number handed to the core, for exact comparisons."""
        return float(cm_to_m(self.access + self.targets[step]))

    def tip(self, state: TrackState) -> tuple[NDArray[np.float64], float]:
        return self.catheter.tip(state.moments, state.base, state.heading)

    def problem(
        self, state: TrackState
    ) -> tuple[StepProblem, Callable[[NDArray[np.float64]], dict[str, NDArray[np.float64]]]]:
        """The step problem for the step after ``state``, and a function that
        measures candidates in full (objective, d_tip, d_body_mean, d_body_max, cm)."""
        t = state.steps_done
        n = self.catheter.n_actuators
        target_arc_m = self.target_arc_m(t)
        tip, _ = self.tip(state)
        tip_to_target = float(np.linalg.norm(self.target_points[t] - tip))
        lower, upper = _core.action_bounds(
            state.moments,
            tip_to_target,
            float(self.settings.moment_step_max_nm),
            self._moment_limit,
        )
        upper[n] = max(upper[n], lower[n] + 1e-12)  # degenerate only if the tip already sits on q_t
        optimizer_seed, sample_seed = step_seed(self.seed, n, t).spawn(2)
        sigma_m = np.asarray(
            cm_to_m(
                body_samples(
                    self.settings.sample_scheme,
                    int(self.settings.body_samples),
                    self.catheter.length,
                    np.random.default_rng(sample_seed),
                )
            )
        )
        base_m = np.asarray(cm_to_m(state.base))
        depth_m = float(cm_to_m(state.depth))
        thresholds = np.array([self.settings.tip_threshold_cm, self.settings.body_threshold_cm])
        body_key = "d_body_max" if self.settings.body_metric == "max" else "d_body_mean"
        evaluator = self._evaluator

        def measure(actions: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
            # The one crossing into the core: insertion column cm -> m, distances m -> cm.
            u = np.array(actions, dtype=np.float64, order="C", copy=True)
            if u.ndim != 2 or u.shape[1] != n + 1:
                raise ValueError(f"actions must have shape (K, {n + 1}), got {u.shape}")
            u[:, n] *= 1.0 / CM_PER_METRE
            r = evaluator.evaluate(
                state.moments, depth_m, base_m, state.heading, target_arc_m, sigma_m, u
            )
            return {k: v * CM_PER_METRE for k, v in r.items()}

        def evaluate(actions: NDArray[np.float64]) -> BatchEvaluation:
            r = measure(actions)
            constraints = np.column_stack([r["d_tip"], r[body_key]]) - thresholds
            return BatchEvaluation(objective=r["objective"], constraints=constraints)

        warm = np.concatenate([np.zeros(n), [tip_to_target]])
        warm = np.clip(warm, lower, upper)
        hints = []
        if state.last_action is not None:
            hints.append(np.clip(state.last_action, lower, upper))
            hints.append(
                np.clip(np.concatenate([state.last_action[:n], [tip_to_target]]), lower, upper)
            )
        problem = StepProblem(
            lower=lower,
            upper=upper,
            warm_start=warm,
            evaluate=evaluate,
            rng=np.random.default_rng(optimizer_seed),
            max_evaluations=self.max_evaluations,
            hints=np.array(hints, dtype=np.float64).reshape(-1, n + 1),
            constraint_names=CONSTRAINTS,
        )
        return problem, measure

    def step(self, state: TrackState) -> tuple[StepRecord | StepFailure, TrackState]:
        """Solve and apply one step. On failure the returned state is unchanged."""
        t = state.steps_done
        if t >= self.n_targets:
            raise ValueError("the trajectory is already complete")
        n = self.catheter.n_actuators
        started = time.perf_counter()
        problem, measure = self.problem(state)
        result: OptimizerResult = self.optimizer.minimize(problem)
        x = np.clip(np.asarray(result.x, dtype=np.float64), problem.lower, problem.upper)
        # Re-evaluate the returned action: the record must describe what is applied.
        full = measure(x[None, :])
        elapsed = time.perf_counter() - started
        d_tip = float(full["d_tip"][0])
        d_mean = float(full["d_body_mean"][0])
        d_max = float(full["d_body_max"][0])
        d_body = d_max if self.settings.body_metric == "max" else d_mean
        broken = tuple(
            name
            for name, value, limit in (
                ("d_tip", d_tip, self.settings.tip_threshold_cm),
                ("d_body", d_body, self.settings.body_threshold_cm),
            )
            if value > limit
        )
        if broken:
            failure = StepFailure(
                step=t + 1,
                target_arc=float(self.targets[t]),
                d_tip=d_tip,
                d_body_mean=d_mean,
                d_body_max=d_max,
                broken=broken,
                action=tuple(float(v) for v in x),
                evaluations=int(result.evaluations) + 1,
                time_s=elapsed,
            )
            return failure, state
        moments = state.moments + x[:n]
        depth_m = float(cm_to_m(state.depth))
        base_m, heading = self._evaluator.base_after(
            state.moments,
            depth_m,
            np.asarray(cm_to_m(state.base)),
            state.heading,
            float(cm_to_m(x[n])),
            self.target_arc_m(t),
        )
        base = np.asarray(m_to_cm(base_m))
        tip, tip_heading = self.catheter.tip(moments, base, heading)
        new_state = TrackState(moments, state.depth + float(x[n]), base, float(heading), t + 1, x)
        record = StepRecord(
            step=t + 1,
            target_arc=float(self.targets[t]),
            target=(float(self.target_points[t][0]), float(self.target_points[t][1])),
            moments=tuple(float(v) for v in moments),
            moment_change=tuple(float(v) for v in x[:n]),
            insertion_step=float(x[n]),
            depth=new_state.depth,
            base=(float(base[0]), float(base[1])),
            base_heading=new_state.heading,
            tip=(float(tip[0]), float(tip[1])),
            tip_heading=float(tip_heading),
            d_tip=d_tip,
            d_body_mean=d_mean,
            d_body_max=d_max,
            objective=float(full["objective"][0]),
            evaluations=int(result.evaluations) + 1,
            time_s=elapsed,
        )
        return record, new_state

    def run(
        self,
        state: TrackState | None = None,
        stop_before: int | None = None,
        progress: Callable[[int], Any] | None = None,
    ) -> tuple[list[StepRecord], StepFailure | None, TrackState]:
        """Run steps from ``state`` (default: the initial state) until the end,
        a failure, or until ``stop_before`` steps are done in total."""
        state = self.initial_state() if state is None else state
        end = self.n_targets if stop_before is None else min(stop_before, self.n_targets)
        records: list[StepRecord] = []
        while state.steps_done < end:
            outcome, state = self.step(state)
            if progress is not None:
                progress(1)
            if isinstance(outcome, StepFailure):
                return records, outcome, state
            records.append(outcome)
        return records, None, state


def track(
    centerline: Centerline,
    catheter: Catheter,
    settings: TrackingSettings,
    optimizer: Optimizer,
    seed: int = 0,
    branch: str = "main",
    max_evaluations: int | None = None,
    progress: Callable[[int], Any] | None = None,
) -> TrackResult:
    """Track ``centerline`` from the initial state to its end (or a failing step).

    Returns
    -------
    TrackResult
        The plan (one :class:`StepRecord` per completed step) and, on failure,
        the :class:`StepFailure` with the best distances found and the broken limit.
    """
    tracker = Tracker(centerline, catheter, settings, optimizer, seed, max_evaluations)
    records, failure, _ = tracker.run(progress=progress)
    return TrackResult(branch, catheter.n_actuators, tracker.n_targets, records, failure)
