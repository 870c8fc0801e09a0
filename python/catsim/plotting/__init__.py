"""Figures from results folders (``results.json``), never from live objects only.

Every function takes the :class:`~catsim.io.results.RunResults` returned by
:func:`catsim.io.load_results` (or built by :meth:`RunResults.from_selection`) and
returns a matplotlib
:class:`~matplotlib.figure.Figure` or writes files. Figures are built on the Agg
canvas directly, without :mod:`matplotlib.pyplot`: no screen, no global state.

* :func:`plot_tree` -- the vessel with each branch coloured by the smallest
  actuator count that tracks it (grey: none), lumen walls where it has radii.
* :func:`plot_shapes` -- catheter shapes at every k-th step over the centerline.
* :func:`plot_plan` -- moments, insertion depth and distances per step, with the
  thresholds.
* :func:`animate_branch` -- a GIF of the catheter moving along a branch.
* :func:`make_figures` -- all of the above, as PNG and SVG files.
* :func:`catsim.plotting.html.write_html` -- one self-contained interactive page
  (plotly): the vessel in 3D, a slider over the plan, dropdowns for branch and design.

A 2D run draws one x-y panel per geometry figure; a 3D run draws the x-y, x-z and y-z
projections and a 3D axes view (:mod:`~catsim.plotting.views`).

Modules: :mod:`~catsim.plotting.style`, :mod:`~catsim.plotting.tree`,
:mod:`~catsim.plotting.geometry` (what a trajectory's figures draw),
:mod:`~catsim.plotting.views` (2D panel or 3D projections, lumen walls),
:mod:`~catsim.plotting.shapes`, :mod:`~catsim.plotting.plan`.

Figures draw the records: a catheter shape is the arc chain of a step's recorded
moments from its recorded base pose (method.md sections 1-2). See
:func:`trajectory_geometry`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from catsim.io.results import RunResults
from catsim.plotting.geometry import TrajectoryGeometry, build_geometry, trajectory_geometry
from catsim.plotting.plan import plot_plan
from catsim.plotting.shapes import animate_branch, animate_geometry, draw_shapes, plot_shapes
from catsim.plotting.style import style
from catsim.plotting.tree import draw_tree, first_success, plot_tree

__all__ = [
    "TrajectoryGeometry",
    "animate_branch",
    "animate_geometry",
    "build_geometry",
    "draw_shapes",
    "draw_tree",
    "first_success",
    "make_figures",
    "plot_plan",
    "plot_shapes",
    "plot_tree",
    "save_figure",
    "trajectory_geometry",
]


def save_figure(
    fig: Figure, stem: str | Path, formats: Sequence[str] = ("png", "svg")
) -> list[Path]:
    """Save ``fig`` as ``stem.<format>`` for each format; returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    with style():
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
    design = data.design(n)  # "3" or "3-helical" in the file names
    tag = f"n{design.file_id}_{branch}"
    written += save_figure(plot_shapes(data, n, branch, every), out / f"shapes_{tag}")
    written += save_figure(plot_plan(data, n, branch), out / f"plan_{tag}")
    if animate is not None:
        gif = out / f"animation_n{design.file_id}_{animate}.gif"
        written.append(animate_branch(data, n, animate, gif))
    return written
