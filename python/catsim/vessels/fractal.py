"""The binary fractal vessel tree of method.md section 5 (paper Section 4.2).

A root segment of length L0 from the origin along heading θ_root; a segment of
heading θ and length L at depth k < n_br forks into a child of heading θ + φ1,
length λ1·L (id suffix "0") and one of heading θ + φ2, length λ2·L (id suffix "1").
A tree of depth n_br has 2^(n_br - 1) branches of n_br straight segments each,
with sharp corners.

Every vertex is computed once, by its segment, and each branch is the stack of the
same vertex values, so branches sharing a prefix share those vertices bit for bit.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from catsim._checks import is_integer, number_fault
from catsim.vessels.tree import Branch, TreeSegment, Vessel

__all__ = ["MAX_BRANCHES", "FractalTreeParams", "fractal_tree", "max_tree_depth"]

#: Largest number of root-to-leaf branches a tree may have (2^16).
MAX_BRANCHES = 2**16


def max_tree_depth() -> int:
    """Largest n_br whose tree has at most :data:`MAX_BRANCHES` branches (17)."""
    return int(math.log2(MAX_BRANCHES)) + 1


@dataclass(frozen=True)
class FractalTreeParams:
    """Parameters of the binary fractal tree (method.md section 5), angles in degrees.

    Parameters
    ----------
    n_br : int
        Depth: segments per branch; the tree has 2^(n_br - 1) branches (1 <= n_br <= 17).
    lambda1, lambda2 : float
        Length ratios (> 0) of the φ1 child ("0") and the φ2 child ("1").
    phi1_deg, phi2_deg : float
        Heading changes of the two children, degrees (+ = counter-clockwise).
    root_length_cm : float
        L0, length of the root segment in cm (> 0). The paper does not give it.
    root_heading_deg : float, optional
        θ_root, heading of the root segment in degrees from +x (default 90: along +y).
    """

    n_br: int
    lambda1: float
    lambda2: float
    phi1_deg: float
    phi2_deg: float
    root_length_cm: float
    root_heading_deg: float = 90.0

    def __post_init__(self) -> None:
        n = self.n_br
        if not is_integer(n):
            raise ValueError(f"n_br must be an integer, got {n!r}")
        if not 1 <= n <= max_tree_depth():
            raise ValueError(
                f"n_br must be between 1 and {max_tree_depth()} (at most 2^16 branches), got {n!r}"
            )
        for name in ("lambda1", "lambda2", "root_length_cm"):
            value = getattr(self, name)
            if number_fault(value, "positive") is not None:
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        for name in ("phi1_deg", "phi2_deg", "root_heading_deg"):
            value = getattr(self, name)
            if number_fault(value, "any") is not None:
                raise ValueError(f"{name} must be a finite number (degrees), got {value!r}")

    @property
    def n_branches(self) -> int:
        """Number of root-to-leaf branches, 2^(n_br - 1)."""
        return 2 ** (int(self.n_br) - 1)


def fractal_tree(params: FractalTreeParams, *, name: str = "tree") -> Vessel:
    """Build the binary fractal vessel tree of ``params``.

    Parameters
    ----------
    params : FractalTreeParams
        Tree depth, ratios, angles and root segment.
    name : str, optional
        Name of the returned vessel.

    Returns
    -------
    Vessel
        ``2^(n_br-1)`` branches in id order, each of ``n_br + 1`` vertices, and
        ``2^n_br - 1`` two-vertex segments in breadth-first order (root first).
    """
    n_br = int(params.n_br)
    phi = (math.radians(params.phi1_deg), math.radians(params.phi2_deg))
    ratio = (float(params.lambda1), float(params.lambda2))

    # Per segment id: end vertex (x, y), heading (rad), length (cm).
    start = (0.0, 0.0)
    theta = math.radians(params.root_heading_deg)
    length = float(params.root_length_cm)
    end = (start[0] + length * math.cos(theta), start[1] + length * math.sin(theta))
    ends: dict[str, tuple[float, float]] = {"": end}
    level: list[tuple[str, float, float]] = [("", theta, length)]
    segments: list[TreeSegment] = []
    seg_points = {"": np.array([start, end])}
    for depth in range(1, n_br + 1):
        next_level: list[tuple[str, float, float]] = []
        for seg_id, seg_theta, seg_length in level:
            if depth < n_br:
                children = (seg_id + "0", seg_id + "1")
                px, py = ends[seg_id]
                for side, child_id in enumerate(children):
                    c_theta = seg_theta + phi[side]
                    c_length = ratio[side] * seg_length
                    c_end = (px + c_length * math.cos(c_theta), py + c_length * math.sin(c_theta))
                    ends[child_id] = c_end
                    seg_points[child_id] = np.array([(px, py), c_end])
                    next_level.append((child_id, c_theta, c_length))
            else:
                children = ()
            segments.append(TreeSegment(seg_id, seg_points[seg_id], depth, children))
        if depth < n_br:
            level = next_level

    # Leaves are the last level, already in id order ("00..0" first).
    branches = []
    for leaf_id, _, _ in level:
        vertices = [start, ends[""]] + [ends[leaf_id[:k]] for k in range(1, len(leaf_id) + 1)]
        branches.append(Branch(leaf_id, np.array(vertices, dtype=np.float64)))
    return Vessel(name, tuple(branches), tuple(segments))
