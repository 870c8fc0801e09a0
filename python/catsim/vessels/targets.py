"""Targets: where tracking of a branch starts and stops (issue 11, item 3).

A branch is tracked from its start to its outlet by default. A :class:`Target`
changes that, in this order:

1. ``reverse``: the centerline is walked from its end to its start (single
   centerlines only; a network chooses its start with ``inlet``);
2. ``stop_at_arc_cm`` (an arc length of the branch, measured from its start) or
   ``stop_near_cm`` (the landmark's nearest point on the branch, the first one
   along it when several are equally near) sets the end;
3. ``start_offset_cm`` drops the part before that arc length: the catheter starts
   straight in the access vessel with its tip there, as it does at a branch start.

The cut is geometric: the branch becomes the part of its polyline between the
start and the stop arc lengths, with the end points interpolated linearly (the
radius too) unless they fall within :data:`SNAP_CM` of a vertex, which is then
used as it is. Branches that share a prefix and are cut at the same start keep
that prefix bit for bit (same vertices, same interpolation).

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim.vessels.polyline import cumulative_lengths
from catsim.vessels.tree import Branch, Vessel

__all__ = ["SNAP_CM", "Target", "TargetError", "apply_targets", "cut_branch", "nearest_arc_length"]

#: A cut this close (cm) to a vertex uses the vertex (no sliver of a segment).
SNAP_CM = 1e-6  # = scenario.spec.MIN_LENGTH_CM, the shortest segment allowed


class TargetError(ValueError):
    """A target that does not fit its branch; ``key`` is the target key at fault."""

    def __init__(self, key: str, reason: str, branch: str | None = None) -> None:
        super().__init__(reason)
        self.key = key
        self.reason = reason
        self.branch = branch


@dataclass(frozen=True)
class Target:
    """Where one branch is tracked from and to (see the module docstring).

    Attributes
    ----------
    start_offset_cm : float
        Arc length (cm, >= 0) where tracking starts.
    reverse : bool
        Walk the centerline from its end.
    stop_at_arc_cm : float or None
        Arc length (cm, from the start of the possibly reversed branch) to stop at.
    stop_near_cm : tuple of float or None
        A landmark (cm, as many coordinates as the vessel has); tracking stops at
        the branch's nearest point to it. At most one of the two stops is given.
    """

    start_offset_cm: float = 0.0
    reverse: bool = False
    stop_at_arc_cm: float | None = None
    stop_near_cm: tuple[float, ...] | None = None

    @property
    def is_default(self) -> bool:
        """Whether the target is the whole branch, start to outlet."""
        return self == Target()


def nearest_arc_length(points: ArrayLike, landmark: ArrayLike) -> tuple[float, float]:
    """Arc length of the point of the polyline nearest ``landmark``, and the distance.

    Exact projection onto every segment; of equally near points the first along
    the polyline.
    """
    pts = np.asarray(points, dtype=np.float64)
    q = np.asarray(landmark, dtype=np.float64)
    a, b = pts[:-1], pts[1:]
    d = b - a
    length2 = np.einsum("ij,ij->i", d, d)
    u = np.clip(np.einsum("ij,ij->i", q - a, d) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    nearest = a + u[:, None] * d
    dist = np.linalg.norm(nearest - q, axis=1)
    k = int(np.argmin(dist))
    s = cumulative_lengths(pts)
    return float(s[k] + u[k] * np.sqrt(length2[k])), float(dist[k])


def _point_at(
    pts: NDArray[np.float64], rad: NDArray[np.float64] | None, s: NDArray[np.float64], at: float
) -> tuple[NDArray[np.float64], float | None]:
    """The point (and radius) at arc length ``at``: a vertex within SNAP_CM, else
    interpolated on its segment."""
    near = np.flatnonzero(np.abs(s - at) <= SNAP_CM)
    if near.size:
        k = int(near[0])
        return pts[k], None if rad is None else float(rad[k])
    k = int(np.clip(np.searchsorted(s, at, side="right") - 1, 0, len(s) - 2))
    u = (at - s[k]) / (s[k + 1] - s[k])
    point = pts[k] + u * (pts[k + 1] - pts[k])
    return point, None if rad is None else float(rad[k] + u * (rad[k + 1] - rad[k]))


def cut_branch(branch: Branch, start_cm: float, stop_cm: float) -> Branch:
    """The part of ``branch`` between two arc lengths (0 <= start < stop <= length).

    The vertices strictly between them (farther than SNAP_CM) are kept as they are.
    """
    pts, rad = branch.points, branch.radius_cm
    s = cumulative_lengths(pts)
    p0, r0 = _point_at(pts, rad, s, start_cm)
    p1, r1 = _point_at(pts, rad, s, stop_cm)
    inner = (s > start_cm + SNAP_CM) & (s < stop_cm - SNAP_CM)
    new_pts = np.vstack([p0[None, :], pts[inner], p1[None, :]])
    new_rad = None
    if rad is not None:
        assert r0 is not None and r1 is not None
        new_rad = np.concatenate(([r0], rad[inner], [r1]))
    return Branch(branch.id, new_pts, new_rad)


def _stop_arc(branch: Branch, target: Target) -> float:
    length = branch.length_cm
    if target.stop_at_arc_cm is not None:
        stop = float(target.stop_at_arc_cm)
        if stop > length + SNAP_CM:
            raise TargetError(
                "stop_at_arc_cm",
                f"is beyond the end of branch {branch.id!r}, which is {length:.6g} cm long",
            )
        return min(stop, length)
    if target.stop_near_cm is not None:
        landmark = np.asarray(target.stop_near_cm, dtype=np.float64)
        if landmark.shape != (branch.dim,):
            want = "[x, y]" if branch.dim == 2 else "[x, y, z]"
            raise TargetError(
                "stop_near_cm",
                f"must be {want} (cm): branch {branch.id!r} is {branch.dim}-D",
            )
        at, _ = nearest_arc_length(branch.points, landmark)
        return at
    return length


def _one(branch: Branch, target: Target) -> Branch:
    if target.reverse:
        rad = None if branch.radius_cm is None else branch.radius_cm[::-1]
        branch = Branch(branch.id, branch.points[::-1], rad)
    stop = _stop_arc(branch, target)
    start = float(target.start_offset_cm)
    if not stop > start + SNAP_CM:
        key = (
            "start_offset_cm"
            if target.start_offset_cm
            else ("stop_at_arc_cm" if target.stop_at_arc_cm is not None else "stop_near_cm")
        )
        raise TargetError(
            key,
            f"leaves nothing to track on branch {branch.id!r}: it would start at "
            f"s = {start:.6g} cm and stop at s = {stop:.6g} cm",
        )
    if start <= SNAP_CM and stop >= branch.length_cm - SNAP_CM:
        return branch
    return cut_branch(branch, start, stop)


def apply_targets(
    vessel: Vessel, default: Target, per_branch: Mapping[str, Target] | None = None
) -> Vessel:
    """``vessel`` with every branch cut to its target.

    Parameters
    ----------
    vessel : Vessel
        A single centerline or a network (its segments are rebuilt from the cut
        branches); a fractal tree is refused by the scenario before this.
    default : Target
        For every branch without its own.
    per_branch : Mapping of str to Target, optional
        By branch id.

    Raises
    ------
    TargetError
        A target that does not fit its branch.
    ValueError
        An unknown branch id.
    """
    from catsim.vessels.network_vessel import network_vessel

    per_branch = dict(per_branch or {})
    for key in per_branch:
        vessel.branch(key)  # raises, listing the valid ids
    if default.is_default and not per_branch:
        return vessel
    cut = []
    for b in vessel.branches:
        try:
            cut.append(_one(b, per_branch.get(b.id, default)))
        except TargetError as exc:
            raise TargetError(exc.key, exc.reason, b.id) from None
    normal = vessel.reference_normal
    if len(cut) == 1:
        return Vessel.from_centerline(vessel.name, cut[0], reference_normal=normal)
    rebuilt, _ = network_vessel(
        vessel.name, [b.id for b in cut], [b.points for b in cut], [b.radius_cm for b in cut]
    )
    if normal is None:
        return rebuilt
    return Vessel(rebuilt.name, rebuilt.branches, rebuilt.segments, normal)
