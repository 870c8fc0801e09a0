"""The tree figure: each branch coloured by the first actuator count that tracks it."""

from __future__ import annotations

from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from catsim.io.results import RunResults
from catsim.plotting.style import NONE_COLOUR, TRUNK_COLOUR, count_colours, figure, style

__all__ = ["first_success", "plot_tree"]


def first_success(data: RunResults) -> dict[str, int | None]:
    """For each branch, the smallest actuator count that tracked it (None: none did)."""
    tracks = data.tracks
    out: dict[str, int | None] = {}
    for b in data.branch_ids:
        ok = [n for n in sorted(tracks) if b in tracks[n] and tracks[n][b].success]
        out[b] = ok[0] if ok else None
    return out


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
    colours = count_colours(counts)
    first = first_success(data)
    tracked = set(data.branch_ids)
    with style():
        fig = figure(figsize=(7.5, 5.0))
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
