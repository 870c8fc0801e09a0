"""What the figures of one trajectory draw, read from its records, and the views of
the branch they share (2D: one x-y panel; 3D: three projections and a 3D view)."""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from catsim.io.results import RunResults
from catsim.planning.records import StepRecord, TrackResult
from catsim.plotting.views import View, as_dim, draw_lumen, fit_views

if TYPE_CHECKING:
    from catsim.model.catheter import Catheter

__all__ = [
    "TrajectoryGeometry",
    "build_geometry",
    "default_every",
    "draw_vessel",
    "embed_heading",
    "geometry_figsize",
    "mark_failure",
    "record_pose",
    "trajectory_geometry",
    "zoom",
]


@dataclass(frozen=True)
class TrajectoryGeometry:
    """What the figures of one planned trajectory draw, read from its records.

    Points have ``dim`` coordinates: 2 in a 2D run, 3 in a 3D run (the records'
    tuples have length 3 and carry a base frame).

    Attributes
    ----------
    track : TrackResult
        The plan, as read from the results (with the base pose of every step).
    dim : int
        2 or 3.
    vessel : list of ndarray (m, dim)
        The points of every vessel segment, drawn as context (cm).
    centerline : ndarray (N, dim)
        The branch centerline (cm).
    radius : ndarray (N,) or None
        The lumen radius at each centerline vertex (cm), when the vessel has radii.
    access : ndarray (2, dim)
        The straight access segment before the centerline start (cm).
    targets : ndarray (T, dim)
        All nominal points of the branch, reached or not (cm).
    bases : ndarray (k + 1, dim)
        Base point before step 1 and after each completed step (cm).
    headings : ndarray (k + 1,)
        Base headings (rad) of a 2D run; NaN in a 3D run.
    frames : ndarray (k + 1, 3, 3) or None
        Base frames (columns e1 e2 t) of a 3D run; None in a 2D run.
    shapes : list of ndarray (m, dim)
        Catheter shapes, initial state first (cm).
    tips : ndarray (k + 1, dim)
        The initial tip and the recorded tip after each step (cm).
    catheter_radius : float
        The catheter's outer radius (cm).
    narrow : ndarray (N,) of bool
        Centerline vertices whose lumen radius is at most the catheter radius plus the
        wall margin (impassable for this catheter, method.md section 8); all False
        without radii.
    """

    track: TrackResult
    dim: int
    vessel: list[NDArray[np.float64]]
    centerline: NDArray[np.float64]
    radius: NDArray[np.float64] | None
    access: NDArray[np.float64]
    targets: NDArray[np.float64]
    bases: NDArray[np.float64]
    headings: NDArray[np.float64]
    frames: NDArray[np.float64] | None
    shapes: list[NDArray[np.float64]]
    tips: NDArray[np.float64]
    catheter_radius: float
    narrow: NDArray[np.bool_]

    @property
    def failure_point(self) -> NDArray[np.float64] | None:
        """The nominal point of the failing step, or None when the plan did not fail."""
        f = self.track.failure
        if f is None or not 1 <= f.step <= len(self.targets):
            return None
        return self.targets[f.step - 1]

    @property
    def impassable_point(self) -> NDArray[np.float64] | None:
        """The centerline vertex with the narrowest lumen among the impassable ones."""
        if self.radius is None or not self.narrow.any():
            return None
        k = int(np.flatnonzero(self.narrow)[np.argmin(self.radius[self.narrow])])
        return self.centerline[k]


def embed_heading(heading: float) -> NDArray[np.float64]:
    """The 3D frame [e1 e2 t] of a planar heading (method.md section 7):
    t = (cos θ, sin θ, 0), e1 = (−sin θ, cos θ, 0), e2 = (0, 0, 1)."""
    c, s = math.cos(heading), math.sin(heading)
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


def record_pose(step: StepRecord) -> tuple[NDArray[np.float64], float | NDArray[np.float64]]:
    """The base point and the base pose (heading in 2D, frame (3, 3) in 3D) after a step.

    ``base_frame`` is stored row-major with columns e1, e2, t.
    """
    frame = getattr(step, "base_frame", None)
    if frame is None:
        return np.asarray(step.base, dtype=np.float64), float(step.base_heading)
    return as_dim(step.base, 3), np.asarray(frame, dtype=np.float64).reshape(3, 3)


def _shape(
    catheter: Catheter, moments: ArrayLike, arc: NDArray[np.float64], base: ArrayLike, pose: Any
) -> NDArray[np.float64]:
    """The catheter of ``moments`` from a base pose: 2D heading or 3D frame."""
    if np.ndim(pose) == 0:
        return catheter.shape(moments, arc, base=base, heading=float(pose))
    if "frame" not in inspect.signature(catheter.shape).parameters:
        raise NotImplementedError(
            "drawing a 3D catheter needs Catheter.shape(moments, s, base=(x, y, z), frame=R) "
            "of the 3D model (method.md section 7), which this build of catsim.model lacks"
        )
    return catheter.shape(moments, arc, base=base, frame=pose)


def build_geometry(
    track: TrackResult,
    catheter: Catheter,
    *,
    start_base: ArrayLike,
    start_pose: float | ArrayLike,
    vessel: Sequence[ArrayLike],
    centerline: ArrayLike,
    access: ArrayLike,
    targets: ArrayLike,
    radius: ArrayLike | None = None,
    wall_margin: float = 0.0,
    samples: int = 81,
) -> TrajectoryGeometry:
    """The geometry of ``track`` from its records and the branch's geometry.

    Each shape is ``catheter`` drawn with :meth:`Catheter.shape` from a step's recorded
    moments and base pose (heading in 2D; ``base_frame``, which includes the roll, in
    3D); the initial state (zero moments) from ``start_base`` and ``start_pose`` (a
    heading, or a frame (3, 3) with columns e1 e2 t). The run is 3D when the start pose
    is a frame or a record has a 3D base; 2D context then gains z = 0.
    """
    steps = track.steps
    poses = [record_pose(s) for s in steps]
    dim = 3 if np.ndim(start_pose) == 2 or any(np.ndim(p) == 2 for _, p in poses) else 2
    start = (np.asarray(start_base, dtype=np.float64), start_pose)
    if dim == 3:
        poses = [
            (as_dim(b, 3), embed_heading(float(p)) if np.ndim(p) == 0 else np.asarray(p))
            for b, p in [start, *poses]
        ]
    else:
        poses = [(b, float(p)) for b, p in [start, *poses]]  # type: ignore[arg-type]
    moments = [np.zeros(catheter.n_actuators)] + [np.asarray(s.moments) for s in steps]
    arc = np.linspace(0.0, catheter.length, samples)
    shapes = [_shape(catheter, m, arc, b, p) for m, (b, p) in zip(moments, poses, strict=True)]
    line = as_dim(centerline, dim)
    rad = None if radius is None else np.asarray(radius, dtype=np.float64)
    narrow = (
        np.zeros(len(line), dtype=bool)
        if rad is None
        else rad <= float(catheter.radius) + float(wall_margin)
    )
    nominal = np.asarray(targets, dtype=np.float64)
    nominal = nominal.reshape(-1, nominal.shape[-1] if nominal.ndim == 2 else dim)
    return TrajectoryGeometry(
        track=track,
        dim=dim,
        vessel=[as_dim(p, dim) for p in vessel],
        centerline=line,
        radius=rad,
        access=as_dim(access, dim),
        targets=as_dim(nominal, dim),
        bases=np.array([b for b, _ in poses]),
        headings=np.array([math.nan if dim == 3 else p for _, p in poses]),
        frames=np.array([p for _, p in poses]) if dim == 3 else None,
        shapes=shapes,
        tips=np.array([shapes[0][-1]] + [as_dim(r.tip, dim) for r in steps]).reshape(-1, dim),
        catheter_radius=float(catheter.radius),
        narrow=narrow,
    )


def _design_catheter(data: RunResults, track: TrackResult, default: Catheter) -> Catheter:
    """The catheter of the track's design: the tracker's, or with the recorded bending
    directions when they are not all zero (a 3D design, method.md section 7)."""
    directions = tuple(getattr(track, "bending_directions_deg", ()) or ())
    if not any(directions):
        return default
    from catsim.model.catheter import Catheter

    spec = data.build_scenario().catheter
    return Catheter(  # type: ignore[call-arg]
        spec.length_cm,
        spec.radius_cm,
        spec.youngs_modulus_pa,
        section_lengths=spec.sections_for(track.n_actuators),
        bending_directions_deg=directions,
    )


def trajectory_geometry(
    data: RunResults, n: int, branch: str, samples: int = 81, track: TrackResult | None = None
) -> TrajectoryGeometry:
    """The catheter shapes, base poses, tips and targets of one trajectory.

    The initial state, the extended path and the nominal points are the tracker's own
    (:meth:`Tracker.from_scenario`); the shapes are drawn from the records (see
    :func:`build_geometry`). 2D files written before the base pose was recorded get it
    from :func:`catsim.io.legacy.with_base_poses`.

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
    track : TrackResult, optional
        The trajectory, when the caller has it (default ``data.track(n, branch)``).
    """
    from catsim.io.legacy import with_base_poses
    from catsim.planning.tracking import Tracker

    scenario = data.build_scenario()
    # Geometry only: no step is solved, so the tracker needs no optimiser.
    tracker = Tracker.from_scenario(scenario, int(n), branch, optimizer=None)
    track = data.track(n, branch) if track is None else track
    if all(getattr(s, "base_frame", None) is None for s in track.steps):
        track = with_base_poses(track, tracker)
    start = tracker.initial_state()
    frame = getattr(start, "frame", None)
    found = scenario.vessel.branch(branch)
    return build_geometry(
        track,
        _design_catheter(data, track, tracker.catheter),
        start_base=start.base,
        start_pose=start.heading if frame is None else frame,
        vessel=[seg.points for seg in scenario.vessel.segments],
        centerline=found.points,
        access=np.vstack([tracker.path.points[0], tracker.path.points[1]]),
        targets=tracker.target_points,
        radius=found.radius_cm,
        wall_margin=float(getattr(scenario.tracking, "wall_margin_cm", 0.0) or 0.0),
        samples=samples,
    )


def default_every(k: int) -> int:
    return max(1, math.ceil(k / 12))


def draw_vessel(views: Sequence[View], geo: TrajectoryGeometry, context: bool = True) -> None:
    """Vessel context, access vessel, branch centerline, lumen wall and nominal points."""
    for i, view in enumerate(views):

        def label(text: str, first: bool = i == 0) -> str | None:
            return text if first else None

        if context:
            for points in geo.vessel:
                view.plot(points, color="0.85", lw=1.0, zorder=0)
        view.plot(geo.access, color="0.35", lw=1.2, ls="--", zorder=1, label=label("access vessel"))
        view.plot(
            geo.centerline,
            color="0.2",
            lw=1.4,
            zorder=1,
            label=label(f"centerline, branch {geo.track.branch}"),
        )
        view.plot(
            geo.targets,
            "o",
            ms=2.5,
            mfc="white",
            mec="0.2",
            mew=0.7,
            zorder=2,
            label=label("nominal points"),
        )
    if geo.radius is not None:
        draw_lumen(views, geo.centerline, geo.radius)


def mark_failure(views: Sequence[View], geo: TrajectoryGeometry) -> None:
    """A red cross at the failing step's target; where the lumen is narrower than the
    catheter, those centerline vertices in red and a diamond at the narrowest one."""
    f = geo.track.failure
    q = geo.failure_point
    for i, view in enumerate(views):
        if q is not None and f is not None:
            view.plot(
                q,
                "x",
                color="crimson",
                ms=8,
                mew=2,
                zorder=6,
                label=f"failed target (step {f.step})" if i == 0 else None,
            )
        p = geo.impassable_point
        if p is not None and geo.radius is not None:
            narrow = np.where(geo.narrow[:, None], geo.centerline, np.nan)
            view.plot(narrow, color="crimson", lw=2.4, zorder=5)
            r = float(geo.radius[geo.narrow].min())
            view.plot(
                p,
                "D",
                color="crimson",
                ms=5,
                zorder=6,
                label=(
                    f"impassable: lumen {r:.3g} cm ≤ catheter {geo.catheter_radius:.3g} cm"
                    if i == 0
                    else None
                ),
            )


def geometry_figsize(
    geo: TrajectoryGeometry, side: float, extra_width: float, extra_height: float
) -> tuple[float, float]:
    """A figure size whose plot area (longer side ``side`` inches) follows the
    trajectory's aspect ratio, plus room for labels, colour bar and legend. A 3D run's
    four panels get a square area 1.6 times as large."""
    if geo.dim == 3:
        return 1.6 * side + extra_width, 1.6 * side + extra_height
    pts = np.vstack([geo.access, geo.centerline, *geo.shapes])
    span = np.ptp(pts, axis=0) + 1e-9
    ratio = float(np.clip(span[1] / span[0], 0.4, 2.5))
    w, h = (side / ratio, side) if ratio >= 1.0 else (side, side * ratio)
    return max(w + extra_width, 4.8), h + extra_height


def zoom(views: Sequence[View], geo: TrajectoryGeometry, margin: float = 0.08) -> None:
    """Limit the views to the branch, its lumen and its catheter, not the whole tree."""
    parts = [geo.access, geo.centerline, *geo.shapes]
    if geo.radius is not None:
        r = float(geo.radius.max())
        parts += [geo.centerline - r, geo.centerline + r]
    fit_views(views, np.vstack(parts), margin)
