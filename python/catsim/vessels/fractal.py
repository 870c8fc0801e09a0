"""The binary fractal vessel tree of method.md section 5 (paper Section 4.2).

A root segment of length L0 from the origin along heading θ_root; a segment of
heading θ and length L at depth k < n_br forks into a child of heading θ + φ1,
length λ1·L (id suffix "0") and one of heading θ + φ2, length λ2·L (id suffix "1").
A tree of depth n_br has 2^(n_br - 1) branches of n_br straight segments each,
with sharp corners.

3-D trees (method.md section 7): with ``twist_deg`` = β given, the tree is built in
R³ and every vertex has three coordinates. The root and the first bifurcation lie
in the plane z = 0 of the 2-D tree; the bifurcation at the end of a segment of
depth k >= 2 lies in the plane that segment was created in (its parent's
bifurcation plane) turned about the segment by +β (right-handed about its
direction, away from the root). Each segment carries its plane as an orthonormal
basis (u, w) and its direction as the heading θ in it, t = cos θ u + sin θ w;
turning the plane rotates u and w about t, and the children take the headings
θ + φ1, θ + φ2 in the turned basis. At β = 0 the basis stays (x, y) and the
vertices are the 2-D tree's exactly, with z = 0.

Every vertex is computed once, by its segment, and each branch is the stack of the
same vertex values, so branches sharing a prefix share those vertices bit for bit.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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
    twist_deg : float or None, optional
        β, the turn of each bifurcation plane about its parent segment, in degrees
        (method.md section 7). None (default): the planar 2-D tree, points (N, 2).
        A number, 0 included: the 3-D tree, points (N, 3).
    """

    n_br: int
    lambda1: float
    lambda2: float
    phi1_deg: float
    phi2_deg: float
    root_length_cm: float
    root_heading_deg: float = 90.0
    twist_deg: float | None = None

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
        angles = ("phi1_deg", "phi2_deg", "root_heading_deg")
        for name in angles + (("twist_deg",) if self.twist_deg is not None else ()):
            value = getattr(self, name)
            if number_fault(value, "any") is not None:
                raise ValueError(f"{name} must be a finite number (degrees), got {value!r}")

    @property
    def is_3d(self) -> bool:
        """Whether the tree is built in 3-D (``twist_deg`` given)."""
        return self.twist_deg is not None

    @property
    def n_branches(self) -> int:
        """Number of root-to-leaf branches, 2^(n_br - 1)."""
        return 2 ** (int(self.n_br) - 1)


def fractal_tree(params: FractalTreeParams, *, name: str = "tree") -> Vessel:
    """Build the binary fractal vessel tree of ``params`` (3-D when it has a twist).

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
        Points (N, 2), or (N, 3) when ``params.twist_deg`` is given.
    """
    if params.is_3d:
        return _fractal_tree_3d(params, name)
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


def _rotate(v: NDArray[np.float64], axis: NDArray[np.float64], c: float, s: float) -> NDArray:
    """Rodrigues: ``v`` turned about the unit ``axis`` by the angle of cosine c, sine s."""
    return v * c + np.cross(axis, v) * s + axis * (float(axis @ v) * (1.0 - c))


def _fractal_tree_3d(params: FractalTreeParams, name: str) -> Vessel:
    """The tree of method.md section 7 (see the module docstring)."""
    assert params.twist_deg is not None
    n_br = int(params.n_br)
    phi = (math.radians(params.phi1_deg), math.radians(params.phi2_deg))
    ratio = (float(params.lambda1), float(params.lambda2))
    beta = math.radians(params.twist_deg)
    cb, sb = math.cos(beta), math.sin(beta)

    def end_of(start: NDArray, theta: float, u: NDArray, w: NDArray, length: float) -> NDArray:
        c, s = math.cos(theta), math.sin(theta)
        return start + length * (c * u + s * w)

    origin = np.zeros(3)
    x_axis, y_axis = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    theta = math.radians(params.root_heading_deg)
    length = float(params.root_length_cm)
    ends: dict[str, NDArray[np.float64]] = {"": end_of(origin, theta, x_axis, y_axis, length)}
    # Per segment id: heading, basis (u, w) of the plane it was created in, length.
    level: list[tuple[str, float, NDArray, NDArray, float]] = [("", theta, x_axis, y_axis, length)]
    segments: list[TreeSegment] = []
    seg_points = {"": np.array([origin, ends[""]])}
    for depth in range(1, n_br + 1):
        next_level: list[tuple[str, float, NDArray, NDArray, float]] = []
        for seg_id, seg_theta, u, w, seg_length in level:
            if depth < n_br:
                children = (seg_id + "0", seg_id + "1")
                if depth >= 2:  # the first bifurcation stays in the plane z = 0
                    t = math.cos(seg_theta) * u + math.sin(seg_theta) * w
                    t = t / np.linalg.norm(t)
                    u, w = _rotate(u, t, cb, sb), _rotate(w, t, cb, sb)
                start = ends[seg_id]
                for side, child_id in enumerate(children):
                    c_theta = seg_theta + phi[side]
                    c_length = ratio[side] * seg_length
                    ends[child_id] = end_of(start, c_theta, u, w, c_length)
                    seg_points[child_id] = np.array([start, ends[child_id]])
                    next_level.append((child_id, c_theta, u, w, c_length))
            else:
                children = ()
            segments.append(TreeSegment(seg_id, seg_points[seg_id], depth, children))
        if depth < n_br:
            level = next_level

    branches = []
    for leaf_id, *_ in level:
        vertices = [origin, ends[""]] + [ends[leaf_id[:k]] for k in range(1, len(leaf_id) + 1)]
        branches.append(Branch(leaf_id, np.array(vertices, dtype=np.float64)))
    return Vessel(name, tuple(branches), tuple(segments))
