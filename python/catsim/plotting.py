"""Figures from results folders (``results.json``), never from live objects only.

Every function takes the :class:`~catsim.io.results.RunResults` returned by
:func:`catsim.io.load_results` (or built by :meth:`RunResults.from_selection`) and
returns a matplotlib
:class:`~matplotlib.figure.Figure` or writes files. Figures are built on the Agg
canvas directly, without :mod:`matplotlib.pyplot`: no screen, no global state.

* :func:`plot_tree` -- the vessel with each branch coloured by the smallest
  actuator count that tracks it (grey: none).
* :func:`plot_shapes` -- catheter shapes at every k-th step over the centerline.
* :func:`plot_plan` -- moments, insertion depth and distances per step, with the
  thresholds.
* :func:`animate_branch` -- a GIF of the catheter moving along a branch.
* :func:`make_figures` -- all of the above, as PNG and SVG files.

Figures draw the records: a catheter shape is the arc chain of a step's recorded
moments from its recorded base pose (method.md sections 1-2). See
:func:`trajectory_geometry`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.cm
import matplotlib.colors
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from catsim.io.results import RunResults
from catsim.planning.records import TrackResult

__all__ = [
    "TrajectoryGeometry",
    "animate_branch",
    "first_success",
    "make_figures",
    "plot_plan",
    "plot_shapes",
    "plot_tree",
    "save_figure",
    "trajectory_geometry",
]

#: Matplotlib settings for print-quality figures (applied while drawing and saving).
STYLE = {
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "svg.fonttype": "none",  # SVG text stays editable text
    "savefig.dpi": 200.0,
}

NONE_COLOUR = "0.6"
TRUNK_COLOUR = "0.25"


@contextmanager
def _style() -> Iterator[None]:
    with matplotlib.rc_context(STYLE):
        yield


def _figure(**kwargs: Any) -> Figure:
    fig = Figure(layout="constrained", **kwargs)
    FigureCanvasAgg(fig)  # an Agg canvas: PNG, SVG and GIF frames without a display
    return fig


def _count_colours(counts: Sequence[int]) -> dict[int, Any]:
    cmap = matplotlib.colormaps["viridis"]
    k = len(counts)
    # Stay off viridis' light yellow end, which vanishes on white paper.
    return {n: cmap(0.85 * i / max(k - 1, 1)) for i, n in enumerate(counts)}


def first_success(data: RunResults) -> dict[str, int | None]:
    """For each branch, the smallest actuator count that tracked it (None: none did)."""
    tracks = data.tracks
    out: dict[str, int | None] = {}
    for b in data.branch_ids:
        ok = [n for n in sorted(tracks) if b in tracks[n] and tracks[n][b].success]
        out[b] = ok[0] if ok else None
    return out


# -------------------------------------------------------------------------------- tree


def plot_tree(data: RunResults) -> Figure:
    """The vessel, each branch coloured by the first actuator count that tracks it.

    Leaf segments (the part of a branch it shares with no other) carry the colour,
    with a dot at the branch end; shared segments are drawn dark grey. Branches no
    tried count tracks are grey ("none").

    Parameters
    ----------
    data : dict
        A results dict (:func:`catsim.results.load_results`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    scenario = data.build_scenario()
    vessel = scenario.vessel
    counts = sorted(data.actuator_counts)
    colours = _count_colours(counts)
    first = first_success(data)
    tracked = set(data.branch_ids)
    with _style():
        fig = _figure(figsize=(7.5, 5.0))
        ax = fig.add_subplot()
        leaf_ids = {b.id for b in vessel.branches}
        single = len(vessel.branches) == 1
        segment_ids = {s.id for s in vessel.segments}
        for seg in vessel.segments:
            if not single and seg.id not in leaf_ids:
                ax.plot(
                    seg.points[:, 0],
                    seg.points[:, 1],
                    color=TRUNK_COLOUR,
                    lw=1.2,
                    solid_capstyle="round",
                    zorder=1,
                )
        for branch in vessel.branches:
            if branch.id not in tracked:
                colour, lw = "0.85", 1.0
            else:
                n = first.get(branch.id)
                colour, lw = (NONE_COLOUR if n is None else colours[n]), 2.2
            if single:
                pts = branch.points
            elif branch.id in segment_ids:
                pts = vessel.segment(branch.id).points
            else:  # a hand-built vessel: colour the last piece of the branch
                pts = branch.points[-2:]
            ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=lw, solid_capstyle="round", zorder=2)
            ax.plot(*branch.points[-1], "o", color=colour, ms=3.5, zorder=3)
            if len(vessel.branches) <= 32:
                ax.annotate(
                    branch.id,
                    branch.points[-1],
                    xytext=(3, 2),
                    textcoords="offset points",
                    fontsize=6.5,
                    color="0.2",
                )
        ax.plot(*vessel.branches[0].points[0], "k^", ms=6, zorder=4)
        handles = []
        for n in counts:
            k = sum(1 for b in tracked if first.get(b) == n)
            handles.append(
                Line2D(
                    [],
                    [],
                    color=colours[n],
                    lw=2.2,
                    label=f"{n} actuator{'s' if n != 1 else ''} ({k})",
                )
            )
        k_none = sum(1 for b in tracked if first.get(b) is None)
        handles.append(
            Line2D(
                [], [], color=NONE_COLOUR, lw=2.2, label=f"none up to n = {max(counts)} ({k_none})"
            )
        )
        if len(tracked) < len(vessel.branches):
            handles.append(Line2D([], [], color="0.85", lw=1.0, label="not tracked"))
        handles.append(Line2D([], [], color="k", marker="^", ls="", label="vessel start"))
        ax.legend(
            handles=handles,
            title="first actuator count\nthat tracks the branch\n(number of branches)",
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            frameon=False,
            alignment="left",
        )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        status = "" if data.complete else " (interrupted run: partial)"
        sel = data.selected_actuators
        ax.set_title(
            f"{scenario.name}: {len(vessel.branches)} branches, selected design "
            f"{'none' if sel is None else f'n = {sel}'}{status}"
        )
    return fig


# ---------------------------------------------------------------------- one trajectory


@dataclass(frozen=True)
class TrajectoryGeometry:
    """What the figures of one planned trajectory draw, read from its records.

    Attributes
    ----------
    track : TrackResult
        The plan, as read from the results (with the base pose of every step).
    vessel : list of ndarray (m, 2)
        The points of every vessel segment, drawn as context (cm).
    centerline : ndarray (N, 2)
        The branch centerline (cm).
    access : ndarray (2, 2)
        The straight access segment before the centerline start (cm).
    targets : ndarray (T, 2)
        All nominal points of the branch, reached or not (cm).
    bases : ndarray (k + 1, 2)
        Base point before step 1 and after each completed step (cm).
    headings : ndarray (k + 1,)
        Base headings (rad).
    shapes : list of ndarray (m, 2)
        Catheter shapes, initial state first (cm).
    tips : ndarray (k + 1, 2)
        The initial tip and the recorded tip after each step (cm).
    """

    track: TrackResult
    vessel: list[NDArray[np.float64]]
    centerline: NDArray[np.float64]
    access: NDArray[np.float64]
    targets: NDArray[np.float64]
    bases: NDArray[np.float64]
    headings: NDArray[np.float64]
    shapes: list[NDArray[np.float64]]
    tips: NDArray[np.float64]


def trajectory_geometry(
    data: RunResults, n: int, branch: str, samples: int = 81
) -> TrajectoryGeometry:
    """The catheter shapes, base poses, tips and targets of one trajectory.

    Each shape is the catheter of the run's design (:meth:`Catheter.from_spec`)
    drawn with :meth:`Catheter.shape` from a step's recorded moments and base pose;
    the initial state, the extended path and the nominal points are the tracker's
    own (:meth:`Tracker.from_scenario`). Files written before the base pose was
    recorded get it from :func:`catsim.io.legacy.with_base_poses`.

    Parameters
    ----------
    data : RunResults
        The results.
    n : int
        Actuator count.
    branch : str
        Branch id.
    samples : int
        Points per catheter shape.
    """
    from catsim.io.legacy import with_base_poses
    from catsim.planning.tracking import Tracker

    scenario = data.build_scenario()
    # Geometry only: no step is solved, so the tracker needs no optimiser.
    tracker = Tracker.from_scenario(scenario, int(n), branch, optimizer=None)  # type: ignore[arg-type]
    track = with_base_poses(data.track(n, branch), tracker)
    start = tracker.initial_state()
    moments = [start.moments] + [np.asarray(r.moments) for r in track.steps]
    bases = [start.base] + [np.asarray(r.base) for r in track.steps]
    headings = [start.heading] + [r.base_heading for r in track.steps]
    catheter = tracker.catheter
    arc = np.linspace(0.0, catheter.length, samples)
    shapes = [
        catheter.shape(m, arc, base=b, heading=h)
        for m, b, h in zip(moments, bases, headings, strict=True)
    ]
    tip0, _ = tracker.tip(start)
    return TrajectoryGeometry(
        track=track,
        vessel=[seg.points for seg in scenario.vessel.segments],
        centerline=np.asarray(scenario.vessel.branch(branch).points),
        access=np.vstack([tracker.path.points[0], tracker.path.points[1]]),
        targets=np.asarray(tracker.target_points).reshape(-1, 2),
        bases=np.array(bases),
        headings=np.array(headings),
        shapes=shapes,
        tips=np.array([tip0] + [r.tip for r in track.steps]).reshape(-1, 2),
    )


def _default_every(k: int) -> int:
    return max(1, math.ceil(k / 12))


def _draw_vessel(ax: Any, geo: TrajectoryGeometry, context: bool = True) -> None:
    if context:
        for points in geo.vessel:
            ax.plot(points[:, 0], points[:, 1], color="0.85", lw=1.0, zorder=0)
    ax.plot(
        geo.access[:, 0],
        geo.access[:, 1],
        color="0.35",
        lw=1.2,
        ls="--",
        zorder=1,
        label="access vessel",
    )
    ax.plot(
        geo.centerline[:, 0],
        geo.centerline[:, 1],
        color="0.2",
        lw=1.4,
        zorder=1,
        label=f"centerline, branch {geo.track.branch}",
    )
    ax.plot(
        geo.targets[:, 0],
        geo.targets[:, 1],
        "o",
        ms=2.5,
        mfc="white",
        mec="0.2",
        mew=0.7,
        zorder=2,
        label="nominal points",
    )


def _mark_failure(ax: Any, geo: TrajectoryGeometry) -> None:
    f = geo.track.failure
    if f is not None and f.step - 1 < len(geo.targets):
        q = geo.targets[f.step - 1]
        ax.plot(
            *q, "x", color="crimson", ms=8, mew=2, zorder=6, label=f"failed target (step {f.step})"
        )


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
    every = _default_every(k) if every is None else int(every)
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    shown = sorted(set(range(0, k + 1, every)) | {k})
    with _style():
        fig = _figure(figsize=_geometry_figsize(geo, side=5.0, extra_width=2.0, extra_height=1.6))
        ax = fig.add_subplot()
        _draw_vessel(ax, geo)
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
        _mark_failure(ax, geo)
        ax.plot([], [], color="0.5", lw=2.0, label="catheter (step 0: initial)")
        ax.plot([], [], "s", color="0.5", ms=3, ls="", label="catheter base")
        sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
        bar = fig.colorbar(sm, ax=ax, label="step", shrink=0.8)
        bar.ax.set_ylim(0, max(k, 1))
        bar.ax.yaxis.get_major_locator().set_params(integer=True)
        _zoom(ax, geo)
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


def _geometry_figsize(
    geo: TrajectoryGeometry, side: float, extra_width: float, extra_height: float
) -> tuple[float, float]:
    """A figure size whose plot area (longer side ``side`` inches) follows the
    trajectory's aspect ratio, plus room for labels, colour bar and legend."""
    pts = np.vstack([geo.access, geo.centerline, *geo.shapes])
    span = np.ptp(pts, axis=0) + 1e-9
    ratio = float(np.clip(span[1] / span[0], 0.4, 2.5))
    w, h = (side / ratio, side) if ratio >= 1.0 else (side, side * ratio)
    return max(w + extra_width, 4.8), h + extra_height


def _zoom(ax: Any, geo: TrajectoryGeometry, margin: float = 0.08) -> None:
    """Limit the view to the branch and its catheter, not the whole tree."""
    pts = np.vstack([geo.access, geo.centerline, *geo.shapes])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * float(max(hi - lo)) + 1e-9
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")


def plot_plan(data: RunResults, n: int, branch: str) -> Figure:
    """The plan of one trajectory per step: moments, insertion, distances.

    Three panels over the step index: the moment of each actuator (N·m); the
    insertion depth (left axis) and the insertion step (right axis), in cm; d_tip,
    d_body_mean and d_body_max (cm) with the tip and body thresholds as horizontal
    lines. At a failing step the best distances found are marked with crosses.
    """
    track = data.track(n, branch)
    tracking = data.scenario["tracking"]
    tip_limit = float(tracking["tip_threshold_cm"])
    body_limit = float(tracking["body_threshold_cm"])
    metric = tracking.get("body_metric", "max")
    steps = np.array([s.step for s in track.steps], dtype=float)
    # Step 0 is the initial state: moments zero, depth zero (method.md section 2).
    steps0 = np.concatenate([[0.0], steps])
    moments = np.vstack(
        [np.zeros((1, int(n))), np.array([s.moments for s in track.steps]).reshape(-1, int(n))]
    )
    depth = np.concatenate([[0.0], [s.depth for s in track.steps]])
    outside: dict[str, Any] = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "frameon": False}
    with _style():
        fig = _figure(figsize=(7.5, 6.5))
        ax_m, ax_d, ax_e = fig.subplots(3, 1, sharex=True)
        colours = matplotlib.colormaps["tab10"]
        for i in range(int(n)):
            ax_m.plot(
                steps0,
                moments[:, i],
                "-o",
                ms=2.5,
                lw=1.2,
                color=colours(i % 10),
                label=f"$M_{{{i + 1}}}$",
            )
        ax_m.axhline(0.0, color="0.3", lw=0.6)
        ax_m.set_ylabel("moment (N·m)")
        ax_m.legend(**outside)
        ax_m.set_title(f"branch {branch}, {n} actuator{'s' if n != 1 else ''}: plan per step")

        # The insertion step is ~100x smaller than the depth: its own axis on the right.
        ax_s = ax_d.twinx()
        ax_s.grid(False)
        ax_s.bar(
            steps,
            [s.insertion_step for s in track.steps],
            width=0.6,
            color="0.75",
            label="insertion step Δd (right)",
        )
        ax_s.set_ylabel("insertion step Δd (cm)")
        ax_d.plot(steps0, depth, "-o", ms=2.5, lw=1.2, color="C0", label="insertion depth d (left)")
        ax_d.set_zorder(ax_s.get_zorder() + 1)  # the depth line above the bars
        ax_d.patch.set_visible(False)
        ax_d.set_ylabel("insertion depth d (cm)")
        ax_d.set_ylim(bottom=0.0)
        handles = ax_d.get_legend_handles_labels()[0] + ax_s.get_legend_handles_labels()[0]
        ax_d.legend(handles=handles, **{**outside, "bbox_to_anchor": (1.1, 1.0)})

        for key, marker, colour, label in (
            ("d_tip", "-o", "C3", "$d_{tip}$"),
            ("d_body_mean", "-s", "C0", "$d_{body}$ mean"),
            ("d_body_max", "-^", "C2", "$d_{body}$ max"),
        ):
            values = [getattr(s, key) for s in track.steps]
            ax_e.plot(steps, values, marker, ms=2.5, lw=1.2, color=colour, label=label)
        body_colour = "C2" if metric == "max" else "C0"
        ax_e.axhline(
            tip_limit, color="C3", ls="--", lw=1.0, label=f"tip threshold {tip_limit:g} cm"
        )
        ax_e.axhline(
            body_limit,
            color=body_colour,
            ls="--",
            lw=1.0,
            label=f"body threshold ({metric}) {body_limit:g} cm",
        )
        f = track.failure
        if f is not None:
            for value, colour in ((f.d_tip, "C3"), (f.d_body_mean, "C0"), (f.d_body_max, "C2")):
                if math.isfinite(value):
                    ax_e.plot(f.step, value, "x", color=colour, ms=7, mew=2)
            ax_e.plot(
                [], [], "x", color="k", ms=7, mew=2, label=f"best found at failing step {f.step}"
            )
            for ax in (ax_m, ax_d, ax_e):
                ax.axvline(f.step, color="crimson", lw=0.8, alpha=0.6)
        ax_e.set_ylim(bottom=0.0)
        ax_e.set_ylabel("distance (cm)")
        ax_e.set_xlabel("step")
        ax_e.legend(**outside)
        last = max(track.n_targets, 1)
        ax_e.set_xlim(-0.6, last + 0.6)
        ax_e.xaxis.get_major_locator().set_params(integer=True)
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
    with _style():
        size = _geometry_figsize(geo, side=4.0, extra_width=1.0, extra_height=1.2)
        fig = _figure(figsize=size, dpi=dpi)
        ax = fig.add_subplot()
        _draw_vessel(ax, geo)
        _mark_failure(ax, geo)
        (trail,) = ax.plot([], [], "-", color="C1", lw=0.8, alpha=0.7, label="tip path")
        (body,) = ax.plot(
            [], [], color="C3", lw=2.5, solid_capstyle="round", zorder=4, label="catheter"
        )
        (tip,) = ax.plot([], [], "o", color="C3", ms=4, zorder=5)
        (target,) = ax.plot(
            [], [], "o", ms=6, mfc="none", mec="C0", mew=1.2, zorder=5, label="current target"
        )
        _zoom(ax, geo)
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


# ------------------------------------------------------------------------------- files


def save_figure(
    fig: Figure, stem: str | Path, formats: Sequence[str] = ("png", "svg")
) -> list[Path]:
    """Save ``fig`` as ``stem.<format>`` for each format; returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    with _style():
        for fmt in formats:
            path = stem.with_name(f"{stem.name}.{fmt}")
            fig.savefig(path, format=fmt)
            written.append(path)
    return written


def make_figures(
    data: RunResults,
    out_dir: str | Path,
    *,
    n: int,
    branch: str,
    every: int | None = None,
    animate: str | None = None,
) -> list[Path]:
    """Write the tree figure, the shapes and plan figures of (``n``, ``branch``) and,
    with ``animate`` = a branch id, the GIF of that branch.

    Returns
    -------
    list of Path
        Every file written.
    """
    out = Path(out_dir)
    written = save_figure(plot_tree(data), out / "tree")
    tag = f"n{int(n)}_{branch}"
    written += save_figure(plot_shapes(data, n, branch, every), out / f"shapes_{tag}")
    written += save_figure(plot_plan(data, n, branch), out / f"plan_{tag}")
    if animate is not None:
        written.append(animate_branch(data, n, animate, out / f"animation_n{int(n)}_{animate}.gif"))
    return written
