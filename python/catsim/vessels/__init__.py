"""Vessels: branches and segments (:mod:`.tree`), fractal trees (:mod:`.fractal`),
line/arc pieces (:mod:`.pieces`) and centerline files (:mod:`.files`).

Pure Python + numpy: this package does not need the compiled core.
"""

from catsim.vessels.files import CenterlineFileError, LoadedCenterline, load_centerline
from catsim.vessels.fractal import FractalTreeParams, fractal_tree
from catsim.vessels.pieces import PieceError, pieces_to_polyline
from catsim.vessels.polyline import polyline_length
from catsim.vessels.tree import Branch, TreeSegment, Vessel

__all__ = [
    "Branch",
    "CenterlineFileError",
    "FractalTreeParams",
    "LoadedCenterline",
    "PieceError",
    "TreeSegment",
    "Vessel",
    "fractal_tree",
    "load_centerline",
    "pieces_to_polyline",
    "polyline_length",
]
