"""3D figures: the x-y, x-z and y-z projections and a 3D view of records with 3D points,
lumen walls and failure marks, the roll panel of the plan, the 3D animation.

Records with 3D tuples are built here (the 3D tracker writes them, api3d.md "Records for
plotting"); expected points are computed in the tests by hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from catsim import plotting
from catsim.model.catheter import Catheter
from catsim.planning.records import StepFailure, StepRecord, TrackResult
from catsim.plotting.geometry import embed_heading, record_pose
from catsim.plotting.views import tube_surface, wall_lines

# A base frame with columns e1 = (1, 0, 0), e2 = (0, 0.8, -0.6), t = (0, 0.6, 0.8): right
# handed (e1 x e2 = t) and not symmetric, so that a transposed reading would show.
E1, E2, T = np.array([1.0, 0, 0]), np.array([0, 0.8, -0.6]), np.array([0, 0.6, 0.8])
FRAME = np.column_stack([E1, E2, T])
FRAME_ROW_MAJOR = (1.0, 0.0, 0.0, 0.0, 0.8, 0.6, 0.0, -0.6, 0.8)


@dataclass(frozen=True)
class Step3(StepRecord):
    """A step record with the 3D fields of api3d.md (the 3D StepRecord has them itself)."""

    base_frame: tuple[float, ...] | None = field(default=None, kw_only=True)
    roll_deg: float = field(default=0.0, kw_only=True)
    roll_change_deg: float = field(default=0.0, kw_only=True)


class StraightCatheter:
    """A catheter whose moments stay zero: straight from its base along the frame's t,
    the shape every arc chain has at zero moments (method.md section 7)."""

    def __init__(self, length: float, radius: float, n: int) -> None:
        self.length, self.radius, self.n_actuators = length, radius, n
        self.calls: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []

    def shape(
        self,
        moments: Any,
        s: Any,
        base: Any = (0.0, 0.0, 0.0),
        frame: Any = None,
        heading: float | None = None,
    ) -> NDArray[np.float64]:
        assert not np.any(np.asarray(moments)), "a straight catheter has zero moments"
        assert frame is not None and heading is None
        self.calls.append((np.asarray(base), np.asarray(frame)))
        return np.asarray(base) + np.asarray(s)[:, None] * np.asarray(frame)[:, 2]


def _steps(base0: NDArray[np.float64], k: int, spacing: float, length: float) -> list[Step3]:
    """k steps straight along T: the base advances by ``spacing`` per step."""
    out = []
    for i in range(1, k + 1):
        base = base0 + i * spacing * T
        tip = base + length * T
        out.append(
            Step3(
                step=i,
                target_arc=i * spacing,
                target=tuple(tip),
                moments=(0.0, 0.0),
                moment_change=(0.0, 0.0),
                insertion_step=spacing,
                depth=i * spacing,
                base=tuple(base),
                base_heading=math.nan,
                tip=tuple(tip),
                tip_heading=math.nan,
                d_tip=0.0,
                d_body_mean=0.0,
                d_body_max=0.0,
                objective=0.0,
                evaluations=1,
                time_s=0.0,
                base_frame=FRAME_ROW_MAJOR,
                roll_deg=10.0 * i,
                roll_change_deg=10.0,
            )
        )
    return out


LENGTH, SPACING, K = 2.0, 0.5, 4


def _geometry(radius: NDArray[np.float64] | None = None, fail: bool = False) -> Any:
    base0 = np.array([0.0, -LENGTH * 0.6, -LENGTH * 0.8])  # tip at the origin
    centerline = np.array([i * 0.5 * T for i in range(8)])  # along T from the origin
    track = TrackResult("b3", 2, K + (1 if fail else 0), _steps(base0, K, SPACING, LENGTH))
    if fail:
        track.add(StepFailure(K + 1, (K + 1) * SPACING, 0.3, 0.1, 0.2, ("d_tip",), (), 10, 0.0))
    catheter = StraightCatheter(LENGTH, 0.2, 2)
    geo = plotting.build_geometry(
        track,
        catheter,  # type: ignore[arg-type]
        start_base=base0,
        start_pose=FRAME,
        vessel=[centerline[:4], centerline[3:]],
        centerline=centerline,
        access=np.vstack([base0, np.zeros(3)]),
        targets=[(i * SPACING) * T for i in range(1, K + 2)],
        radius=radius,
        samples=5,
    )
    return geo, catheter


def test_record_pose_reads_the_frame_row_major() -> None:
    (step,) = _steps(np.zeros(3), 1, SPACING, LENGTH)
    base, frame = record_pose(step)
    np.testing.assert_array_equal(base, SPACING * T)
    np.testing.assert_array_equal(frame, FRAME)  # columns e1, e2, t


def test_embed_heading_is_method_section_7() -> None:
    for h in (0.0, 0.3, math.pi / 2, -2.0):
        c, s = math.cos(h), math.sin(h)
        f = embed_heading(h)
        np.testing.assert_allclose(f[:, 0], [-s, c, 0.0], atol=1e-15)
        np.testing.assert_allclose(f[:, 1], [0.0, 0.0, 1.0], atol=1e-15)
        np.testing.assert_allclose(f[:, 2], [c, s, 0.0], atol=1e-15)
        np.testing.assert_allclose(np.cross(f[:, 0], f[:, 1]), f[:, 2], atol=1e-15)


def test_3d_geometry_of_a_straight_catheter() -> None:
    geo, catheter = _geometry()
    assert geo.dim == 3 and geo.frames is not None and np.isnan(geo.headings).all()
    s = np.linspace(0.0, LENGTH, 5)
    for t in range(K + 1):
        base = np.array([0.0, -1.2, -1.6]) + t * SPACING * T
        np.testing.assert_allclose(geo.bases[t], base, atol=1e-15)
        np.testing.assert_allclose(geo.shapes[t], base + s[:, None] * T, atol=1e-15)
        np.testing.assert_allclose(geo.tips[t], base + LENGTH * T, atol=1e-15)
        np.testing.assert_array_equal(catheter.calls[t][1], FRAME)
    np.testing.assert_allclose(geo.tips[0], [0.0, 0.0, 0.0], atol=1e-15)


def test_3d_geometry_through_the_model() -> None:
    # The same records drawn with the real 3D catheter: straight at zero moments.
    geo, _ = _geometry()
    real = Catheter(LENGTH, 0.2, 1e8, n_actuators=2)
    again = plotting.build_geometry(
        geo.track,
        real,
        start_base=geo.bases[0],
        start_pose=FRAME,
        vessel=geo.vessel,
        centerline=geo.centerline,
        access=geo.access,
        targets=geo.targets,
        samples=5,
    )
    for a, b in zip(again.shapes, geo.shapes, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_2d_records_in_3d_context_are_embedded() -> None:
    # A 2D start pose with 3D records: the start gains z = 0 and the embedded frame.
    geo, catheter = _geometry()
    again = plotting.build_geometry(
        geo.track,
        catheter,  # type: ignore[arg-type]
        start_base=(0.0, -2.0),
        start_pose=math.pi / 2,
        vessel=[np.array([[0.0, 0.0], [0.0, 1.0]])],
        centerline=np.array([[0.0, 0.0], [0.0, 1.0]]),
        access=np.array([[0.0, -2.0], [0.0, 0.0]]),
        targets=np.array([[0.0, 0.5]]),
        samples=3,
    )
    np.testing.assert_allclose(again.shapes[0], [[0, -2, 0], [0, -1, 0], [0, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(again.vessel[0], [[0, 0, 0], [0, 1, 0]])
    np.testing.assert_allclose(again.targets, [[0, 0.5, 0]])


def _lines(ax: Any) -> list[NDArray[np.float64]]:
    return [np.column_stack(line.get_data()).astype(float) for line in ax.get_lines()]


def _has_line(ax: Any, expected: NDArray[np.float64], atol: float = 1e-12) -> bool:
    return any(
        p.shape == expected.shape and np.allclose(p, expected, atol=atol, equal_nan=True)
        for p in _lines(ax)
    )


def test_shapes_figure_has_three_projections_and_a_3d_view(tmp_path: Path) -> None:
    geo, _ = _geometry()
    fig = plotting.draw_shapes(geo, every=1)
    views = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    three = [ax for ax in views if ax.name == "3d"]
    flat = [ax for ax in views if ax.name != "3d"]
    assert len(three) == 1 and three[0].get_zlabel() == "z (cm)"
    assert [(ax.get_xlabel(), ax.get_ylabel()) for ax in flat] == [
        ("x (cm)", "y (cm)"),
        ("x (cm)", "z (cm)"),
        ("y (cm)", "z (cm)"),
    ]
    s = np.linspace(0.0, LENGTH, 5)
    last = np.array([0.0, -1.2, -1.6]) + K * SPACING * T + s[:, None] * T
    for ax, (i, j) in zip(flat, [(0, 1), (0, 2), (1, 2)], strict=True):
        assert _has_line(ax, last[:, [i, j]]), f"the last shape in the {i}-{j} projection"
        assert ax.get_aspect() == 1.0
    drawn3 = [np.column_stack(ln.get_data_3d()) for ln in three[0].get_lines()]
    assert any(p.shape == last.shape and np.allclose(p, last, atol=1e-12) for p in drawn3)
    out = plotting.save_figure(fig, tmp_path / "shapes3d", formats=("png",))
    with Image.open(out[0]) as im:
        assert np.asarray(im.convert("L")).std() > 5.0  # not blank


def test_wall_lines_by_hand() -> None:
    # A straight centerline along (1, 1, 1)/sqrt(3), radius 0.5 then 0.25.
    d = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    pts = np.array([0.0, 0.5, 1.0])[:, None] * d
    r = np.array([0.5, 0.5, 0.25])
    for coords in ((0, 1), (0, 2), (1, 2)):
        left, right = wall_lines(pts, r, coords)
        normal = np.array([-1.0, 1.0]) / math.sqrt(2.0)  # left normal of (1, 1)/sqrt(2)
        np.testing.assert_allclose(left, pts[:, list(coords)] + r[:, None] * normal, atol=1e-15)
        np.testing.assert_allclose(right, pts[:, list(coords)] - r[:, None] * normal, atol=1e-15)
    # Along the viewing direction the wall is undefined: NaN, not a made-up offset.
    along = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    left, _ = wall_lines(along, [0.1, 0.1], (0, 1))
    assert np.isnan(left).all()


def test_tube_surface_is_at_the_radius() -> None:
    # A helix: every ring point lies at the radius from its centre, normal to the tangent.
    u = np.linspace(0.0, 4.0 * math.pi, 200)
    pts = np.column_stack([np.cos(u), np.sin(u), 0.3 * u])
    r = np.linspace(0.1, 0.2, len(u))
    tube = tube_surface(pts, r, around=12)
    dist = np.linalg.norm(tube - pts[:, None, :], axis=2)
    np.testing.assert_allclose(dist, np.repeat(r[:, None], 12, axis=1), rtol=1e-12)
    tangent = np.column_stack([-np.sin(u), np.cos(u), np.full_like(u, 0.3)])
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    cos = np.einsum("nkd,nd->nk", tube - pts[:, None, :], tangent[:, :])
    # The ring's plane is normal to the chord from s - r to s + r, which on a helix is
    # parallel to the tangent at s (the helix is symmetric about its normal there), up
    # to the polyline's sampling; within r of an end the chord is one-sided.
    inner = slice(5, -5)  # vertices 0.066 cm apart, r <= 0.2 cm
    assert np.abs(cos[inner]).max() < 0.01 * r.max()


def test_lumen_wall_and_impassable_mark(tmp_path: Path) -> None:
    # The lumen narrows to 0.15 cm (catheter radius 0.2 cm) at vertex 5.
    radius = np.array([0.6, 0.6, 0.5, 0.4, 0.3, 0.15, 0.25, 0.3])
    geo, _ = _geometry(radius=radius, fail=True)
    np.testing.assert_array_equal(geo.narrow, radius <= 0.2)
    np.testing.assert_allclose(geo.impassable_point, 2.5 * T)
    np.testing.assert_allclose(geo.failure_point, (K + 1) * SPACING * T)
    fig = plotting.draw_shapes(geo)
    flat = [ax for ax in fig.axes if ax.name != "3d" and ax.get_label() != "<colorbar>"]
    for ax, (i, j) in zip(flat, [(0, 1), (0, 2), (1, 2)], strict=True):
        p = geo.centerline[:, [i, j]]
        tangent = T[[i, j]] / np.linalg.norm(T[[i, j]]) if np.linalg.norm(T[[i, j]]) else None
        if tangent is not None:
            normal = np.array([-tangent[1], tangent[0]])
            assert _has_line(ax, p + radius[:, None] * normal)
            assert _has_line(ax, p - radius[:, None] * normal)
        assert _has_line(ax, (2.5 * T)[[i, j]][None, :])  # the narrowest vertex
        assert _has_line(ax, ((K + 1) * SPACING * T)[[i, j]][None, :])  # the failed target
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "lumen wall" in labels
    assert "impassable: lumen 0.15 cm ≤ catheter 0.2 cm" in labels
    assert f"failed target (step {K + 1})" in labels
    three = next(ax for ax in fig.axes if ax.name == "3d")
    assert three.collections, "the 3D view draws the lumen as a surface"
    plotting.save_figure(fig, tmp_path / "lumen3d", formats=("png",))


def test_tree_figure_3d(tmp_path: Path) -> None:
    root = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    left = np.array([[0.0, 1.0, 0.0], [-0.5, 1.5, 0.5]])
    right = np.array([[0.0, 1.0, 0.0], [0.5, 1.5, -0.5]])
    segments = {"": root, "0": left, "1": right}
    vessel = SimpleNamespace(
        branches=(
            SimpleNamespace(id="0", points=np.vstack([root, left[1:]]), radius_cm=None),
            SimpleNamespace(id="1", points=np.vstack([root, right[1:]]), radius_cm=None),
        ),
        segments=(*(SimpleNamespace(id=i, points=p) for i, p in segments.items()),),
        segment=lambda i: SimpleNamespace(points=segments[i]),
    )
    fig = plotting.draw_tree(
        vessel, first={"0": 1, "1": None}, counts=[1, 2], tracked={"0", "1"}, title="t"
    )
    flat = [ax for ax in fig.axes if ax.name != "3d"]
    assert len(flat) == 3 and sum(ax.name == "3d" for ax in fig.axes) == 1
    assert _has_line(flat[1], left[:, [0, 2]])  # the x-z projection of branch 0's segment
    assert _has_line(flat[2], right[:, [1, 2]])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "1 actuator (1)" in labels and "none up to n = 2 (1)" in labels
    plotting.save_figure(fig, tmp_path / "tree3d", formats=("png",))


def test_plan_has_a_roll_panel() -> None:
    from catsim.plotting.plan import _roll_panel
    from catsim.plotting.style import figure

    geo, _ = _geometry()
    fig = figure()
    ax = fig.add_subplot()
    _roll_panel(
        ax, np.arange(K + 1.0), np.array([10.0 * i for i in range(1, K + 1)]), geo.track.steps, {}
    )
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "roll α"]
    np.testing.assert_allclose(line.get_ydata(), [0.0, 10.0, 20.0, 30.0, 40.0])
    assert [p.get_height() for p in ax.patches] == [10.0] * K


def test_animation_3d(tmp_path: Path) -> None:
    geo, _ = _geometry(radius=np.full(8, 0.4))
    path = plotting.animate_geometry(geo, tmp_path / "a3.gif", fps=4, dpi=60)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == K + 1


class _Design(int):
    """A design key as the 3D runs have it: the count, with a bending pattern."""

    def __new__(cls, n: int, pattern: str = "planar") -> _Design:
        self = super().__new__(cls, n)
        self.pattern = pattern  # type: ignore[attr-defined]
        return self

    def __eq__(self, other: object) -> bool:
        mine = getattr(self, "pattern", "planar")
        return int(self) == other and getattr(other, "pattern", "planar") == mine

    def __hash__(self) -> int:
        mine = getattr(self, "pattern", "planar")
        return hash(int(self)) if mine == "planar" else hash((int(self), mine))


def test_design_labels_and_first_success_by_design() -> None:
    assert plotting.tree.design_label(1) == "1 actuator"
    assert plotting.tree.design_label(_Design(3)) == "3 actuators"
    assert plotting.tree.design_label(_Design(2, "helical")) == "2 actuators, helical"
    assert plotting.tree.design_label((2, "alternating")) == "2 actuators, alternating"

    def track(ok: bool) -> TrackResult:
        steps = _steps(np.zeros(3), 1, SPACING, LENGTH)
        return TrackResult("b", 2, 1 if ok else 2, steps)

    planar, helical = _Design(2), _Design(2, "helical")
    data = SimpleNamespace(
        designs=(planar, helical),
        actuator_counts=(2,),
        branch_ids=("a", "b", "c"),
        tracks={planar: {"a": track(False), "b": track(True)}, helical: {"a": track(True)}},
    )
    first = plotting.first_success(data)  # type: ignore[arg-type]
    assert first == {"a": helical, "b": planar, "c": None}
    assert getattr(first["a"], "pattern", None) == "helical"
