"""Pure-NumPy reference of the catsim step evaluator, from the paper's equations.

(About 600 lines, on purpose: the oracle is one self-contained module that shares no
code with the package it checks, so its shapes, paths, distances, base motion and
step evaluator stand together.)

This module re-derives what the C++ core computes (method.md sections 1-3) in
the most direct way, for tests and for the evaluator benchmark. It shares no code
with ``catsim._core`` and deliberately uses different formulas:

* Shapes use the paper's radius-of-curvature form (P 4-5) instead of the core's
  sinc form. In the section's local frame (start at the origin, heading +y)::

      x = -(EI/M) (1 - cos(M s / EI)),    y = (EI/M) sin(M s / EI)

  The paper writes ``x = +(EI/M)(1 - cos ...)``; catsim counts curvature positive
  counter-clockwise, which turns a +y heading towards -x, hence the sign (the C++
  test ``cpp/tests/test_arc_chain.cpp`` documents the same convention). The local
  frame is rotated by ``theta - pi/2`` and moved to the section start (P 10-11).
  The form is undefined at M == 0 (EI/M); a section whose moment is exactly zero
  is straight, ``(x, y) = (0, s)``. Near zero the form loses precision: the
  absolute error of ``x`` is about ``eps * EI / |M|`` (``1 - cos`` cancels), so
  it is meant for moments that are not tiny compared with EI / length.
* Distances to a path prefix are brute force: the prefix polyline is built
  explicitly (vertices up to ``s_max``, the last segment clipped there) and every
  point is projected onto every segment with the textbook
  ``t = (p - a).(b - a) / |b - a|^2`` clamped to [0, 1].
* Arc-length lookups on the path interpolate the vertices like ``np.interp`` and
  extend the end segments as straight lines outside [0, length]; at a vertex the
  tangent is the incoming segment's, the convention of the core.

Everything is in SI units (metres, N·m, radians), like the core. Two evaluators
are provided: :func:`reference_evaluate` loops over candidates (one candidate per
call, vectorised over body samples and segments, as the paper's fitness function
works) and :func:`reference_evaluate_batched` vectorises over the whole batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

# The 3D reference (method.md section 7) lives in its own module; it is part of this one's API.
from catsim.testing.reference3d import (
    reference_evaluate3,
    reference_path_frames3,
    reference_prefix_distance3,
    reference_shape3,
)

__all__ = [
    "reference_base_after",
    "reference_evaluate",
    "reference_evaluate3",
    "reference_evaluate_batched",
    "reference_nearest_arc_length",
    "reference_path_frames3",
    "reference_path_heading",
    "reference_path_point",
    "reference_prefix_distance",
    "reference_prefix_distance3",
    "reference_shape",
    "reference_shape3",
    "reference_tip",
]

FloatArray = NDArray[np.float64]

#: Largest number of float64 elements in one (candidates, samples, segments)
#: block of the batched distance computation: 1 MB per temporary, which stays in
#: cache (measured faster here than larger blocks).
DEFAULT_MAX_ELEMENTS = 1 << 17


# --------------------------------------------------------------------------- checks


def _array(value: ArrayLike, name: str, shape: tuple[int | None, ...]) -> FloatArray:
    """Float64 copy of ``value`` with the given shape (None = any size), all finite."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers: {exc}") from None
    wrong = arr.ndim != len(shape) or any(
        w is not None and w != a for w, a in zip(shape, arr.shape, strict=True)
    )
    if wrong:
        want = ", ".join("N" if w is None else str(w) for w in shape)
        want = f"({want},)" if len(shape) == 1 else f"({want})"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


def _scalar(value: float, name: str, *, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}") from None
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    if positive and v <= 0.0:
        raise ValueError(f"{name} must be positive, got {v!r}")
    return v


def _sections(section_lengths: ArrayLike, EI: float) -> tuple[FloatArray, float]:
    lengths = _array(section_lengths, "section_lengths", (None,))
    if lengths.size == 0:
        raise ValueError("section_lengths must not be empty")
    if np.any(lengths <= 0.0):
        raise ValueError(f"section_lengths must be positive, got {lengths.tolist()}")
    return lengths, _scalar(EI, "EI", positive=True)


# --------------------------------------------------------------------------- shape


def _paper_arc(
    origin: FloatArray, theta: FloatArray, moment: FloatArray, EI: float, s: FloatArray
) -> FloatArray:
    """(P 4-5) in the local frame, rotated by theta - pi/2 and moved to ``origin`` (P 10-11).

    ``origin`` has shape (..., 2); ``theta``, ``moment`` and ``s`` broadcast to (...).
    """
    theta, moment, s = np.broadcast_arrays(theta, moment, s)
    bent = moment != 0.0
    # EI/M is undefined at M == 0: such sections are straight, (x, y) = (0, s).
    m = np.where(bent, moment, 1.0)
    rho = EI / m
    x_local = np.where(bent, -rho * (1.0 - np.cos(m * s / EI)), 0.0)
    y_local = np.where(bent, rho * np.sin(m * s / EI), s)
    a = theta - np.pi / 2.0
    ca, sa = np.cos(a), np.sin(a)
    out = np.empty((*theta.shape, 2))
    out[..., 0] = origin[..., 0] + ca * x_local - sa * y_local
    out[..., 1] = origin[..., 1] + sa * x_local + ca * y_local
    return out


def _section_poses(
    lengths: FloatArray, EI: float, moments: FloatArray, base: FloatArray, heading: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Start poses of every section plus the tip pose, for a batch of candidates.

    ``moments`` has shape (K, n), ``base`` (K, 2), ``heading`` (K,); returns points
    (K, n + 1, 2) and headings (K, n + 1).
    """
    K, n = moments.shape
    points = np.empty((K, n + 1, 2))
    headings = np.empty((K, n + 1))
    points[:, 0] = base
    headings[:, 0] = heading
    for i in range(n):
        points[:, i + 1] = _paper_arc(points[:, i], headings[:, i], moments[:, i], EI, lengths[i])
        headings[:, i + 1] = headings[:, i] + moments[:, i] * lengths[i] / EI
    return points, headings


def _locate(lengths: FloatArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Section index of each arc length s and the local arc length inside it.

    An s on a section boundary belongs to the earlier section; beyond the tip the
    last arc continues, below 0 the first one (both forms agree there anyway).
    """
    ends = np.cumsum(lengths)
    index = np.clip(np.searchsorted(ends, s, side="left"), 0, lengths.size - 1)
    return index, s - (ends[index] - lengths[index])


def reference_shape(
    section_lengths: ArrayLike,
    EI: float,
    moments: ArrayLike,
    s: ArrayLike,
    base: ArrayLike,
    heading: float,
) -> FloatArray:
    """Catheter points at arc lengths ``s`` from the paper's (P 4-5) and (P 10-11).

    Parameters
    ----------
    section_lengths : array_like, shape (n,)
        Section lengths l_1..l_n in m, each > 0.
    EI : float
        Bending stiffness in N·m², > 0.
    moments : array_like, shape (n,)
        Actuator moments M_i in N·m; a section with M_i == 0 exactly is straight.
    s : array_like, shape (k,)
        Arc lengths in m measured from the base.
    base : array_like, shape (2,)
        Base point in m.
    heading : float
        Base heading in radians from +x, counter-clockwise.

    Returns
    -------
    numpy.ndarray, shape (k, 2)
        Points in m.
    """
    lengths, EI = _sections(section_lengths, EI)
    m = _array(moments, "moments", (lengths.size,))
    arc = _array(s, "s", (None,))
    p0 = _array(base, "base", (2,))
    h0 = _scalar(heading, "heading")
    points, headings = _section_poses(lengths, EI, m[None, :], p0[None, :], np.array([h0]))
    index, sigma = _locate(lengths, arc)
    return _paper_arc(points[0, index], headings[0, index], m[index], EI, sigma)


def reference_tip(
    section_lengths: ArrayLike, EI: float, moments: ArrayLike, base: ArrayLike, heading: float
) -> tuple[FloatArray, float]:
    """Tip point (m) and tip heading (rad) by chaining (P 4-5) over the sections.

    Parameters are those of :func:`reference_shape` without ``s``. The tip heading
    is ``heading + sum_i M_i l_i / EI``.
    """
    lengths, EI = _sections(section_lengths, EI)
    m = _array(moments, "moments", (lengths.size,))
    p0 = _array(base, "base", (2,))
    h0 = _scalar(heading, "heading")
    points, headings = _section_poses(lengths, EI, m[None, :], p0[None, :], np.array([h0]))
    return points[0, -1].copy(), float(headings[0, -1])


# --------------------------------------------------------------------------- path


@dataclass(frozen=True)
class _Path:
    """Vertices (N, 2) and their cumulative arc lengths (N,) of a polyline."""

    vertices: FloatArray
    arc: FloatArray

    @classmethod
    def build(cls, vertices: ArrayLike) -> _Path:
        v = _array(vertices, "vertices", (None, 2))
        if v.shape[0] < 2:
            raise ValueError(f"vertices must have at least 2 rows, got shape {v.shape}")
        seg = np.hypot(*np.diff(v, axis=0).T)
        if np.any(seg == 0.0):
            i = int(np.flatnonzero(seg == 0.0)[0])
            raise ValueError(f"vertices {i} and {i + 1} coincide")
        return cls(v, np.concatenate([[0.0], np.cumsum(seg)]))

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def point(self, s: FloatArray) -> FloatArray:
        """Points at arc lengths s (any shape), extending the end segments linearly."""
        s = np.asarray(s, dtype=np.float64)
        v, arc = self.vertices, self.arc
        out = np.stack([np.interp(s, arc, v[:, 0]), np.interp(s, arc, v[:, 1])], axis=-1)
        # np.interp clamps outside [0, length]: continue the end segments instead.
        first = (v[1] - v[0]) / arc[1]
        last = (v[-1] - v[-2]) / (arc[-1] - arc[-2])
        before = s < 0.0
        after = s > arc[-1]
        out[before] = v[0] + s[before][:, None] * first
        out[after] = v[-1] + (s[after] - arc[-1])[:, None] * last
        return out

    def heading(self, s: FloatArray) -> FloatArray:
        """Heading of the segment holding each arc length (incoming one at a vertex)."""
        seg = np.clip(np.searchsorted(self.arc, s, side="left") - 1, 0, self.arc.size - 2)
        d = self.vertices[seg + 1] - self.vertices[seg]
        return np.arctan2(d[..., 1], d[..., 0])

    def prefix(self, s_max: float) -> _Prefix:
        """The polyline between arc length 0 and ``s_max`` (clamped to [0, length])."""
        s = min(max(s_max, 0.0), self.length)
        inside = self.arc < s
        inside[0] = True  # the start vertex always belongs to the prefix
        verts = self.vertices[inside]
        arcs = self.arc[inside]
        if s > arcs[-1]:  # clip the last segment at s_max
            verts = np.vstack([verts, self.point(np.array([s]))])
            arcs = np.append(arcs, s)
        if len(arcs) == 1:  # s_max <= 0: the start point, as a zero-length segment
            return _Prefix(verts, arcs, arcs)
        return _Prefix(verts, arcs[:-1], arcs[1:])


@dataclass(frozen=True)
class _Prefix:
    """A prefix polyline (possibly a single point) and the arc lengths of its segments."""

    vertices: FloatArray
    starts: FloatArray  # arc length at each segment's first vertex (n_segments >= 1)
    ends: FloatArray  # arc length at each segment's last vertex

    def project(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Squared distance from ``points`` (..., 2) to every segment, and the foot's arc length.

        Returns two arrays of shape (..., n_segments). A single-vertex prefix (s_max
        <= 0) counts as one zero-length segment at the path start.
        """
        v = self.vertices
        a = v[:-1] if len(v) > 1 else v
        ab = (v[1:] - v[:-1]) if len(v) > 1 else np.zeros((1, 2))
        ab2 = ab[:, 0] ** 2 + ab[:, 1] ** 2
        # A zero-length segment (single-vertex prefix) has ab = 0, so t = 0: its start.
        ab2 = np.where(ab2 > 0.0, ab2, 1.0)
        px = points[..., 0, None] - a[:, 0]
        py = points[..., 1, None] - a[:, 1]
        t = np.clip((px * ab[:, 0] + py * ab[:, 1]) / ab2, 0.0, 1.0)
        ex = px - t * ab[:, 0]
        ey = py - t * ab[:, 1]
        # This form gives a segment's end arc length exactly at t = 1, so a foot on a
        # vertex gets the vertex's arc length whichever of its two segments found it.
        return ex * ex + ey * ey, (1.0 - t) * self.starts + t * self.ends


def reference_path_point(vertices: ArrayLike, s: ArrayLike) -> FloatArray:
    """Points (k, 2) at arc lengths ``s`` (k,) on the polyline through ``vertices``.

    Linear interpolation between vertices; outside [0, length] the first and last
    segments continue as straight lines.
    """
    return _Path.build(vertices).point(_array(s, "s", (None,)))


def reference_path_heading(vertices: ArrayLike, s: ArrayLike) -> FloatArray:
    """Tangent headings (k,) at arc lengths ``s``; at a vertex, the incoming segment's."""
    return _Path.build(vertices).heading(_array(s, "s", (None,)))


def reference_prefix_distance(vertices: ArrayLike, points: ArrayLike, s_max: float) -> FloatArray:
    """Brute-force distance from each point to the path prefix [0, s_max].

    Parameters
    ----------
    vertices : array_like, shape (N, 2)
        Path vertices in m, N >= 2, no two consecutive ones equal.
    points : array_like, shape (K, 2)
        Query points in m.
    s_max : float
        End of the prefix, clamped to [0, path length]; the last segment is cut there.

    Returns
    -------
    numpy.ndarray, shape (K,)
        Distances in m.
    """
    pts = _array(points, "points", (None, 2))
    prefix = _Path.build(vertices).prefix(_scalar(s_max, "s_max"))
    return np.sqrt(prefix.project(pts)[0].min(axis=-1))


def reference_nearest_arc_length(
    vertices: ArrayLike, points: ArrayLike, s_max: float
) -> FloatArray:
    """Arc length of the nearest point of the prefix [0, s_max] to each point (ties: first)."""
    pts = _array(points, "points", (None, 2))
    prefix = _Path.build(vertices).prefix(_scalar(s_max, "s_max"))
    return _nearest_arc(prefix, pts)


def _nearest_arc(
    prefix: _Prefix, points: FloatArray, max_elements: int = DEFAULT_MAX_ELEMENTS
) -> FloatArray:
    """Foot arc length of each point (K, 2), in chunks of at most ``max_elements``."""
    out = np.empty(points.shape[0])
    chunk = max(1, max_elements // len(prefix.starts))
    for lo in range(0, points.shape[0], chunk):
        d2, arc = prefix.project(points[lo : lo + chunk])
        best = np.argmin(d2, axis=-1)  # ties go to the first segment, as in the core
        out[lo : lo + chunk] = np.take_along_axis(arc, best[:, None], axis=-1)[:, 0]
    return out


# --------------------------------------------------------------------------- one step


def _motion(base_motion: str) -> str:
    if base_motion not in ("rail", "straight"):
        raise ValueError(f"base_motion must be 'rail' or 'straight', got {base_motion!r}")
    return base_motion


def _bases_after(
    path: _Path,
    prefix: _Prefix,
    depth: float,
    base: FloatArray,
    heading: float,
    dd: FloatArray,
    base_motion: str,
) -> tuple[FloatArray, FloatArray]:
    """Base points (K, 2) and headings (K,) after pushing by each dd (K,), method.md 2."""
    if base_motion == "rail":
        s = depth + dd
        return path.point(s), path.heading(s)
    # (P 8): along the old heading; new heading from the nearest point of the prefix.
    p = base + dd[:, None] * np.array([np.cos(heading), np.sin(heading)])
    return p, path.heading(_nearest_arc(prefix, p))


def reference_base_after(
    vertices: ArrayLike,
    depth: float,
    base: ArrayLike,
    heading: float,
    dd: float,
    target_arc: float,
    base_motion: str = "rail",
) -> tuple[FloatArray, float]:
    """Base point (m) and heading after pushing the catheter by ``dd`` (method.md 2).

    ``"rail"``: the path point and tangent heading at arc length ``depth + dd``.
    ``"straight"`` (P 8): ``base + dd (cos heading, sin heading)``, with the heading
    of the path at the nearest point of the prefix [0, target_arc].
    """
    path = _Path.build(vertices)
    prefix = path.prefix(_scalar(target_arc, "target_arc"))
    p, h = _bases_after(
        path,
        prefix,
        _scalar(depth, "depth"),
        _array(base, "base", (2,)),
        _scalar(heading, "heading"),
        np.array([_scalar(dd, "dd")]),
        _motion(base_motion),
    )
    return p[0], float(h[0])


@dataclass(frozen=True)
class _Step:
    """Checked inputs of one step, shared by both evaluators."""

    lengths: FloatArray
    EI: float
    path: _Path
    prefix: _Prefix
    moments: FloatArray
    depth: float
    base: FloatArray
    heading: float
    target: FloatArray
    samples: FloatArray
    actions: FloatArray
    gamma: float
    base_motion: str


def _step(
    section_lengths: ArrayLike,
    EI: float,
    vertices: ArrayLike,
    moments: ArrayLike,
    depth: float,
    base: ArrayLike,
    heading: float,
    target_arc: float,
    body_samples: ArrayLike,
    actions: ArrayLike,
    gamma: float,
    base_motion: str,
) -> _Step:
    lengths, EI = _sections(section_lengths, EI)
    n = lengths.size
    samples = _array(body_samples, "body_samples", (None,))
    if samples.size == 0:
        raise ValueError("body_samples must not be empty")
    total = lengths.sum()
    if np.any(samples <= 0.0) or np.any(samples > total * (1 + 1e-12)):
        raise ValueError(f"body_samples must lie in (0, catheter length = {total!r} m]")
    g = _scalar(gamma, "gamma")
    if g < 0.0:
        raise ValueError(f"gamma must be >= 0, got {g!r}")
    path = _Path.build(vertices)
    target = _scalar(target_arc, "target_arc")
    return _Step(
        lengths=lengths,
        EI=EI,
        path=path,
        prefix=path.prefix(target),
        moments=_array(moments, "moments", (n,)),
        depth=_scalar(depth, "depth"),
        base=_array(base, "base", (2,)),
        heading=_scalar(heading, "heading"),
        target=path.point(np.array([target]))[0],
        samples=samples,
        actions=_array(actions, "actions", (None, n + 1)),
        gamma=g,
        base_motion=_motion(base_motion),
    )


def reference_evaluate(
    section_lengths: ArrayLike,
    EI: float,
    vertices: ArrayLike,
    moments: ArrayLike,
    depth: float,
    base: ArrayLike,
    heading: float,
    target_arc: float,
    body_samples: ArrayLike,
    actions: ArrayLike,
    gamma: float = 1.0,
    base_motion: str = "rail",
    radii: ArrayLike | None = None,
    wall_offset: float | None = None,
) -> dict[str, FloatArray]:
    """Evaluate K candidate actions one at a time, as the paper's fitness function does.

    Parameters
    ----------
    section_lengths : array_like, shape (n,)
        Section lengths in m.
    EI : float
        Bending stiffness in N·m².
    vertices : array_like, shape (N, 2)
        The extended path (access segment + centerline) in m.
    moments : array_like, shape (n,)
        Moments M_t in N·m.
    depth : float
        Insertion depth d_t in m (arc length of the base on the extended path).
    base : array_like, shape (2,)
        Base point at step t in m.
    heading : float
        Base heading at step t in rad.
    target_arc : float
        Arc length s_{t+1} of the target on the extended path, m.
    body_samples : array_like, shape (S,)
        Arc lengths from the base in (0, l], m.
    actions : array_like, shape (K, n + 1)
        Candidates (dM_1..dM_n, dd).
    gamma : float
        Weight of d_body_mean in the objective.
    base_motion : {"rail", "straight"}
        How the base moves (method.md section 2).
    radii, wall_offset : array_like (N,) and float, optional
        Lumen clearance (method.md section 8), both or neither: the lumen radius per
        vertex (m) and the catheter radius + margin (m). Adds ``wall_excess`` =
        max_j (b_j + wall_offset - rho(s*_j)), rho linear in arc length between
        vertices, s*_j the foot of sample j on the first nearest segment.

    Returns
    -------
    dict of str to numpy.ndarray
        ``objective``, ``d_tip``, ``d_body_mean``, ``d_body_max`` (and
        ``wall_excess``), each of shape (K,).
    """
    st = _step(
        section_lengths, EI, vertices, moments, depth, base, heading, target_arc,
        body_samples, actions, gamma, base_motion,
    )  # fmt: skip
    n = st.lengths.size
    K = st.actions.shape[0]
    out = {key: np.empty(K) for key in ("objective", "d_tip", "d_body_mean", "d_body_max")}
    rho = _wall_inputs(radii, wall_offset, st.path.arc.size)
    if rho is not None:
        out["wall_excess"] = np.empty(K)
    index, sigma = _locate(st.lengths, st.samples)
    for k in range(K):
        m = st.moments + st.actions[k, :n]
        p0, h0 = _bases_after(
            st.path, st.prefix, st.depth, st.base, st.heading, st.actions[k, n:], st.base_motion
        )
        points, headings = _section_poses(st.lengths, st.EI, m[None, :], p0, h0)
        body = _paper_arc(points[0, index], headings[0, index], m[index], st.EI, sigma)
        d2, feet = st.prefix.project(body)
        b = np.sqrt(d2.min(axis=-1))
        if rho is not None:
            foot = np.take_along_axis(feet, np.argmin(d2, axis=-1)[:, None], axis=-1)[:, 0]
            wall = b + float(wall_offset) - np.interp(foot, st.path.arc, rho)  # type: ignore[arg-type]
            out["wall_excess"][k] = wall.max()
        d_tip = float(np.hypot(*(points[0, -1] - st.target)))
        out["d_tip"][k] = d_tip
        out["d_body_mean"][k] = b.mean()
        out["d_body_max"][k] = b.max()
        out["objective"][k] = d_tip + st.gamma * b.mean()
    return out


def _wall_inputs(
    radii: ArrayLike | None, wall_offset: float | None, n_vertices: int
) -> FloatArray | None:
    """The checked radii (n_vertices,) when the wall term is on, else None."""
    if (radii is None) != (wall_offset is None):
        raise ValueError("radii and wall_offset go together (both or neither)")
    if radii is None:
        return None
    rho = _array(radii, "radii", (n_vertices,))
    _scalar(float(wall_offset), "wall_offset")  # type: ignore[arg-type]
    return rho


def reference_evaluate_batched(
    section_lengths: ArrayLike,
    EI: float,
    vertices: ArrayLike,
    moments: ArrayLike,
    depth: float,
    base: ArrayLike,
    heading: float,
    target_arc: float,
    body_samples: ArrayLike,
    actions: ArrayLike,
    gamma: float = 1.0,
    base_motion: str = "rail",
    max_elements: int = DEFAULT_MAX_ELEMENTS,
) -> dict[str, FloatArray]:
    """Same as :func:`reference_evaluate`, vectorised over the whole batch.

    Shapes are computed for all K candidates at once; distances use
    (candidates, samples, segments) arrays, in chunks of candidates holding at
    most ``max_elements`` elements each to bound memory.
    """
    st = _step(
        section_lengths, EI, vertices, moments, depth, base, heading, target_arc,
        body_samples, actions, gamma, base_motion,
    )  # fmt: skip
    if isinstance(max_elements, bool) or not isinstance(max_elements, (int, np.integer)):
        raise TypeError(f"max_elements must be an integer, got {max_elements!r}")
    if max_elements < 1:
        raise ValueError(f"max_elements must be >= 1, got {max_elements}")
    n = st.lengths.size
    m = st.moments + st.actions[:, :n]
    p0, h0 = _bases_after(
        st.path, st.prefix, st.depth, st.base, st.heading, st.actions[:, n], st.base_motion
    )
    points, headings = _section_poses(st.lengths, st.EI, m, p0, h0)
    index, sigma = _locate(st.lengths, st.samples)
    body = _paper_arc(points[:, index], headings[:, index], m[:, index], st.EI, sigma)  # (K, S, 2)

    K, S = body.shape[:2]
    n_seg = max(len(st.prefix.vertices) - 1, 1)
    chunk = max(1, int(max_elements) // (S * n_seg))
    b = np.empty((K, S))
    for lo in range(0, K, chunk):
        b[lo : lo + chunk] = st.prefix.project(body[lo : lo + chunk])[0].min(axis=-1)
    b = np.sqrt(b)
    d_tip = np.hypot(*(points[:, -1] - st.target).T)
    mean = b.mean(axis=1)
    return {
        "objective": d_tip + st.gamma * mean,
        "d_tip": d_tip,
        "d_body_mean": mean,
        "d_body_max": b.max(axis=1),
    }
