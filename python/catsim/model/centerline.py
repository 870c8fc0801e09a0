"""Vessel centerlines: polylines in the plane or in space with arc-length queries
(method.md sections 2, 3 and 7).

Public API in cm; the C++ core holds the polyline in metres with a bounding
volume hierarchy and, for dense planar polylines, per-segment clearance
certificates: exact, fast distances to a prefix of the path. A 3D centerline
also carries the parallel-transport frame of section 7 (:meth:`Centerline.frame`).

The extended path (the centerline after a straight access vessel) is built
once per centerline and access length: :meth:`Centerline.with_access` returns
the same object on every call, so trackers for several catheter designs of
one length share one core polyline.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim import _core
from catsim._checks import finite_array, finite_scalar, positive
from catsim.units import cm_to_m, m_to_cm


def _check_arc_lengths(arc_cm: NDArray[np.float64], pts: NDArray[np.float64]) -> None:
    """The arc lengths the core computed strictly increase: a segment too short to
    change the arc length next to the coordinates' magnitude would give a zero step.
    (The core itself refuses lengths that overflow, at the binding boundary.)"""
    steps = np.diff(arc_cm)
    flat = np.flatnonzero(steps <= 0.0)
    if flat.size:
        i = int(flat[0])
        raise ValueError(
            f"points {i} and {i + 1} are too close to change the arc length "
            f"({float(np.linalg.norm(pts[i + 1] - pts[i])):.3g} cm apart at arc length "
            f"{arc_cm[i]:.6g} cm); remove the near-duplicate point"
        )


class Centerline:
    """A vessel centerline through the points of an (N, 2) or (N, 3) array in cm.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 3)
        Vertices in cm, N >= 2, no two consecutive points equal; in 3D, no
        reversal (a vertex where the path turns back by 180 degrees).
    reference_normal : array_like, shape (3,), optional
        3D only: e1 of the start frame is this vector projected orthogonal to the
        first tangent (default: the left normal of the best-fit plane of the first
        centimetres; for a path in a plane z = const exactly the 2D embedding).
    radii : array_like, shape (N,), optional
        Lumen radius at each vertex in cm, finite and >= 0 (method.md section 8):
        linear in arc length between vertices. The extended path
        (:meth:`with_access`) gives the access vessel the first radius.
    """

    def __init__(
        self,
        points: ArrayLike,
        reference_normal: ArrayLike | None = None,
        radii: ArrayLike | None = None,
    ) -> None:
        want = "points must have shape (N, 2) or (N, 3), got"
        try:
            pts = finite_array(points, "points", (None, None))
        except ValueError as exc:
            if "must have shape" not in str(exc):
                raise
            raise ValueError(f"{want} {np.shape(points)}") from None  # type: ignore[arg-type]
        if pts.shape[1] not in (2, 3):
            raise ValueError(f"{want} {pts.shape}")
        if pts.shape[0] < 2:
            raise ValueError(f"a centerline needs at least 2 points, got {pts.shape[0]}")
        same = np.flatnonzero(np.all(pts[1:] == pts[:-1], axis=1))
        if same.size:
            raise ValueError(
                f"points {same[0]} and {same[0] + 1} coincide; remove duplicate consecutive points"
            )
        self.points: NDArray[np.float64] = pts
        self.points.flags.writeable = False
        #: Lumen radius per vertex in cm, or None.
        self.radii: NDArray[np.float64] | None = None
        if radii is not None:
            rad = finite_array(radii, "radii", (pts.shape[0],))
            bad = np.flatnonzero(rad < 0.0)
            if bad.size:
                raise ValueError(f"radii[{bad[0]}] must be >= 0 cm, got {rad[bad[0]]!r}")
            rad.flags.writeable = False
            self.radii = rad
        radii_m = None if self.radii is None else np.asarray(cm_to_m(self.radii))
        #: 2 or 3.
        self.dim: int = int(pts.shape[1])
        self._path: _core.Polyline | _core.Polyline3
        if self.dim == 2:
            if reference_normal is not None:
                raise ValueError(
                    "reference_normal applies to 3D centerlines; this one has (N, 2) points"
                )
            self._path = _core.Polyline(np.asarray(cm_to_m(pts)), radii_m)
        else:
            normal = None
            if reference_normal is not None:
                normal = finite_array(reference_normal, "reference_normal", (3,))
            try:
                self._path = _core.Polyline3(np.asarray(cm_to_m(pts)), normal, radii_m)
            except ValueError as exc:
                raise ValueError(f"points: {exc}") from None
        self.arc_lengths: NDArray[np.float64] = np.asarray(m_to_cm(self._path.arc_lengths))
        _check_arc_lengths(self.arc_lengths, pts)
        self.arc_lengths.flags.writeable = False
        self._extended: dict[float, Centerline] = {}
        self._as_3d: Centerline | None = None if self.dim == 2 else self

    @property
    def core_polyline(self) -> _core.Polyline | _core.Polyline3:
        """The core's polyline of this centerline (metres), for building core
        objects: ``_core.Polyline`` (2D, for ``_core.StepEvaluator``) or
        ``_core.Polyline3`` (3D, for ``_core.StepEvaluator3``)."""
        return self._path

    def as_3d(self) -> Centerline:
        """This centerline in 3D: the z = 0 embedding of a 2D one (built once), or
        itself when it is 3D already."""
        if self._as_3d is None:
            self._as_3d = Centerline(
                np.column_stack([self.points, np.zeros(len(self.points))]), radii=self.radii
            )
        return self._as_3d

    def frame(self, s: ArrayLike) -> NDArray[np.float64]:
        """Parallel-transport frame(s) at arc length(s) ``s`` in cm (method.md section 7):
        shape (3, 3) for a scalar, (k, 3, 3) for an array; columns [e1 e2 t].

        3D centerlines only (``as_3d()`` embeds a 2D one).
        """
        if not isinstance(self._path, _core.Polyline3):
            raise ValueError("frame() needs a 3D centerline; use centerline.as_3d().frame(s)")
        arc, scalar = self._arc(s)
        out = self._path.frames_at(np.asarray(cm_to_m(arc)))
        return out[0] if scalar else out

    @property
    def arc_lengths_m(self) -> NDArray[np.float64]:
        """Arc length of each vertex in metres, as the core computed it.

        These are the very numbers the core compares arc lengths against, for
        decisions that must agree exactly with the core's (``arc_lengths`` is
        this array converted to cm).
        """
        out = np.asarray(self._path.arc_lengths)
        out.flags.writeable = False
        return out

    @property
    def length(self) -> float:
        """Total arc length in cm."""
        return float(m_to_cm(self._path.length))

    def point(self, s: ArrayLike) -> NDArray[np.float64]:
        """Point(s) at arc length(s) ``s`` in cm: shape (dim,) for a scalar, (k, dim) for an array.

        Beyond either end the end segments continue as straight lines.
        """
        arc, scalar = self._arc(s)
        out = np.asarray(m_to_cm(self._path.points_at(np.asarray(cm_to_m(arc)))))
        return out[0] if scalar else out

    def tangent(self, s: ArrayLike) -> NDArray[np.float64]:
        """Unit tangent(s) at arc length(s) ``s`` in cm; at a vertex, the incoming segment's."""
        arc, scalar = self._arc(s)
        out = self._path.tangents_at(np.asarray(cm_to_m(arc)))
        return out[0] if scalar else out

    def distance(self, points: ArrayLike, s_max: float | None = None) -> NDArray[np.float64]:
        """Distance (cm) from each of the (K, dim) ``points`` to the prefix [0, s_max]."""
        pts = finite_array(points, "points", (None, self.dim))
        limit = self.length if s_max is None else finite_scalar(s_max, "s_max")
        return np.asarray(
            m_to_cm(self._path.distance(np.asarray(cm_to_m(pts)), float(cm_to_m(limit))))
        )

    def nearest_arc_length(
        self, points: ArrayLike, s_max: float | None = None
    ) -> NDArray[np.float64]:
        """Arc length (cm) of the point of the prefix [0, s_max] nearest to each point."""
        pts = finite_array(points, "points", (None, self.dim))
        limit = self.length if s_max is None else finite_scalar(s_max, "s_max")
        out = self._path.nearest_arc_length(np.asarray(cm_to_m(pts)), float(cm_to_m(limit)))
        return np.asarray(m_to_cm(out))

    def radius(self, s: ArrayLike) -> NDArray[np.float64] | float:
        """Lumen radius (cm) at arc length(s) ``s`` in cm, linear between vertices and
        clamped to [0, length]; a float for a scalar. Needs radii."""
        if self.radii is None:
            raise ValueError("this centerline has no radii")
        arc, scalar = self._arc(s)
        out = np.asarray(m_to_cm(self._path.radius_at(np.asarray(cm_to_m(arc)))))
        return float(out[0]) if scalar else out

    def with_access(self, access_length: float) -> Centerline:
        """The extended path of method.md section 2: a straight access vessel of
        ``access_length`` cm laid before the start along the initial tangent.

        Built once per access length: later calls return the same object. In 3D the
        extended path starts with this centerline's start frame, so its frames on
        the centerline are this centerline's.
        """
        access = positive(access_length, "access_length", "(cm)")
        if access not in self._extended:
            t0 = self.points[1] - self.points[0]
            t0 = t0 / np.linalg.norm(t0)
            points = np.vstack([self.points[0] - access * t0, self.points])
            planar = self.dim == 2 or bool(self._path.is_planar_z)  # type: ignore[union-attr]
            # (A path in a plane z = const takes the exact 2D embedding by default.)
            normal = None if planar else self.frame(0.0)[:, 0]
            radii = None if self.radii is None else np.concatenate([self.radii[:1], self.radii])
            self._extended[access] = Centerline(points, normal, radii)
        return self._extended[access]

    @staticmethod
    def _arc(s: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        try:
            arr = np.asarray(s)
        except (TypeError, ValueError):
            raise TypeError(f"s must be a number or an array of numbers, got {s!r}") from None
        scalar = arr.ndim == 0
        arc = finite_array(np.atleast_1d(arr), "s", (None,))
        return arc, scalar

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def __repr__(self) -> str:
        kind = "" if self.dim == 2 else ", 3D"
        return f"Centerline({self.points.shape[0]} points{kind}, length {self.length:.6g} cm)"
