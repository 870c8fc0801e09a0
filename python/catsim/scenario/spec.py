"""The records of a scenario (catheter, tracking settings, optimiser, scenario),
the choices of the tracking settings and the nominal-point rule.

These are plain validated values in scenario units (cm, Pa, N·m, degrees); the
file schema that fills them is :mod:`catsim.scenario.fields`.

About 500 lines: the four records, their ``to_dict`` (which
``Scenario.to_dict`` composes) and the nominal-point rule they use belong together.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from catsim._checks import is_integer, number_fault
from catsim.scenario.bending import BENDING_PATTERNS, CUSTOM_PATTERN, pattern_directions
from catsim.units import bending_stiffness

if TYPE_CHECKING:
    from catsim.vessels.tree import Vessel

__all__ = [
    "BASE_MOTIONS",
    "BENDING_PATTERNS",
    "BODY_METRICS",
    "CLEARANCES",
    "DEFAULT_ROLL_STEP_MAX_DEG",
    "MAX_ACTUATORS",
    "MAX_BODY_SAMPLES",
    "MAX_BRANCHES",
    "MAX_LENGTH_CM",
    "MAX_POINTS",
    "MAX_STEPS_PER_BRANCH",
    "MAX_STEP_BEND_RAD",
    "MAX_STIFFNESS_NM2",
    "MAX_TOTAL_STEPS",
    "MAX_VERTICES",
    "MIN_LENGTH_CM",
    "MIN_STIFFNESS_NM2",
    "SAMPLE_SCHEMES",
    "SECTION_SUM_RTOL",
    "BaseMotion",
    "BodyMetric",
    "CatheterSpec",
    "Clearance",
    "FrozenMapping",
    "OptimizerSpec",
    "SampleScheme",
    "Scenario",
    "TrackingSettings",
    "nominal_arc_lengths",
    "nominal_point_count",
]

#: Upper limits that catch typos (an extra zero) before they cost hours of compute.
MAX_ACTUATORS = 64
MAX_BODY_SAMPLES = 100_000
#: Work a scenario may imply: nominal points (steps) on one branch, and on all
#: branches together; branches (2^16, the deepest fractal tree: n_br = 17); vessel
#: vertices (all branches together, resampled or built from pieces).
MAX_STEPS_PER_BRANCH = 100_000
MAX_TOTAL_STEPS = 20_000_000
MAX_BRANCHES = 2**16
MAX_VERTICES = 2_000_000
#: The point count T of ``tracking.n_points`` is the steps of a branch.
MAX_POINTS = MAX_STEPS_PER_BRANCH
#: Lengths and coordinates (cm): from 10 nm to 10 km, so that every length, its
#: square and its sum with a coordinate stay well inside a float's range and
#: resolution. Every segment of a vessel is at least MIN_LENGTH_CM long.
MIN_LENGTH_CM = 1e-6
MAX_LENGTH_CM = 1e6
#: Bending stiffness EI (N·m²): curvatures M / EI stay finite for any moment used.
MIN_STIFFNESS_NM2 = 1e-30
MAX_STIFFNESS_NM2 = 1e30
#: Largest bend of the whole catheter for one step's moment change, M_max · l / EI
#: (rad): 1e6 rad is 160,000 turns, far past any physical motion.
MAX_STEP_BEND_RAD = 1e6
#: Relative tolerance for explicit section lengths summing to the catheter length.
SECTION_SUM_RTOL = 1e-6
#: Default bound on each step's roll (method.md section 7), degrees.
DEFAULT_ROLL_STEP_MAX_DEG = 45.0
#: Tracking keys that ``to_dict`` leaves out at their default (the 3-D additions).
_LEFT_OUT_AT_DEFAULT = {
    "roll": False,
    "roll_step_max_deg": DEFAULT_ROLL_STEP_MAX_DEG,
    "wall_margin_cm": 0.0,
}


class _Choice(str, Enum):
    """A choice that is its string: ``==``, hashing, ``str()``, f-strings, JSON and
    the C++ binding all see the plain value (``"rail"``)."""

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)

    @classmethod
    def values(cls) -> tuple[str, ...]:
        """The allowed strings, in declaration order."""
        return tuple(str(m.value) for m in cls)


class SampleScheme(_Choice):
    """Where the body samples sit (method.md section 3)."""

    GRID = "grid"  #: midpoints (j - 1/2) l / S
    MC = "mc"  #: uniform random in (0, l]


class BodyMetric(_Choice):
    """Which body distance the d_body constraint bounds."""

    MAX = "max"
    MEAN = "mean"


class Clearance(_Choice):
    """What the body constraint bounds (method.md sections 3 and 8)."""

    LUMEN = "lumen"  #: every body sample inside the lumen: b_j <= rho(s*_j) - r - m
    FIXED = "fixed"  #: d_body <= body_threshold_cm


class BaseMotion(_Choice):
    """How the catheter base advances between steps."""

    RAIL = "rail"  #: along the vessel centerline (tangent heading)
    STRAIGHT = "straight"  #: along the access direction


SAMPLE_SCHEMES = SampleScheme.values()
BODY_METRICS = BodyMetric.values()
BASE_MOTIONS = BaseMotion.values()
CLEARANCES = Clearance.values()


class FrozenMapping(Mapping[Any, Any]):
    """A read-only mapping that, unlike ``types.MappingProxyType``, pickles:
    scenarios travel to worker processes."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[Any, Any] | None = None) -> None:
        self._data = dict(data or {})

    def __getitem__(self, key: Any) -> Any:
        return self._data[key]

    def __iter__(self) -> Any:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"FrozenMapping({self._data!r})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (FrozenMapping, (self._data,))


def _frozen_sections(sections: Mapping[int, Sequence[float]]) -> Mapping[int, tuple[float, ...]]:
    return FrozenMapping({int(n): tuple(float(x) for x in v) for n, v in sorted(sections.items())})


@dataclass(frozen=True)
class CatheterSpec:
    """The catheter of a scenario, in scenario units.

    Attributes
    ----------
    length_cm : float
        Total length l (cm).
    radius_cm : float
        Radius r (cm).
    youngs_modulus_pa : float
        Young's modulus E (Pa).
    actuator_counts : tuple of int
        Actuator counts to consider, increasing, e.g. ``(1, 2, 3, 4)``.
    section_lengths_cm : Mapping[int, tuple of float]
        Explicit section lengths (cm) for some counts; other counts get equal sections.
    bending_directions_deg : Mapping[int, tuple of float] or None
        Explicit bending directions ψ (degrees, one per section) for some counts:
        for such a count they are its only design, pattern ``"custom"`` (as explicit
        section lengths replace equal ones). None: no count has explicit directions.
    bending_patterns : tuple of str
        Named patterns (:data:`~catsim.scenario.bending.BENDING_PATTERNS`) tried for
        every other count; default ``("planar",)``, today's 2-D designs.

    A design is ``(count, pattern)``; :meth:`designs` lists them.
    """

    length_cm: float
    radius_cm: float
    youngs_modulus_pa: float
    actuator_counts: tuple[int, ...] = (1, 2, 3, 4)
    section_lengths_cm: Mapping[int, tuple[float, ...]] = field(
        default_factory=lambda: FrozenMapping({})
    )
    bending_directions_deg: Mapping[int, tuple[float, ...]] | None = None
    bending_patterns: tuple[str, ...] = ("planar",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "actuator_counts", tuple(int(n) for n in self.actuator_counts))
        object.__setattr__(self, "section_lengths_cm", _frozen_sections(self.section_lengths_cm))
        patterns = tuple(self.bending_patterns)
        if not patterns or len(set(patterns)) != len(patterns):
            raise ValueError(f"bending_patterns must be distinct names, got {patterns!r}")
        for name in patterns:
            if name not in BENDING_PATTERNS:
                pattern_directions(name, 1)  # raises, naming the closest pattern
        object.__setattr__(self, "bending_patterns", patterns)
        if self.bending_directions_deg is not None:
            given = _frozen_sections(self.bending_directions_deg)
            for n, psi in given.items():
                if len(psi) != n or not all(math.isfinite(x) for x in psi):
                    raise ValueError(
                        f"bending_directions_deg[{n}] must be {n} finite angles, got {psi!r}"
                    )
            object.__setattr__(self, "bending_directions_deg", given or None)

    def designs(self) -> tuple[tuple[int, str], ...]:
        """The designs ``(count, pattern)``, by count, patterns in their given order."""
        out: list[tuple[int, str]] = []
        for n in self.actuator_counts:
            if self.bending_directions_deg is not None and n in self.bending_directions_deg:
                out.append((n, CUSTOM_PATTERN))
            else:
                out.extend((n, p) for p in self.bending_patterns)
        return tuple(out)

    def directions_for(self, n: int, pattern: str = "planar") -> tuple[float, ...]:
        """Bending directions ψ (degrees) of the design ``(n, pattern)``.

        Raises
        ------
        ValueError
            ``"custom"`` for a count without explicit directions, or an unknown name.
        """
        if pattern == CUSTOM_PATTERN:
            given = (self.bending_directions_deg or {}).get(int(n))
            if given is None:
                raise ValueError(
                    f"catheter.bending_directions_deg gives no directions for {n} actuators"
                )
            return given
        return pattern_directions(pattern, int(n))

    @property
    def is_planar(self) -> bool:
        """Whether every design bends in one plane (all ψ = 0)."""
        return all(not any(self.directions_for(n, p)) for n, p in self.designs())

    @property
    def bending_stiffness_nm2(self) -> float:
        """EI in N·m² (solid round cross-section)."""
        return bending_stiffness(self.radius_cm, self.youngs_modulus_pa)

    def sections_for(self, n: int) -> tuple[float, ...]:
        """Section lengths (cm) of a catheter with ``n`` actuators.

        The explicit lengths of ``section_lengths_cm[n]`` when given, else ``n``
        equal sections ``l / n``.

        Raises
        ------
        ValueError
            If ``n`` is not a positive integer.
        """
        if not is_integer(n) or n < 1:
            raise ValueError(f"actuator count must be a positive integer, got {n!r}")
        given = self.section_lengths_cm.get(int(n))
        if given is not None:
            return given
        return (self.length_cm / int(n),) * int(n)

    def to_dict(self) -> dict[str, Any]:
        """The ``[catheter]`` table of a scenario file (JSON-ready)."""
        counts = list(self.actuator_counts)
        out: dict[str, Any] = {
            "length_cm": self.length_cm,
            "radius_cm": self.radius_cm,
            "youngs_modulus_pa": self.youngs_modulus_pa,
        }
        if counts == list(range(counts[0], counts[-1] + 1)):
            out["actuator_count_min"], out["actuator_count_max"] = counts[0], counts[-1]
        else:
            out["actuator_counts"] = counts
        if self.section_lengths_cm:
            out["section_lengths_cm"] = {
                str(n): list(v) for n, v in self.section_lengths_cm.items()
            }
        if self.bending_directions_deg:
            out["bending_directions_deg"] = {
                str(n): list(v) for n, v in self.bending_directions_deg.items()
            }
        if self.bending_patterns != ("planar",):  # the default stays out: 2-D output unchanged
            out["bending_patterns"] = list(self.bending_patterns)
        return out


def nominal_point_count(
    length_cm: float, *, spacing_cm: float | None = None, n_points: int | None = None
) -> float:
    """How many nominal points :func:`nominal_arc_lengths` gives, without making them.

    A float, so that an absurd count (``inf`` for a spacing of 1e-300 cm) can be
    compared with a limit before anything is allocated. Same arguments and errors
    as :func:`nominal_arc_lengths`.
    """
    if number_fault(length_cm, "positive") is not None:
        raise ValueError(f"length_cm must be a positive number, got {length_cm!r}")
    if (spacing_cm is None) == (n_points is None):
        raise ValueError("give exactly one of spacing_cm and n_points")
    if n_points is not None:
        if not is_integer(n_points) or n_points < 1:
            raise ValueError(f"n_points must be an integer >= 1, got {n_points!r}")
        return float(n_points)
    if number_fault(spacing_cm, "positive") is not None:
        raise ValueError(f"spacing_cm must be a positive number, got {spacing_cm!r}")
    assert spacing_cm is not None
    tol = 1e-9 * spacing_cm
    ratio = (length_cm + tol) / spacing_cm
    if not ratio <= 2.0 * MAX_STEPS_PER_BRANCH:  # inf included
        return ratio
    n_full = math.floor(ratio)
    # The end point is added unless the last full step already reaches it.
    return float(n_full + (0 if n_full and abs(spacing_cm * n_full - length_cm) <= tol else 1))


def nominal_arc_lengths(
    length_cm: float, *, spacing_cm: float | None = None, n_points: int | None = None
) -> NDArray[np.float64]:
    """Arc lengths of the nominal tracking points on a centerline (method.md, section 3).

    Parameters
    ----------
    length_cm : float
        Centerline length in cm.
    spacing_cm : float, optional
        Uniform spacing Δs: points at Δs, 2Δs, ... and the end (the last gap may be
        shorter). A remainder below 1e-9 Δs counts as none, so that a length that
        is a multiple of Δs up to rounding gets no sliver of a step.
    n_points : int, optional
        Point count T: the k-th point sits at k·L/T, the last at the end.

    Exactly one of ``spacing_cm`` and ``n_points`` must be given.

    Returns
    -------
    ndarray of shape (T,)
        Increasing arc lengths in cm, the last equal to ``length_cm``.
    """
    count = nominal_point_count(length_cm, spacing_cm=spacing_cm, n_points=n_points)
    if count > MAX_STEPS_PER_BRANCH:
        what = f"spacing_cm = {spacing_cm!r}" if n_points is None else f"n_points = {n_points!r}"
        raise ValueError(
            f"{what} gives {count:.6g} nominal points on a {length_cm:.6g} cm centerline, "
            f"more than the limit of {MAX_STEPS_PER_BRANCH} steps per branch"
        )
    if n_points is not None:
        return length_cm * np.arange(1, int(n_points) + 1) / int(n_points)
    assert spacing_cm is not None
    tol = 1e-9 * spacing_cm
    n_full = math.floor((length_cm + tol) / spacing_cm)
    s = spacing_cm * np.arange(1, n_full + 1, dtype=np.float64)
    if s.size and abs(s[-1] - length_cm) <= tol:
        s[-1] = length_cm
    else:
        s = np.append(s, length_cm)
    return s


@dataclass(frozen=True)
class TrackingSettings:
    """How each step is posed (method.md sections 2-3), in scenario units.

    Attributes
    ----------
    tip_threshold_cm, body_threshold_cm : float
        d_tip and d_body thresholds (cm).
    moment_step_max_Nm : float
        M_max (N·m), the bound on each step's change of a moment.
    moment_limit_Nm : float or None
        Optional absolute limit on |M_i| (N·m); None = off, as in the paper.
    strain_max : float or None
        Optional limit on the surface strain r |M_i| / (E I) after each action, a
        fraction (method.md section 9); None = off.
    spacing_cm, n_points : float or None, int or None
        Nominal point spacing Δs (cm) or count T; exactly one is set.
    body_samples : int
        S, body samples per step.
    gamma : float
        Weight of d_body_mean in the objective.
    sample_scheme : SampleScheme
        ``"grid"`` or ``"mc"`` (a plain string is accepted and converted).
    body_metric : BodyMetric
        ``"max"`` or ``"mean"``: which body distance is constrained.
    base_motion : BaseMotion
        ``"rail"`` or ``"straight"``.
    roll : bool
        Whether each step may roll the catheter about its axis at the base (the
        action gains Δα; method.md section 7). Default False.
    roll_step_max_deg : float
        Bound on each step's |Δα| in degrees, in (0, 180]; default 45.
    clearance : Clearance or None
        ``"lumen"``: the body constraint is the lumen clearance of method.md section
        8, b_j <= rho(s*_j) - r - m for every body sample (the vessel must carry
        radii; only with ``body_metric = "max"``); ``"fixed"``: d_body <=
        body_threshold_cm (section 3). None (the default): ``"lumen"`` where the
        vessel has radii and the body metric is ``"max"``, else ``"fixed"``
        (:meth:`uses_lumen`).
    wall_margin_cm : float
        The safety margin m of the lumen clearance (cm, >= 0; default 0).
    """

    tip_threshold_cm: float
    body_threshold_cm: float
    moment_step_max_Nm: float  # N·m, spelled as in the file key
    moment_limit_Nm: float | None = None
    strain_max: float | None = None
    spacing_cm: float | None = None
    n_points: int | None = None
    body_samples: int = 100
    gamma: float = 1.0
    sample_scheme: SampleScheme = SampleScheme.GRID
    body_metric: BodyMetric = BodyMetric.MAX
    base_motion: BaseMotion = BaseMotion.RAIL
    roll: bool = False
    roll_step_max_deg: float = DEFAULT_ROLL_STEP_MAX_DEG
    clearance: Clearance | None = None
    wall_margin_cm: float = 0.0

    def uses_lumen(self, has_radii: bool) -> bool:
        """Whether the body constraint is the lumen clearance on a vessel that has
        (``has_radii``) or has not lumen radii (method.md section 8)."""
        if self.clearance is None:  # the mean body distance asks for a fixed threshold
            return bool(has_radii) and self.body_metric is BodyMetric.MAX
        return self.clearance is Clearance.LUMEN

    def __post_init__(self) -> None:
        if not isinstance(self.roll, (bool, np.bool_)):
            raise ValueError(f"TrackingSettings: roll must be True or False, got {self.roll!r}")
        object.__setattr__(self, "roll", bool(self.roll))
        step = self.roll_step_max_deg
        if number_fault(step, "positive") is not None or not step <= 180.0:
            raise ValueError(
                f"TrackingSettings: roll_step_max_deg must be > 0 and <= 180 degrees, got {step!r}"
            )
        if (self.spacing_cm is None) == (self.n_points is None):
            raise ValueError("TrackingSettings: give exactly one of spacing_cm and n_points")
        margin = self.wall_margin_cm
        if number_fault(margin, "nonnegative") is not None:
            raise ValueError(
                f"TrackingSettings: wall_margin_cm must be a number >= 0 (cm), got {margin!r}"
            )
        object.__setattr__(self, "wall_margin_cm", float(margin))
        if self.clearance is not None:
            try:
                object.__setattr__(self, "clearance", Clearance(self.clearance))
            except ValueError:
                raise ValueError(
                    f"TrackingSettings: clearance must be one of {Clearance.values()} or None, "
                    f"got {self.clearance!r}"
                ) from None
        # The one place the choices are validated (files check them earlier only
        # to word a friendlier message).
        for name, choice in (
            ("sample_scheme", SampleScheme),
            ("body_metric", BodyMetric),
            ("base_motion", BaseMotion),
        ):
            value = getattr(self, name)
            try:
                object.__setattr__(self, name, choice(value))
            except ValueError:
                raise ValueError(
                    f"TrackingSettings: {name} must be one of {choice.values()}, got {value!r}"
                ) from None

    @staticmethod
    def file_keys() -> tuple[str, ...]:
        """The ``[tracking]`` keys of a scenario file: the attribute names."""
        return tuple(f.name for f in fields(TrackingSettings))

    @classmethod
    def from_file_values(cls, values: Mapping[str, Any]) -> TrackingSettings:
        """Build from ``[tracking]`` values by file key (absent = default)."""
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """The ``[tracking]`` table of a scenario file (JSON-ready; unset values left out)."""
        out: dict[str, Any] = {}
        for key in self.file_keys():
            value = getattr(self, key)
            if value is None:  # TOML has no null
                continue
            if key in _LEFT_OUT_AT_DEFAULT and value == _LEFT_OUT_AT_DEFAULT[key]:
                continue  # 2-D scenarios keep today's record
            out[key] = value.value if isinstance(value, Enum) else value
        return out

    def nominal_arc_lengths(self, length_cm: float) -> NDArray[np.float64]:
        """Arc lengths (cm) of the nominal points on a centerline of length ``length_cm``."""
        return nominal_arc_lengths(length_cm, spacing_cm=self.spacing_cm, n_points=self.n_points)


@dataclass(frozen=True)
class OptimizerSpec:
    """The default optimiser of a scenario.

    Attributes
    ----------
    name : str
        Plugin name (checked against the installed plugins later, not here).
    options : Mapping[str, Any]
        Free-form options passed to the plugin.
    """

    name: str = "slsqp"
    options: Mapping[str, Any] = field(default_factory=lambda: FrozenMapping({}))

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", FrozenMapping(copy.deepcopy(dict(self.options))))

    def to_dict(self) -> dict[str, Any]:
        """The ``[optimizer]`` table of a scenario file."""
        return {"name": self.name, "options": copy.deepcopy(dict(self.options))}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name : str
        File stem (or the name given to :func:`catsim.scenario.scenario_from_dict`).
    source : Path or None
        The scenario file.
    description : str
        Free text from the file.
    catheter : CatheterSpec
    vessel : Vessel
    tracking : TrackingSettings
    optimizer : OptimizerSpec
    seed : int
        Run seed (>= 0).
    vessel_spec : Mapping or None
        The ``[vessel]`` table as validated, JSON-ready: tree parameters and pieces
        as written (defaults filled in); a centerline file as inline ``points_cm``
        (after projection, clean-up and resampling) plus a ``source_file`` record.
    """

    name: str
    source: Path | None
    description: str
    catheter: CatheterSpec
    vessel: Vessel
    tracking: TrackingSettings
    optimizer: OptimizerSpec
    seed: int = 0
    vessel_spec: Mapping[str, Any] | None = None

    @property
    def has_radii(self) -> bool:
        """Whether every branch of the vessel carries a lumen radius per vertex."""
        return all(b.radius_cm is not None for b in self.vessel.branches)

    @property
    def uses_lumen(self) -> bool:
        """Whether the body constraint is the lumen clearance (method.md section 8)."""
        return self.tracking.uses_lumen(self.has_radii)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as loaded, JSON-serialisable (no numpy), for results.json.

        Apart from ``name`` and ``source`` the dict follows the scenario file schema,
        so :func:`catsim.scenario.scenario_from_dict` rebuilds an equal scenario.
        """
        if self.vessel_spec is not None:
            vessel = copy.deepcopy(dict(self.vessel_spec))
        elif len(self.vessel.branches) == 1:
            branch = self.vessel.branches[0]
            vessel = {"name": self.vessel.name, "points_cm": branch.points.tolist()}
            if branch.radius_cm is not None:
                vessel["radius_cm"] = branch.radius_cm.tolist()
        else:  # a hand-built tree: record its geometry (not loadable as a scenario)
            vessel = {
                "name": self.vessel.name,
                "branches_cm": {b.id: b.points.tolist() for b in self.vessel.branches},
            }
        return {
            "name": self.name,
            "source": None if self.source is None else str(self.source),
            "description": self.description,
            "seed": self.seed,
            "catheter": self.catheter.to_dict(),
            "vessel": vessel,
            "tracking": self.tracking.to_dict(),
            "optimizer": self.optimizer.to_dict(),
        }
