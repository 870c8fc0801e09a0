"""The optimiser plugin interface: what a plugin author reads.

(Over 400 lines for a reason: the plugin guide below and the checked problem with
its prevalidated twin for the tracker belong together.)

Every tracking step of catsim (method.md, section 3) asks an optimiser to

    minimise    J(u)
    subject to  c_j(u) <= 0          for every constraint j (:data:`CONSTRAINT_NAMES`)
                lower <= u <= upper

for the action ``u = (dM_1..dM_n, dd)``: the moment changes of the ``n`` actuators
and the push. Built-in and third-party optimisers see the same problem and return the
same result, so they are interchangeable.

The protocol
------------
An optimiser is any object with a ``name`` and a method
``minimize(problem: StepProblem) -> OptimizerResult`` (:class:`Optimizer`).

* :class:`StepProblem` is the read-only view of one step: the bounds, a warm start,
  extra starting points (``hints``), a *batch* evaluation function, a seeded
  :class:`numpy.random.Generator` and an evaluation budget.
* ``problem.evaluate(X)`` takes a ``(K, nvars)`` float64 C-contiguous array of
  candidate actions (``K >= 1``, inside the bounds) and returns a
  :class:`BatchEvaluation`: the ``(K,)`` objective values and the ``(K, m)``
  constraint values, column ``j`` for ``problem.constraint_names[j]``. Each call
  has a fixed cost, so evaluate few large batches rather than many single points.
* Constraints are signed so that ``c_j <= 0`` is satisfied: a candidate is
  feasible iff every entry of its row is ``<= 0``, and a positive entry is by how
  much the constraint is broken. catsim's constraints are ``d_tip - d_tip_thld``
  and ``d_body - d_body_thld``, both in the scenario's length unit.
* ``problem.gradient`` is optional (None unless the caller provides it; catsim's
  tracker does): ``gradient(x)`` for one ``(nvars,)`` action returns a
  :class:`StepGradient`, the exact derivatives a gradient-based plugin uses. It is
  not counted in the budget and does not feed the result: evaluate the point
  through ``evaluate`` (or an :class:`~catsim.optimizers.Incumbent`) as well. A
  plugin must work without it (e.g. with finite differences of ``evaluate``).
* ``problem.local`` is optional too (None unless the caller provides it; catsim's
  tracker does, except with the lumen clearance): ``local(margin)`` returns the
  core's :class:`catsim._core.StepLocalProblem`, values and derivatives in the unit
  box in *one* compiled call per point, with NLopt-shaped callbacks
  ``objective(z, grad)`` and ``constraints(result, z, grad)`` (the pieces of
  :class:`StepGradient`, ``margin`` added). Its points *are* evaluations: it counts
  them and keeps the best by Deb's rules on the full constraints; a plugin hands
  them to its :class:`~catsim.optimizers.Incumbent` with ``Incumbent.record``.
* :class:`OptimizerResult` is what ``minimize`` returns: the best evaluated action
  with exactly the objective and constraint values its evaluation returned.

Rules every optimiser follows
-----------------------------
* Randomness comes only from ``problem.rng`` (seeded by the tracker from the run
  seed, the actuator count and the step index), never from global state, so the
  same problem gives bit-identical results in any order and any process. A library
  that needs its own generator is seeded from ``problem.rng``.
* At most ``problem.max_evaluations`` candidates are evaluated in total.
* The returned point is one that was evaluated, with exactly the objective and
  constraint values the evaluation returned, and lies inside the bounds.
* The warm start and the hints are among the evaluated candidates, so the result is
  never worse than the best of them.

:class:`~catsim.optimizers.Incumbent` (in :mod:`catsim.optimizers.ranking`) does the
bookkeeping for the last three rules: it evaluates batches, counts the budget and
keeps the best point by Deb's feasible-first rules (a feasible point beats any
infeasible one; infeasible points by total violation ``sum_j max(c_j, 0)``; feasible
points by objective; NaN ranks last).

Writing a plugin
----------------
A minimal plugin (``tests/plugins/catsim_randomsearch`` is a complete, installable
one)::

    from dataclasses import dataclass
    from catsim.optimizers import Incumbent, OptimizerOptions

    @dataclass(frozen=True)
    class RandomSearchOptions(OptimizerOptions):
        batch_size: int = 100

    class RandomSearch:
        '''Uniform random search (one line shown by ``available_optimizers``).'''
        name = "randomsearch"

        def __init__(self, **options):
            self.options = RandomSearchOptions.from_mapping(options, context="randomsearch")

        def minimize(self, problem):
            best = Incumbent(problem)
            best.evaluate(problem.warm_start[None, :])
            while best.remaining > 0:
                k = min(self.options.batch_size, best.remaining)
                best.evaluate(problem.from_unit(problem.rng.random((k, problem.nvars))))
            return best.result(iterations=1)

and in the plugin's ``pyproject.toml``::

    [project.entry-points."catsim.optimizers"]
    randomsearch = "my_package.module:RandomSearch"

The entry point names a class or factory; catsim calls it with the user's options
as keyword arguments (values from files and the command line may be strings:
:class:`~catsim.optimizers.OptimizerOptions` coerces them and rejects unknown
names). Import everything from :mod:`catsim.optimizers`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "CONSTRAINT_NAMES",
    "BatchEvaluation",
    "Optimizer",
    "OptimizerResult",
    "StepGradient",
    "StepProblem",
]

CONSTRAINT_NAMES: tuple[str, ...] = ("d_tip", "d_body")
"""The constraint columns of a tracking step, in order: tip and body distance over
their thresholds (method.md, section 3)."""


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class BatchEvaluation:
    """Objective and constraint values of a batch of ``K`` candidates.

    Attributes
    ----------
    objective : numpy.ndarray
        ``(K,)`` float64 objective values.
    constraints : numpy.ndarray
        ``(K, m)`` float64 constraint values; candidate ``k`` is feasible iff
        ``all(constraints[k] <= 0)``.
    """

    objective: np.ndarray
    constraints: np.ndarray


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class StepGradient:
    """Values and exact first derivatives of one action (``StepProblem.gradient``).

    Constraint ``j`` is the maximum of its smooth *pieces* (``piece_constraint ==
    j``): catsim's ``d_body`` with ``body_metric = "max"`` is the max of one piece
    per body sample, ``d_tip`` is one piece. A solver may constrain every piece
    (``pieces <= 0``, which is the same feasible set and smooth almost
    everywhere) or use ``constraints`` with the gradient of the active piece.

    Attributes
    ----------
    objective : float
        The objective J(x).
    objective_grad : numpy.ndarray
        ``(nvars,)`` its gradient.
    constraints : numpy.ndarray
        ``(m,)`` constraint values (as ``evaluate`` returns them, to rounding).
    constraint_jac : numpy.ndarray
        ``(m, nvars)``: row ``j`` the gradient of constraint ``j`` (of its active piece).
    pieces : numpy.ndarray
        ``(P,)`` values of the pieces, ``P >= m``.
    piece_jac : numpy.ndarray
        ``(P, nvars)`` their gradients.
    piece_constraint : numpy.ndarray
        ``(P,)`` int: the constraint column each piece belongs to.
    """

    objective: float
    objective_grad: np.ndarray
    constraints: np.ndarray
    constraint_jac: np.ndarray
    pieces: np.ndarray
    piece_jac: np.ndarray
    piece_constraint: np.ndarray


def _float_vector(value: Any, name: str) -> np.ndarray:
    """Return ``value`` as a read-only finite 1-D float64 copy, or raise naming ``name``."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"StepProblem.{name} must be an array of numbers ({exc})") from exc
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"StepProblem.{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"StepProblem.{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class StepProblem:
    """One tracking step's optimisation problem, as an optimiser sees it.

    Attributes
    ----------
    lower, upper : numpy.ndarray
        ``(nvars,)`` bounds of the action, ``lower < upper`` element-wise.
    warm_start : numpy.ndarray
        ``(nvars,)`` action inside the bounds that keeps the moments and pushes by
        ``d_TN``; optimisers always evaluate it.
    evaluate : callable
        ``evaluate(X) -> BatchEvaluation`` for a ``(K, nvars)`` float64 C-contiguous
        array, ``K >= 1``. Prefer few large batches: each call has a fixed cost.
    rng : numpy.random.Generator
        The only source of randomness an optimiser may use.
    max_evaluations : int
        Budget: the total number of candidates an optimiser may evaluate (>= 1).
    hints : numpy.ndarray
        ``(h, nvars)``, ``h >= 0``: further good starting points (e.g. the previous
        step's action). Optimisers evaluate them among their first candidates. Rows
        are clipped into the bounds.
    constraint_names : tuple of str
        Names of the ``m`` constraint columns, used in messages.
    gradient : callable or None
        ``gradient(x) -> StepGradient`` for one ``(nvars,)`` action inside the
        bounds, or None (the default: no derivatives offered).
    local : callable or None
        ``local(margin) -> StepLocalProblem`` (module docstring), or None.
    useful_step : numpy.ndarray or None
        ``(nvars,)`` positive: the change of each variable that a step can usefully
        make (for a moment, the change that moves the tip by d_TN; issue 14 item 3),
        or None (unknown: the box width). Sampling optimisers size their first
        search by it (:meth:`initial_steps`), not by the box, so a wider box does
        not make their first steps coarser.
    release : numpy.ndarray or None
        ``(nvars,)``: the action that releases the moments (``dM = -M``, clipped to
        the box; the warm start's other values), or None. With ``useful_step`` it
        spans the region of :meth:`random_unit_points`.
    """

    lower: np.ndarray
    upper: np.ndarray
    warm_start: np.ndarray
    evaluate: Callable[[np.ndarray], BatchEvaluation]
    rng: np.random.Generator
    max_evaluations: int
    hints: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    constraint_names: tuple[str, ...] = CONSTRAINT_NAMES
    gradient: Callable[[np.ndarray], StepGradient] | None = None
    local: Callable[[float], Any] | None = None
    useful_step: np.ndarray | None = None
    release: np.ndarray | None = None

    def __post_init__(self) -> None:
        lower = _float_vector(self.lower, "lower")
        upper = _float_vector(self.upper, "upper")
        if lower.shape != upper.shape:
            raise ValueError(
                f"StepProblem.lower and StepProblem.upper must have the same shape, "
                f"got {lower.shape} and {upper.shape}"
            )
        bad = np.flatnonzero(~(lower < upper))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"StepProblem.lower must be < upper in every variable; variable {i} has "
                f"lower={lower[i]!r}, upper={upper[i]!r}"
            )
        span = upper - lower
        warm = _float_vector(self.warm_start, "warm_start")
        if warm.shape != lower.shape:
            raise ValueError(
                f"StepProblem.warm_start must have shape {lower.shape}, got {warm.shape}"
            )
        # Allow rounding-level excursions (the tracker computes bounds and warm start
        # separately) but not a genuinely outside start.
        slack = 1e-9 * span
        if np.any(warm < lower - slack) or np.any(warm > upper + slack):
            raise ValueError(
                f"StepProblem.warm_start {warm.tolist()} lies outside the bounds "
                f"[{lower.tolist()}, {upper.tolist()}]"
            )
        warm = np.clip(warm, lower, upper)
        warm.setflags(write=False)

        hints = np.array(self.hints, dtype=np.float64)
        if hints.size == 0:
            hints = np.empty((0, lower.size))
        if hints.ndim != 2 or hints.shape[1] != lower.size:
            raise ValueError(
                f"StepProblem.hints must have shape (h, {lower.size}), got {hints.shape}"
            )
        if not np.all(np.isfinite(hints)):
            raise ValueError("StepProblem.hints must be finite")
        hints = np.ascontiguousarray(np.clip(hints, lower, upper))
        hints.setflags(write=False)

        if not callable(self.evaluate):
            raise TypeError("StepProblem.evaluate must be callable (X) -> BatchEvaluation")
        if self.gradient is not None and not callable(self.gradient):
            raise TypeError("StepProblem.gradient must be None or callable (x) -> StepGradient")
        if self.local is not None and not callable(self.local):
            raise TypeError(
                "StepProblem.local must be None or callable (margin) -> StepLocalProblem"
            )
        if not isinstance(self.rng, np.random.Generator):
            raise TypeError(
                f"StepProblem.rng must be a numpy.random.Generator, got {type(self.rng).__name__}"
            )
        budget = self.max_evaluations
        if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 1:
            raise ValueError(f"StepProblem.max_evaluations must be an integer >= 1, got {budget!r}")
        names = tuple(self.constraint_names)
        if not names or not all(isinstance(n, str) for n in names):
            raise ValueError(
                f"StepProblem.constraint_names must be a non-empty tuple of str, got {names!r}"
            )
        useful = None
        if self.useful_step is not None:
            useful = _float_vector(self.useful_step, "useful_step")
            if useful.shape != lower.shape or not np.all(useful > 0):
                raise ValueError(
                    f"StepProblem.useful_step must be {lower.size} positive numbers, "
                    f"got {useful.tolist()}"
                )
            useful.setflags(write=False)
        release = None
        if self.release is not None:
            release = _float_vector(self.release, "release")
            if release.shape != lower.shape:
                raise ValueError(
                    f"StepProblem.release must have shape {lower.shape}, got {release.shape}"
                )
            release = np.clip(release, lower, upper)
            release.setflags(write=False)
        span.setflags(write=False)
        for attr, value in (
            ("useful_step", useful),
            ("release", release),
            ("lower", lower),
            ("upper", upper),
            ("warm_start", warm),
            ("hints", hints),
            ("max_evaluations", int(budget)),
            ("constraint_names", names),
            ("_span", span),
        ):
            object.__setattr__(self, attr, value)

    @classmethod
    def prevalidated(
        cls,
        *,
        lower: np.ndarray,
        upper: np.ndarray,
        warm_start: np.ndarray,
        evaluate: Callable[[np.ndarray], BatchEvaluation],
        rng: np.random.Generator | Callable[[], np.random.Generator],
        max_evaluations: int,
        hints: np.ndarray,
        constraint_names: tuple[str, ...],
        gradient: Callable[[np.ndarray], StepGradient] | None = None,
        local: Callable[[float], Any] | None = None,
        useful_step: np.ndarray | None = None,
        release: np.ndarray | None = None,
    ) -> StepProblem:
        """A problem whose fields are already what :meth:`__post_init__` would make of
        them, built without its checks (catsim's tracker, once per step).

        The caller guarantees: ``lower``, ``upper``, ``warm_start`` finite float64
        ``(nvars,)`` arrays with ``lower < upper`` and the warm start inside; ``hints``
        a C-contiguous float64 ``(h, nvars)`` array inside the bounds; an ``int``
        budget >= 1; a Generator; a tuple of names; ``useful_step`` positive and
        ``release`` inside the bounds, float64 ``(nvars,)``, when given. The arrays
        are taken (not copied) and made read-only. Anything built from user input
        goes through the checked constructor instead. Given a function for ``rng``,
        the generator is built by it on first use (most steps never draw from
        theirs, and seeding one costs about as much as the rest of such a problem).
        """
        lazy = not isinstance(rng, np.random.Generator)
        self = object.__new__(_DeferredRngProblem if lazy else cls)
        span = upper - lower
        for arr in (lower, upper, warm_start, hints, span, useful_step, release):
            if arr is not None:
                arr.setflags(write=False)
        for attr, value in (
            ("lower", lower),
            ("upper", upper),
            ("warm_start", warm_start),
            ("evaluate", evaluate),
            ("_make_rng" if lazy else "rng", rng),
            ("max_evaluations", max_evaluations),
            ("hints", hints),
            ("constraint_names", constraint_names),
            ("gradient", gradient),
            ("local", local),
            ("useful_step", useful_step),
            ("release", release),
            ("_span", span),
        ):
            object.__setattr__(self, attr, value)
        return self

    @property
    def nvars(self) -> int:
        """Number of decision variables."""
        return int(self.lower.size)

    @property
    def span(self) -> np.ndarray:
        """``upper - lower``, the scale used by :meth:`to_unit` and :meth:`from_unit`."""
        return self._span  # type: ignore[attr-defined]

    def initial_steps(self, fraction: float, useful_multiple: float) -> np.ndarray:
        """First search steps in the unit box: ``fraction`` of the range, at most
        ``useful_multiple`` useful steps (:attr:`useful_step`) per variable."""
        steps = np.full(self.nvars, float(fraction))
        if self.useful_step is not None:
            np.minimum(steps, useful_multiple * self.useful_step / self.span, out=steps)
        return steps

    def random_unit_points(self, count: int, useful_multiple: float) -> np.ndarray:
        """``(count, nvars)`` points in the unit box drawn from :attr:`rng`: rows
        0, 1, 2 of every four uniform in the useful region, row 3 in the whole box.

        The useful region spans the warm start (hold the moments) and
        :attr:`release` (release them), widened by ``useful_multiple`` useful
        steps (:attr:`useful_step`) either way and cut to the box. Without
        ``useful_step``, every row is uniform in the box. Two scales, because a box
        widened by a huge raw bound spreads uniform points so thin that the region
        a step can usefully reach gets almost none, while the whole box still holds
        the large changes a step may need.
        """
        z = self.rng.random((count, self.nvars))
        if self.useful_step is not None:
            half = useful_multiple * self.useful_step / self.span
            warm = self.to_unit(self.warm_start)
            other = warm if self.release is None else self.to_unit(self.release)
            lo = np.clip(np.minimum(warm, other) - half, 0.0, 1.0)
            hi = np.clip(np.maximum(warm, other) + half, 0.0, 1.0)
            local = np.arange(count) % 4 != 3
            z[local] = lo + z[local] * (hi - lo)
        return z

    def clip(self, x: np.ndarray) -> np.ndarray:
        """Clip ``x`` (shape ``(nvars,)`` or ``(K, nvars)``) into the bounds (a new array)."""
        return np.clip(x, self.lower, self.upper)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Map actions to the unit box ``[0, 1]^nvars`` (``(x - lower) / span``)."""
        return (np.asarray(x, dtype=np.float64) - self.lower) / self._span  # type: ignore[attr-defined]

    def from_unit(self, z: np.ndarray) -> np.ndarray:
        """Map unit-box points back to actions, clipped into the bounds.

        The result is a new float64 C-contiguous array, ready for :attr:`evaluate`.
        Points of ``z`` outside ``[0, 1]`` end up on the nearest bound.
        """
        x = self.lower + np.asarray(z, dtype=np.float64) * self._span  # type: ignore[attr-defined]
        # The clip also removes rounding excursions of lower + 1.0 * span past upper.
        np.clip(x, self.lower, self.upper, out=x)
        return x


class _DeferredRngProblem(StepProblem):
    """A prevalidated StepProblem whose generator is built on first use: the same
    draws as a generator built up front (``StepProblem.prevalidated``)."""

    @property  # type: ignore[override]
    def rng(self) -> np.random.Generator:
        """The step's generator (built on first use)."""
        g = self.__dict__.get("_rng")
        if g is None:
            g = self.__dict__["_make_rng"]()
            object.__setattr__(self, "_rng", g)
        return g

    @rng.setter
    def rng(self, value: np.random.Generator) -> None:
        # Only the dataclass __init__ sets it (dataclasses.replace of such a problem).
        self.__dict__["_rng"] = value


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class OptimizerResult:
    """Best action an optimiser found for one step.

    Attributes
    ----------
    x : numpy.ndarray
        ``(nvars,)`` best evaluated action (inside the bounds).
    objective : float
        Its objective value.
    constraints : numpy.ndarray
        ``(m,)`` its constraint values.
    evaluations : int
        Total number of candidates evaluated.
    iterations : int
        Generations / iterations / local runs; the meaning is plugin-defined.
    """

    x: np.ndarray
    objective: float
    constraints: np.ndarray
    evaluations: int
    iterations: int

    @property
    def feasible(self) -> bool:
        """True iff every constraint value is ``<= 0``."""
        return bool(np.all(self.constraints <= 0.0))

    @property
    def violation(self) -> float:
        """Total constraint violation ``sum_j max(c_j, 0)`` (0 when feasible)."""
        # Deferred: ranking builds OptimizerResults, so it imports this module.
        from catsim.optimizers.ranking import total_violation

        return float(total_violation(self.constraints[None, :])[0])


@runtime_checkable
class Optimizer(Protocol):
    """What a plugin's entry point must produce when called with keyword options.

    Attributes
    ----------
    name : str
        Short name, normally the entry-point name.
    """

    name: str

    def minimize(self, problem: StepProblem) -> OptimizerResult:
        """Solve ``problem`` and return the best evaluated action."""
        ...
