"""Centerline networks as rooted trees (method.md section 8).

(A little over 400 lines: the three stages below share their records; the graph of
pieces is already in :mod:`.network_graph`.)

Several lines from one inlet (VMTK writes one line per outlet, all from the inlet)
or pieces that meet at end points (3D Slicer curves, some drawn against the
direction of insertion) become one tree:

1. the lines are joined where their ends meet (:mod:`.network_graph`), the inlet
   is chosen (``inlet = "auto"``: the line start shared by most lines), and every
   piece is oriented away from it; loops, lines that join nothing, two inlets
   and unreachable outlets are errors naming the file and the line;
2. each outlet's chain of pieces is one inlet-to-outlet path;
3. two paths share their prefix up to the first vertex where they are farther
   apart than the merge tolerance (default 0.5 x the smaller local lumen radius,
   or ``merge_tolerance_cm``); the shared prefix takes the FIRST path's vertices
   and radii bit for bit, so that branches share their steps exactly.

The result is plain 3-D arrays in cm (:class:`NetworkTree`): per outlet a branch
polyline with its radius, and the segment tree for plotting and prefix sharing.
Pure Python + numpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from catsim._checks import finite_scalar

from .network_graph import NetworkError, OrientedPiece, PieceGraph, end_points
from .readers.lines import CenterlineLines

__all__ = [
    "DEFAULT_JOIN_TOLERANCE_CM",
    "MERGE_RADIUS_FRACTION",
    "NetworkBranch",
    "NetworkError",
    "NetworkSegment",
    "NetworkTree",
    "OrientedPiece",
    "end_points",
    "network_tree",
    "shared_segments",
]

#: Ends of two lines closer than this (cm) are one node (0.01 mm).
DEFAULT_JOIN_TOLERANCE_CM = 1e-3

#: Default merge tolerance as a fraction of the smaller local lumen radius.
MERGE_RADIUS_FRACTION = 0.5

#: A projection this close to a segment's end (parameter t) is at its end vertex:
#: a shared vertex projects to t = 1 only up to rounding.
_AT_VERTEX = 1.0 - 1e-9


def _readonly(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr = np.array(arr, dtype=np.float64)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class NetworkBranch:
    """One inlet-to-outlet path of a network tree.

    Attributes
    ----------
    name : str
        The outlet's name (the name of the line that ends there).
    points_cm : ndarray of shape (N, 3)
        Vertices in cm from the inlet to the outlet (read-only).
    radius_cm : ndarray of shape (N,) or None
        Lumen radius per vertex in cm, None when the lines have none.
    parent : str or None
        The earlier branch whose vertices this one starts with (None for the first).
    fork_vertex : int
        ``points_cm[: fork_vertex + 1]`` equals the parent's bit for bit (0 when
        there is no parent: only the inlet).
    """

    name: str
    points_cm: NDArray[np.float64]
    radius_cm: NDArray[np.float64] | None
    parent: str | None
    fork_vertex: int

    @property
    def length_cm(self) -> float:
        """Polyline length in cm."""
        return float(np.sum(np.linalg.norm(np.diff(self.points_cm, axis=0), axis=1)))


@dataclass(frozen=True, eq=False)
class NetworkSegment:
    """A run of vertices shared by the same set of branches.

    Attributes
    ----------
    id : str
        ``""`` for a root segment shared by every branch, else the child indices
        from the root (``"0"``, ``"01"``; an index above 9 is written ``"[10]"``).
    points_cm : ndarray of shape (m, 3)
        Vertices in cm, both ends included (a child starts at its parent's last vertex).
    radius_cm : ndarray of shape (m,) or None
        Lumen radius per vertex.
    depth : int
        1 for the segments that start at the inlet.
    children : tuple of str
        Ids of the child segments (empty at an outlet).
    branches : tuple of str
        Names of the branches that run through the segment.
    """

    id: str
    points_cm: NDArray[np.float64]
    radius_cm: NDArray[np.float64] | None
    depth: int
    children: tuple[str, ...]
    branches: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class NetworkTree:
    """A centerline network as a rooted tree, in cm.

    Attributes
    ----------
    branches : tuple of NetworkBranch
        One per outlet: in the order of ``outlets`` when given, else in walk order
        (lines in file order at every node).
    segments : tuple of NetworkSegment
        The tree, parents before children.
    pieces : tuple of OrientedPiece
        The input pieces the tree uses, each oriented away from the inlet.
    dropped : tuple of str
        Lines the tree does not use (beyond the named outlets, or off their paths).
    inlet_cm : ndarray of shape (3,)
        The inlet.
    merge_tolerance_cm : float or None
        The fixed merge tolerance, or None when it was 0.5 x the local radius.
    """

    branches: tuple[NetworkBranch, ...]
    segments: tuple[NetworkSegment, ...]
    pieces: tuple[OrientedPiece, ...]
    dropped: tuple[str, ...]
    inlet_cm: NDArray[np.float64]
    merge_tolerance_cm: float | None

    @property
    def branch_names(self) -> tuple[str, ...]:
        """The outlet names, in branch order."""
        return tuple(b.name for b in self.branches)

    @property
    def has_radius(self) -> bool:
        """True when the branches carry a lumen radius."""
        return self.branches[0].radius_cm is not None

    def branch(self, name: str) -> NetworkBranch:
        """The branch ending at outlet ``name``."""
        for b in self.branches:
            if b.name == name:
                return b
        raise NetworkError(
            f"no branch {name!r}; outlets: {', '.join(self.branch_names)}",
            field="branch",
            value=name,
        )


def network_tree(
    lines: CenterlineLines,
    *,
    inlet: object = "auto",
    outlets: Sequence[str] | None = None,
    join_tolerance_cm: float = DEFAULT_JOIN_TOLERANCE_CM,
    merge_tolerance_cm: float | None = None,
) -> NetworkTree:
    """Make one rooted tree of a network's lines.

    Parameters
    ----------
    lines : CenterlineLines
        From :func:`catsim.vessels.readers.read_centerline_lines` (cm).
    inlet : "auto", int, (str, "start" | "end") or (x, y, z)
        ``"auto"``: the point where most lines start (ties: an open end, which only
        one piece touches; still tied: an error listing the candidates). An int
        ``k``: end point ``k`` (``2*i`` = start of line ``i``, ``2*i+1`` its end; see
        :func:`end_points`).
        A line name and end. Or coordinates in cm: the line end nearest to them.
    outlets : sequence of str, optional
        Line names to stop at: the tree is the union of the paths from the inlet to
        these lines' far ends; lines beyond or off these paths are dropped. Default:
        every end the walk reaches is an outlet, and every line must be reached.
    join_tolerance_cm : float
        Ends (and inner vertices) closer than this are one node.
    merge_tolerance_cm : float, optional
        Paths closer than this share vertices. Default 0.5 x the smaller local
        lumen radius; without radii, ``join_tolerance_cm``.

    Returns
    -------
    NetworkTree

    Raises
    ------
    NetworkError
        Loops, lines that join nothing or that the inlet does not reach, two
        inlets, unknown or unreachable outlets, a line that runs along another to
        its end (no outlet of its own); each names the file and the line.
    """
    join = _tolerance(join_tolerance_cm, "join_tolerance_cm")
    merge = (
        None
        if merge_tolerance_cm is None
        else _tolerance(merge_tolerance_cm, "merge_tolerance_cm", zero=True)
    )
    graph = PieceGraph(lines, join)
    walk = graph.walk(graph.inlet_node(inlet), outlets)
    use_radius = all(lines.radii[p.line] is not None for p in walk.pieces)
    if merge is None and not use_radius:
        merge = join
    paths = [_path(lines, walk.pieces, chain, use_radius) for _, chain in walk.outlets]
    names = [
        _unique(name, [n for n, _ in walk.outlets[:k]]) for k, (name, _) in enumerate(walk.outlets)
    ]
    branches: list[NetworkBranch] = []
    for name, (points, radius), (_, chain) in zip(names, paths, walk.outlets, strict=True):
        branches.append(
            _merge(branches, name, points, radius, merge, lines, walk.pieces[chain[-1]])
        )
    return NetworkTree(
        tuple(branches),
        _segments(branches),
        walk.pieces,
        walk.dropped,
        _readonly(walk.inlet_cm),
        merge,
    )


def _tolerance(value: float, name: str, *, zero: bool = False) -> float:
    try:
        v = finite_scalar(value, name)
    except (TypeError, ValueError) as exc:
        raise NetworkError(str(exc), field=name, value=value) from None
    if v < 0.0 or (v == 0.0 and not zero):
        raise NetworkError(
            f"must be {'>= 0' if zero else 'positive'} (cm)", field=name, value=value
        )
    return v


def _unique(name: str, taken: list[str]) -> str:
    if name not in taken:
        return name
    k = 2
    while f"{name}#{k}" in taken:
        k += 1
    return f"{name}#{k}"


def _path(
    lines: CenterlineLines,
    pieces: tuple[OrientedPiece, ...],
    chain: tuple[int, ...],
    use_radius: bool,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """The inlet-to-outlet vertices of a chain of pieces (each joint vertex once)."""
    pts: list[NDArray[np.float64]] = []
    rad: list[NDArray[np.float64]] = []
    for n, k in enumerate(chain):
        p = pieces[k]
        span = slice(p.first_vertex, p.last_vertex + 1)
        xyz = lines.lines[p.line][span]
        r = lines.radii[p.line][span] if use_radius else None  # type: ignore[index]
        if p.reversed:
            xyz = xyz[::-1]
            r = None if r is None else r[::-1]
        skip = 1 if n else 0  # the joint vertex is the previous piece's
        pts.append(xyz[skip:])
        if r is not None:
            rad.append(r[skip:])
    return np.vstack(pts), (np.concatenate(rad) if use_radius else None)


def _nearest_on(
    a: NDArray[np.float64], q: NDArray[np.float64], from_segment: int
) -> tuple[float, int, float]:
    """Distance from ``q`` to the polyline ``a`` (segments from ``from_segment`` on).

    Returns (distance, segment index, parameter t in [0, 1] along it).
    """
    p0 = a[from_segment:-1]
    d = a[from_segment + 1 :] - p0
    dd = np.einsum("ij,ij->i", d, d)
    t = np.where(dd > 0.0, np.einsum("ij,ij->i", q - p0, d) / np.where(dd > 0.0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    dist = np.linalg.norm(p0 + t[:, None] * d - q, axis=1)
    k = int(np.argmin(dist))
    return float(dist[k]), from_segment + k, float(t[k])


def _fork(
    a: NetworkBranch,
    points: NDArray[np.float64],
    radius: NDArray[np.float64] | None,
    merge: float | None,
) -> tuple[int, int]:
    """(j, k): the new path shares ``a``'s vertices 0..j and goes on with its own from k.

    k is the first vertex of the new path farther from ``a`` than the tolerance
    (the search along ``a`` only moves forward); j is ``a``'s last vertex at or
    before the point of ``a`` nearest to vertex k-1. k = len(points) when the new
    path never leaves ``a``.
    """
    seg, t = 0, 0.0
    for i in range(points.shape[0]):
        dist, s, ti = _nearest_on(a.points_cm, points[i], seg)
        if merge is not None:
            tol = merge
        else:
            assert radius is not None and a.radius_cm is not None
            ra = a.radius_cm[s] + ti * (a.radius_cm[s + 1] - a.radius_cm[s])
            tol = MERGE_RADIUS_FRACTION * min(float(radius[i]), float(ra))
        if dist > tol:
            if i == 0:
                return 0, 1  # paths always share the inlet
            return seg + (1 if t >= _AT_VERTEX else 0), i  # from vertex i-1's projection
        seg, t = s, ti
    return seg + (1 if t >= _AT_VERTEX else 0), points.shape[0]


def _merge(
    done: list[NetworkBranch],
    name: str,
    points: NDArray[np.float64],
    radius: NDArray[np.float64] | None,
    merge: float | None,
    lines: CenterlineLines,
    outlet_piece: OrientedPiece,
) -> NetworkBranch:
    """The branch for a new path: its prefix along an earlier branch replaced by that one's."""
    if not done:
        return NetworkBranch(
            name, _readonly(points), None if radius is None else _readonly(radius), None, 0
        )
    best: tuple[int, int, NetworkBranch] | None = None
    for a in done:
        j, k = _fork(a, points, radius, merge)
        if k == points.shape[0] or j >= a.points_cm.shape[0] - 1:
            other, outlet = (a.name, name) if k == points.shape[0] else (name, a.name)
            raise NetworkError(
                f"the path to outlet {outlet!r} runs along the path to {other!r} to its "
                "end (within the merge tolerance): it has no outlet of its own; leave one "
                "line out or give a smaller merge_tolerance_cm",
                file=lines.files[outlet_piece.line],
                field=lines.fields[outlet_piece.line],
            )
        if best is None or j > best[0]:
            best = (j, k, a)
    assert best is not None
    j, k, a = best
    pts = np.vstack([a.points_cm[: j + 1], points[k:]])
    rad = None
    if radius is not None and a.radius_cm is not None:
        rad = _readonly(np.concatenate([a.radius_cm[: j + 1], radius[k:]]))
    return NetworkBranch(name, _readonly(pts), rad, a.name, j)


def shared_segments(
    names: Sequence[str],
    points: Sequence[NDArray[np.float64]],
    radii: Sequence[NDArray[np.float64] | None],
) -> tuple[NetworkSegment, ...]:
    """The segment tree of branch polylines (any dimension) that share prefixes bit for bit.

    The rule of :attr:`NetworkTree.segments`: a segment is a run of vertices shared
    by the same set of branches (parents first, ids as there). Used for the
    projected branches of a network (:mod:`catsim.vessels.network_vessel`).
    """
    shells = [
        NetworkBranch(name, _readonly(p), None if r is None else _readonly(r), None, 0)
        for name, p, r in zip(names, points, radii, strict=True)
    ]
    if not shells:
        raise ValueError("shared_segments: needs at least one branch")
    return _segments(shells)


def _shared(a: NDArray[np.float64], b: NDArray[np.float64]) -> int:
    """Number of leading vertices ``a`` and ``b`` have bit for bit in common."""
    n = min(a.shape[0], b.shape[0])
    same = np.all(a[:n] == b[:n], axis=1)
    return n if bool(np.all(same)) else int(np.argmin(same))


def _segments(branches: list[NetworkBranch]) -> tuple[NetworkSegment, ...]:
    """Cut the branches into runs shared by the same branches (parents first)."""
    out: list[NetworkSegment] = []
    pts = [b.points_cm for b in branches]
    common = [[_shared(p, q) for q in pts] for p in pts]

    def split(group: list[int], start: int) -> list[list[int]]:
        parts: list[list[int]] = []
        for b in group:
            for part in parts:
                if common[part[0]][b] > start + 1:
                    part.append(b)
                    break
            else:
                parts.append([b])
        return parts

    def build(group: list[int], start: int, seg_id: str, depth: int) -> str:
        first = branches[group[0]]
        end = (
            first.points_cm.shape[0] - 1
            if len(group) == 1
            else min(common[group[0]][b] for b in group[1:]) - 1
        )
        index = len(out)
        out.append(None)  # type: ignore[arg-type]  # placeholder: parents before children
        kids = split(group, end) if len(group) > 1 else []
        child_ids = tuple(
            build(part, end, seg_id + (str(c) if c < 10 else f"[{c}]"), depth + 1)
            for c, part in enumerate(kids)
        )
        span = slice(start, end + 1)
        rad = None if first.radius_cm is None else _readonly(first.radius_cm[span])
        out[index] = NetworkSegment(
            seg_id,
            _readonly(first.points_cm[span]),
            rad,
            depth,
            child_ids,
            tuple(branches[b].name for b in group),
        )
        return seg_id

    everyone = list(range(len(branches)))
    root_end = min((common[0][b] for b in everyone[1:]), default=pts[0].shape[0]) - 1
    if len(branches) > 1 and root_end == 0:
        # The branches share only the inlet: no root segment, one per first piece.
        for c, part in enumerate(split(everyone, 0)):
            build(part, 0, str(c) if c < 10 else f"[{c}]", 1)
    else:
        build(everyone, 0, "", 1)
    return tuple(out)
