"""The look of every figure: print-quality matplotlib settings, an Agg canvas, colours."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import matplotlib
import matplotlib.cm
import matplotlib.colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["NONE_COLOUR", "STYLE", "TRUNK_COLOUR", "count_colours", "figure", "style"]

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
def style() -> Iterator[None]:
    with matplotlib.rc_context(STYLE):
        yield


def figure(**kwargs: Any) -> Figure:
    fig = Figure(layout="constrained", **kwargs)
    FigureCanvasAgg(fig)  # an Agg canvas: PNG, SVG and GIF frames without a display
    return fig


def count_colours(counts: Sequence[int]) -> dict[int, Any]:
    cmap = matplotlib.colormaps["viridis"]
    k = len(counts)
    # Stay off viridis' light yellow end, which vanishes on white paper.
    return {n: cmap(0.85 * i / max(k - 1, 1)) for i, n in enumerate(counts)}
