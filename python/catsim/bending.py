"""Bending-direction patterns of a multi-actuator catheter (method.md section 7).

Actuator i bends its section towards b_i = cos ψ_i e1 + sin ψ_i e2 of the frame at
the section's start. A design is an actuator count with a pattern of directions:

* ``"planar"``: ψ = 0, 0, 0, ... (the 2-D catheter);
* ``"alternating"``: ψ = 0, 90, 0, 90, ... degrees;
* ``"helical"``: ψ = 0, 90, 180, 270, 0, ... degrees;
* ``"custom"``: the explicit list of ``catheter.bending_directions_deg`` for a count.

The one home of the rule: the scenario checker (:mod:`catsim.scenario.spec`) and the
model (:func:`catsim.model.catheter.bending_directions`) both use it. Pure Python, like
:mod:`catsim.units`: it needs neither the compiled core nor the scenario schema.
"""

from __future__ import annotations

from collections.abc import Sequence

from catsim._checks import did_you_mean

__all__ = ["BENDING_PATTERNS", "CUSTOM_PATTERN", "pattern_directions"]

#: Named patterns, in the order tables list them.
BENDING_PATTERNS = ("planar", "alternating", "helical")
#: The pattern name of explicit directions (``catheter.bending_directions_deg``).
CUSTOM_PATTERN = "custom"


def pattern_directions(pattern: str | Sequence[float], n: int) -> tuple[float, ...]:
    """The bending directions ψ_1..ψ_n in degrees of a named pattern.

    Parameters
    ----------
    pattern : str or sequence of float
        One of :data:`BENDING_PATTERNS`, or ``n`` angles in degrees (returned as floats).
    n : int
        Actuator count (>= 1).

    Raises
    ------
    ValueError
        An unknown name (with the closest one), or a list of the wrong length.
    """
    if isinstance(pattern, str):
        if pattern == "planar":
            return (0.0,) * n
        if pattern == "alternating":
            return tuple(90.0 * (i % 2) for i in range(n))
        if pattern == "helical":
            return tuple(90.0 * (i % 4) for i in range(n))
        close = did_you_mean(pattern, BENDING_PATTERNS, cutoff=0.5)
        hint = f"; did you mean {close!r}?" if close else ""
        raise ValueError(
            f"unknown bending pattern {pattern!r}{hint} (allowed: {', '.join(BENDING_PATTERNS)})"
        )
    values = tuple(float(x) for x in pattern)
    if len(values) != n:
        raise ValueError(f"a bending pattern for {n} actuators needs {n} angles, got {len(values)}")
    return values
