"""The plan figure of one trajectory: moments, insertion and distances per step."""

from __future__ import annotations

import math
from typing import Any

import matplotlib
import matplotlib.cm
import matplotlib.colors
import numpy as np
from matplotlib.figure import Figure

from catsim.io.results import RunResults
from catsim.plotting.style import figure, style
from catsim.plotting.tree import design_label

__all__ = ["plot_plan"]


def plot_plan(data: RunResults, n: int, branch: str) -> Figure:
    """The plan of one trajectory per step: moments, insertion, distances.

    Three panels over the step index: the moment of each actuator (N·m); the
    insertion depth (left axis) and the insertion step (right axis), in cm; d_tip,
    d_body_mean and d_body_max (cm) with the tip and body thresholds as horizontal
    lines. At a failing step the best distances found are marked with crosses. A run
    with base roll (3D, ``roll_deg`` recorded and not all zero) gets a fourth panel:
    the accumulated roll and the roll change per step (degrees).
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
    roll = np.array([float(getattr(s, "roll_deg", 0.0) or 0.0) for s in track.steps])
    has_roll = bool(np.any(roll != 0.0))
    outside: dict[str, Any] = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "frameon": False}
    with style():
        if has_roll:
            fig = figure(figsize=(7.5, 8.2))
            ax_m, ax_d, ax_e, ax_r = fig.subplots(4, 1, sharex=True)
            _roll_panel(ax_r, steps0, roll, track.steps, outside)
        else:
            fig = figure(figsize=(7.5, 6.5))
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
        design = design_label((track.n_actuators, getattr(track, "pattern", None)))
        ax_m.set_title(f"branch {branch}, {design}: plan per step")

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
            for ax in (ax_m, ax_d, ax_e, *((ax_r,) if has_roll else ())):
                ax.axvline(f.step, color="crimson", lw=0.8, alpha=0.6)
        ax_e.set_ylim(bottom=0.0)
        ax_e.set_ylabel("distance (cm)")
        (ax_r if has_roll else ax_e).set_xlabel("step")
        ax_e.legend(**outside)
        last = max(track.n_targets, 1)
        ax_e.set_xlim(-0.6, last + 0.6)
        ax_e.xaxis.get_major_locator().set_params(integer=True)
    return fig


def _roll_panel(
    ax: Any, steps0: np.ndarray, roll: np.ndarray, steps: list[Any], outside: dict[str, Any]
) -> None:
    """Accumulated roll α (line, step 0: 0) and roll change Δα per step (bars), degrees."""
    change = [float(getattr(s, "roll_change_deg", 0.0) or 0.0) for s in steps]
    ax.bar(steps0[1:], change, width=0.6, color="0.75", label="roll change Δα")
    ax.plot(steps0, np.concatenate([[0.0], roll]), "-o", ms=2.5, lw=1.2, color="C4", label="roll α")
    ax.axhline(0.0, color="0.3", lw=0.6)
    ax.set_ylabel("roll (deg)")
    ax.legend(**outside)
