"""The catheter: an arc chain of n actuator sections (method.md section 1).

Public API in scenario units: lengths in cm, Young's modulus in Pa, moments in
N·m. The model itself runs in the C++ core in SI units.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim import _core
from catsim._checks import finite_array, finite_scalar, integer, positive
from catsim.units import bending_stiffness, cm_to_m, m_to_cm

if TYPE_CHECKING:
    from catsim.scenario import CatheterSpec


#: Most sections a catheter may have (far above any actuator count in use).
MAX_SECTIONS = 10_000


def _stiffness(radius_cm: float, youngs_modulus_pa: float) -> float:
    """EI (N·m²), or ValueError when it is not a positive finite float."""
    try:
        ei = bending_stiffness(radius_cm, youngs_modulus_pa)
    except OverflowError:
        ei = math.inf
    if not (math.isfinite(ei) and ei >= sys.float_info.min):
        raise ValueError(
            f"bending stiffness EI = E·π·r⁴/4 = {ei!r} N·m² (radius = {radius_cm!r} cm, "
            f"youngs_modulus = {youngs_modulus_pa!r} Pa) is not a positive finite number"
        )
    return ei


class Catheter:
    """A soft catheter with ``n_actuators`` pneumatic actuators in series.

    Parameters
    ----------
    length : float
        Total length l in cm.
    radius : float
        Outer radius r in cm (solid round section, I = pi r^4 / 4).
    youngs_modulus : float
        Young's modulus E in Pa.
    n_actuators : int, optional
        Number of equal sections; required unless ``section_lengths`` is given.
    section_lengths : sequence of float, optional
        Lengths l_1..l_n in cm; they must sum to ``length`` (to 1e-9 relative).

    Examples
    --------
    >>> cat = Catheter(length=2.0, radius=0.4, youngs_modulus=1e8, n_actuators=3)
    >>> tip, heading = cat.tip([1.0, -0.5, 0.2], base=(0.0, 0.0), heading=np.pi / 2)

    A scenario's design with a given number of actuators:
    :meth:`Catheter.from_spec`.
    """

    def __init__(
        self,
        length: float,
        radius: float,
        youngs_modulus: float,
        n_actuators: int | None = None,
        section_lengths: Sequence[float] | None = None,
    ) -> None:
        self.length = positive(length, "length", "(cm)")
        self.radius = positive(radius, "radius", "(cm)")
        self.youngs_modulus = positive(youngs_modulus, "youngs_modulus", "(Pa)")
        if section_lengths is None:
            if n_actuators is None:
                raise ValueError("give n_actuators or section_lengths")
            if isinstance(n_actuators, bool) or not isinstance(n_actuators, (int, np.integer)):
                raise TypeError(f"n_actuators must be an integer, got {n_actuators!r}")
            if n_actuators < 1:
                raise ValueError(f"n_actuators must be >= 1, got {n_actuators}")
            if n_actuators > MAX_SECTIONS:
                raise ValueError(f"n_actuators must be at most {MAX_SECTIONS}, got {n_actuators}")
            sections = np.full(int(n_actuators), self.length / int(n_actuators))
        else:
            sections = finite_array(section_lengths, "section_lengths", (None,))
            if sections.size == 0 or np.any(sections <= 0):
                raise ValueError(f"section_lengths must be positive, got {sections.tolist()}")
            if sections.size > MAX_SECTIONS:
                raise ValueError(
                    f"section_lengths: at most {MAX_SECTIONS} sections, got {sections.size}"
                )
            if n_actuators is not None:
                integer(n_actuators, "n_actuators", 1)
            if n_actuators is not None and n_actuators != sections.size:
                raise ValueError(
                    f"n_actuators = {n_actuators} does not match {sections.size} section_lengths"
                )
            if abs(sections.sum() - self.length) > 1e-9 * self.length:
                raise ValueError(
                    f"section_lengths sum to {sections.sum()!r} cm, "
                    f"not the length {self.length!r} cm"
                )
        self.section_lengths: NDArray[np.float64] = sections
        self.section_lengths.flags.writeable = False
        #: EI in N·m².
        self.bending_stiffness = _stiffness(self.radius, self.youngs_modulus)
        if np.any(np.asarray(cm_to_m(sections)) <= 0.0):
            raise ValueError(
                f"section lengths {sections.tolist()!r} cm are too small to represent in metres"
            )
        self._chain = _core.ArcChain(np.asarray(cm_to_m(sections)), self.bending_stiffness)

    @classmethod
    def from_spec(cls, spec: CatheterSpec, n_actuators: int) -> Catheter:
        """The catheter of a scenario's design ``spec`` with ``n_actuators`` sections.

        Parameters
        ----------
        spec : catsim.scenario.CatheterSpec
            Length, radius, Young's modulus and section rule (``spec.sections_for``).
        n_actuators : int
            Number of actuator sections.

        Examples
        --------
        >>> from catsim.scenario import load_scenario
        >>> cat = Catheter.from_spec(load_scenario("tree_a").catheter, 2)
        >>> cat.n_actuators
        2
        """
        return cls(
            spec.length_cm,
            spec.radius_cm,
            spec.youngs_modulus_pa,
            section_lengths=spec.sections_for(n_actuators),
        )

    @property
    def core_chain(self) -> _core.ArcChain:
        """The core's arc chain of this catheter (SI units: section lengths in m,
        EI in N·m²), for building core objects such as ``_core.StepEvaluator``."""
        return self._chain

    @property
    def n_actuators(self) -> int:
        """Number of actuator sections n."""
        return int(self.section_lengths.size)

    def curvature(self, moments: ArrayLike) -> NDArray[np.float64]:
        """Curvature kappa_i = M_i / EI of each section, in 1/cm."""
        m = self._moments(moments)
        return m / self.bending_stiffness / float(m_to_cm(1.0))

    def shape(
        self,
        moments: ArrayLike,
        s: ArrayLike | None = None,
        base: ArrayLike = (0.0, 0.0),
        heading: float = np.pi / 2,
    ) -> NDArray[np.float64]:
        """Points of the catheter at arc lengths ``s`` (cm from the base).

        Parameters
        ----------
        moments : array_like, shape (n,)
            Actuator moments in N·m.
        s : array_like, shape (k,), optional
            Arc lengths in cm, default 101 points from base to tip.
        base : array_like, shape (2,)
            Base point in cm.
        heading : float
            Base heading in radians from +x, counter-clockwise.

        Returns
        -------
        numpy.ndarray, shape (k, 2)
            Points in cm.
        """
        arc = np.linspace(0.0, self.length, 101) if s is None else finite_array(s, "s", (None,))
        m = self._moments(moments)
        pts = self._chain.points(
            m, np.asarray(cm_to_m(arc)), self._base(base), finite_scalar(heading, "heading")
        )
        out = np.asarray(m_to_cm(pts))
        self._check_finite(out, m)
        return out

    def tip(
        self, moments: ArrayLike, base: ArrayLike = (0.0, 0.0), heading: float = np.pi / 2
    ) -> tuple[NDArray[np.float64], float]:
        """Tip point (cm) and tip heading (rad) for the given moments and base pose."""
        m = self._moments(moments)
        point, tip_heading = self._chain.tip(m, self._base(base), finite_scalar(heading, "heading"))
        out = np.asarray(m_to_cm(point))
        self._check_finite(out, m, float(tip_heading))
        return out, float(tip_heading)

    def _check_finite(self, points: NDArray[np.float64], moments: NDArray, *extra: float) -> None:
        """Finite moments whose shape is not finite (M / EI or the points overflow)."""
        if not (np.all(np.isfinite(points)) and all(np.isfinite(x) for x in extra)):
            raise ValueError(
                f"moments {moments.tolist()!r} N·m are too large for this catheter "
                f"(EI = {self.bending_stiffness:.6g} N·m²): its shape is not finite"
            )

    def _moments(self, moments: ArrayLike) -> NDArray[np.float64]:
        return finite_array(moments, "moments", (self.n_actuators,))

    @staticmethod
    def _base(base: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(cm_to_m(finite_array(base, "base", (2,))))

    def __repr__(self) -> str:
        return (
            f"Catheter(length={self.length!r}, radius={self.radius!r}, "
            f"youngs_modulus={self.youngs_modulus!r}, "
            f"section_lengths={self.section_lengths.tolist()!r})"
        )
