"""Catheter shapes over the centerline: a figure of every k-th step, and a GIF."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.cm
import matplotlib.colors
import numpy as np
from matplotlib.figure import Figure

from catsim.io.results import RunResults
from catsim.plotting.geometry import (
    default_every,
    draw_vessel,
    geometry_figsize,
    mark_failure,
    trajectory_geometry,
    zoom,
)
from catsim.plotting.style import figure, style

__all__ = ["animate_branch", "plot_shapes"]


def plot_shapes(data: RunResults, n: int, branch: str, every: int | None = None) -> Figure:
    """Catheter shapes at every ``every``-th step drawn over the centerline.

    Shapes are coloured by step (colour bar); the initial straight catheter in the
    access vessel and the last step are always drawn. A failing target is marked
    with a red cross.

    Parameters
    ----------
    data : dict
        A results dict.
    n : int
        Actuator count.
    branch : str
        Branch id.
    every : int, optional
        Step interval (default: about 12 shapes).
    """
    geo = trajectory_geometry(data, n, branch)
    k = geo.track.steps_completed
    every = default_every(k) if every is None else int(every)
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    shown = sorted(set(range(0, k + 1, every)) | {k})
    with style():
        fig = figure(figsize=geometry_figsize(geo, side=5.0, extra_width=2.0, extra_height=1.6))
        ax = fig.add_subplot()
        draw_vessel(ax, geo)
        cmap = matplotlib.colormaps["plasma"]
        # Stop short of plasma's pale yellow end, which vanishes on white paper.
        norm = matplotlib.colors.Normalize(vmin=0, vmax=max(k, 1) / 0.9)
        for t in shown:
            shape = geo.shapes[t]
            ax.plot(
                shape[:, 0],
                shape[:, 1],
                color=cmap(norm(t)) if t else "0.5",
                lw=2.0,
                alpha=0.9,
                solid_capstyle="round",
                zorder=3,
            )
            ax.plot(*geo.bases[t], "s", color=cmap(norm(t)) if t else "0.5", ms=3, zorder=4)
        ax.plot(
            geo.tips[1:, 0],
            geo.tips[1:, 1],
            ".",
            color="k",
            ms=2.5,
            zorder=5,
            label="tip after each step",
        )
        mark_failure(ax, geo)
        ax.plot([], [], color="0.5", lw=2.0, label="catheter (step 0: initial)")
        ax.plot([], [], "s", color="0.5", ms=3, ls="", label="catheter base")
        sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
        bar = fig.colorbar(sm, ax=ax, label="step", shrink=0.8)
        bar.ax.set_ylim(0, max(k, 1))
        bar.ax.yaxis.get_major_locator().set_params(integer=True)
        zoom(ax, geo)
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncols=2, frameon=False)
        outcome = (
            "success"
            if geo.track.success
            else (f"failed at step {geo.track.failure.step}" if geo.track.failure else "incomplete")
        )
        ax.set_title(
            f"branch {branch}, {n} actuator{'s' if n != 1 else ''}: {outcome}, "
            f"{k} / {geo.track.n_targets} steps\n"
            f"catheter shown every {every} step{'s' if every != 1 else ''}"
        )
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
    step is always shown). Uses matplotlib's PillowWriter.

    Returns
    -------
    Path
        The GIF written.
    """
    from matplotlib.animation import PillowWriter

    geo = trajectory_geometry(data, n, branch)
    k = geo.track.steps_completed
    frames = sorted(set(np.linspace(0, k, min(k + 1, max_frames)).round().astype(int)) | {k})
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with style():
        size = geometry_figsize(geo, side=4.0, extra_width=1.0, extra_height=1.2)
        fig = figure(figsize=size, dpi=dpi)
        ax = fig.add_subplot()
        draw_vessel(ax, geo)
        mark_failure(ax, geo)
        (trail,) = ax.plot([], [], "-", color="C1", lw=0.8, alpha=0.7, label="tip path")
        (body,) = ax.plot(
            [], [], color="C3", lw=2.5, solid_capstyle="round", zorder=4, label="catheter"
        )
        (tip,) = ax.plot([], [], "o", color="C3", ms=4, zorder=5)
        (target,) = ax.plot(
            [], [], "o", ms=6, mfc="none", mec="C0", mew=1.2, zorder=5, label="current target"
        )
        zoom(ax, geo)
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        ax.legend(
            loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=2, frameon=False, fontsize=7
        )
        title = ax.set_title("")
        writer = PillowWriter(fps=fps)
        with writer.saving(fig, str(out), dpi):
            for t in frames:
                shape = geo.shapes[t]
                body.set_data(shape[:, 0], shape[:, 1])
                tip.set_data([shape[-1, 0]], [shape[-1, 1]])
                trail.set_data(geo.tips[: t + 1, 0], geo.tips[: t + 1, 1])
                if t > 0:
                    target.set_data([geo.targets[t - 1, 0]], [geo.targets[t - 1, 1]])
                title.set_text(
                    f"branch {branch}, {n} actuator{'s' if n != 1 else ''}: "
                    f"step {t} / {geo.track.n_targets}"
                )
                writer.grab_frame()
    return out
