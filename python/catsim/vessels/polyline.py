"""Polyline measures shared by every vessel form: the only copy of polyline length.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["cumulative_lengths", "polyline_length"]


def cumulative_lengths(points: ArrayLike) -> NDArray[np.float64]:
    """Arc length at each vertex of a polyline ``(N, d)``: 0 first, the total last."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] < 1:
        raise ValueError(f"points must be an (N, d) array, got shape {pts.shape}")
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))


def polyline_length(points: ArrayLike) -> float:
    """Total length of a polyline ``(N, 2)`` or ``(N, 3)``, in its own units."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] < 1:
        raise ValueError(f"points must be an (N, d) array, got shape {pts.shape}")
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
