"""Optimiser plugin interface: the step problem, results, options and the registry.

Every tracking step of catsim (method.md, section 3) asks an optimiser to

    minimise    J(u)
    subject to  c_j(u) <= 0          for every constraint j (d_tip, d_body)
                lower <= u <= upper

for the action ``u = (dM_1..dM_n, dd)``. This module defines what an optimiser sees
and returns, so that built-in and third-party optimisers are interchangeable:

* :class:`StepProblem` is the read-only view of one step: bounds, a warm start,
  extra starting points (``hints``), a *batch* evaluation function, a seeded
  :class:`numpy.random.Generator` and an evaluation budget.
* :class:`OptimizerResult` is what :meth:`Optimizer.minimize` returns.
* :class:`Optimizer` is the protocol: a ``name`` and ``minimize(problem)``.
* Plugins are registered as entry points in the group ``catsim.optimizers``
  (:data:`ENTRY_POINT_GROUP`); each entry point names a class or factory that is
  called with the user's options as keyword arguments. :func:`available_optimizers`
  and :func:`create_optimizer` find them through :mod:`importlib.metadata`.

Writing a plugin
----------------
A minimal plugin (see ``tests/plugins/catsim_randomsearch`` for a complete one)::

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

Rules every optimiser follows
-----------------------------
* Randomness comes only from ``problem.rng`` (seeded by the tracker from the run
  seed, the actuator count and the step index), never from global state, so the
  same problem gives bit-identical results in any order and any process.
* At most ``problem.max_evaluations`` candidates are evaluated in total.
* The returned point is one that was evaluated, with exactly the objective and
  constraint values the evaluation returned, and lies inside the bounds.
* The warm start and the hints are among the evaluated candidates, so the result is
  never worse than the best of them.

Constraint handling
-------------------
:class:`Incumbent` ranks candidates by Deb's feasible-first rules, which is the
ordering of the pair ``(violation, objective)``: a feasible point (all constraints
``<= 0``, violation 0) beats any infeasible one; among infeasible points the smaller
total violation ``sum_j max(c_j, 0)`` wins; among feasible points the smaller
objective wins. Violations are summed in the constraints' own units (catsim's are
both distances in the scenario's length unit). A NaN objective counts as ``+inf``
and a NaN constraint as an infinite violation, so a broken candidate never wins.
Each built-in optimiser documents how it uses this ranking in its module docstring.
"""

from __future__ import annotations

import difflib
import inspect
import math
import types
import typing
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from importlib.metadata import EntryPoint, entry_points
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

__all__ = [
    "ENTRY_POINT_GROUP",
    "BatchEvaluation",
    "Incumbent",
    "Optimizer",
    "OptimizerOptions",
    "OptimizerPluginWarning",
    "OptimizerResult",
    "StepProblem",
    "available_optimizers",
    "check_fraction",
    "check_positive",
    "create_optimizer",
    "feasible_first_order",
    "reflect_into_unit_box",
    "total_violation",
]

ENTRY_POINT_GROUP = "catsim.optimizers"
"""Entry-point group under which optimiser plugins register."""


# --------------------------------------------------------------------------- data types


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
    """

    lower: np.ndarray
    upper: np.ndarray
    warm_start: np.ndarray
    evaluate: Callable[[np.ndarray], BatchEvaluation]
    rng: np.random.Generator
    max_evaluations: int
    hints: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    constraint_names: tuple[str, ...] = ("d_tip", "d_body")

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
        span.setflags(write=False)
        for attr, value in (
            ("lower", lower),
            ("upper", upper),
            ("warm_start", warm),
            ("hints", hints),
            ("max_evaluations", int(budget)),
            ("constraint_names", names),
            ("_span", span),
        ):
            object.__setattr__(self, attr, value)

    @property
    def nvars(self) -> int:
        """Number of decision variables."""
        return int(self.lower.size)

    @property
    def span(self) -> np.ndarray:
        """``upper - lower``, the scale used by :meth:`to_unit` and :meth:`from_unit`."""
        return self._span  # type: ignore[attr-defined]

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


class OptimizerPluginWarning(UserWarning):
    """An optimiser plugin is registered but cannot be loaded (the others still work)."""


# ------------------------------------------------------------------ ranking and tracking


def total_violation(constraints: np.ndarray) -> np.ndarray:
    """Total violation ``sum_j max(c_j, 0)`` per row of a ``(K, m)`` array.

    NaN constraint values give ``inf``, so a broken candidate ranks last.
    """
    viol = np.maximum(constraints, 0.0).sum(axis=1)
    viol[np.isnan(viol)] = np.inf
    return viol


def feasible_first_order(objective: np.ndarray, violation: np.ndarray) -> np.ndarray:
    """Indices that sort candidates best first by Deb's feasible-first rules.

    Parameters
    ----------
    objective : numpy.ndarray
        ``(K,)`` objective values (NaN counts as ``+inf``).
    violation : numpy.ndarray
        ``(K,)`` total violations from :func:`total_violation`.

    Returns
    -------
    numpy.ndarray
        ``(K,)`` stable ordering: by violation, then by objective.
    """
    obj = np.where(np.isnan(objective), np.inf, objective)
    return np.lexsort((obj, violation))


def reflect_into_unit_box(z: np.ndarray) -> np.ndarray:
    """Fold points into ``[0, 1]`` by mirroring at the faces (a triangle wave).

    Unlike clipping, mirroring keeps a distribution's mass inside the box instead of
    piling it on the faces, and it is the identity inside the box.
    """
    t = np.mod(z, 2.0)
    return np.where(t > 1.0, 2.0 - t, t)


class Incumbent:
    """Evaluate batches through a problem, count the budget and keep the best point.

    "Best" follows Deb's rules (see the module docstring). Plugins use one instance
    per :meth:`Optimizer.minimize` call and return :meth:`result`.

    Parameters
    ----------
    problem : StepProblem
        The problem whose :attr:`StepProblem.evaluate` is called.
    max_evaluations : int, optional
        A budget below the problem's own (the smaller of the two applies).
    """

    def __init__(self, problem: StepProblem, max_evaluations: int | None = None) -> None:
        self.problem = problem
        self.budget = problem.max_evaluations
        if max_evaluations is not None:
            self.budget = min(self.budget, int(max_evaluations))
        self.evaluations = 0
        self.batches = 0
        self._m = len(problem.constraint_names)
        self.x: np.ndarray | None = None
        self.objective = math.inf
        self.violation = math.inf
        self.constraints = np.full(self._m, np.inf)

    @property
    def remaining(self) -> int:
        """Evaluations left in the budget."""
        return self.budget - self.evaluations

    @property
    def feasible(self) -> bool:
        """True once a feasible point has been evaluated."""
        return self.violation == 0.0

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the rows of ``X`` (actions, inside the bounds) as one batch.

        Parameters
        ----------
        X : numpy.ndarray
            ``(K, nvars)`` candidates, ``1 <= K <= remaining``.

        Returns
        -------
        objective, constraints, violation : numpy.ndarray
            ``(K,)``, ``(K, m)`` and ``(K,)`` arrays (objective NaN replaced by inf).

        Raises
        ------
        RuntimeError
            If the batch would exceed the budget, or ``problem.evaluate`` returns
            arrays of the wrong shape.
        """
        X = np.ascontiguousarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] != self.problem.nvars:
            raise RuntimeError(
                f"optimiser bug: batch of shape {X.shape}, expected (K>=1, {self.problem.nvars})"
            )
        k = X.shape[0]
        if k > self.budget - self.evaluations:
            raise RuntimeError(
                f"optimiser bug: batch of {k} exceeds the remaining budget of "
                f"{self.budget - self.evaluations} evaluations"
            )
        ev = self.problem.evaluate(X)
        # Copies: the evaluator may reuse its output buffers on the next call.
        obj = np.array(ev.objective, dtype=np.float64)
        cons = np.array(ev.constraints, dtype=np.float64)
        if obj.shape != (k,) or cons.shape != (k, self._m):
            raise RuntimeError(
                f"StepProblem.evaluate returned objective {obj.shape} and constraints "
                f"{cons.shape} for {k} candidates; expected ({k},) and ({k}, {self._m}) "
                f"for constraints {self.problem.constraint_names}"
            )
        self.evaluations += k
        self.batches += 1
        if k == 1:
            # Fast path for one-at-a-time optimisers (COBYLA): plain floats.
            f0 = float(obj[0])
            if f0 != f0:
                f0 = math.inf
                obj[0] = f0
            v0 = 0.0
            for c in cons[0].tolist():
                if c > 0.0:
                    v0 += c
                elif c != c:
                    v0 = math.inf
            if v0 < self.violation or (
                v0 == self.violation and (f0 < self.objective or self.x is None)
            ):
                self.x = X[0].copy()
                self.objective = f0
                self.violation = v0
                self.constraints = cons[0].copy()
            return obj, cons, np.array([v0])
        nan = np.isnan(obj)
        if nan.any():
            obj[nan] = np.inf
        viol = total_violation(cons)
        # Best of the batch by (violation, objective), then compare with the incumbent.
        vmin = viol.min()
        if vmin <= self.violation:
            cand = np.flatnonzero(viol == vmin)
            i = int(cand[np.argmin(obj[cand])]) if cand.size > 1 else int(cand[0])
            if vmin < self.violation or obj[i] < self.objective or self.x is None:
                self.x = X[i].copy()
                self.objective = float(obj[i])
                self.violation = float(vmin)
                self.constraints = cons[i].copy()
        return obj, cons, viol

    def result(self, iterations: int) -> OptimizerResult:
        """The best point so far as an :class:`OptimizerResult`."""
        if self.x is None:
            raise RuntimeError("optimiser bug: result() before any evaluation")
        return OptimizerResult(
            x=self.x.copy(),
            objective=self.objective,
            constraints=self.constraints.copy(),
            evaluations=self.evaluations,
            iterations=int(iterations),
        )


# --------------------------------------------------------------------------- options

_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}
_NONE = {"none", "null", ""}

_O = TypeVar("_O", bound="OptimizerOptions")


def _is_optional(tp: Any) -> tuple[bool, Any]:
    """Split ``X | None`` into ``(True, X)``; other types give ``(False, tp)``."""
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return True, args[0]
    return False, tp


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Coerce one option value to the declared type ``tp`` or raise ``ValueError``."""
    optional, base = _is_optional(tp)
    if value is None or (optional and isinstance(value, str) and value.strip().lower() in _NONE):
        if optional:
            return None
        raise ValueError(f"{where} must not be None")
    if base is bool:
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in _TRUE | _FALSE:
            return value.strip().lower() in _TRUE
        if isinstance(value, (int, np.integer)) and value in (0, 1):
            return bool(value)
        raise ValueError(f"{where} must be a boolean (true/false), got {value!r}")
    if base is int:
        if isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{where} must be an integer, got {value!r}")
        if isinstance(value, (int, np.integer)):
            return int(value)
        num: float
        if isinstance(value, str):
            text = value.strip()
            try:
                return int(text)
            except ValueError:
                pass
            try:
                num = float(text)
            except ValueError:
                raise ValueError(f"{where} must be an integer, got {value!r}") from None
        elif isinstance(value, (float, np.floating)):
            num = float(value)
        else:
            raise ValueError(f"{where} must be an integer, got {value!r}")
        if not math.isfinite(num) or not num.is_integer():
            raise ValueError(f"{where} must be an integer, got {value!r}")
        return int(num)
    if base is float:
        if isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{where} must be a number, got {value!r}")
        if isinstance(value, str):
            try:
                num = float(value.strip())
            except ValueError:
                raise ValueError(f"{where} must be a number, got {value!r}") from None
        elif isinstance(value, (int, float, np.integer, np.floating)):
            num = float(value)
        else:
            raise ValueError(f"{where} must be a number, got {value!r}")
        if not math.isfinite(num):
            raise ValueError(f"{where} must be finite, got {value!r}")
        return num
    if base is str:
        if isinstance(value, str):
            return value
        raise ValueError(f"{where} must be a string, got {value!r}")
    raise TypeError(f"{where}: unsupported option type {tp!r} (use int, float, bool, str)")


@dataclass(frozen=True)
class OptimizerOptions:
    """Base class for an optimiser's options: a frozen dataclass with typed defaults.

    Subclass it with fields of type ``int``, ``float``, ``bool``, ``str`` or
    ``X | None`` and build instances with :meth:`from_mapping`, which accepts the
    loosely typed values of scenario files and the command line (``"80"`` for an
    int, ``"true"`` for a bool, ``"none"`` for an optional). Override
    :meth:`validate` for range checks.
    """

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the declared options, in declaration order."""
        return tuple(f.name for f in fields(cls) if f.init)

    @classmethod
    def from_mapping(
        cls: type[_O], options: Mapping[str, Any] | None = None, *, context: str = "optimizer"
    ) -> _O:
        """Build options from a mapping of names to (possibly string) values.

        Parameters
        ----------
        options : mapping, optional
            Option name -> value. Dashes in names are read as underscores
            (``population-size`` = ``population_size``).
        context : str
            Prefix for error messages, e.g. ``"optimizer 'ga'"`` or a file and table.

        Returns
        -------
        OptimizerOptions
            An instance of ``cls`` with every value coerced to its declared type.

        Raises
        ------
        ValueError
            For an unknown name (with the valid names and a did-you-mean
            suggestion), a value that cannot be coerced, or a failed :meth:`validate`.
        """
        names = cls.field_names()
        hints = typing.get_type_hints(cls)
        if options is None:
            options = {}
        if not isinstance(options, Mapping):
            raise ValueError(
                f"{context}: options must be a table of name = value, got {type(options).__name__}"
            )
        values: dict[str, Any] = {}
        for key, value in options.items():
            if not isinstance(key, str):
                raise ValueError(f"{context}: option names must be strings, got {key!r}")
            name = key.strip().replace("-", "_")
            if name in values:
                raise ValueError(f"{context}: option {name!r} is given twice")
            if name not in names:
                close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                valid = ", ".join(names) if names else "(none)"
                raise ValueError(f"{context}: unknown option {key!r}{hint}; valid options: {valid}")
            values[name] = _coerce(value, hints[name], f"{context}: option {name!r}")
        obj = cls(**values)
        try:
            obj.validate()
        except ValueError as exc:
            raise ValueError(f"{context}: {exc}") from None
        return obj

    def validate(self) -> None:
        """Check value ranges; raise ``ValueError`` naming the option. Default: no checks."""

    def as_dict(self) -> dict[str, Any]:
        """Options as a plain dict (for result files)."""
        return {name: getattr(self, name) for name in self.field_names()}


def check_positive(options: OptimizerOptions, *names: str, allow_none: bool = True) -> None:
    """Raise ``ValueError`` unless each named option is > 0 (or None when allowed)."""
    for name in names:
        value = getattr(options, name)
        if value is None and allow_none:
            continue
        if value is None or not value > 0:
            raise ValueError(f"option {name!r} must be > 0, got {value!r}")


def check_fraction(options: OptimizerOptions, *names: str) -> None:
    """Raise ``ValueError`` unless each named option lies in [0, 1]."""
    for name in names:
        value = getattr(options, name)
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"option {name!r} must lie in [0, 1], got {value!r}")


# -------------------------------------------------------------------------- registry


def _entry_points() -> dict[str, EntryPoint]:
    """Registered plugin entry points by name (first registration of a name wins)."""
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        other = found.get(ep.name)
        if other is None:
            found[ep.name] = ep
        elif other.value != ep.value:
            warnings.warn(
                f"optimizer plugin name {ep.name!r} is registered twice ({other.value!r} and "
                f"{ep.value!r}); using {other.value!r}",
                OptimizerPluginWarning,
                stacklevel=3,
            )
    return found


def _load(ep: EntryPoint) -> Any | None:
    """Load an entry point; on any failure warn and return None."""
    try:
        obj = ep.load()
    except Exception as exc:  # a broken plugin must not break the others
        warnings.warn(
            f"optimizer plugin {ep.name!r} ({ep.value}) failed to load and is skipped: "
            f"{type(exc).__name__}: {exc}",
            OptimizerPluginWarning,
            stacklevel=3,
        )
        return None
    if not callable(obj):
        warnings.warn(
            f"optimizer plugin {ep.name!r} ({ep.value}) is not callable and is skipped",
            OptimizerPluginWarning,
            stacklevel=3,
        )
        return None
    return obj


def _describe(obj: Any) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.strip().splitlines()[0].strip() if doc.strip() else ""


def available_optimizers() -> dict[str, str]:
    """Optimisers that can be loaded now, with a one-line description each.

    Every registered plugin is imported (lazily, at this call). A plugin that fails to
    import gives an :class:`OptimizerPluginWarning` and is left out.

    Returns
    -------
    dict
        Name -> first line of the plugin's docstring, sorted by name.
    """
    out: dict[str, str] = {}
    for name, ep in sorted(_entry_points().items()):
        obj = _load(ep)
        if obj is not None:
            out[name] = _describe(obj)
    return out


def create_optimizer(name: str, options: Mapping[str, Any] | None = None) -> Optimizer:
    """Instantiate the optimiser plugin registered as ``name``.

    Only the requested plugin is imported.

    Parameters
    ----------
    name : str
        Entry-point name in the group ``catsim.optimizers`` (e.g. ``"ga"``).
    options : mapping, optional
        Keyword options passed to the plugin (values may be strings).

    Returns
    -------
    Optimizer
        The plugin instance.

    Raises
    ------
    ValueError
        Unknown name (the message lists the registered ones), a plugin that failed
        to load, or invalid options.
    TypeError
        The plugin produced an object without a ``minimize`` method.
    """
    eps = _entry_points()
    registered = sorted(eps)
    listing = ", ".join(registered) if registered else "(none registered)"
    ep = eps.get(name) if isinstance(name, str) else None
    if ep is None:
        close = difflib.get_close_matches(str(name), registered, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"unknown optimizer {name!r}{hint}; available optimizers: {listing}")
    factory = _load(ep)
    if factory is None:
        raise ValueError(
            f"optimizer {name!r} ({ep.value}) is registered but failed to load "
            f"(see the OptimizerPluginWarning); registered optimizers: {listing}"
        )
    if options is not None and not isinstance(options, Mapping):
        raise ValueError(
            f"optimizer {name!r}: options must be a table of name = value, "
            f"got {type(options).__name__}"
        )
    opts = dict(options or {})
    try:
        obj = factory(**opts)
    except TypeError as exc:
        # Typically a third-party factory without **options given an unknown keyword.
        raise ValueError(f"optimizer {name!r}: invalid options {sorted(opts)}: {exc}") from exc
    if not callable(getattr(obj, "minimize", None)):
        raise TypeError(
            f"optimizer plugin {name!r} ({ep.value}) produced {type(obj).__name__!r}, "
            "which has no minimize(problem) method"
        )
    return obj
