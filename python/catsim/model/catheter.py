"""The catheter: an arc chain of n actuator sections (method.md sections 1 and 7).

Public API in scenario units: lengths in cm, Young's modulus in Pa, moments in
N·m, bending directions in degrees. The model itself runs in the C++ core in SI
units. A catheter whose bending directions are all 0 is planar: its shape in the
plane is today's 2D model; any other catheter bends out of the plane and is drawn
from a 3D base pose (point and frame).

(Over 400 lines for a reason: the checked shape queries and their unchecked twin
for the tracker's own states, :meth:`Catheter.state_tip`, share one class.)
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim import _core
from catsim._checks import finite_array, finite_scalar, integer, positive
from catsim.bending import pattern_directions
from catsim.units import CM_PER_METRE as _CM_PER_M
from catsim.units import METRES_PER_CM as _M_PER_CM
from catsim.units import bending_stiffness, cm_to_m, m_to_cm

if TYPE_CHECKING:
    from catsim.scenario import CatheterSpec


#: Most sections a catheter may have (far above any actuator count in use).
MAX_SECTIONS = 10_000


def bending_directions(pattern: str | Sequence[float], n: int) -> tuple[float, ...]:
    """Bending direction (degrees) of each of ``n`` sections for a named pattern.

    The rule is :func:`catsim.bending.pattern_directions`; this checks ``n`` and, for a
    list of degrees, that its values are finite.

    Parameters
    ----------
    pattern : str or sequence of float
        ``"planar"`` (0, 0, ...), ``"alternating"`` (0, 90, 0, 90, ...),
        ``"helical"`` (0, 90, 180, 270, 0, ...), or a sequence of ``n`` degrees.
    n : int
        Number of sections (>= 1).

    Examples
    --------
    >>> bending_directions("helical", 5)
    (0.0, 90.0, 180.0, 270.0, 0.0)
    """
    count = integer(n, "n", 1, MAX_SECTIONS)
    if isinstance(pattern, str):
        return pattern_directions(pattern, count)
    return _directions(pattern, count)


def _directions(value: object, n: int) -> tuple[float, ...]:
    """``value`` as n finite bending directions in degrees, or an error naming the field."""
    arr = finite_array(value, "bending_directions_deg", (None,))  # type: ignore[arg-type]
    if arr.size != n:
        raise ValueError(
            f"bending_directions_deg: one direction per actuator section ({n}), "
            f"got {arr.size}: {arr.tolist()!r}"
        )
    return tuple(float(x) for x in arr)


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
    bending_directions_deg : sequence of float, optional
        Bending direction psi_i of each section in degrees (method.md section 7):
        section i bends towards cos(psi_i) e1 + sin(psi_i) e2 of the frame at its
        start. Default all 0 (a planar catheter); see :func:`bending_directions`.

    Examples
    --------
    >>> cat = Catheter(length=2.0, radius=0.4, youngs_modulus=1e8, n_actuators=3)
    >>> tip, heading = cat.tip([1.0, -0.5, 0.2], base=(0.0, 0.0), heading=np.pi / 2)

    Out of the plane: a base point (x, y, z) and frame (columns e1, e2, t):

    >>> bent = Catheter(2.0, 0.4, 1e8, 2, bending_directions_deg=[0, 90])
    >>> point, frame = bent.tip([1.0, 1.0], base=(0.0, 0.0, 0.0), frame=np.eye(3))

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
        bending_directions_deg: Sequence[float] | None = None,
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
        n = int(sections.size)
        #: Bending direction of each section in degrees.
        self.bending_directions_deg: tuple[float, ...] = (
            (0.0,) * n if bending_directions_deg is None else _directions(bending_directions_deg, n)
        )
        self._chain = _core.ArcChain(
            np.asarray(cm_to_m(sections)),
            self.bending_stiffness,
            np.radians(np.array(self.bending_directions_deg, dtype=np.float64)),
        )

    @classmethod
    def from_spec(
        cls,
        spec: CatheterSpec,
        n_actuators: int,
        bending_directions_deg: Sequence[float] | None = None,
    ) -> Catheter:
        """The catheter of a scenario's design ``spec`` with ``n_actuators`` sections.

        Parameters
        ----------
        spec : catsim.scenario.CatheterSpec
            Length, radius, Young's modulus and section rule (``spec.sections_for``).
        n_actuators : int
            Number of actuator sections.
        bending_directions_deg : sequence of float, optional
            The design's bending directions (for example
            ``bending_directions(pattern, n_actuators)``); default planar.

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
            bending_directions_deg=bending_directions_deg,
        )

    @property
    def core_chain(self) -> _core.ArcChain:
        """The core's arc chain of this catheter (SI units: section lengths in m,
        EI in N·m²), for building core objects such as ``_core.StepEvaluator``."""
        return self._chain

    @property
    def is_planar(self) -> bool:
        """Whether every bending direction is 0 (the catheter bends in one plane)."""
        return all(d == 0.0 for d in self.bending_directions_deg)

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
        frame: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Points of the catheter at arc lengths ``s`` (cm from the base).

        Parameters
        ----------
        moments : array_like, shape (n,)
            Actuator moments in N·m.
        s : array_like, shape (k,), optional
            Arc lengths in cm, default 101 points from base to tip.
        base : array_like, shape (2,) or (3,)
            Base point in cm. A 3D point gives 3D output.
        heading : float
            Base heading in radians from +x, counter-clockwise (2D; for a 3D base
            without ``frame``, the frame of this heading in the plane z = const).
        frame : array_like, shape (3, 3) or (9,), optional
            Base frame, columns [e1 e2 t] (roll included), or its 9 entries row by
            row (``StepRecord.base_frame``); needs a 3D ``base``.

        Returns
        -------
        numpy.ndarray, shape (k, 2) or (k, 3)
            Points in cm: (k, 2) for a 2D base, (k, 3) for a 3D one.
        """
        arc = np.linspace(0.0, self.length, 101) if s is None else finite_array(s, "s", (None,))
        m = self._moments(moments)
        s_m = np.asarray(cm_to_m(arc))
        pose = self._pose(base, heading, frame)
        if isinstance(pose, tuple):
            pts = self._chain.points3(m, s_m, *pose)
        else:
            pts = self._chain.points(m, s_m, pose, finite_scalar(heading, "heading"))
        out = np.asarray(m_to_cm(pts))
        self._check_finite(out, m)
        return out

    def frames(
        self,
        moments: ArrayLike,
        s: ArrayLike | None = None,
        base: ArrayLike = (0.0, 0.0, 0.0),
        heading: float = np.pi / 2,
        frame: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Cross-section frames (k, 3, 3), columns [e1 e2 t], at arc lengths ``s`` (cm);
        the base as :meth:`shape` (a 2D base is taken in the plane z = 0)."""
        arc = np.linspace(0.0, self.length, 101) if s is None else finite_array(s, "s", (None,))
        m = self._moments(moments)
        b = finite_array(base, "base", (None,))
        if b.size not in (2, 3):
            raise ValueError(f"base must have shape (2,) or (3,), got {b.shape}")
        point, rot = self._pose3(np.append(b, 0.0) if b.size == 2 else b, heading, frame)
        out = self._chain.frames3(m, np.asarray(cm_to_m(arc)), point, rot)
        return np.asarray(out)

    def tip(
        self,
        moments: ArrayLike,
        base: ArrayLike = (0.0, 0.0),
        heading: float = np.pi / 2,
        frame: ArrayLike | None = None,
    ) -> tuple[NDArray[np.float64], Any]:
        """Tip pose for the given moments and base pose.

        Returns the tip point (2,) in cm and heading (rad) for a 2D base, or the tip
        point (3,) in cm and frame (3, 3) for a 3D one (see :meth:`shape`).
        """
        m = self._moments(moments)
        pose = self._pose(base, heading, frame)
        if isinstance(pose, tuple):
            point, tip_frame = self._chain.tip3(m, *pose)
            out = np.asarray(m_to_cm(point))
            self._check_finite(out, m, *np.asarray(tip_frame).ravel())
            return out, np.asarray(tip_frame)
        point, tip_heading = self._chain.tip(m, pose, finite_scalar(heading, "heading"))
        out = np.asarray(m_to_cm(point))
        self._check_finite(out, m, float(tip_heading))
        return out, float(tip_heading)

    def state_tip(
        self,
        moments: NDArray[np.float64],
        base: NDArray[np.float64],
        heading: float,
        frame: NDArray[np.float64] | None = None,
    ) -> tuple[NDArray[np.float64], Any]:
        """:meth:`tip` for a tracker's own state, without the argument checks.

        For the float64 arrays catsim's tracker builds itself (moments (n,), a (2,)
        base with ``heading``, or a (3,) base with its rotation ``frame``), once or
        twice per step; the same numbers as :meth:`tip`. A shape that is not finite
        still raises (the output check is kept). User input goes through :meth:`tip`.
        """
        moments = np.asarray(moments, dtype=np.float64)  # no copy for the tracker's own
        base = np.asarray(base, dtype=np.float64)
        if frame is None:
            point, tip_heading = self._chain.tip(moments, base * _M_PER_CM, float(heading))
            out = np.asarray(point) * _CM_PER_M
            self._check_finite(out, moments, float(tip_heading))
            return out, float(tip_heading)
        rot = np.ascontiguousarray(frame, dtype=np.float64)
        point, tip_frame = self._chain.tip3(moments, base * _M_PER_CM, rot)
        out = np.asarray(point) * _CM_PER_M
        self._check_finite(out, moments, *np.asarray(tip_frame).ravel())
        return out, np.asarray(tip_frame)

    def _pose(
        self, base: ArrayLike, heading: float, frame: ArrayLike | None
    ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The base in metres: a (2,) point for a planar pose, or (point (3,), frame)."""
        b = finite_array(base, "base", (None,))
        if b.size not in (2, 3):
            raise ValueError(f"base must have shape (2,) or (3,), got {b.shape}")
        if b.size == 2:
            if frame is not None:
                raise ValueError("a base frame needs a 3D base point: give base=(x, y, z)")
            if not self.is_planar:
                raise ValueError(
                    f"this catheter bends out of the plane (bending_directions_deg = "
                    f"{list(self.bending_directions_deg)!r}): give a 3D base=(x, y, z) and a frame"
                )
            return np.asarray(cm_to_m(b))
        return self._pose3(b, heading, frame)

    @staticmethod
    def _pose3(
        b: NDArray[np.float64], heading: float, frame: ArrayLike | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if frame is None:
            h = finite_scalar(heading, "heading")
            c, s = math.cos(h), math.sin(h)
            rot = np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])
        else:
            flat = np.asarray(frame) if isinstance(frame, (list, tuple, np.ndarray)) else frame
            if np.ndim(flat) == 1 and np.size(flat) == 9:  # a record's row-major 9 floats
                frame = np.reshape(np.asarray(flat), (3, 3))
            rot = finite_array(frame, "frame", (3, 3))
            off = float(np.max(np.abs(rot.T @ rot - np.eye(3))))
            if not (off <= 1e-9 and np.linalg.det(rot) > 0):
                raise ValueError(
                    "frame must be a rotation matrix whose columns e1, e2, t are "
                    f"orthonormal and right-handed (max |R^T R - I| = {off:.3g}, "
                    f"det = {np.linalg.det(rot):.6g})"
                )
        return np.asarray(cm_to_m(b)), rot

    def _check_finite(self, points: NDArray[np.float64], moments: NDArray, *extra: float) -> None:
        """Finite moments whose shape is not finite (M / EI or the points overflow)."""
        if not (np.all(np.isfinite(points)) and all(np.isfinite(x) for x in extra)):
            raise ValueError(
                f"moments {moments.tolist()!r} N·m are too large for this catheter "
                f"(EI = {self.bending_stiffness:.6g} N·m²): its shape is not finite"
            )

    def _moments(self, moments: ArrayLike) -> NDArray[np.float64]:
        return finite_array(moments, "moments", (self.n_actuators,))

    def __repr__(self) -> str:
        return (
            f"Catheter(length={self.length!r}, radius={self.radius!r}, "
            f"youngs_modulus={self.youngs_modulus!r}, "
            f"section_lengths={self.section_lengths.tolist()!r}"
            + (
                ""
                if self.is_planar
                else f", bending_directions_deg={list(self.bending_directions_deg)!r}"
            )
            + ")"
        )
