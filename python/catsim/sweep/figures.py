"""Figures of a sweep, from its stored case summaries only.

* :func:`plot_heatmap` -- design x vessel: the share of branches tracked by the best
  actuator count (mean over seeds), each cell labelled with the selected count.
* :func:`plot_pareto` -- actuator count against the share of branches tracked (over
  every vessel and seed), or in a robustness study the robust success (re-planned
  when the study re-plans, else open loop), one point per (design, count); the
  Pareto front (fewer actuators, more success) drawn as a line.
* :func:`make_sweep_figures` -- both, as PNG and SVG files.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from catsim.plotting.style import figure, style
from catsim.sweep.summary import headline

__all__ = [
    "make_sweep_figures",
    "pareto_front",
    "pareto_points",
    "plot_heatmap",
    "plot_pareto",
    "robust_reading",
]

Summaries = Mapping[str, Mapping[str, Any]]


def _order(values: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(values))


def plot_heatmap(summaries: Summaries, designs: Sequence[str], vessels: Sequence[str]) -> Figure:
    """The design x vessel success heatmap (see the module docstring)."""
    share = np.full((len(designs), len(vessels)), np.nan)
    label: dict[tuple[int, int], set[str]] = {}
    for s in summaries.values():
        if s["design"] not in designs or s["vessel"] not in vessels:
            continue
        i, j = designs.index(s["design"]), vessels.index(s["vessel"])
        value, selected, _ = headline(s)
        share[i, j] = value if np.isnan(share[i, j]) else share[i, j] + value
        label.setdefault((i, j), set()).add("none" if selected is None else str(selected))
    counts = np.zeros_like(share)
    for s in summaries.values():
        if s["design"] in designs and s["vessel"] in vessels:
            counts[designs.index(s["design"]), vessels.index(s["vessel"])] += 1
    share = share / np.where(counts > 0, counts, 1)
    with style():
        fig = figure(figsize=(1.6 + 1.1 * len(vessels), 1.2 + 0.45 * len(designs)))
        ax = fig.add_subplot()
        ax.grid(False)
        image = ax.imshow(100.0 * share, vmin=0.0, vmax=100.0, cmap="viridis", aspect="auto")
        for (i, j), names in label.items():
            ax.text(j, i, "/".join(sorted(names)), ha="center", va="center", color="white")
        ax.set_xticks(range(len(vessels)), vessels, rotation=30, ha="right")
        ax.set_yticks(range(len(designs)), designs)
        ax.set_title("branches tracked (%)\nlabel: selected actuator count")
        fig.colorbar(image, ax=ax, label="success (%)")
    return fig


def robust_reading(summaries: Summaries) -> str | None:
    """Which robust success the Pareto front uses: ``"replanned"`` when every case has
    it, else ``"open_loop"`` when every case has a robust record, else None (the
    nominal share of branches tracked)."""
    if not summaries or not all("robust_success" in s for s in summaries.values()):
        return None
    every = all(
        v.get("replanned") is not None
        for s in summaries.values()
        for v in s["robust_success"].values()
    )
    return "replanned" if every else "open_loop"


def pareto_points(summaries: Summaries) -> dict[tuple[str, int], float]:
    """(study design, actuator count) -> its success over every vessel and seed: the
    robust success (mean over the cases of ``robust_success``, :func:`robust_reading`)
    when the study has one, else the share of branches tracked. A count tried with
    several bending patterns counts its best pattern."""
    reading = robust_reading(summaries)
    acc: dict[tuple[str, str], list[float]] = {}
    for s in summaries.values():
        for d, row in s["by_count"].items():
            entry = acc.setdefault((str(s["design"]), d), [0.0, 0.0])
            if reading is None:
                entry[0] += int(row["passed"])
                entry[1] += int(row["total"])
            else:
                entry[0] += float(s["robust_success"][d][reading])
                entry[1] += 1.0
    out: dict[tuple[str, int], float] = {}
    for (design, d), (num, den) in acc.items():
        key = (design, int(d.split("/")[0]))
        out[key] = max(out.get(key, 0.0), num / den if den else 0.0)
    return out


def pareto_front(points: Mapping[tuple[str, int], float]) -> list[tuple[str, int]]:
    """The points no other point dominates (no more actuators and a larger share, or
    fewer actuators and no smaller share), by increasing count."""
    front = []
    for key, share in points.items():
        n = key[1]
        dominated = any(
            (m <= n and other > share) or (m < n and other >= share)
            for (_, m), other in points.items()
        )
        if not dominated:
            front.append(key)
    return sorted(front, key=lambda k: (k[1], k[0]))


def plot_pareto(summaries: Summaries) -> Figure:
    """Actuator count vs success share, with the Pareto front (see the module docstring)."""
    points = pareto_points(summaries)
    reading = robust_reading(summaries)
    front = pareto_front(points)
    with style():
        fig = figure(figsize=(4.5, 3.2))
        ax = fig.add_subplot()
        ax.scatter(
            [k[1] for k in points],
            [100.0 * v for v in points.values()],
            color="0.6",
            label="design, count",
        )
        ax.plot(
            [k[1] for k in front],
            [100.0 * points[k] for k in front],
            "o-",
            color="C3",
            label="Pareto front",
        )
        # Designs on one point share one label.
        labels: dict[tuple[int, float], list[str]] = {}
        for k in front:
            labels.setdefault((k[1], points[k]), []).append(k[0])
        for (n, share), names in labels.items():
            text = ", ".join(names[:4]) + (f" +{len(names) - 4}" if len(names) > 4 else "")
            ax.annotate(text, (n, 100.0 * share), textcoords="offset points", xytext=(4, -10))
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_xlabel("actuator count")
        ax.set_ylabel(
            "branches tracked (%)"
            if reading is None
            else f"robust success, {reading.replace('_', ' ')} (%)"
        )
        ax.set_ylim(-5.0, 105.0)
        ax.legend(loc="lower right")
    return fig


def make_sweep_figures(
    summaries: Summaries,
    designs: Sequence[str],
    vessels: Sequence[str],
    folder: str | Path,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Write ``heatmap`` and ``pareto`` in each format to ``folder``; return the paths."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    figures = {
        "heatmap": plot_heatmap(summaries, _order(designs), _order(vessels)),
        "pareto": plot_pareto(summaries),
    }
    with style():
        for name, fig in figures.items():
            for fmt in formats:
                path = out / f"{name}.{fmt}"
                fig.savefig(path, format=fmt)
                written.append(path)
    return written
