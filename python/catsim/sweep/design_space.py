"""The search space of ``catsim design``: what varies, and how a CMA-ES vector maps to it.

A design for ``N`` actuators is written as one real vector ``x`` (CMA-ES's genotype),
in blocks, in this order:

``section_lengths`` (``N - 1`` coordinates)
    Softmax logits with the last one fixed at 0: ``w = softmax(x_1..x_{N-1}, 0)`` and
    ``l_i = m + (L - N m) w_i``. Every vector is a valid design: the lengths sum to
    the catheter length ``L`` (up to rounding) and each is above the minimum ``m``,
    with no bounds and no penalty; ``x = 0`` is equal sections; there is no flat
    direction (a sum-normalised positive vector would have ``N`` coordinates for
    ``N - 1`` degrees of freedom, one of which CMA-ES would wander along, and
    simplex bounds CMA-ES cannot keep). One unit of a logit is ``e`` times the
    share of one section against the last.
``bending_directions`` (``N`` coordinates)
    ``psi_i = 90 x_i`` degrees, wrapped into [-180, 180): periodic, unbounded.
``radius`` and ``modulus`` (one coordinate each)
    ``u`` in [0, 1] (bounds CMA-ES keeps): the radius linear from its low to its
    high bound, the modulus geometric (it spans orders of magnitude).

Pure Python and NumPy: no compiled core.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from catsim.errors import CatsimError

__all__ = ["VARY_NAMES", "DesignError", "DesignSpace", "parse_bounds", "parse_vary"]

#: What ``--vary`` may name, in the order of the vector's blocks.
VARY_NAMES = ("section_lengths", "bending_directions", "radius", "modulus")
#: Bounded parameters -> the catheter key they set and their unit.
BOUNDED = {"radius": ("radius_cm", "cm"), "modulus": ("youngs_modulus_pa", "Pa")}
#: Default bounds of a bounded parameter, relative to the base design's value.
DEFAULT_SPREAD = 0.25
#: Default minimum section length, as a fraction of the equal section L / N.
DEFAULT_MIN_SECTION = 0.1
_DIRECTION_UNIT_DEG = 90.0


class DesignError(CatsimError):
    """Bad settings of a design optimisation: names the flag or field, the value, why."""


def parse_vary(text: str, field: str = "--vary") -> tuple[str, ...]:
    """The names of ``--vary a,b`` in vector order (each once, each known)."""
    from catsim._checks import did_you_mean

    names = [t.strip() for t in text.split(",")]
    for name in names:
        if name not in VARY_NAMES:
            close = did_you_mean(name, VARY_NAMES) if name else None
            hint = f"did you mean {close!r}? " if close else ""
            raise DesignError(
                f"unknown parameter {name!r}; {hint}allowed: {', '.join(VARY_NAMES)}",
                field=field,
                value=text,
            )
    if len(set(names)) != len(names):
        raise DesignError("names a parameter twice", field=field, value=text)
    return tuple(n for n in VARY_NAMES if n in names)


def parse_bounds(text: str, field: str = "--bounds") -> dict[str, tuple[float, float]]:
    """``radius=0.3:0.5,modulus=5e7:2e8`` -> {name: (low, high)}, low < high, both > 0."""
    out: dict[str, tuple[float, float]] = {}
    for item in (t.strip() for t in text.split(",")):
        name, eq, span = item.partition("=")
        name = name.strip()
        if name not in BOUNDED:
            raise DesignError(
                f"bounds are for {' and '.join(BOUNDED)} (as radius=0.3:0.5, "
                "modulus=5e7:2e8: cm and Pa)",
                field=field,
                value=item,
            )
        low_text, colon, high_text = span.partition(":")
        try:
            low, high = float(low_text), float(high_text)
        except ValueError:
            low = high = math.nan
        if not eq or not colon or not (math.isfinite(low) and math.isfinite(high)):
            raise DesignError(
                f"write {name}=LOW:HIGH with two finite numbers", field=field, value=item
            )
        if not 0 < low < high:
            reason = "inverted (LOW must be below HIGH)" if low >= high else "must be positive"
            raise DesignError(f"bounds {reason}", field=field, value=item)
        if name in out:
            raise DesignError(f"bounds {name} twice", field=field, value=text)
        out[name] = (low, high)
    return out


@dataclass(frozen=True)
class DesignSpace:
    """The continuous design parameters for ``count`` actuators (see the module docstring).

    Attributes
    ----------
    count : int
        Actuator count N.
    vary : tuple of str
        The varied parameters, in :data:`VARY_NAMES` order.
    length_cm : float
        Catheter length L, kept by every design.
    min_section_cm : float
        Minimum section length m (``N m < L``).
    bounds : Mapping[str, (float, float)]
        Bounds of the varied bounded parameters (``radius`` cm, ``modulus`` Pa).
    """

    count: int
    vary: tuple[str, ...]
    length_cm: float
    min_section_cm: float
    bounds: Mapping[str, tuple[float, float]]

    @classmethod
    def build(
        cls,
        count: int,
        vary: Sequence[str],
        base: Mapping[str, Any],
        bounds: Mapping[str, tuple[float, float]] | None = None,
        min_section_cm: float | None = None,
    ) -> DesignSpace:
        """Check the settings against the base catheter (``length_cm``, ``radius_cm``,
        ``youngs_modulus_pa``) and fill the defaults.

        Raises
        ------
        DesignError
            Sections with nothing to vary (one actuator), a minimum section that leaves
            no room, bounds for a parameter not varied.
        """
        bounds = dict(bounds or {})
        length = float(base["length_cm"])
        if "section_lengths" in vary and count < 2:
            raise DesignError(
                "one actuator has one section, the whole catheter: nothing to vary",
                field="--vary",
                value="section_lengths",
            )
        m = DEFAULT_MIN_SECTION * length / count if min_section_cm is None else min_section_cm
        if not (math.isfinite(m) and 0 < m and count * m < length):
            raise DesignError(
                f"{count} sections of at least {m:g} cm do not fit the catheter length "
                f"{length:g} cm; give a positive minimum below {length / count:g} cm",
                field="--min-section",
                value=m,
            )
        for name in bounds:
            if name not in vary:
                raise DesignError(
                    f"bounds {name}, but --vary does not name it (only varied parameters "
                    "have bounds)",
                    field="--bounds",
                    value=name,
                )
        for name in BOUNDED:
            if name in vary and name not in bounds:
                v = float(base[BOUNDED[name][0]])
                bounds[name] = (v * (1 - DEFAULT_SPREAD), v * (1 + DEFAULT_SPREAD))
        return cls(int(count), tuple(vary), length, float(m), bounds)

    # ------------------------------------------------------------------ vector layout

    @property
    def blocks(self) -> list[tuple[str, int]]:
        """(name, coordinates) of each varied parameter, in vector order."""
        size = {"section_lengths": self.count - 1, "bending_directions": self.count}
        return [(n, size.get(n, 1)) for n in self.vary]

    @property
    def dimension(self) -> int:
        return sum(k for _, k in self.blocks)

    def cma_bounds(self) -> tuple[list[float], list[float]]:
        """Lower and upper bounds per coordinate (infinite for unbounded ones)."""
        low: list[float] = []
        high: list[float] = []
        for name, k in self.blocks:
            bounded = name in BOUNDED
            low += [0.0 if bounded else -math.inf] * k
            high += [1.0 if bounded else math.inf] * k
        return low, high

    def cma_stds(self) -> list[float]:
        """Relative step sizes per coordinate (bounded ones, on [0, 1], move half as far)."""
        return [0.5 if name in BOUNDED else 1.0 for name, k in self.blocks for _ in range(k)]

    # ------------------------------------------------------------------ maps

    def decode(self, x: Sequence[float]) -> dict[str, Any]:
        """The catheter keys (a design's values) of vector ``x``."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.dimension,):
            raise ValueError(f"a design vector has {self.dimension} coordinates, got {x.shape}")
        out: dict[str, Any] = {}
        at = 0
        n = str(self.count)
        for name, k in self.blocks:
            part = x[at : at + k]
            at += k
            if name == "section_lengths":
                z = np.append(part, 0.0)
                w = np.exp(z - z.max())
                w /= w.sum()
                free = self.length_cm - self.count * self.min_section_cm
                out["section_lengths_cm"] = {n: [self.min_section_cm + free * float(v) for v in w]}
            elif name == "bending_directions":
                deg = (_DIRECTION_UNIT_DEG * part + 180.0) % 360.0 - 180.0
                out["bending_directions_deg"] = {n: [float(v) for v in deg]}
            else:
                key = BOUNDED[name][0]
                low, high = self.bounds[name]
                u = min(1.0, max(0.0, float(part[0])))
                out[key] = low + u * (high - low) if name == "radius" else low * (high / low) ** u
        return out

    def encode(self, values: Mapping[str, Any]) -> list[float]:
        """A vector whose :meth:`decode` is ``values`` (missing keys: the start point:
        equal sections, planar, mid-bounds); values outside the bounds are clipped."""
        x: list[float] = []
        n = str(self.count)
        for name, _k in self.blocks:
            if name == "section_lengths":
                given = (values.get("section_lengths_cm") or {}).get(n)
                if given is None:
                    x += [0.0] * (self.count - 1)
                    continue
                free = self.length_cm - self.count * self.min_section_cm
                w = [max((float(v) - self.min_section_cm) / free, 1e-12) for v in given]
                x += [math.log(v / w[-1]) for v in w[:-1]]
            elif name == "bending_directions":
                given = (values.get("bending_directions_deg") or {}).get(n) or [0.0] * self.count
                x += [float(v) / _DIRECTION_UNIT_DEG for v in given]
            else:
                key = BOUNDED[name][0]
                low, high = self.bounds[name]
                v = values.get(key)
                if v is None:
                    x.append(0.5)
                    continue
                u = (
                    (float(v) - low) / (high - low)
                    if name == "radius"
                    else math.log(float(v) / low) / math.log(high / low)
                )
                x.append(min(1.0, max(0.0, u)))
        return x

    def to_dict(self) -> dict[str, Any]:
        """The settings (stored in the run's header, compared on resume)."""
        return {
            "count": self.count,
            "vary": list(self.vary),
            "length_cm": self.length_cm,
            "min_section_cm": self.min_section_cm,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
        }
