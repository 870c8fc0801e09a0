"""Pure-NumPy reference of the catsim 3D step evaluator (method.md section 7).

Re-exported by :mod:`catsim.testing.reference`. Like the planar reference, it shares
no code with ``catsim._core`` and uses different formulas where it can:

* A section's shape uses the radius-of-curvature form in the section's bending
  plane, ``p = P + rho (1 - cos(s / rho)) b + rho sin(s / rho) t`` with
  ``rho = EI / M`` (straight, ``P + s t``, at M == 0), and its frame the
  axis-angle rotation ``R = R0 exp(x [a]_x)`` (Rodrigues' matrix) about the
  section's axis ``a = (-sin psi, cos psi, 0)`` in its own coordinates.
* The path's parallel-transport frame turns at each vertex by Rodrigues'
  rotation about the unit axis ``t_a x t_b / |t_a x t_b|`` by the angle
  ``arccos(t_a . t_b)`` (no re-orthonormalisation); the start frame is given.
* Distances to a path prefix are brute force over every segment of the prefix.

Everything is in SI units (m, N·m, rad). Accurate for moments that are not tiny
compared with EI / length (the EI/M form loses precision there).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "reference_evaluate3",
    "reference_path_frames3",
    "reference_prefix_distance3",
    "reference_shape3",
]

FloatArray = NDArray[np.float64]


def _rodrigues(axis: FloatArray, angle: float) -> FloatArray:
    """Rotation matrix about the unit ``axis`` by ``angle`` (right-handed)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _roll(frame: FloatArray, angle: float) -> FloatArray:
    """``frame`` turned about its tangent (third column) by ``angle``: frame · Rot(z, angle)."""
    return frame @ _rodrigues(np.array([0.0, 0.0, 1.0]), angle)


def _local_arc(moment: float, EI: float, psi: float, s: FloatArray) -> FloatArray:
    """Points (k, 3) of a section in its own frame (b = (cos psi, sin psi, 0), t = z)."""
    b = np.array([np.cos(psi), np.sin(psi), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    if moment == 0.0:
        return s[:, None] * z
    rho = EI / moment
    return rho * (1.0 - np.cos(s / rho))[:, None] * b + rho * np.sin(s / rho)[:, None] * z


def _section_frame(frame: FloatArray, moment: float, EI: float, psi: float, s: float) -> FloatArray:
    axis = np.array([-np.sin(psi), np.cos(psi), 0.0])
    return frame @ _rodrigues(axis, moment * s / EI)


def _chain(
    section_lengths: FloatArray,
    EI: float,
    directions: FloatArray,
    moments: FloatArray,
    point: FloatArray,
    frame: FloatArray,
) -> tuple[list[FloatArray], list[FloatArray]]:
    """Start point and frame of every section plus the tip's."""
    points, frames = [point], [frame]
    for li, m, psi in zip(section_lengths, moments, directions, strict=True):
        local = _local_arc(float(m), EI, float(psi), np.array([li]))[0]
        points.append(points[-1] + frames[-1] @ local)
        frames.append(_section_frame(frames[-1], float(m), EI, float(psi), float(li)))
    return points, frames


def reference_shape3(
    section_lengths: ArrayLike,
    EI: float,
    directions: ArrayLike,
    moments: ArrayLike,
    s: ArrayLike,
    base_point: ArrayLike,
    base_frame: ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Points (k, 3), tip point (3,) and tip frame (3, 3) of the 3D arc chain.

    ``s`` are arc lengths in [0, l] from the base; a boundary belongs to the earlier
    section.
    """
    lengths = np.asarray(section_lengths, dtype=np.float64)
    psi = np.asarray(directions, dtype=np.float64)
    m = np.asarray(moments, dtype=np.float64)
    pts, frs = _chain(
        lengths, float(EI), psi, m, np.asarray(base_point, float), np.asarray(base_frame, float)
    )
    arc = np.asarray(s, dtype=np.float64)
    ends = np.cumsum(lengths)
    index = np.clip(np.searchsorted(ends, arc, side="left"), 0, lengths.size - 1)
    out = np.empty((arc.size, 3))
    for j, (i, sj) in enumerate(zip(index, arc, strict=True)):
        sigma = np.array([sj - (ends[i] - lengths[i])])
        local = _local_arc(float(m[i]), float(EI), float(psi[i]), sigma)
        out[j] = pts[i] + frs[i] @ local[0]
    return out, pts[-1], frs[-1]


def reference_path_frames3(vertices: ArrayLike, start_e1: ArrayLike) -> FloatArray:
    """Parallel-transport frame (n_segments, 3, 3) of each segment, columns [e1 e2 t].

    The first frame has e1 = ``start_e1`` projected orthogonal to the first tangent.
    """
    v = np.asarray(vertices, dtype=np.float64)
    d = np.diff(v, axis=0)
    t = d / np.linalg.norm(d, axis=1)[:, None]
    e1 = np.asarray(start_e1, dtype=np.float64)
    e1 = e1 - (e1 @ t[0]) * t[0]
    e1 = e1 / np.linalg.norm(e1)
    frames = np.empty((len(t), 3, 3))
    frames[0] = np.column_stack([e1, np.cross(t[0], e1), t[0]])
    for k in range(1, len(t)):
        axis = np.cross(t[k - 1], t[k])
        sin = np.linalg.norm(axis)
        if sin == 0.0:
            frames[k] = frames[k - 1]
            continue
        # arccos(t_a . t_b), computed as atan2(|t_a x t_b|, t_a . t_b): arccos
        # itself loses half the digits for nearly collinear segments.
        angle = np.arctan2(sin, t[k - 1] @ t[k])
        frames[k] = _rodrigues(axis / sin, angle) @ frames[k - 1]
    return frames


def _segment_of(arc: FloatArray, s: float) -> int:
    """arc[k] < s <= arc[k + 1], clamped to the end segments."""
    return int(np.clip(np.searchsorted(arc, s, side="left") - 1, 0, arc.size - 2))


def _prefix_segments(v: FloatArray, arc: FloatArray, s_max: float) -> tuple[FloatArray, FloatArray]:
    """Start points and end points of the prefix's segments (the last one clipped)."""
    s = min(max(s_max, 0.0), float(arc[-1]))
    k = _segment_of(arc, s)
    a = v[: k + 1].copy()
    b = v[1 : k + 2].copy()
    u = (v[k + 1] - v[k]) / (arc[k + 1] - arc[k])
    b[k] = v[k] + max(0.0, s - arc[k]) * u
    return a, b


def reference_prefix_distance3(vertices: ArrayLike, points: ArrayLike, s_max: float) -> FloatArray:
    """Distance (K,) from each of ``points`` (K, 3) to the prefix [0, s_max], brute force."""
    v = np.asarray(vertices, dtype=np.float64)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(v, axis=0), axis=1))])
    a, b = _prefix_segments(v, arc, float(s_max))
    p = np.asarray(points, dtype=np.float64)
    ab = b - a
    ab2 = np.einsum("ij,ij->i", ab, ab)
    ab2 = np.where(ab2 > 0.0, ab2, 1.0)
    rel = p[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("kij,ij->ki", rel, ab) / ab2, 0.0, 1.0)
    e = rel - t[..., None] * ab
    return np.sqrt(np.einsum("kij,kij->ki", e, e).min(axis=1))


def _nearest_arc3(v: FloatArray, arc: FloatArray, p: FloatArray, s_max: float) -> float:
    a, b = _prefix_segments(v, arc, s_max)
    ab = b - a
    ab2 = np.where(np.einsum("ij,ij->i", ab, ab) > 0, np.einsum("ij,ij->i", ab, ab), 1.0)
    t = np.clip(((p - a) * ab).sum(axis=1) / ab2, 0.0, 1.0)
    d2 = (((p - a) - t[:, None] * ab) ** 2).sum(axis=1)
    i = int(np.argmin(d2))
    return float(arc[i] + t[i] * np.sqrt((ab[i] ** 2).sum()))


def reference_evaluate3(
    section_lengths: ArrayLike,
    EI: float,
    directions: ArrayLike,
    vertices: ArrayLike,
    start_e1: ArrayLike,
    moments: ArrayLike,
    depth: float,
    roll_angle: float,
    base_point: ArrayLike,
    base_frame: ArrayLike,
    target_arc: float,
    body_samples: ArrayLike,
    actions: ArrayLike,
    gamma: float = 1.0,
    base_motion: str = "rail",
    roll: bool = False,
    radii: ArrayLike | None = None,
    wall_offset: float | None = None,
) -> dict[str, FloatArray]:
    """Evaluate K candidate actions (K, n + 1) or, with ``roll``, (K, n + 2), one at a time.

    The path is the extended path through ``vertices`` (N, 3) whose start frame has
    e1 = ``start_e1``. Rail: base at arc length depth + dd with frame
    R_pt(depth + dd) Rot(z, roll_angle + droll); straight: base_point + dd t, with
    the path frame at the nearest point of the prefix [0, target_arc], rolled.
    Returns ``objective``, ``d_tip``, ``d_body_mean``, ``d_body_max`` (K,); with
    ``radii`` (N,) and ``wall_offset`` (m; both or neither) also ``wall_excess`` =
    max_j (b_j + wall_offset - rho(s*_j)) (method.md section 8), rho linear in arc
    length, s*_j the foot of sample j on the first nearest segment.
    """
    lengths = np.asarray(section_lengths, dtype=np.float64)
    psi = np.asarray(directions, dtype=np.float64)
    v = np.asarray(vertices, dtype=np.float64)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(v, axis=0), axis=1))])
    frames = reference_path_frames3(v, start_e1)
    u = np.asarray(actions, dtype=np.float64)
    n = lengths.size
    if u.ndim != 2 or u.shape[1] != n + (2 if roll else 1):
        raise ValueError(f"actions must have shape (K, {n + (2 if roll else 1)}), got {u.shape}")
    k_target = _segment_of(arc, float(target_arc))
    target = v[k_target] + (target_arc - arc[k_target]) * (v[k_target + 1] - v[k_target]) / (
        arc[k_target + 1] - arc[k_target]
    )
    samples = np.asarray(body_samples, dtype=np.float64)
    out = {key: np.empty(len(u)) for key in ("objective", "d_tip", "d_body_mean", "d_body_max")}
    if (radii is None) != (wall_offset is None):
        raise ValueError("radii and wall_offset go together (both or neither)")
    rho = None if radii is None else np.asarray(radii, dtype=np.float64)
    if rho is not None:
        out["wall_excess"] = np.empty(len(u))
    for k, row in enumerate(u):
        dd = float(row[n])
        droll = float(row[n + 1]) if roll else 0.0
        if base_motion == "rail":
            s = depth + dd
            seg = _segment_of(arc, s)
            p0 = v[seg] + (s - arc[seg]) * frames[seg][:, 2]
            f0 = _roll(frames[seg], roll_angle + droll)
        else:
            bf = np.asarray(base_frame, dtype=np.float64)
            p0 = np.asarray(base_point, dtype=np.float64) + dd * bf[:, 2]
            s_near = _nearest_arc3(v, arc, p0, float(target_arc))
            f0 = _roll(frames[_segment_of(arc, s_near)], roll_angle + droll)
        m = np.asarray(moments, dtype=np.float64) + row[:n]
        body, tip, _ = reference_shape3(lengths, EI, psi, m, samples, p0, f0)
        b = reference_prefix_distance3(v, body, float(target_arc))
        if rho is not None:
            feet = np.array([_nearest_arc3(v, arc, p, float(target_arc)) for p in body])
            wall = b + float(wall_offset) - np.interp(feet, arc, rho)  # type: ignore[arg-type]
            out["wall_excess"][k] = wall.max()
        d_tip = float(np.linalg.norm(tip - target))
        out["d_tip"][k] = d_tip
        out["d_body_mean"][k] = b.mean()
        out["d_body_max"][k] = b.max()
        out["objective"][k] = d_tip + gamma * b.mean()
    return out
