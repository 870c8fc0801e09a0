"""Vessels as branches and segments: what the tracker walks and the plots draw.

A :class:`Vessel` is a tuple of root-to-leaf :class:`Branch` polylines (cm), plus
the :class:`TreeSegment` structure for plotting and for sharing work between
branches with a common prefix. Fractal trees are built in :mod:`catsim.vessels.fractal`,
single centerlines come from pieces (:mod:`catsim.vessels.pieces`), files
(:mod:`catsim.vessels.files`) or inline points.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim.vessels.polyline import polyline_length

__all__ = ["PARALLEL_SINE", "Branch", "TreeSegment", "Vessel", "check_reference_normal"]

#: A reference normal whose angle to the first tangent has a sine below this is
#: parallel to it (its projection orthogonal to the tangent is not a direction).
PARALLEL_SINE = 1e-6


def _readonly_points(points: ArrayLike, what: str, *, min_points: int) -> NDArray[np.float64]:
    """Copy ``points`` to a read-only (N, 2) or (N, 3) float64 array, checking shape
    and finiteness."""
    arr = np.array(points, dtype=np.float64)  # a copy: callers may not mutate ours
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"{what}: points must have shape (N, 2) or (N, 3), got {arr.shape}")
    if arr.shape[0] < min_points:
        raise ValueError(f"{what}: needs at least {min_points} points, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: points must be finite (no NaN or inf)")
    arr.flags.writeable = False
    return arr


def first_tangent(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit tangent (3,) of the first non-zero segment (z = 0 for planar points)."""
    steps = np.diff(points, axis=0)
    norms = np.linalg.norm(steps, axis=1)
    k = int(np.flatnonzero(norms > 0.0)[0])
    t = steps[k] / norms[k]
    return t if t.shape[0] == 3 else np.array([t[0], t[1], 0.0])


def check_reference_normal(normal: ArrayLike, vessel: Vessel) -> NDArray[np.float64]:
    """``normal`` as a read-only (3,) array, after checking it against ``vessel``.

    Raises
    ------
    ValueError
        Not three finite numbers, zero, or parallel to the first tangent of a
        branch (the message names the branch and the tangent).
    """
    arr = np.array(normal, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"vessel {vessel.name!r}: reference_normal must be three finite numbers "
            f"[x, y, z], got {np.asarray(normal).tolist()!r}"
        )
    size = float(np.linalg.norm(arr))
    if size == 0.0:
        raise ValueError(f"vessel {vessel.name!r}: reference_normal must not be zero")
    for b in vessel.branches:
        t = first_tangent(b.points)
        sine = float(np.linalg.norm(np.cross(arr / size, t)))
        if sine < PARALLEL_SINE:
            raise ValueError(
                f"vessel {vessel.name!r}: reference_normal {arr.tolist()} is parallel to "
                f"the first tangent {np.round(t, 12).tolist()} of branch {b.id!r}; it must "
                f"have a component orthogonal to it (e1 of the start frame)"
            )
    arr.flags.writeable = False
    return arr


def _same_array(a: NDArray | None, b: NDArray | None) -> bool:
    if a is None or b is None:
        return a is b
    return a.shape == b.shape and bool(np.array_equal(a, b))


@dataclass(frozen=True, eq=False)
class Branch:
    """One root-to-leaf path of a vessel, as a polyline.

    Parameters
    ----------
    id : str
        Left/right choices from the root (``"0"`` = φ1 child), e.g. ``"01101"``;
        single-centerline vessels use ``"main"``.
    points : ndarray of shape (N, 2) or (N, 3)
        Vertices in cm, first point = vessel start. Stored as a read-only float64 copy.
        (N, 3) for a 3-D vessel (method.md section 7).
    radius_cm : ndarray of shape (N,), optional
        Vessel radius at each vertex in cm, when known (centerline files).
    """

    id: str
    points: NDArray[np.float64]
    radius_cm: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str):
            raise ValueError(f"branch id must be a string, got {self.id!r}")
        pts = _readonly_points(self.points, f"branch {self.id!r}", min_points=2)
        if not np.any(np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.0):
            raise ValueError(f"branch {self.id!r}: needs at least two distinct points")
        object.__setattr__(self, "points", pts)
        if self.radius_cm is not None:
            rad = np.array(self.radius_cm, dtype=np.float64)
            if rad.shape != (pts.shape[0],):
                raise ValueError(
                    f"branch {self.id!r}: radius_cm must have shape "
                    f"({pts.shape[0]},), got {rad.shape}"
                )
            if not np.all(np.isfinite(rad) & (rad > 0.0)):
                raise ValueError(f"branch {self.id!r}: radius_cm must be positive and finite")
            rad.flags.writeable = False
            object.__setattr__(self, "radius_cm", rad)

    @property
    def length_cm(self) -> float:
        """Polyline length in cm."""
        return polyline_length(self.points)

    @property
    def dim(self) -> int:
        """2 for a planar branch, 3 for a 3-D one."""
        return int(self.points.shape[1])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Branch):
            return NotImplemented
        return (
            self.id == other.id
            and _same_array(self.points, other.points)
            and _same_array(self.radius_cm, other.radius_cm)
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable


@dataclass(frozen=True, eq=False)
class TreeSegment:
    """One segment of a vessel tree, for plotting and prefix sharing.

    Parameters
    ----------
    id : str
        ``""`` for the root, else the choices to reach it, e.g. ``"0"``, ``"01"``.
    points : ndarray of shape (m, 2) or (m, 3)
        Vertices in cm, both end vertices included (m = 2 for tree segments).
    depth : int
        1 for the root, up to n_br for leaves.
    children : tuple of str
        Ids of the child segments (empty for a leaf).
    """

    id: str
    points: NDArray[np.float64]
    depth: int
    children: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "points", _readonly_points(self.points, f"segment {self.id!r}", min_points=2)
        )
        object.__setattr__(self, "children", tuple(self.children))
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 1:
            raise ValueError(
                f"segment {self.id!r}: depth must be an integer >= 1, got {self.depth!r}"
            )

    @property
    def length_cm(self) -> float:
        """Polyline length in cm."""
        return polyline_length(self.points)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TreeSegment):
            return NotImplemented
        return (
            self.id == other.id
            and self.depth == other.depth
            and self.children == other.children
            and _same_array(self.points, other.points)
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Vessel:
    """A vessel: its root-to-leaf branches and its segment tree.

    Parameters
    ----------
    name : str
        Display name (usually the scenario name).
    branches : tuple of Branch
        In id order (``"000..0"`` first); ``("main",)`` for a single centerline.
    segments : tuple of TreeSegment
        The tree for plotting; a single centerline has one segment with id ``""``.
    reference_normal : ndarray of shape (3,), optional
        The scenario's ``vessel.reference_normal`` (method.md section 7): e1 of the
        start frame is it projected orthogonal to the first tangent. Checked here:
        three finite numbers, not parallel to the first tangent of any branch (a
        planar branch's tangent is taken in the plane z = 0). Stored read-only.

    All branches and segments have the same dimension: 2 (planar) or 3.
    """

    name: str
    branches: tuple[Branch, ...]
    segments: tuple[TreeSegment, ...]
    reference_normal: NDArray[np.float64] | None = None
    _by_id: dict[str, Branch] = field(init=False, repr=False)
    _segments_by_id: dict[str, TreeSegment] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "branches", tuple(self.branches))
        object.__setattr__(self, "segments", tuple(self.segments))
        if not self.branches:
            raise ValueError(f"vessel {self.name!r}: needs at least one branch")
        by_id = {b.id: b for b in self.branches}
        if len(by_id) != len(self.branches):
            raise ValueError(f"vessel {self.name!r}: branch ids must be unique")
        seg_by_id = {s.id: s for s in self.segments}
        if len(seg_by_id) != len(self.segments):
            raise ValueError(f"vessel {self.name!r}: segment ids must be unique")
        dims = {b.dim for b in self.branches} | {s.points.shape[1] for s in self.segments}
        if len(dims) != 1:
            raise ValueError(f"vessel {self.name!r}: branches and segments mix 2-D and 3-D points")
        object.__setattr__(self, "_by_id", by_id)
        object.__setattr__(self, "_segments_by_id", seg_by_id)
        if self.reference_normal is not None:
            object.__setattr__(
                self, "reference_normal", check_reference_normal(self.reference_normal, self)
            )

    @classmethod
    def from_centerline(
        cls,
        name: str,
        points: ArrayLike | Branch,
        *,
        radius_cm: ArrayLike | None = None,
        reference_normal: ArrayLike | None = None,
    ) -> Vessel:
        """A single-centerline vessel: one branch ``"main"`` and one segment ``""``.

        Parameters
        ----------
        name : str
            Display name.
        points : array_like of shape (N, 2) or (N, 3), or Branch
            Centerline vertices in cm, N >= 2 with at least two distinct points; or a
            branch (e.g. what :func:`catsim.vessels.files.load_centerline` returns),
            whose points and radius are used.
        radius_cm : array_like of shape (N,), optional
            Vessel radius at each vertex in cm (default: the branch's, if any).
        reference_normal : array_like of shape (3,), optional
            See the class.
        """
        if isinstance(points, Branch):
            if radius_cm is None:
                radius_cm = points.radius_cm
            points = points.points
        branch = Branch(
            "main",
            np.asarray(points, dtype=np.float64),
            None if radius_cm is None else np.asarray(radius_cm, dtype=np.float64),
        )
        return cls(
            name,
            (branch,),
            (TreeSegment("", branch.points, 1, ()),),
            None if reference_normal is None else np.asarray(reference_normal, dtype=np.float64),
        )

    @property
    def dim(self) -> int:
        """2 for a planar vessel, 3 for a 3-D one."""
        return self.branches[0].dim

    @property
    def branch_ids(self) -> tuple[str, ...]:
        """Ids of all branches, in order."""
        return tuple(b.id for b in self.branches)

    @property
    def is_tree(self) -> bool:
        """True when the vessel has more than one segment (a fork somewhere)."""
        return len(self.segments) > 1

    def branch(self, branch_id: str) -> Branch:
        """The branch with id ``branch_id``.

        Raises
        ------
        ValueError
            If there is no such branch; the message lists the valid ids.
        """
        try:
            return self._by_id[branch_id]
        except (KeyError, TypeError):
            ids = self.branch_ids
            shown = ", ".join(repr(i) for i in ids[:16])
            more = f", ... ({len(ids)} in all)" if len(ids) > 16 else ""
            raise ValueError(
                f"vessel {self.name!r} has no branch {branch_id!r}; valid ids: {shown}{more}"
            ) from None

    def segment(self, segment_id: str) -> TreeSegment:
        """The segment with id ``segment_id`` (``""`` = root).

        Raises
        ------
        ValueError
            If there is no such segment.
        """
        try:
            return self._segments_by_id[segment_id]
        except (KeyError, TypeError):
            raise ValueError(
                f"vessel {self.name!r} has no segment {segment_id!r} "
                f"({len(self.segments)} segments)"
            ) from None

    def __repr__(self) -> str:
        # The default repr would print every array of a 2^16-branch tree.
        return (
            f"Vessel(name={self.name!r}, {len(self.branches)} branches, "
            f"{len(self.segments)} segments)"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Vessel):
            return NotImplemented
        return (
            self.name == other.name
            and self.branches == other.branches
            and self.segments == other.segments
            and _same_array(self.reference_normal, other.reference_normal)
        )

    __hash__ = None  # type: ignore[assignment]
