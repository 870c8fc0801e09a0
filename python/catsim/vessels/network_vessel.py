"""A centerline network as a :class:`~catsim.vessels.tree.Vessel` (method.md 5, 7, 8).

A network (:class:`~catsim.vessels.network.NetworkTree`, 3-D, cm) is tracked in 3-D
(``projection = "none"``, the default) or as its projection onto ONE best-fit plane
of the whole network. Every vertex is taken (or projected) once and each branch is
assembled from those vertices of its segments, so branches keep their common
prefix bit for bit: that is what
lets ``select`` share the steps of a trunk (:mod:`catsim.planning.walk` groups
branches by bitwise-equal leading vertices).

Branch ids are the outlet names; a segment's id is ``""`` for a trunk every branch
runs through, the branch id for the part of a branch it shares with no other (as
in fractal trees, so the plots colour it), else the ids of its branches joined by
``"+"``.

:func:`impassable_parts` finds where a lumen is no wider than the catheter.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from catsim.vessels.network import NetworkTree, shared_segments
from catsim.vessels.planar import project_to_best_fit_plane
from catsim.vessels.polyline import cumulative_lengths
from catsim.vessels.tree import Branch, TreeSegment, Vessel

__all__ = [
    "DUPLICATE_TOLERANCE_CM",
    "ImpassablePart",
    "ProjectedNetwork",
    "impassable_parts",
    "network_vessel",
    "project_network",
]

#: Consecutive projected vertices closer than this (cm) are one (the core rejects
#: repeated vertices; Slicer curves repeat a vertex where pieces meet).
DUPLICATE_TOLERANCE_CM = 1e-9


@dataclass(frozen=True, eq=False)
class ProjectedNetwork:
    """A network projected onto its best-fit plane.

    Attributes
    ----------
    vessel : Vessel
        Planar branches (cm) named by outlet, with radii where the network has them.
    out_of_plane_cm : float
        Largest distance of a network vertex from the plane.
    branch_out_of_plane_cm : dict of str to float
        The same per branch.
    branch_min_radius_cm : dict of str to float or None
        Smallest lumen radius along each branch (None without radii).
    lengths_3d_cm : dict of str to float
        Length of each branch before the projection.
    plane_origin_cm, plane_normal : ndarray of shape (3,)
        The plane (centroid of the vertices, unit normal).
    duplicates_removed : int
        Vertices dropped from the branches as repeats of the one before.
    """

    vessel: Vessel
    out_of_plane_cm: float
    branch_out_of_plane_cm: dict[str, float]
    branch_min_radius_cm: dict[str, float | None]
    lengths_3d_cm: dict[str, float]
    plane_origin_cm: NDArray[np.float64]
    plane_normal: NDArray[np.float64]
    duplicates_removed: int


def project_network(tree: NetworkTree, name: str, *, project: bool = True) -> ProjectedNetwork:
    """Project ``tree`` onto the best-fit plane of all its vertices, each vertex once.

    Parameters
    ----------
    tree : NetworkTree
        From :func:`catsim.vessels.network.network_tree`.
    name : str
        The vessel's display name.
    project : bool, optional
        False: keep the vertices in 3-D (``projection = "none"``, method.md section
        7); the distances from the best-fit plane are still measured and reported.
    """
    # Number every distinct vertex once: a child segment starts at its parent's last
    # vertex, and the first segments all start at the inlet.
    parent: dict[str, str] = {s_id: seg.id for seg in tree.segments for s_id in seg.children}
    xyz: list[NDArray[np.float64]] = []
    rad: list[NDArray[np.float64]] = []
    index: dict[str, NDArray[np.int64]] = {}
    count = 0
    for seg in tree.segments:
        if seg.id in parent:
            start = int(index[parent[seg.id]][-1])
        elif count:  # another first segment: it starts at the inlet, vertex 0
            start = 0
        else:
            start = None
        own = seg.points_cm if start is None else seg.points_cm[1:]
        xyz.append(own)
        if seg.radius_cm is not None:
            rad.append(seg.radius_cm if start is None else seg.radius_cm[1:])
        ids = np.arange(count, count + own.shape[0])
        index[seg.id] = ids if start is None else np.concatenate(([start], ids))
        count += own.shape[0]
    vertices = np.vstack(xyz)
    radius = np.concatenate(rad) if tree.has_radius else None
    flat, out_of_plane, origin, normal = project_to_best_fit_plane(vertices)
    if not project:
        flat = vertices
    distance = np.abs((vertices - origin) @ normal)

    names: list[str] = []
    points: list[NDArray[np.float64]] = []
    radii: list[NDArray[np.float64] | None] = []
    oop: dict[str, float] = {}
    rmin: dict[str, float | None] = {}
    for branch in tree.branches:
        chain = sorted(
            (s for s in tree.segments if branch.name in s.branches), key=lambda s: s.depth
        )
        idx = np.concatenate(
            [index[s.id] if k == 0 else index[s.id][1:] for k, s in enumerate(chain)]
        )
        names.append(branch.name)
        points.append(flat[idx])
        radii.append(None if radius is None else radius[idx])
        oop[branch.name] = float(distance[idx].max())
        rmin[branch.name] = None if radius is None else float(radius[idx].min())
    vessel, removed = network_vessel(name, names, points, radii)
    return ProjectedNetwork(
        vessel,
        float(out_of_plane),
        oop,
        rmin,
        {b.name: b.length_cm for b in tree.branches},
        origin,
        normal,
        removed,
    )


def _without_repeats(
    points: NDArray[np.float64], radius: NDArray[np.float64] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Drop vertices within DUPLICATE_TOLERANCE_CM of the last kept one.

    Sequential from the first vertex, with a fixed tolerance: branches that share a
    prefix keep the same vertices of it.
    """
    keep = np.ones(points.shape[0], dtype=bool)
    last = points[0]
    for i in range(1, points.shape[0]):
        if float(np.linalg.norm(points[i] - last)) <= DUPLICATE_TOLERANCE_CM:
            keep[i] = False
        else:
            last = points[i]
    return points[keep], (None if radius is None else radius[keep])


def network_vessel(
    name: str,
    ids: Sequence[str],
    points: Sequence[NDArray[np.float64]],
    radii: Sequence[NDArray[np.float64] | None],
) -> tuple[Vessel, int]:
    """The :class:`Vessel` of branches (all 2-D or all 3-D) that start at one inlet.

    Repeated vertices are dropped (see :data:`DUPLICATE_TOLERANCE_CM`); the segments
    are the runs of vertices shared bit for bit by the same branches.

    Returns
    -------
    vessel : Vessel
    removed : int
        How many vertices were dropped as repeats.

    Raises
    ------
    ValueError
        Branches that do not start at the same point, or that
        :class:`~catsim.vessels.tree.Branch` rejects.
    """
    cleaned = [
        _without_repeats(np.asarray(p, dtype=np.float64), r)
        for p, r in zip(points, radii, strict=True)
    ]
    removed = sum(len(p) for p in points) - sum(len(p) for p, _ in cleaned)
    first = cleaned[0][0][0]
    for branch_id, (pts, _) in zip(ids, cleaned, strict=True):
        if not np.array_equal(pts[0], first):
            raise ValueError(
                f"branch {branch_id!r} starts at {pts[0].tolist()}, not at the inlet "
                f"{first.tolist()} where the first branch starts: the branches of a network "
                "start at one inlet"
            )
    branches = tuple(Branch(i, p, r) for i, (p, r) in zip(ids, cleaned, strict=True))
    if len(branches) == 1:
        return Vessel(name, branches, (TreeSegment("", branches[0].points, 1, ()),)), removed
    segs = shared_segments(list(ids), [b.points for b in branches], [b.radius_cm for b in branches])
    every = set(ids)

    def seg_name(branch_ids: tuple[str, ...]) -> str:
        return "" if set(branch_ids) == every else "+".join(branch_ids)

    rename = {s.id: seg_name(s.branches) for s in segs}
    if len(set(rename.values())) != len(rename):  # a branch id with "+" in it
        rename = {s.id: (s.id if len(s.branches) > 1 else s.branches[0]) for s in segs}
        rename = {k: (v if v in ids or v == "" else f"fork {v}") for k, v in rename.items()}
    segments = tuple(
        TreeSegment(rename[s.id], s.points_cm, s.depth, tuple(rename[c] for c in s.children))
        for s in segs
    )
    return Vessel(name, branches, segments), removed


@dataclass(frozen=True)
class ImpassablePart:
    """A run of a branch where the lumen is no wider than the catheter.

    Attributes
    ----------
    branch : str
    start_cm, end_cm : float
        Arc lengths along the (tracked, planar) branch where the run starts and ends.
    radius_cm : float
        The smallest lumen radius in the run, at arc length ``at_cm``.
    at_cm : float
    """

    branch: str
    start_cm: float
    end_cm: float
    radius_cm: float
    at_cm: float


def impassable_parts(
    vessel: Vessel, catheter_radius_cm: float, margin_cm: float = 0.0
) -> list[ImpassablePart]:
    """The runs of vertices whose lumen radius is <= catheter radius + margin, per branch.

    Branches without radii have none. Radii are per vertex (method.md section 8), so
    a run is reported from its first to its last such vertex.
    """
    limit = float(catheter_radius_cm) + float(margin_cm)
    parts: list[ImpassablePart] = []
    for b in vessel.branches:
        if b.radius_cm is None:
            continue
        s = cumulative_lengths(b.points)
        narrow = b.radius_cm <= limit
        if not narrow.any():
            continue
        edges = np.diff(np.concatenate(([0], narrow.astype(np.int8), [0])))
        for a, z in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True):
            k = a + int(np.argmin(b.radius_cm[a : z + 1]))
            parts.append(
                ImpassablePart(b.id, float(s[a]), float(s[z]), float(b.radius_cm[k]), float(s[k]))
            )
    return parts
