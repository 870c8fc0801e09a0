"""From raw centerline points to a clean centerline: optional projection onto the
best-fit plane, clean-up, resampling; the result is a :class:`LoadedCenterline`,
a :class:`~catsim.vessels.tree.Branch` that remembers where it came from.

Processing, in order: unit conversion; the largest distance of a 3-D centerline
from its best-fit plane (SVD) is recorded, and with ``projection =
"best_fit_plane"`` the points are projected onto that plane (with a
:class:`PlanarApproximationWarning` when the distance exceeds ``warn_above_cm``);
with ``projection = "none"`` (the default) 3-D points stay 3-D (method.md section
7); consecutive duplicate points are removed; optionally the polyline is resampled
to uniform arc length. The file readers are :mod:`catsim.vessels.files`.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import KW_ONLY, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim._checks import number_fault
from catsim.errors import CatsimError
from catsim.units import LENGTH_UNITS_TO_CM
from catsim.vessels.polyline import cumulative_lengths
from catsim.vessels.tree import Branch

__all__ = [
    "PLAUSIBLE_PATH_CM",
    "PLAUSIBLE_RADIUS_CM",
    "PROJECTIONS",
    "CenterlineFileError",
    "ImplausibleSizeWarning",
    "LoadedCenterline",
    "PlanarApproximationWarning",
    "centerline_from_points",
    "project_to_best_fit_plane",
    "remove_consecutive_duplicates",
    "resample_uniform",
]


#: What :func:`centerline_from_points` does with 3-D points.
PROJECTIONS = ("none", "best_fit_plane")


class PlanarApproximationWarning(UserWarning):
    """A 3-D centerline lies farther from its best-fit plane than the body threshold.

    catsim's catheter model is planar; such a vessel is only approximated by its
    projection onto the plane.
    """


class ImplausibleSizeWarning(UserWarning):
    """A vessel read from data is larger than any human vessel in the stated unit: a
    lumen radius above :data:`PLAUSIBLE_RADIUS_CM` or a path longer than
    :data:`PLAUSIBLE_PATH_CM`, usually a file in mm read as cm (method.md section 8).
    The network readers (:mod:`catsim.vessels.readers`) warn per line; a centerline
    file or inline points warn once they are loaded."""


#: The widest lumen radius (cm) and the longest path (cm) plausible for a vessel.
PLAUSIBLE_RADIUS_CM = 2.0
PLAUSIBLE_PATH_CM = 200.0


class CenterlineFileError(CatsimError):
    """A centerline file or array that cannot be used.

    ``str()`` reads ``"FILE:LINE: REASON"`` (``"FILE: REASON"`` without a line,
    just the reason without a file).

    Attributes
    ----------
    file : Path or None
        The centerline file, when there is one.
    line : int or None
        1-based line number in a text file, when the problem is on one line.
    reason : str
        What is wrong, without the file prefix.
    """

    def __init__(
        self, reason: str, *, file: Path | str | None = None, line: int | None = None
    ) -> None:
        super().__init__(reason, file=file, line=line)


@dataclass(frozen=True, eq=False)
class LoadedCenterline(Branch):
    """A centerline read from a file or an array: a :class:`Branch` (id ``"main"``,
    points and radius in cm) that also says where it came from.

    Compares equal to a plain :class:`Branch` with the same id, points and radius;
    ``Vessel.from_centerline(name, loaded)`` takes it as it is.

    Attributes
    ----------
    points : ndarray of shape (N, 2) or (N, 3)
        Vertices in cm (read-only), no two consecutive ones equal; (N, 3) for 3-D
        input that was not projected.
    radius_cm : ndarray of shape (N,) or None
        Vessel radius per vertex in cm, when the input had a radius column.
    source : Path or None
        The file read, if any.
    units : str
        Units of the input (``"mm"``, ``"cm"`` or ``"m"``).
    is_3d : bool
        Whether the input had a z column.
    projected : bool
        Whether 3-D input was projected onto its best-fit plane.
    out_of_plane_cm : float
        Largest distance of an input point from the best-fit plane (0 for 2-D input).
    plane_origin_cm, plane_normal : ndarray of shape (3,) or None
        The best-fit plane (centroid and unit normal) of 3-D input.
    duplicates_removed : int
        Number of consecutive duplicate points dropped.
    resampled : bool
        Whether the polyline was resampled to uniform arc length.
    """

    _: KW_ONLY
    source: Path | None = None
    units: str = "cm"
    is_3d: bool = False
    projected: bool = False
    out_of_plane_cm: float = 0.0
    plane_origin_cm: NDArray[np.float64] | None = None
    plane_normal: NDArray[np.float64] | None = None
    duplicates_removed: int = 0
    resampled: bool = False


def project_to_best_fit_plane(
    points: ArrayLike,
) -> tuple[NDArray[np.float64], float, NDArray[np.float64], NDArray[np.float64]]:
    """Project 3-D points onto their least-squares plane.

    The plane passes through the centroid; its normal is the right singular vector
    of the centred points with the smallest singular value, oriented with a
    non-negative z component. In-plane coordinates come from the smallest rotation
    that takes that normal to +z, so a curve already in a plane z = const keeps its
    x and y unchanged.

    Parameters
    ----------
    points : array_like of shape (N, 3)

    Returns
    -------
    points_2d : ndarray of shape (N, 2)
        In-plane coordinates (same units as the input).
    out_of_plane : float
        Largest distance of an input point from the plane.
    origin : ndarray of shape (3,)
        The centroid.
    normal : ndarray of shape (3,)
        Unit normal of the plane.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    origin = pts.mean(axis=0)
    centred = pts - origin
    # Zero rows change nothing but give a full 3x3 V when there are fewer than 3 points.
    padded = centred if pts.shape[0] >= 3 else np.vstack((centred, np.zeros((3, 3))))
    _, _, vt = np.linalg.svd(padded, full_matrices=False)
    normal = vt[2] / np.linalg.norm(vt[2])
    if normal[2] < 0.0 or (normal[2] == 0.0 and normal[np.flatnonzero(normal)[0]] < 0.0):
        normal = -normal
    out_of_plane = float(np.max(np.abs(centred @ normal)))
    points_2d = (pts @ plane_rotation(normal).T)[:, :2]
    return np.ascontiguousarray(points_2d), out_of_plane, origin, normal


def plane_rotation(normal: ArrayLike) -> NDArray[np.float64]:
    """The smallest rotation taking the unit ``normal`` (z >= 0) to +z, as a 3x3 matrix.

    :func:`project_to_best_fit_plane` maps a point p to ``(R @ p)[:2]``.
    """
    normal = np.asarray(normal, dtype=np.float64)
    # Rodrigues: rotation taking `normal` to e_z; well conditioned since normal_z >= 0.
    v = np.array([normal[1], -normal[0], 0.0])  # normal x e_z
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + (k @ k) / (1.0 + normal[2])


def remove_consecutive_duplicates(
    points: ArrayLike, radius: ArrayLike | None = None, *, rel_tol: float = 1e-12
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, int]:
    """Drop points equal (within ``rel_tol`` of the extent) to the point before them.

    Returns
    -------
    points, radius, n_removed
        The kept points (first of each run of duplicates), their radii, and how many
        points were dropped.
    """
    pts = np.asarray(points, dtype=np.float64)
    extent = float(np.max(np.ptp(pts, axis=0))) if pts.shape[0] else 0.0
    tol = rel_tol * max(extent, 1.0)
    keep = np.ones(pts.shape[0], dtype=bool)
    last = 0
    for i in range(1, pts.shape[0]):
        # Compare with the last kept point, so a slow creep of tiny steps is not lost.
        if np.linalg.norm(pts[i] - pts[last]) <= tol:
            keep[i] = False
        else:
            last = i
    rad = None if radius is None else np.asarray(radius, dtype=np.float64)[keep]
    return pts[keep], rad, int(np.count_nonzero(~keep))


def resample_uniform(
    points: ArrayLike, spacing: float, radius: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Resample a polyline to uniform arc length (linear interpolation).

    The new vertices sit at k·L/m, k = 0..m, with m = ceil(L / spacing), so the
    actual spacing is the largest uniform one not above ``spacing``; both ends are
    kept. Radii are interpolated the same way.
    """
    pts = np.asarray(points, dtype=np.float64)
    if number_fault(spacing, "positive") is not None:
        raise ValueError(f"spacing must be a positive number, got {spacing!r}")
    s = cumulative_lengths(pts)
    length = float(s[-1])
    if length <= 0.0:
        raise ValueError("cannot resample a polyline of zero length")
    m = max(1, math.ceil(length / spacing - 1e-9))
    s_new = length * np.arange(m + 1) / m
    new = np.column_stack([np.interp(s_new, s, pts[:, d]) for d in range(pts.shape[1])])
    new[0], new[-1] = pts[0], pts[-1]  # exact ends
    rad = None if radius is None else np.interp(s_new, s, np.asarray(radius, dtype=np.float64))
    return new, rad


def centerline_from_points(
    points: ArrayLike,
    *,
    radius: ArrayLike | None = None,
    units: str = "cm",
    resample_spacing_cm: float | None = None,
    warn_above_cm: float | None = None,
    source: str | Path | None = None,
    projection: str = "none",
) -> LoadedCenterline:
    """Turn raw 2-D or 3-D centerline points into a clean centerline in cm.

    Parameters
    ----------
    points : array_like of shape (N, 2) or (N, 3)
        Coordinates in ``units``.
    radius : array_like of shape (N,), optional
        Vessel radius per point, in ``units``.
    units : {"mm", "cm", "m"}, optional
        Units of ``points`` and ``radius`` (default cm).
    resample_spacing_cm : float, optional
        If given, resample to uniform arc length with at most this spacing (cm).
    warn_above_cm : float, optional
        Emit a :class:`PlanarApproximationWarning` when projected 3-D input lies
        farther than this from its best-fit plane.
    source : str or Path, optional
        File the points came from, for messages.
    projection : {"none", "best_fit_plane"}, optional
        ``"none"`` (default): 3-D points stay 3-D. ``"best_fit_plane"``: 3-D points
        are projected onto their best-fit plane (2-D input is never changed).

    Returns
    -------
    LoadedCenterline

    Raises
    ------
    CenterlineFileError
        On a bad shape, NaN/inf, a non-positive radius, unknown units or fewer than
        two distinct points.
    """
    src = None if source is None else Path(source)
    if projection not in PROJECTIONS:
        raise CenterlineFileError(
            f"projection must be one of {', '.join(PROJECTIONS)}, got {projection!r}", file=src
        )
    if units not in LENGTH_UNITS_TO_CM:
        raise CenterlineFileError(
            f"units must be one of {', '.join(LENGTH_UNITS_TO_CM)}, got {units!r}", file=src
        )
    pts = np.array(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise CenterlineFileError(
            f"points must have shape (N, 2) (x, y) or (N, 3) (x, y, z), got {pts.shape}",
            file=src,
        )
    if not np.all(np.isfinite(pts)):
        raise CenterlineFileError("points contain NaN or inf", file=src)
    rad = None
    if radius is not None:
        rad = np.array(radius, dtype=np.float64)
        if rad.shape != (pts.shape[0],):
            raise CenterlineFileError(
                f"radius must have one value per point ({pts.shape[0]}), got shape {rad.shape}",
                file=src,
            )
        if not np.all(np.isfinite(rad) & (rad > 0.0)):
            bad = int(np.flatnonzero(~(np.isfinite(rad) & (rad > 0.0)))[0])
            raise CenterlineFileError(
                f"radius must be positive and finite; point {bad} has radius {rad[bad]!r}", file=src
            )
    scale = LENGTH_UNITS_TO_CM[units]
    pts = pts * scale
    if rad is not None:
        rad = rad * scale

    is_3d = pts.shape[1] == 3
    projected = is_3d and projection == "best_fit_plane"
    out_of_plane, origin, normal = 0.0, None, None
    if is_3d:
        flat, out_of_plane, origin, normal = project_to_best_fit_plane(pts)
        if projected:
            pts = flat

    pts, rad, n_removed = remove_consecutive_duplicates(pts, rad)
    if pts.shape[0] < 2:
        raise CenterlineFileError(
            f"a centerline needs at least two distinct points, got "
            f"{pts.shape[0]} (after removing {n_removed} duplicates)",
            file=src,
        )
    resampled = False
    if resample_spacing_cm is not None:
        if number_fault(resample_spacing_cm, "positive") is not None:
            raise CenterlineFileError(
                f"resample_spacing_cm must be a positive number (cm), got {resample_spacing_cm!r}",
                file=src,
            )
        pts, rad = resample_uniform(pts, resample_spacing_cm, rad)
        resampled = True

    if projected and warn_above_cm is not None and out_of_plane > warn_above_cm:
        where = f"{src}: " if src is not None else ""
        warnings.warn(
            f"{where}the 3-D centerline lies up to {out_of_plane:.4g} cm from its best-fit "
            f"plane, more than the body threshold {warn_above_cm:g} cm: the planar catheter "
            f"model is only an approximation for this vessel",
            PlanarApproximationWarning,
            stacklevel=2,
        )

    return LoadedCenterline(
        "main",
        pts,
        rad,
        source=src,
        units=units,
        is_3d=is_3d,
        projected=projected,
        out_of_plane_cm=out_of_plane,
        plane_origin_cm=origin,
        plane_normal=normal,
        duplicates_removed=n_removed,
        resampled=resampled,
    )
