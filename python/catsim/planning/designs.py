"""Catheter designs: an actuator count and a bending pattern (method.md section 7).

A design is what actuator selection compares. With bending directions (method.md
section 7) a design is no longer a count alone: ``(3, "helical")`` bends its three
sections towards 0°, 90° and 180° of the section frame. :class:`Design` is that
pair. It *is* the actuator count (an ``int`` subclass) and, for the planar pattern,
equal to and hashed as the plain count: ``tracks[2]`` finds the planar design with
2 actuators, so that every table keyed by actuator count before 3D existed is a
table keyed by designs whose pattern is planar, and files of planar runs read and
write exactly as before. A design with another pattern is a different key:
``Design(2, "helical") != 2``. Its text form is ``"2"`` for a planar design and
``"2/helical"`` otherwise (results.json keys, the store's unit keys).

The selected design is the simplest that tracks every branch: fewest actuators, and
among equal counts the pattern with the lowest mean discrepancy
(:func:`simplest_design`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, SupportsIndex

from catsim.bending import BENDING_PATTERNS, CUSTOM_PATTERN, pattern_directions

if TYPE_CHECKING:
    from catsim.model.catheter import Catheter
    from catsim.planning.records import ActuatorSummary
    from catsim.scenario import CatheterSpec

__all__ = [
    "CUSTOM",
    "NAMED_PATTERNS",
    "PLANAR",
    "Design",
    "check_buildable",
    "check_patterns",
    "design_catheter",
    "design_directions",
    "named_directions",
    "needs_3d_model",
    "run_designs",
    "scenario_patterns",
    "simplest_design",
]

PLANAR = "planar"
#: The pattern of a scenario's explicit ``catheter.bending_directions_deg`` for a count.
CUSTOM = CUSTOM_PATTERN
#: The named bending patterns (:data:`catsim.bending.BENDING_PATTERNS`).
NAMED_PATTERNS = BENDING_PATTERNS
_SEP = "/"


class Design(int):
    """An actuator count with a bending pattern; the count itself when planar.

    Parameters
    ----------
    n : int
        Number of actuators.
    pattern : str
        Bending pattern name (default ``"planar"``).

    Examples
    --------
    >>> Design(3) == 3, Design(3, "helical") == 3
    (True, False)
    >>> str(Design(3, "helical")), Design.parse("3/helical").pattern
    ('3/helical', 'helical')
    """

    _pattern: str

    def __new__(cls, n: SupportsIndex, pattern: str = PLANAR) -> Design:
        if isinstance(n, Design) and pattern == PLANAR:
            pattern = n.pattern
        self = super().__new__(cls, int(n))
        if not isinstance(pattern, str) or not pattern or _SEP in pattern or ":" in pattern:
            raise ValueError(
                f"a bending pattern must be a non-empty name without '{_SEP}' or ':', "
                f"got {pattern!r}"
            )
        self._pattern = pattern
        return self

    @property
    def n(self) -> int:
        """The number of actuators (a plain int)."""
        return int(self)

    @property
    def pattern(self) -> str:
        return self._pattern

    @property
    def is_planar(self) -> bool:
        return self._pattern == PLANAR

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Design):
            return int(self) == int(other) and self._pattern == other._pattern
        if isinstance(other, int):
            return self.is_planar and int(self) == int(other)
        return NotImplemented

    def __ne__(self, other: object) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    def __hash__(self) -> int:
        return hash(int(self)) if self.is_planar else hash((int(self), self._pattern))

    def __str__(self) -> str:
        return str(int(self)) if self.is_planar else f"{int(self)}{_SEP}{self._pattern}"

    def __format__(self, spec: str) -> str:
        return str(self) if not spec else format(int(self), spec)

    def __repr__(self) -> str:
        return f"Design({int(self)}, {self._pattern!r})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (Design, (int(self), self._pattern))

    @property
    def label(self) -> str:
        """For people: ``"3 actuators"``, ``"3 actuators, helical"``."""
        n = int(self)
        text = f"{n} actuator{'s' if n != 1 else ''}"
        return text if self.is_planar else f"{text}, {self._pattern}"

    @property
    def file_id(self) -> str:
        """For file names: ``"3"``, ``"3-helical"``."""
        return str(int(self)) if self.is_planar else f"{int(self)}-{self._pattern}"

    @classmethod
    def parse(cls, text: str) -> Design:
        """The design written as ``"3"`` or ``"3/helical"`` (ValueError otherwise)."""
        count, sep, pattern = str(text).partition(_SEP)
        bad = ValueError(f"expected a design '3' or '3/helical', got {text!r}")
        if not count.isdigit() or str(int(count)) != count or (sep and not pattern):
            raise bad
        try:
            return cls(int(count), pattern if sep else PLANAR)
        except ValueError:
            raise bad from None


def named_directions(pattern: str, n: int) -> tuple[float, ...]:
    """The directions psi_1..psi_n (degrees) of a named pattern (the one rule,
    :func:`catsim.bending.pattern_directions`)."""
    if pattern not in NAMED_PATTERNS:
        raise ValueError(
            f"{pattern!r} is not a named bending pattern ({', '.join(NAMED_PATTERNS)})"
        )
    return pattern_directions(pattern, n)


def check_patterns(patterns: Iterable[str], field: str = "bending patterns") -> tuple[str, ...]:
    """Pattern names, checked: :data:`NAMED_PATTERNS` or ``"custom"`` (the explicit
    ``catheter.bending_directions_deg`` of a scenario).

    Raises
    ------
    ValueError
        An unknown name (with a suggestion), an empty list or a repeated pattern.
    """
    from catsim._checks import did_you_mean

    if isinstance(patterns, str):
        patterns = [patterns]
    out: list[str] = []
    for i, raw in enumerate(patterns):
        if not isinstance(raw, str):
            raise TypeError(f"{field}[{i}]: a pattern is a name, got {raw!r}")
        name = raw.strip().lower()
        if name not in (*NAMED_PATTERNS, CUSTOM):
            close = did_you_mean(name, NAMED_PATTERNS)
            hint = f" (did you mean {close!r}?)" if close else ""
            raise ValueError(
                f"{field}: unknown bending pattern {raw!r}{hint}; one of "
                f"{', '.join(NAMED_PATTERNS)}"
            )
        if name in out:
            raise ValueError(f"{field}: pattern {name!r} is given twice")
        out.append(name)
    if not out:
        raise ValueError(f"{field}: give one bending pattern at least")
    return tuple(out)


def scenario_patterns(spec: CatheterSpec) -> tuple[str, ...]:
    """The bending patterns of a scenario's catheter (``bending_patterns``, default
    planar; read with a default so that scenarios without 3D keys load)."""
    return tuple(getattr(spec, "bending_patterns", None) or (PLANAR,))


def _given(spec: CatheterSpec) -> Mapping[int, tuple[float, ...]]:
    return getattr(spec, "bending_directions_deg", None) or {}


def run_designs(
    spec: CatheterSpec, counts: Sequence[int], patterns: Sequence[str]
) -> tuple[Design, ...]:
    """The designs of a run: each count with each pattern, except a count for which the
    scenario gives explicit ``bending_directions_deg``, whose only design is
    ``(n, "custom")`` (as explicit section lengths replace equal ones)."""
    given = _given(spec)
    out: list[Design] = []
    for n in counts:
        if int(n) in given:
            out.append(Design(int(n), CUSTOM))
        else:
            out.extend(Design(int(n), p) for p in patterns if p != CUSTOM)
    if not out:
        raise ValueError(
            "pattern 'custom' needs catheter.bending_directions_deg for the counts of the run"
        )
    return tuple(out)


def design_directions(spec: CatheterSpec, design: Design) -> tuple[float, ...]:
    """The bending directions psi_i (degrees) of ``design`` for a scenario's catheter:
    a named pattern's, or the scenario's explicit list for ``"custom"``."""
    n = int(design)
    if design.pattern == CUSTOM:
        given = _given(spec).get(n)
        if given is None:
            raise ValueError(
                f"catheter.bending_directions_deg gives no directions for {n} actuators"
            )
        return tuple(float(v) for v in given)
    return named_directions(design.pattern, n)


def needs_3d_model(directions: Sequence[float]) -> bool:
    """Whether a catheter with these bending directions is not the planar one."""
    return any(float(v) != 0.0 for v in directions)


def check_buildable(spec: CatheterSpec, designs: Iterable[Design]) -> None:
    """Every design can be built by this catsim: a non-planar one needs the 3D model.

    Raises
    ------
    ValueError
        Naming the first design that cannot be built, never a planar stand-in.
    """
    from catsim.model import catheter as catheter_module

    for d in designs:
        directions = design_directions(spec, d)
        if needs_3d_model(directions) and not hasattr(catheter_module, "bending_directions"):
            raise ValueError(
                f"design {d} (bending pattern {d.pattern!r}, directions {list(directions)} deg) "
                "needs the 3D catheter model, which this catsim build does not have"
            )


def design_catheter(spec: CatheterSpec, design: int) -> Catheter:
    """The catheter of ``design`` (an actuator count, or a
    :class:`~catsim.planning.designs.Design` with its bending pattern) for a
    scenario's catheter ``spec``.

    A planar design without directions of its own is ``Catheter.from_spec``, as
    before 3D; any other builds the catheter with its bending directions.
    """
    design = Design(design)
    directions = design_directions(spec, design)
    if not needs_3d_model(directions):
        from catsim.model.catheter import Catheter

        return Catheter.from_spec(spec, int(design))
    check_buildable(spec, [design])
    from catsim.model.catheter import Catheter

    return Catheter(  # type: ignore[call-arg]
        spec.length_cm,
        spec.radius_cm,
        spec.youngs_modulus_pa,
        section_lengths=spec.sections_for(int(design)),
        bending_directions_deg=directions,
    )


def simplest_design(rows: Sequence[ActuatorSummary]) -> Design | None:
    """The simplest design whose row passed every branch: fewest actuators, and among
    equal counts the lowest mean discrepancy (ties: the earlier row). None if none did."""
    passed = [
        (r.n, _disc(r.mean_discrepancy_cm), i, r)
        for i, r in enumerate(rows)
        if r.branches_total > 0 and r.branches_passed == r.branches_total
    ]
    if not passed:
        return None
    best = min(passed, key=lambda item: item[:3])[3]
    return Design(best.n, best.pattern)


def _disc(value: float) -> float:
    return value if math.isfinite(value) else math.inf
