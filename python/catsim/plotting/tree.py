"""The tree figure: each branch coloured by the first actuator count that tracks it.

2D vessels draw one x-y panel; 3D vessels the three orthographic projections and a 3D
view (:mod:`catsim.plotting.views`). Branches with lumen radii get their lumen wall and,
where the lumen is narrower than the catheter, a red mark at the narrowest vertex.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from catsim.io.results import RunResults
from catsim.plotting.style import NONE_COLOUR, TRUNK_COLOUR, count_colours, figure, style
from catsim.plotting.views import as_dim, draw_lumen, fit_views, make_views

__all__ = ["design_label", "draw_tree", "first_success", "plot_tree", "run_designs"]


def design_label(key: Any) -> str:
    """``"2 actuators"`` for a count (or a planar design); ``"2 actuators, helical"`` for
    a design with another bending pattern (a key with a ``pattern``, or a pair)."""
    if isinstance(key, tuple):
        n, pattern = int(key[0]), key[1]
    else:
        n, pattern = int(key), getattr(key, "pattern", None)
    text = f"{n} actuator{'s' if n != 1 else ''}"
    return text if pattern in (None, "planar") else f"{text}, {pattern}"


def run_designs(data: RunResults) -> list[Any]:
    """The run's designs in table order: its ``designs`` when it has bending patterns
    (method.md section 7), else its actuator counts."""
    designs = list(getattr(data, "designs", ()) or ())
    return designs or sorted(data.actuator_counts)


def first_success(data: RunResults) -> dict[str, Any]:
    """For each branch, the first design (smallest actuator count, then the run's
    pattern order) that tracked it (None: none did)."""
    tracks = data.tracks
    order = [d for d in run_designs(data) if d in tracks] or sorted(tracks)
    out: dict[str, Any] = {}
    for b in data.branch_ids:
        ok = [n for n in order if b in tracks[n] and tracks[n][b].success]
        out[b] = ok[0] if ok else None
    return out


def plot_tree(data: RunResults) -> Figure:
    """The vessel, each branch coloured by the first actuator count that tracks it.

    Leaf segments (the part of a branch it shares with no other) carry the colour,
    with a dot at the branch end; shared segments are drawn dark grey. Branches no
    tried count tracks are grey ("none").

    Parameters
    ----------
    data : RunResults
        The results (:func:`catsim.io.load_results`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    scenario = data.build_scenario()
    status = "" if data.complete else " (interrupted run: partial)"
    sel = data.selected_actuators
    title = (
        f"{scenario.name}: {len(scenario.vessel.branches)} branches, selected design "
        f"{'none' if sel is None else f'n = {sel}'}{status}"
    )
    return draw_tree(
        scenario.vessel,
        first=first_success(data),
        counts=run_designs(data),
        tracked=set(data.branch_ids),
        title=title,
        catheter_radius=scenario.catheter.radius_cm,
    )


def _dim(vessel: Any) -> int:
    return max(np.shape(b.points)[1] for b in vessel.branches)


def _new_part(points: np.ndarray, drawn: Sequence[np.ndarray]) -> int:
    """The first vertex of ``points`` from which a wall is still to be drawn: one before
    the end of the longest prefix it shares exactly with a branch already drawn."""
    best = 0
    for other in drawn:
        m = min(len(points), len(other))
        same = np.all(points[:m] == other[:m], axis=1)
        k = m if same.all() else int(np.argmin(same))
        best = max(best, k)
    return max(best - 1, 0)


def draw_tree(
    vessel: Any,
    *,
    first: Mapping[str, Any],
    counts: Sequence[Any],
    tracked: set[str],
    title: str,
    catheter_radius: float | None = None,
) -> Figure:
    """The tree figure of :func:`plot_tree` from a vessel (its ``segments`` and
    ``branches``, points (N, 2) or (N, 3) in cm) and the first count tracking each branch."""
    dim = _dim(vessel)
    colours = count_colours(counts)
    with style():
        fig = figure(figsize=(7.5, 5.0) if dim == 2 else (9.0, 8.0))
        views = make_views(fig, dim)
        leaf_ids = {b.id for b in vessel.branches}
        single = len(vessel.branches) == 1
        segment_ids = {s.id for s in vessel.segments}
        everything = [as_dim(b.points, dim) for b in vessel.branches]
        drawn: list[np.ndarray] = []
        narrowest: list[tuple[np.ndarray, float, str]] = []
        for branch, pts_all in zip(vessel.branches, everything, strict=True):
            radius = getattr(branch, "radius_cm", None)
            if radius is None:
                continue
            radius = np.asarray(radius, dtype=np.float64)
            k0 = _new_part(pts_all, drawn)
            draw_lumen(views, pts_all[k0:], radius[k0:], label="lumen wall" if not drawn else None)
            drawn.append(pts_all)
            if catheter_radius is not None and np.any(radius <= catheter_radius):
                narrow = np.flatnonzero(radius <= catheter_radius)
                k = int(narrow[np.argmin(radius[narrow])])
                narrowest.append((pts_all[k], float(radius[k]), branch.id))
        for view in views:
            for seg in vessel.segments:
                if not single and seg.id not in leaf_ids:
                    view.plot(
                        as_dim(seg.points, dim),
                        color=TRUNK_COLOUR,
                        lw=1.2,
                        solid_capstyle="round",
                        zorder=1,
                    )
            for branch, pts_all in zip(vessel.branches, everything, strict=True):
                if branch.id not in tracked:
                    colour, lw = "0.85", 1.0
                else:
                    n = first.get(branch.id)
                    colour, lw = (NONE_COLOUR if n is None else colours[n]), 2.2
                if single:
                    pts = pts_all
                elif branch.id in segment_ids:
                    pts = as_dim(vessel.segment(branch.id).points, dim)
                else:  # a hand-built vessel: colour the last piece of the branch
                    pts = pts_all[-2:]
                view.plot(pts, color=colour, lw=lw, solid_capstyle="round", zorder=2)
                view.plot(pts_all[-1], "o", color=colour, ms=3.5, zorder=3)
                if len(vessel.branches) <= 32 and not view.is_3d:
                    end = pts_all[-1]
                    view.ax.annotate(
                        branch.id,
                        (end[view.coords[0]], end[view.coords[1]]),
                        xytext=(3, 2),
                        textcoords="offset points",
                        fontsize=6.5,
                        color="0.2",
                    )
            view.plot(everything[0][0], "k^", ms=6, zorder=4)
            for point, _, _ in narrowest:
                view.plot(point, "D", color="crimson", ms=5, zorder=5)
        handles = []
        for n in counts:
            k = sum(1 for b in tracked if first.get(b) == n)
            handles.append(
                Line2D([], [], color=colours[n], lw=2.2, label=f"{design_label(n)} ({k})")
            )
        k_none = sum(1 for b in tracked if first.get(b) is None)
        handles.append(
            Line2D(
                [],
                [],
                color=NONE_COLOUR,
                lw=2.2,
                label=f"none up to n = {int(max(counts))} ({k_none})",
            )
        )
        if len(tracked) < len(vessel.branches):
            handles.append(Line2D([], [], color="0.85", lw=1.0, label="not tracked"))
        handles.append(Line2D([], [], color="k", marker="^", ls="", label="vessel start"))
        if drawn:
            handles.append(Line2D([], [], color="0.55", lw=0.7, label="lumen wall"))
        if narrowest:
            worst = min(narrowest, key=lambda x: x[1])
            handles.append(
                Line2D(
                    [],
                    [],
                    color="crimson",
                    marker="D",
                    ls="",
                    label=f"impassable ({len(narrowest)}): lumen ≤ catheter radius\n"
                    f"narrowest {worst[1]:.3g} cm on {worst[2]}",
                )
            )
        legend = {
            "handles": handles,
            "title": "first actuator count\nthat tracks the branch\n(number of branches)",
            "frameon": False,
            "alignment": "left",
        }
        ax = views[0].ax
        if dim == 2:
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), **legend)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(title)
        else:
            pts = np.vstack(everything)
            if drawn:
                r = max(
                    float(np.max(b.radius_cm)) for b in vessel.branches if b.radius_cm is not None
                )
                pts = np.vstack([pts, pts - r, pts + r])
            fit_views(views, pts)
            fig.legend(loc="outside right upper", **legend)
            fig.suptitle(title)
    return fig
