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
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, SupportsIndex

if TYPE_CHECKING:
    from catsim.planning.records import ActuatorSummary
    from catsim.scenario import CatheterSpec

__all__ = [
    "NAMED_PATTERNS",
    "PLANAR",
    "Design",
    "check_patterns",
    "design_directions",
    "scenario_patterns",
    "simplest_design",
]

PLANAR = "planar"
#: The named bending patterns (``catsim.model.catheter.bending_directions``).
NAMED_PATTERNS = ("planar", "alternating", "helical")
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


def _explicit(pattern: str) -> tuple[float, ...] | None:
    """The degrees of a pattern written as a list of numbers ``"0,90,45"``, else None."""
    parts = [p.strip() for p in pattern.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        return None
    return values if all(math.isfinite(v) for v in values) else None


def check_patterns(patterns: Iterable[str], field: str = "bending patterns") -> tuple[str, ...]:
    """Pattern names, checked: named patterns, or explicit degree lists ``"0,90,45"``.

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
        name = raw.strip().lower() if _explicit(raw) is None else raw.replace(" ", "")
        if name not in NAMED_PATTERNS and _explicit(name) is None:
            close = did_you_mean(name, NAMED_PATTERNS)
            hint = f" (did you mean {close!r}?)" if close else ""
            raise ValueError(
                f"{field}: unknown bending pattern {raw!r}{hint}; one of "
                f"{', '.join(NAMED_PATTERNS)} or a list of degrees such as '0,90,45'"
            )
        if name in out:
            raise ValueError(f"{field}: pattern {name!r} is given twice")
        out.append(name)
    if not out:
        raise ValueError(f"{field}: give one bending pattern at least")
    Design(1, out[0])  # the text form must hold it
    return tuple(out)


def scenario_patterns(spec: CatheterSpec) -> tuple[str, ...]:
    """The bending patterns of a scenario's catheter (``bending_patterns``, default
    planar; read with a default so that scenarios without 3D keys load)."""
    return tuple(getattr(spec, "bending_patterns", None) or (PLANAR,))


def design_directions(spec: CatheterSpec, design: Design) -> tuple[float, ...]:
    """The bending directions psi_i (degrees) of ``design`` for a scenario's catheter.

    A named pattern gives :func:`catsim.model.catheter.bending_directions`; an
    explicit list its degrees (its length must be the count). For the planar pattern
    a scenario's own ``bending_directions_deg`` for that count wins, as section
    lengths do.
    """
    n = int(design)
    given = getattr(spec, "bending_directions_deg", None) or {}
    if design.is_planar and n in given:
        return tuple(float(v) for v in given[n])
    explicit = _explicit(design.pattern)
    if explicit is not None:
        if len(explicit) != n:
            raise ValueError(
                f"bending pattern {design.pattern!r} has {len(explicit)} directions, "
                f"the design has {n} actuators"
            )
        return explicit
    if design.is_planar:
        return (0.0,) * n
    from catsim.model import catheter as catheter_module

    directions = getattr(catheter_module, "bending_directions", None)
    if directions is None:  # before the 3D model: no non-planar catheter can be built
        raise ValueError(
            f"bending pattern {design.pattern!r} needs the 3D catheter model, which this "
            "catsim build does not have"
        )
    return tuple(float(v) for v in directions(design.pattern, n))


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
