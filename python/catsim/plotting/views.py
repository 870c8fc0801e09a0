"""Where geometry is drawn: one x-y panel for a 2D run; for a 3D run three orthographic
projections (x-y, x-z, y-z) and a 3D axes view. And the lumen wall in each view.

A :class:`View` is one panel and the coordinates it shows; every drawing function of
the figures draws through :meth:`View.plot`, so that one piece of drawing code serves
2D and 3D runs. Points are (N, 2) in a 2D run and (N, 3) in a 3D one.

The lumen wall of a centerline with lumen radius ρ (per vertex) is drawn in an
orthographic projection as the projected centerline offset by ±ρ perpendicular to its
projected tangent: the outline of the envelope of the spheres of radius ρ centred on the
centerline (the maximum inscribed spheres of a VMTK centerline), whose projections are
discs. In the 3D axes view the wall is a translucent tube.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "PROJECTIONS",
    "View",
    "as_dim",
    "draw_lumen",
    "fit_views",
    "make_views",
    "tube_surface",
    "wall_lines",
]

#: The orthographic projections of a 3D run, as coordinate index pairs.
PROJECTIONS: tuple[tuple[int, int], ...] = ((0, 1), (0, 2), (1, 2))
_NAMES = "xyz"


@dataclass(frozen=True)
class View:
    """One panel: a matplotlib axes and the coordinate indices it shows.

    ``coords`` is a pair for a projection (``(0, 2)``: x horizontal, z vertical) and
    ``(0, 1, 2)`` for a 3D axes view.
    """

    ax: Any
    coords: tuple[int, ...]

    @property
    def is_3d(self) -> bool:
        return len(self.coords) == 3

    @property
    def name(self) -> str:
        """``"x-y"``, ``"x-z"``, ``"y-z"`` or ``"3D"``."""
        return "3D" if self.is_3d else "-".join(_NAMES[c] for c in self.coords)

    def plot(self, points: ArrayLike, *args: Any, **kwargs: Any) -> list[Any]:
        """``ax.plot`` of the shown coordinates of ``points`` ((N, dim) or (dim,))."""
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        return self.ax.plot(*(pts[:, c] for c in self.coords), *args, **kwargs)


def as_dim(points: ArrayLike, dim: int) -> NDArray[np.float64]:
    """``points`` ((N, 2) or (N, 3), or one point) with ``dim`` columns: a 2D point gains
    z = 0 (method.md section 7); 3D points are never cut to 2D (ValueError)."""
    pts = np.asarray(points, dtype=np.float64)
    have = pts.shape[-1]
    if have == dim:
        return pts
    if have == 2 and dim == 3:
        return np.concatenate([pts, np.zeros((*pts.shape[:-1], 1))], axis=-1)
    raise ValueError(f"points with {have} coordinates cannot be drawn in {dim}D")


def make_views(fig: Figure, dim: int, grid: Any = None) -> list[View]:
    """The panels of a ``dim``-D run in ``fig`` (or in the subplot spec ``grid``).

    2D: one x-y panel. 3D: a 2 x 2 grid, x-y (top view) and the 3D view on top, x-z and
    y-z below, each projection labelled with its axes in cm.
    """
    if dim == 2:
        ax = fig.add_subplot() if grid is None else fig.add_subplot(grid)
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        return [View(ax, (0, 1))]
    if dim != 3:
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    spec = grid.subgridspec(2, 2) if grid is not None else fig.add_gridspec(2, 2)
    views = []
    for cell, coords in ((spec[0, 0], (0, 1)), (spec[1, 0], (0, 2)), (spec[1, 1], (1, 2))):
        ax = fig.add_subplot(cell)
        ax.set_xlabel(f"{_NAMES[coords[0]]} (cm)")
        ax.set_ylabel(f"{_NAMES[coords[1]]} (cm)")
        views.append(View(ax, coords))
    ax3 = fig.add_subplot(spec[0, 1], projection="3d")
    ax3.set_xlabel("x (cm)")
    ax3.set_ylabel("y (cm)")
    ax3.set_zlabel("z (cm)")
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    views.insert(1, View(ax3, (0, 1, 2)))
    for view in views:
        if not view.is_3d:
            view.ax.set_title(f"{view.name} projection", fontsize=8)
    return views


def fit_views(views: Sequence[View], points: ArrayLike, margin: float = 0.08) -> None:
    """Limit every view to ``points`` (N, dim) plus a margin, equal scales on every axis."""
    pts = np.asarray(points, dtype=np.float64)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * float(max(hi - lo)) + 1e-9
    lo, hi = lo - pad, hi + pad
    for view in views:
        c = view.coords
        view.ax.set_xlim(lo[c[0]], hi[c[0]])
        view.ax.set_ylim(lo[c[1]], hi[c[1]])
        if view.is_3d:
            view.ax.set_zlim(lo[c[2]], hi[c[2]])
            view.ax.set_box_aspect(tuple(float(hi[k] - lo[k]) for k in c))
        else:
            view.ax.set_aspect("equal", adjustable="box")


def _smooth_directions(
    points: NDArray[np.float64], span: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per vertex: p(s + h) - p(s - h) along the curve (clamped to its ends), h = ``span``
    (the local radius): the direction of the tube there, steady on a densely sampled,
    noisy imaging centerline where neighbouring vertices are closer than its radius."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    ahead, behind = np.minimum(s + span, s[-1]), np.maximum(s - span, 0.0)
    at = [
        np.column_stack([np.interp(q, s, points[:, k]) for k in range(points.shape[1])])
        for q in (ahead, behind)
    ]
    return at[0] - at[1]


def wall_lines(
    points: ArrayLike, radius: ArrayLike, coords: tuple[int, int]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two sides of the lumen wall in the projection on ``coords``, each (N, 2).

    The projected centerline offset by ± the radius along the in-view left normal of
    the tube's direction (the chord from s − ρ to s + ρ, projected); NaN where the
    centerline runs along the viewing direction (the wall there is a disc, drawn by its
    neighbours).
    """
    full = np.asarray(points, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    pts = full[:, list(coords)]
    d = _smooth_directions(full, r)[:, list(coords)]
    norm = np.linalg.norm(d, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = d / norm[:, None]
    t[norm <= 1e-9 * (2.0 * r)] = np.nan
    normal = np.column_stack([-t[:, 1], t[:, 0]])
    return pts + r[:, None] * normal, pts - r[:, None] * normal


def tube_surface(points: ArrayLike, radius: ArrayLike, around: int = 16) -> NDArray[np.float64]:
    """The lumen wall as a tube around a 3D centerline: points (N, around, 3).

    The circle at each vertex lies in the plane normal to the tube's direction there
    (the chord from s − ρ to s + ρ), oriented by a normal carried along the centerline
    by projection (a discrete parallel transport).
    """
    pts = np.asarray(points, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    d = _smooth_directions(pts, r)
    size = np.linalg.norm(d, axis=1)
    t = np.where(size[:, None] > 0.0, d / np.maximum(size, 1e-300)[:, None], [0.0, 0.0, 1.0])
    seed = np.eye(3)[int(np.argmin(np.abs(t[0])))]
    normal = np.empty_like(pts)
    n = seed - (seed @ t[0]) * t[0]
    for i in range(len(pts)):
        n = n - (n @ t[i]) * t[i]
        size = np.linalg.norm(n)
        if size < 1e-12:  # the tangent turned onto the carried normal: start afresh
            seed = np.eye(3)[int(np.argmin(np.abs(t[i])))]
            n = seed - (seed @ t[i]) * t[i]
            size = np.linalg.norm(n)
        n = n / size
        normal[i] = n
    binormal = np.cross(t, normal)
    angle = np.linspace(0.0, 2.0 * np.pi, around)
    ring = (
        np.cos(angle)[None, :, None] * normal[:, None, :]
        + np.sin(angle)[None, :, None] * (binormal[:, None, :])
    )
    return pts[:, None, :] + r[:, None, None] * ring


def draw_lumen(
    views: Sequence[View],
    points: ArrayLike,
    radius: ArrayLike,
    *,
    colour: Any = "0.55",
    label: str | None = "lumen wall",
) -> None:
    """The lumen wall of one centerline ((N, dim) points, (N,) radii, cm) in every view."""
    pts = np.asarray(points, dtype=np.float64)
    first = True
    for view in views:
        if view.is_3d:
            tube = tube_surface(pts, radius)
            view.ax.plot_surface(
                tube[..., 0],
                tube[..., 1],
                tube[..., 2],
                color=colour,
                alpha=0.15,
                linewidth=0,
                shade=False,
            )
            continue
        coords = (view.coords[0], view.coords[1])
        for k, side in enumerate(wall_lines(pts, radius, coords)):
            view.ax.plot(
                side[:, 0],
                side[:, 1],
                color=colour,
                lw=0.7,
                zorder=0.5,
                label=label if (first and k == 0) else None,
            )
        first = False
