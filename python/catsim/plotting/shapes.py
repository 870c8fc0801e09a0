"""Catheter shapes over the centerline: a figure of every k-th step, and a GIF.

A 2D run draws one x-y panel; a 3D run draws the x-y, x-z and y-z projections and a
3D axes view (:func:`catsim.plotting.views.make_views`), the GIF too.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.cm
import matplotlib.colors
import numpy as np
from matplotlib.figure import Figure

from catsim.io.results import RunResults
from catsim.plotting.geometry import (
    TrajectoryGeometry,
    default_every,
    draw_vessel,
    geometry_figsize,
    mark_failure,
    trajectory_geometry,
    zoom,
)
from catsim.plotting.style import figure, style
from catsim.plotting.tree import design_label
from catsim.plotting.views import make_views

__all__ = ["animate_branch", "animate_geometry", "draw_shapes", "plot_shapes"]


def _outcome(geo: TrajectoryGeometry) -> str:
    if geo.track.success:
        return "success"
    return f"failed at step {geo.track.failure.step}" if geo.track.failure else "incomplete"


def _design(geo: TrajectoryGeometry) -> str:
    return design_label((geo.track.n_actuators, getattr(geo.track, "pattern", None)))


def plot_shapes(data: RunResults, n: int, branch: str, every: int | None = None) -> Figure:
    """Catheter shapes at every ``every``-th step drawn over the centerline.

    Shapes are coloured by step (colour bar); the initial straight catheter in the
    access vessel and the last step are always drawn. A failing target is marked
    with a red cross; a lumen wall, where the vessel has radii, is drawn on both
    sides of the centerline.

    Parameters
    ----------
    data : RunResults
        The results.
    n : int
        Actuator count.
    branch : str
        Branch id.
    every : int, optional
        Step interval (default: about 12 shapes).
    """
    if every is not None and int(every) < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    return draw_shapes(trajectory_geometry(data, n, branch), every)


def draw_shapes(geo: TrajectoryGeometry, every: int | None = None) -> Figure:
    """The shapes figure of :func:`plot_shapes` from a trajectory's geometry."""
    k = geo.track.steps_completed
    every = default_every(k) if every is None else int(every)
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    shown = sorted(set(range(0, k + 1, every)) | {k})
    with style():
        fig = figure(figsize=geometry_figsize(geo, side=5.0, extra_width=2.0, extra_height=1.6))
        views = make_views(fig, geo.dim)
        draw_vessel(views, geo)
        cmap = matplotlib.colormaps["plasma"]
        # Stop short of plasma's pale yellow end, which vanishes on white paper.
        norm = matplotlib.colors.Normalize(vmin=0, vmax=max(k, 1) / 0.9)
        for view in views:
            for t in shown:
                colour = cmap(norm(t)) if t else "0.5"
                view.plot(
                    geo.shapes[t],
                    color=colour,
                    lw=2.0,
                    alpha=0.9,
                    solid_capstyle="round",
                    zorder=3,
                )
                view.plot(geo.bases[t], "s", color=colour, ms=3, zorder=4)
            view.plot(
                geo.tips[1:],
                ".",
                color="k",
                ms=2.5,
                zorder=5,
                label="tip after each step" if view is views[0] else None,
            )
        mark_failure(views, geo)
        ax = views[0].ax
        ax.plot([], [], color="0.5", lw=2.0, label="catheter (step 0: initial)")
        ax.plot([], [], "s", color="0.5", ms=3, ls="", label="catheter base")
        sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
        bar = fig.colorbar(
            sm, ax=ax if geo.dim == 2 else [v.ax for v in views], label="step", shrink=0.8
        )
        bar.ax.set_ylim(0, max(k, 1))
        bar.ax.yaxis.get_major_locator().set_params(integer=True)
        zoom(views, geo)
        handles, labels = ax.get_legend_handles_labels()
        title = (
            f"branch {geo.track.branch}, {_design(geo)}: {_outcome(geo)}, "
            f"{k} / {geo.track.n_targets} steps\n"
            f"catheter shown every {every} step{'s' if every != 1 else ''}"
        )
        # Below the panels, centred on the figure (a narrow branch has a narrow panel).
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=2 if geo.dim == 2 else 3,
            frameon=False,
        )
        if geo.dim == 2:
            ax.set_title(title)
        else:
            fig.suptitle(title)
    return fig


def animate_branch(
    data: RunResults,
    n: int,
    branch: str,
    path: str | Path,
    *,
    fps: float = 5.0,
    max_frames: int = 150,
    dpi: float = 100.0,
) -> Path:
    """Write a GIF of the catheter moving along ``branch`` (one frame per step).

    Long trajectories are subsampled to at most ``max_frames`` frames (the last
    step is always shown). Uses matplotlib's PillowWriter. A 3D run shows the three
    projections and the 3D view, which turns slowly about the vertical axis.

    Returns
    -------
    Path
        The GIF written.
    """
    return animate_geometry(
        trajectory_geometry(data, n, branch), path, fps=fps, max_frames=max_frames, dpi=dpi
    )


def animate_geometry(
    geo: TrajectoryGeometry,
    path: str | Path,
    *,
    fps: float = 5.0,
    max_frames: int = 150,
    dpi: float = 100.0,
) -> Path:
    """The GIF of :func:`animate_branch` from a trajectory's geometry."""
    from matplotlib.animation import PillowWriter

    k = geo.track.steps_completed
    frames = sorted(set(np.linspace(0, k, min(k + 1, max_frames)).round().astype(int)) | {k})
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with style():
        size = geometry_figsize(geo, side=4.0, extra_width=1.0, extra_height=1.2)
        fig = figure(figsize=size, dpi=dpi)
        views = make_views(fig, geo.dim)
        draw_vessel(views, geo)
        mark_failure(views, geo)
        moving = []
        for view in views:
            first = view is views[0]
            (trail,) = view.plot(
                geo.tips[:1],
                "-",
                color="C1",
                lw=0.8,
                alpha=0.7,
                label="tip path" if first else None,
            )
            (body,) = view.plot(
                geo.shapes[0],
                color="C3",
                lw=2.5,
                solid_capstyle="round",
                zorder=4,
                label="catheter" if first else None,
            )
            (tip,) = view.plot(geo.shapes[0][-1], "o", color="C3", ms=4, zorder=5)
            (target,) = view.plot(
                geo.tips[0],
                "o",
                ms=6,
                mfc="none",
                mec="C0",
                mew=1.2,
                zorder=5,
                label="current target" if first else None,
            )
            target.set_visible(False)
            moving.append((view, trail, body, tip, target))
        zoom(views, geo)
        ax = views[0].ax
        if geo.dim == 2:
            ax.legend(
                loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=2, frameon=False, fontsize=7
            )
            title = ax.set_title("")
        else:
            handles, labels = ax.get_legend_handles_labels()
            fig.legend(handles, labels, loc="outside lower center", ncols=3, frameon=False)
            title = fig.suptitle("")
        writer = PillowWriter(fps=fps)
        with writer.saving(fig, str(out), dpi):
            for i, t in enumerate(frames):
                shape = geo.shapes[t]
                for view, trail, body, tip, target in moving:
                    _set(view.coords, body, shape)
                    _set(view.coords, tip, shape[-1:])
                    _set(view.coords, trail, geo.tips[: t + 1])
                    if t > 0 and t - 1 < len(geo.targets):
                        _set(view.coords, target, geo.targets[t - 1 : t])
                        target.set_visible(True)
                    if view.is_3d:
                        view.ax.view_init(elev=25.0, azim=-60.0 + 90.0 * i / max(len(frames), 1))
                title.set_text(
                    f"branch {geo.track.branch}, {_design(geo)}: step {t} / {geo.track.n_targets}"
                )
                writer.grab_frame()
    return out


def _set(coords: tuple[int, ...], line: object, points: np.ndarray) -> None:
    """Move a line of a view to ``points`` (its shown coordinates)."""
    pts = np.atleast_2d(points)
    if len(coords) == 3:
        line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])  # type: ignore[attr-defined]
    else:
        line.set_data(pts[:, coords[0]], pts[:, coords[1]])  # type: ignore[attr-defined]
