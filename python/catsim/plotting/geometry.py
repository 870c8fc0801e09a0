"""What the figures of one trajectory draw, read from its records, and the view
of the branch they share."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from catsim.io.results import RunResults
from catsim.planning.records import TrackResult

__all__ = [
    "TrajectoryGeometry",
    "default_every",
    "draw_vessel",
    "geometry_figsize",
    "mark_failure",
    "trajectory_geometry",
    "zoom",
]


@dataclass(frozen=True)
class TrajectoryGeometry:
    """What the figures of one planned trajectory draw, read from its records.

    Attributes
    ----------
    track : TrackResult
        The plan, as read from the results (with the base pose of every step).
    vessel : list of ndarray (m, 2)
        The points of every vessel segment, drawn as context (cm).
    centerline : ndarray (N, 2)
        The branch centerline (cm).
    access : ndarray (2, 2)
        The straight access segment before the centerline start (cm).
    targets : ndarray (T, 2)
        All nominal points of the branch, reached or not (cm).
    bases : ndarray (k + 1, 2)
        Base point before step 1 and after each completed step (cm).
    headings : ndarray (k + 1,)
        Base headings (rad).
    shapes : list of ndarray (m, 2)
        Catheter shapes, initial state first (cm).
    tips : ndarray (k + 1, 2)
        The initial tip and the recorded tip after each step (cm).
    """

    track: TrackResult
    vessel: list[NDArray[np.float64]]
    centerline: NDArray[np.float64]
    access: NDArray[np.float64]
    targets: NDArray[np.float64]
    bases: NDArray[np.float64]
    headings: NDArray[np.float64]
    shapes: list[NDArray[np.float64]]
    tips: NDArray[np.float64]


def trajectory_geometry(
    data: RunResults, n: int, branch: str, samples: int = 81
) -> TrajectoryGeometry:
    """The catheter shapes, base poses, tips and targets of one trajectory.

    Each shape is the catheter of the run's design (:meth:`Catheter.from_spec`)
    drawn with :meth:`Catheter.shape` from a step's recorded moments and base pose;
    the initial state, the extended path and the nominal points are the tracker's
    own (:meth:`Tracker.from_scenario`). Files written before the base pose was
    recorded get it from :func:`catsim.io.legacy.with_base_poses`.

    Parameters
    ----------
    data : RunResults
        The results.
    n : int
        Actuator count.
    branch : str
        Branch id.
    samples : int
        Points per catheter shape.
    """
    from catsim.io.legacy import with_base_poses
    from catsim.planning.tracking import Tracker

    scenario = data.build_scenario()
    # Geometry only: no step is solved, so the tracker needs no optimiser.
    tracker = Tracker.from_scenario(scenario, int(n), branch, optimizer=None)
    track = with_base_poses(data.track(n, branch), tracker)
    start = tracker.initial_state()
    moments = [start.moments] + [np.asarray(r.moments) for r in track.steps]
    bases = [start.base] + [np.asarray(r.base) for r in track.steps]
    headings = [start.heading] + [r.base_heading for r in track.steps]
    catheter = tracker.catheter
    arc = np.linspace(0.0, catheter.length, samples)
    shapes = [
        catheter.shape(m, arc, base=b, heading=h)
        for m, b, h in zip(moments, bases, headings, strict=True)
    ]
    tip0, _ = tracker.tip(start)
    return TrajectoryGeometry(
        track=track,
        vessel=[seg.points for seg in scenario.vessel.segments],
        centerline=np.asarray(scenario.vessel.branch(branch).points),
        access=np.vstack([tracker.path.points[0], tracker.path.points[1]]),
        targets=np.asarray(tracker.target_points).reshape(-1, 2),
        bases=np.array(bases),
        headings=np.array(headings),
        shapes=shapes,
        tips=np.array([tip0] + [r.tip for r in track.steps]).reshape(-1, 2),
    )


def default_every(k: int) -> int:
    return max(1, math.ceil(k / 12))


def draw_vessel(ax: Any, geo: TrajectoryGeometry, context: bool = True) -> None:
    if context:
        for points in geo.vessel:
            ax.plot(points[:, 0], points[:, 1], color="0.85", lw=1.0, zorder=0)
    ax.plot(
        geo.access[:, 0],
        geo.access[:, 1],
        color="0.35",
        lw=1.2,
        ls="--",
        zorder=1,
        label="access vessel",
    )
    ax.plot(
        geo.centerline[:, 0],
        geo.centerline[:, 1],
        color="0.2",
        lw=1.4,
        zorder=1,
        label=f"centerline, branch {geo.track.branch}",
    )
    ax.plot(
        geo.targets[:, 0],
        geo.targets[:, 1],
        "o",
        ms=2.5,
        mfc="white",
        mec="0.2",
        mew=0.7,
        zorder=2,
        label="nominal points",
    )


def mark_failure(ax: Any, geo: TrajectoryGeometry) -> None:
    f = geo.track.failure
    if f is not None and f.step - 1 < len(geo.targets):
        q = geo.targets[f.step - 1]
        ax.plot(
            *q, "x", color="crimson", ms=8, mew=2, zorder=6, label=f"failed target (step {f.step})"
        )


def geometry_figsize(
    geo: TrajectoryGeometry, side: float, extra_width: float, extra_height: float
) -> tuple[float, float]:
    """A figure size whose plot area (longer side ``side`` inches) follows the
    trajectory's aspect ratio, plus room for labels, colour bar and legend."""
    pts = np.vstack([geo.access, geo.centerline, *geo.shapes])
    span = np.ptp(pts, axis=0) + 1e-9
    ratio = float(np.clip(span[1] / span[0], 0.4, 2.5))
    w, h = (side / ratio, side) if ratio >= 1.0 else (side, side * ratio)
    return max(w + extra_width, 4.8), h + extra_height


def zoom(ax: Any, geo: TrajectoryGeometry, margin: float = 0.08) -> None:
    """Limit the view to the branch and its catheter, not the whole tree."""
    pts = np.vstack([geo.access, geo.centerline, *geo.shapes])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * float(max(hi - lo)) + 1e-9
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
