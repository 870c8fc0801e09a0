"""The step loop: follow a centerline point by point (method.md sections 2-4).

Per step t the tracker computes the action bounds, hands a
:class:`~catsim.optimizers.problem.StepProblem` to the optimiser, checks the
returned action against the thresholds and applies it. Everything here is in
scenario units (cm, N·m); :class:`~catsim.model.step_model.StepModel` crosses
into the core's metres. The one exception is :meth:`Tracker.target_arc_m`, the
number the step model hands to the core, for exact comparisons.

Randomness enters only through per-step generators seeded from
(run seed, actuator count, step index), so a step's outcome depends on its
state and path prefix alone, never on the order in which steps are computed.
That is what lets branches of a tree share the steps of a common prefix.

Build a tracker for a scenario's branch with :meth:`Tracker.from_scenario`;
:meth:`Tracker.iter_steps` yields each step as it finishes and
:meth:`Tracker.track` collects them into a :class:`TrackResult`, keeping the
finished steps when interrupted.

(Over 400 lines for a reason: the one Tracker class holds the step, its replay of a
given action (:meth:`Tracker.apply_action`, for mapped plans and look-ahead) and the
geometry queries the group walk compares, so that all of them measure a step the
same way.)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.optimizers import Optimizer, OptimizerResult, StepProblem
from catsim.planning.designs import PLANAR, Design, design_catheter
from catsim.planning.kinematics import branch_centerline, motion_for
from catsim.planning.records import (
    StepFailure,
    StepRecord,
    TrackResult,
    TrackState,
    strain_per_moment,
)
from catsim.planning.step_problem import (
    CONSTRAINTS,
    Measure,
    body_samples,
    constraint_distances,
    constraint_names,
    step_bounds,
    step_problem,
    step_samples,
    step_seed,
    thresholds,
)
from catsim.units import cm_to_m

if TYPE_CHECKING:
    from catsim.scenario import Scenario, TrackingSettings
    from catsim.vessels.tree import Branch

StepProgress = Callable[[int], Any]  # called with the number of steps just finished

__all__ = [
    "CONSTRAINTS",
    "StepFailure",
    "StepProgress",
    "StepRecord",
    "TrackResult",
    "TrackState",
    "Tracker",
    "body_samples",
    "branch_centerline",
    "design_catheter",
    "step_seed",
    "track",
]


class Tracker:
    """Tracks one centerline with one catheter design.

    Parameters
    ----------
    centerline : Centerline
        The vessel centerline (cm), starting where the access vessel ends. Its
        extended path (``centerline.with_access(catheter.length)``) is built on
        first use and shared by every tracker given the same centerline.
    catheter : Catheter
        The catheter design.
    settings : TrackingSettings
        Thresholds, bounds, spacing, sampling and model options (scenario units).
    optimizer : Optimizer or None
        The per-step solver; None for a tracker used only for its geometry
        (extended path, targets, step model), which cannot solve steps.
    seed : int
        Run seed; each step draws from (seed, n, step index).
    max_evaluations : int, optional
        Evaluation budget per step, default 5000 x (n + 1) (MATLAB ga's
        population 50 x 100 generations per variable).
    branch : str
        Branch id written into the :class:`TrackResult`.

    Examples
    --------
    >>> from catsim.optimizers import create_optimizer
    >>> from catsim.scenario import load_scenario
    >>> scenario = load_scenario("scenario_1")
    >>> tracker = Tracker.from_scenario(scenario, 2, "main", create_optimizer("cobyla"))
    >>> result = tracker.track(progress=lambda k: None)  # doctest: +SKIP
    >>> result.success, result.interrupted  # doctest: +SKIP
    (True, False)
    """

    def __init__(
        self,
        centerline: Centerline,
        catheter: Catheter,
        settings: TrackingSettings,
        optimizer: Optimizer | None,
        seed: int = 0,
        max_evaluations: int | None = None,
        branch: str = "main",
        pattern: str = PLANAR,
    ) -> None:
        self.catheter = catheter
        self.settings = settings
        self.optimizer = optimizer
        self.seed = int(seed)
        self.branch = branch
        n = catheter.n_actuators
        #: The design tracked: actuator count and bending pattern.
        self.design = Design(n, pattern)
        self.max_evaluations = int(max_evaluations or 5000 * (n + 1))
        #: 2D or 3D (method.md section 7), and the centerline it runs on.
        self.motion, self.centerline = motion_for(catheter, centerline, settings)
        self.model = self.motion.model
        self.path = self.motion.path
        self.access = catheter.length
        self.targets = settings.nominal_arc_lengths(self.centerline.length)
        self.target_points = self.path.point(self.access + self.targets)
        #: Per-step hint actions (steps, k), e.g. the mapped plan of a smaller design
        #: (:mod:`catsim.planning.monotone`): row t is a hint of step t + 1.
        self.hint_actions: NDArray[np.float64] | None = None
        self._reach: tuple[TrackState, float] | None = None  # the last d_TN asked
        # The tip of the last state a step reached (its record computed it).
        self._tip: tuple[TrackState, NDArray[np.float64], float] | None = None
        self._strain_per_moment = strain_per_moment(catheter.radius, catheter.bending_stiffness)
        lumen = self.motion.lumen
        #: (name, limit) of each constraint column, as _outcome checks them.
        self._limits = tuple(
            zip(
                constraint_names(lumen),
                (float(v) for v in thresholds(settings, lumen)),
                strict=True,
            )
        )
        self._samples: dict[tuple[Any, ...], NDArray[np.float64]] = {}  # per step, drawn once

    @classmethod
    def from_scenario(
        cls,
        scenario: Scenario,
        n_actuators: int,
        branch: Branch | str,
        optimizer: Optimizer | None,
        seed: int | None = None,
        max_evaluations: int | None = None,
        centerline: Centerline | None = None,
    ) -> Tracker:
        """The tracker of one branch of ``scenario`` with ``n_actuators`` actuators.

        Parameters
        ----------
        scenario : Scenario
            Its catheter design, vessel and tracking settings are used.
        n_actuators : int or Design
            Number of actuator sections; a :class:`~catsim.planning.designs.Design`
            also gives the bending pattern (default planar).
        branch : Branch or str
            A branch of ``scenario.vessel`` or its id.
        optimizer : Optimizer or None
            The per-step solver (``create_optimizer(name, options)``), or None
            for geometry only (see :class:`Tracker`).
        seed : int, optional
            Run seed, default the scenario's.
        max_evaluations : int, optional
            Evaluation budget per step (see :class:`Tracker`).
        centerline : Centerline, optional
            The branch's centerline, if already built: pass the same object for
            every actuator count so that the extended path is built once.

        Examples
        --------
        >>> from catsim.optimizers import create_optimizer
        >>> from catsim.scenario import load_scenario
        >>> scenario = load_scenario("tree_a")
        >>> tracker = Tracker.from_scenario(scenario, 2, "01101", create_optimizer("ga"), seed=3)
        >>> tracker.branch, tracker.catheter.n_actuators
        ('01101', 2)
        """
        found = scenario.vessel.branch(branch) if isinstance(branch, str) else branch
        design = Design(n_actuators)
        return cls(
            branch_centerline(scenario, found) if centerline is None else centerline,
            design_catheter(scenario.catheter, design),
            scenario.tracking,
            optimizer,
            scenario.seed if seed is None else seed,
            max_evaluations,
            branch=found.id,
            pattern=design.pattern,
        )

    @property
    def n_targets(self) -> int:
        return int(self.targets.size)

    @property
    def is_3d(self) -> bool:
        """Whether this tracker runs the 3D model (method.md section 7)."""
        return self.motion.dim == 3

    def initial_state(self) -> TrackState:
        """Section 2: moments zero, catheter straight in the access vessel, tip at the start."""
        return self.motion.initial_state()

    def path_arc(self, step: int) -> float:
        """Target arc length of step ``step`` (0-based) on the extended path (cm)."""
        return float(self.access + self.targets[step])

    def target_arc_m(self, step: int) -> float:
        """Target arc length of step ``step`` (0-based) on the extended path, in
        metres: the very number the step model hands to the core, for exact comparisons."""
        return float(cm_to_m(self.path_arc(step)))

    def tip(self, state: TrackState) -> tuple[NDArray[np.float64], float]:
        """Tip point (cm, 2 or 3 coordinates) and heading (rad; in 3D the azimuth of
        the tip tangent) of the catheter in ``state``."""
        last = self._tip
        if last is not None and last[0] is state:
            return last[1].copy(), last[2]
        return self.motion.tip(state)

    def tip_to_target(self, state: TrackState) -> float:
        """Distance d_TN (cm) from the tip in ``state`` to the next step's target.

        Kept for the last state asked (states are frozen): a group walk asks for
        it before the step (:meth:`step_stays_before`) and the step again."""
        last = self._reach
        if last is not None and last[0] is state:
            return last[1]
        tip, _ = self.tip(state)
        reach = float(np.linalg.norm(self.target_points[state.steps_done] - tip))
        self._reach = (state, reach)
        return reach

    def step_samples(self, step: int, seed: int | None = None) -> NDArray[np.float64]:
        """The body samples of step ``step`` (0-based) with the run seed or ``seed``:
        drawn once (they depend on the seed, the design and the step only)."""
        seed = self.seed if seed is None else int(seed)
        s = self.settings
        key = (seed, step, s.sample_scheme, int(s.body_samples), self.catheter.length)
        if key not in self._samples:
            self._samples[key] = step_samples(
                s, seed, self.motion.n_actuators, step, self.catheter.length
            )
        return self._samples[key]

    def step_stays_before(self, state: TrackState, arc_m: float) -> bool:
        """Whether the step after ``state`` works on the path before ``arc_m`` only.

        ``arc_m`` is an arc length of the extended path in the core's own numbers
        (metres, e.g. ``self.path.arc_lengths_m[k]``). True when the step's target
        lies at or before it and no candidate base (d + at most 2 d_TN) can reach
        it; a relative margin of 1e-9 and 1e-12 m make the test conservative.
        """
        if self.target_arc_m(state.steps_done) > arc_m:
            return False
        reach = self.tip_to_target(state)
        return float(cm_to_m(state.depth + 2.0 * reach)) * (1 + 1e-9) + 1e-12 < arc_m

    def same_target(self, other: Tracker, step: int) -> bool:
        """Whether ``other`` has a step ``step`` (0-based) with exactly this target arc length."""
        return other.n_targets > step and other.target_arc_m(step) == self.target_arc_m(step)

    def step_hint(self, step: int) -> NDArray[np.float64] | None:
        """The hint action of step ``step`` (0-based), or None."""
        hints = self.hint_actions
        return None if hints is None or step >= len(hints) else hints[step]

    def same_hint(self, other: Tracker, step: int) -> bool:
        """Whether ``other`` has bitwise the same hint of step ``step`` (or both none)."""
        mine, theirs = self.step_hint(step), other.step_hint(step)
        if mine is None or theirs is None:
            return mine is None and theirs is None
        return mine.shape == theirs.shape and mine.tobytes() == theirs.tobytes()

    def problem(self, state: TrackState, seed: int | None = None) -> tuple[StepProblem, Measure]:
        """The step problem for the step after ``state``, and a function that
        measures candidates in full (objective, d_tip, d_body_mean, d_body_max, cm).
        ``seed`` replaces the run seed (another candidate of the same step)."""
        return step_problem(
            self.motion,
            self.settings,
            state,
            target_arc=self.path_arc(state.steps_done),
            tip_to_target=self.tip_to_target(state),
            catheter_length=self.catheter.length,
            seed=self.seed if seed is None else int(seed),
            max_evaluations=self.max_evaluations,
            strain_per_moment=self._strain_per_moment,
            extra_hints=self.step_hint(state.steps_done),
            samples=self.step_samples(state.steps_done, seed),
        )

    def step(
        self, state: TrackState, seed: int | None = None
    ) -> tuple[StepRecord | StepFailure, TrackState]:
        """Solve and apply one step. On failure the returned state is unchanged.
        ``seed`` replaces the run seed for this step (another candidate, e.g. for
        look-ahead, :mod:`catsim.planning.beam`)."""
        t = state.steps_done
        if t >= self.n_targets:
            raise ValueError("the trajectory is already complete")
        if self.optimizer is None:
            raise ValueError("this tracker has no optimizer: it gives geometry but solves no step")
        started = time.perf_counter()
        problem, measure = self.problem(state, seed)
        result: OptimizerResult = self.optimizer.minimize(problem)
        x = np.clip(np.asarray(result.x, dtype=np.float64), problem.lower, problem.upper)
        return self._outcome(state, measure, x, int(result.evaluations) + 1, started)

    def apply_action(
        self, state: TrackState, action: NDArray[np.float64], rtol: float = 1e-9
    ) -> tuple[StepRecord | StepFailure, TrackState]:
        """Apply a given action (no search) as the step after ``state``: checked
        against this step's bounds and thresholds like a searched one.

        An action outside the bounds by more than ``rtol`` of the box width is a
        failure whose ``broken`` is ``("bounds",)``; within it, it is clipped.
        """
        t = state.steps_done
        if t >= self.n_targets:
            raise ValueError("the trajectory is already complete")
        started = time.perf_counter()
        # The bounds and samples of the step problem, without the problem (no search).
        lower, upper = step_bounds(
            self.motion,
            self.settings,
            state,
            self.tip_to_target(state),
            self._strain_per_moment,
        )
        target_arc, sigma = self.path_arc(t), self.step_samples(t)

        measure: Measure = self.motion.bind(state, target_arc, sigma).evaluate
        x = np.asarray(action, dtype=np.float64).reshape(-1)
        if x.shape != lower.shape:
            raise ValueError(f"an action of step {t + 1} has {lower.size} values, got {x.size}")
        slack = rtol * np.maximum(upper - lower, 1.0)
        outside = (x < lower - slack) | (x > upper + slack)
        x = np.clip(x, lower, upper)
        return self._outcome(state, measure, x, 1, started, bounds_broken=bool(outside.any()))

    def _outcome(
        self,
        state: TrackState,
        measure: Measure,
        x: NDArray[np.float64],
        evaluations: int,
        started: float,
        bounds_broken: bool = False,
    ) -> tuple[StepRecord | StepFailure, TrackState]:
        """Measure the action ``x`` in full, check it and apply it (or fail)."""
        t = state.steps_done
        n = self.catheter.n_actuators
        # Re-evaluate the returned action: the record must describe what is applied.
        full = measure(x[None, :])
        elapsed = time.perf_counter() - started
        d_tip = float(full["d_tip"][0])
        d_mean = float(full["d_body_mean"][0])
        d_max = float(full["d_body_max"][0])
        lumen = self.motion.lumen
        wall = float(full["wall_excess"][0]) if lumen else None
        distances = constraint_distances(full, self.settings, lumen)[0]
        broken = tuple(
            name
            for (name, limit), value in zip(self._limits, distances.tolist(), strict=True)
            if value > limit
        ) + (("bounds",) if bounds_broken else ())
        if broken:
            failure = StepFailure(
                step=t + 1,
                target_arc=float(self.targets[t]),
                d_tip=d_tip,
                d_body_mean=d_mean,
                d_body_max=d_max,
                broken=broken,
                action=tuple(x.tolist()),
                evaluations=evaluations,
                time_s=elapsed,
                wall_excess=wall,
            )
            return failure, state
        new_state = self.motion.apply(state, x, self.access + self.targets[t])
        record = StepRecord(
            step=t + 1,
            target_arc=float(self.targets[t]),
            target=tuple(self.target_points[t].tolist()),
            moments=tuple(new_state.moments.tolist()),
            moment_change=tuple(x[:n].tolist()),
            insertion_step=float(x[n]),
            depth=new_state.depth,
            d_tip=d_tip,
            d_body_mean=d_mean,
            d_body_max=d_max,
            objective=float(full["objective"][0]),
            evaluations=evaluations,
            time_s=elapsed,
            wall_excess=wall,
            **self.motion.pose(new_state, x),
        )
        # The next step's d_TN needs this tip: the record's numbers are the tip's.
        self._tip = (new_state, np.array(record.tip), record.tip_heading)
        return record, new_state

    def iter_steps(
        self, state: TrackState | None = None
    ) -> Iterator[tuple[StepRecord | StepFailure, TrackState]]:
        """Solve and apply steps from ``state`` (default: the initial state) to
        the end or a failing step, yielding each one as it finishes.

        Yields
        ------
        (StepRecord or StepFailure, TrackState)
            The step's outcome and the state after it. A :class:`StepFailure`
            is the last item (its state is the one before the failing step).
        """
        state = self.initial_state() if state is None else state
        while state.steps_done < self.n_targets:
            outcome, state = self.step(state)
            yield outcome, state
            if isinstance(outcome, StepFailure):
                return

    def run(
        self, state: TrackState | None = None, progress: StepProgress | None = None
    ) -> tuple[TrackResult, TrackState]:
        """Track from ``state`` (default: the initial state) to the end or a
        failing step: the result (the steps taken from ``state``) and the final
        state. An interrupt propagates; :meth:`track` keeps the steps instead.
        """
        result = self.new_result()
        return result, self._extend(result, state, progress)

    def track(
        self, state: TrackState | None = None, progress: StepProgress | None = None
    ) -> TrackResult:
        """Track from ``state`` (default: the initial state) to the end or a failing step.

        Ctrl-C (KeyboardInterrupt) stops the run and returns the steps finished
        so far in a result marked ``interrupted=True``.

        Parameters
        ----------
        state : TrackState, optional
            Where to start; the result holds the steps taken from there.
        progress : callable, optional
            Called as ``progress(1)`` after each step (a failing one included).
        """
        result = self.new_result()
        try:
            self._extend(result, state, progress)
        except KeyboardInterrupt:
            result.interrupted = True
        return result

    def new_result(self) -> TrackResult:
        """An empty trajectory of this tracker's branch and design."""
        return TrackResult(
            self.branch,
            self.catheter.n_actuators,
            self.n_targets,
            pattern=self.design.pattern,
            bending_directions_deg=tuple(
                float(v) for v in getattr(self.catheter, "bending_directions_deg", ())
            ),
            clearance="lumen" if self.motion.lumen else "fixed",
        )

    def _extend(
        self, result: TrackResult, state: TrackState | None, progress: StepProgress | None
    ) -> TrackState:
        """Append the steps from ``state`` on to ``result``; return the final state."""
        state = self.initial_state() if state is None else state
        for outcome, after in self.iter_steps(state):
            if progress is not None:
                progress(1)
            result.add(outcome)
            state = after
        return state


def track(
    centerline: Centerline,
    catheter: Catheter,
    settings: TrackingSettings,
    optimizer: Optimizer,
    seed: int = 0,
    branch: str = "main",
    max_evaluations: int | None = None,
    progress: StepProgress | None = None,
) -> TrackResult:
    """Track ``centerline`` from the initial state to its end (or a failing step).

    Returns
    -------
    TrackResult
        The plan (one :class:`StepRecord` per completed step) and, on failure,
        the :class:`StepFailure` with the best distances found and the broken
        limit; on Ctrl-C the steps finished so far, marked ``interrupted``.
    """
    tracker = Tracker(centerline, catheter, settings, optimizer, seed, max_evaluations, branch)
    return tracker.track(progress=progress)
