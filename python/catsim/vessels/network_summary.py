"""What ``catsim validate FILE.vtp`` says about a centerline network (method.md section 8).

A network file is checked before any scenario is written for it: its branches
(one per outlet), their lengths, the range of the lumen radius, how far it is from
a plane (a planar projection is only an indication where that distance is not
small against the lumen radius) and, for a given catheter radius, the runs of a
branch where the lumen is no wider than the catheter (impassable: method.md 8).

Pure Python + numpy over :class:`~catsim.vessels.network.NetworkTree` (cm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from catsim.vessels.network import NetworkBranch, NetworkTree
from catsim.vessels.planar import project_to_best_fit_plane
from catsim.vessels.polyline import cumulative_lengths

__all__ = ["BranchSummary", "NarrowRun", "NetworkSummary", "summarise_network"]


@dataclass(frozen=True)
class NarrowRun:
    """A run of vertices whose lumen radius is <= the catheter radius + margin.

    Arc lengths are along the branch from the inlet (cm); the narrowest vertex of
    the run has radius ``radius_cm`` at arc length ``at_cm``.
    """

    start_cm: float
    end_cm: float
    radius_cm: float
    at_cm: float


@dataclass(frozen=True)
class BranchSummary:
    """One inlet-to-outlet branch: length, radius range, distance from the network's plane."""

    name: str
    n_vertices: int
    length_cm: float
    min_radius_cm: float | None
    max_radius_cm: float | None
    out_of_plane_cm: float
    parent: str | None
    narrow: tuple[NarrowRun, ...]


@dataclass(frozen=True)
class NetworkSummary:
    """The summary of a network tree."""

    branches: tuple[BranchSummary, ...]
    inlet_cm: NDArray[np.float64]
    out_of_plane_cm: float
    catheter_radius_cm: float | None
    margin_cm: float
    dropped: tuple[str, ...]

    @property
    def impassable(self) -> tuple[str, ...]:
        """Names of the branches with a narrow run (empty without a catheter radius)."""
        return tuple(b.name for b in self.branches if b.narrow)

    def lines(self) -> list[str]:
        """The summary as printable lines (lengths in cm, radii in mm and cm)."""
        out = [
            f"network: {len(self.branches)} branch(es) from the inlet at "
            f"({', '.join(f'{v:.4g}' for v in self.inlet_cm)}) cm"
        ]
        if self.dropped:
            out.append(f"  lines not used: {', '.join(self.dropped)}")
        out.append(
            f"  largest distance from the best-fit plane: {self.out_of_plane_cm:.4g} cm "
            f"({10 * self.out_of_plane_cm:.4g} mm)"
        )
        for b in self.branches:
            radius = (
                "no lumen radius"
                if b.min_radius_cm is None
                else f"lumen radius {10 * b.min_radius_cm:.4g}-{10 * (b.max_radius_cm or 0):.4g} mm"
            )
            fork = "" if b.parent is None else f", shares its start with {b.parent!r}"
            out.append(
                f"  branch {b.name!r}: {b.length_cm:.4g} cm, {b.n_vertices} vertices, {radius}, "
                f"out of plane {b.out_of_plane_cm:.4g} cm{fork}"
            )
            if b.min_radius_cm is not None and b.out_of_plane_cm > b.min_radius_cm:
                out.append(
                    "    (a planar projection moves this branch by more than its narrowest "
                    "lumen radius: track it in 3D)"
                )
            for run in b.narrow:
                out.append(
                    f"    impassable for a catheter of radius {self.catheter_radius_cm:g} cm"
                    f"{f' + margin {self.margin_cm:g} cm' if self.margin_cm else ''}: "
                    f"{run.start_cm:.4g}-{run.end_cm:.4g} cm from the inlet, lumen radius "
                    f"down to {10 * run.radius_cm:.4g} mm at {run.at_cm:.4g} cm"
                )
        if self.catheter_radius_cm is not None and not self.impassable:
            out.append(
                f"  every branch is wider than a catheter of radius {self.catheter_radius_cm:g} cm"
            )
        return out


def _narrow_runs(
    s: NDArray[np.float64], radius: NDArray[np.float64], limit: float
) -> tuple[NarrowRun, ...]:
    narrow = radius <= limit
    if not narrow.any():
        return ()
    edges = np.diff(np.concatenate(([0], narrow.astype(np.int8), [0])))
    runs = []
    for a, z in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True):
        k = a + int(np.argmin(radius[a : z + 1]))
        runs.append(NarrowRun(float(s[a]), float(s[z]), float(radius[k]), float(s[k])))
    return tuple(runs)


def _plane_distances(
    points: NDArray[np.float64], origin: NDArray[np.float64], normal: NDArray[np.float64]
) -> float:
    return float(np.max(np.abs((points - origin) @ normal)))


def _branch(
    b: NetworkBranch,
    origin: NDArray[np.float64],
    normal: NDArray[np.float64],
    limit: float | None,
) -> BranchSummary:
    s = cumulative_lengths(b.points_cm)
    r = b.radius_cm
    return BranchSummary(
        name=b.name,
        n_vertices=len(b.points_cm),
        length_cm=float(s[-1]),
        min_radius_cm=None if r is None else float(np.min(r)),
        max_radius_cm=None if r is None else float(np.max(r)),
        out_of_plane_cm=_plane_distances(b.points_cm, origin, normal),
        parent=b.parent,
        narrow=() if r is None or limit is None else _narrow_runs(s, r, limit),
    )


def summarise_network(
    tree: NetworkTree, *, catheter_radius_cm: float | None = None, margin_cm: float = 0.0
) -> NetworkSummary:
    """Summarise ``tree``; with ``catheter_radius_cm``, find its impassable runs.

    The best-fit plane is the least-squares plane of the network's vertices, each once
    (:func:`~catsim.vessels.planar.project_to_best_fit_plane`).
    """
    # each vertex once: branches repeat the vertices they share
    every = np.unique(np.concatenate([b.points_cm for b in tree.branches]), axis=0)
    _, out_of_plane, origin, normal = project_to_best_fit_plane(every)
    limit = None if catheter_radius_cm is None else float(catheter_radius_cm) + float(margin_cm)
    return NetworkSummary(
        branches=tuple(_branch(b, origin, normal, limit) for b in tree.branches),
        inlet_cm=np.asarray(tree.inlet_cm, dtype=np.float64),
        out_of_plane_cm=float(out_of_plane),
        catheter_radius_cm=None if catheter_radius_cm is None else float(catheter_radius_cm),
        margin_cm=float(margin_cm),
        dropped=tree.dropped,
    )
