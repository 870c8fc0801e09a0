"""Fractal vessel trees (method.md section 5) and the Vessel / Branch types."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from catsim.scenario import load_scenario
from catsim.vessels.fractal import FractalTreeParams, fractal_tree
from catsim.vessels.tree import Branch, TreeSegment, Vessel

# The paper's trees (method.md section 6), angles in radians as the paper writes them;
# L0 = 4 cm and theta_root = +90 degrees are catsim's choices (stated in the files).
PAPER_TREES = {
    "tree_a": dict(n_br=6, lam=(0.75, 0.8), phi=(5 * math.pi / 12, -math.pi / 6)),
    "tree_b": dict(n_br=9, lam=(0.7, 0.75), phi=(5 * math.pi / 12, -5 * math.pi / 36)),
}
L0_CM = 4.0
THETA_ROOT = math.pi / 2


def recursion_segments(n_br, lam, phi, l0=L0_CM, theta_root=THETA_ROOT):
    """Independent reading of section 5: leaf id -> [(length, heading)] per segment."""
    out = {}

    def walk(prefix, length, heading, path):
        path = [*path, (length, heading)]
        if len(path) == n_br:
            out[prefix] = path
            return
        walk(prefix + "0", lam[0] * length, heading + phi[0], path)
        walk(prefix + "1", lam[1] * length, heading + phi[1], path)

    walk("", l0, theta_root, [])
    return out


def common_prefix_length(a: str, b: str) -> int:
    k = 0
    while k < min(len(a), len(b)) and a[k] == b[k]:
        k += 1
    return k


def angle_diff(a, b):
    """a - b wrapped to (-pi, pi]."""
    return math.remainder(a - b, 2 * math.pi)


@pytest.fixture(scope="module", params=sorted(PAPER_TREES))
def paper_tree(request):
    return request.param, load_scenario(request.param).vessel


def test_branch_counts_match_the_paper():
    assert len(load_scenario("tree_a").vessel.branches) == 32  # 2^(6-1)
    assert len(load_scenario("tree_b").vessel.branches) == 256  # 2^(9-1)


def test_segments_follow_the_recursion(paper_tree):
    name, vessel = paper_tree
    spec = PAPER_TREES[name]
    expected = recursion_segments(spec["n_br"], spec["lam"], spec["phi"])
    assert [b.id for b in vessel.branches] == sorted(expected)
    for branch in vessel.branches:
        steps = np.diff(branch.points, axis=0)
        assert steps.shape == (spec["n_br"], 2), branch.id
        for (dx, dy), (length, heading) in zip(steps, expected[branch.id], strict=True):
            assert math.hypot(dx, dy) == pytest.approx(length, rel=1e-12, abs=1e-12)
            assert abs(angle_diff(math.atan2(dy, dx), heading)) < 1e-12


def test_root_starts_at_origin_heading_up(paper_tree):
    _, vessel = paper_tree
    for branch in vessel.branches:
        assert branch.points[0].tolist() == [0.0, 0.0]
        assert branch.points[1] == pytest.approx([0.0, L0_CM], abs=1e-12)


def test_shared_prefixes_share_vertices_bitwise(paper_tree):
    _, vessel = paper_tree
    for a, b in itertools.combinations(vessel.branches, 2):
        k = common_prefix_length(a.id, b.id)
        # Vertices 0..k+1 (origin, root end, k fork children) belong to the shared prefix.
        assert a.points[: k + 2].tobytes() == b.points[: k + 2].tobytes(), (a.id, b.id)
        assert not np.array_equal(a.points[k + 2], b.points[k + 2]), (a.id, b.id)


def test_segment_structure(paper_tree):
    name, vessel = paper_tree
    n_br = PAPER_TREES[name]["n_br"]
    assert len(vessel.segments) == 2**n_br - 1
    for seg in vessel.segments:
        assert seg.points.shape == (2, 2)
        assert seg.depth == len(seg.id) + 1
        if seg.depth < n_br:
            assert seg.children == (seg.id + "0", seg.id + "1")
            for child_id in seg.children:
                child = vessel.segment(child_id)
                assert child.points[0].tobytes() == seg.points[1].tobytes()
        else:
            assert seg.children == ()
    # Each branch is the chain of its segments' vertices.
    for branch in vessel.branches:
        chain = [vessel.segment(branch.id[:k]) for k in range(len(branch.id) + 1)]
        stacked = np.vstack([chain[0].points[:1]] + [s.points[1:] for s in chain])
        assert stacked.tobytes() == branch.points.tobytes()


def test_points_are_read_only(paper_tree):
    _, vessel = paper_tree
    branch = vessel.branches[0]
    assert not branch.points.flags.writeable
    with pytest.raises(ValueError):
        branch.points[0, 0] = 1.0
    assert not vessel.segments[0].points.flags.writeable


def test_branch_lookup_lists_valid_ids():
    vessel = load_scenario("tree_a").vessel
    assert vessel.branch("01101").id == "01101"
    with pytest.raises(ValueError, match=r"no branch '0110'.*'00000'"):
        vessel.branch("0110")


def test_small_tree_by_hand():
    # n_br = 2, L0 = 2, heading 0: root (0,0)->(2,0); children of length 1 at +90 / -90 deg.
    vessel = fractal_tree(
        FractalTreeParams(
            n_br=2,
            lambda1=0.5,
            lambda2=0.5,
            phi1_deg=90.0,
            phi2_deg=-90.0,
            root_length_cm=2.0,
            root_heading_deg=0.0,
        ),
        name="tiny",
    )
    assert vessel.branch_ids == ("0", "1")
    np.testing.assert_allclose(vessel.branch("0").points, [[0, 0], [2, 0], [2, 1]], atol=1e-15)
    np.testing.assert_allclose(vessel.branch("1").points, [[0, 0], [2, 0], [2, -1]], atol=1e-15)
    assert vessel.branch("0").length_cm == pytest.approx(3.0)
    assert vessel.is_tree
    assert "2 branches" in repr(vessel)


def test_depth_one_tree_is_a_single_segment():
    vessel = fractal_tree(FractalTreeParams(1, 0.5, 0.5, 30.0, -30.0, 3.0))
    assert len(vessel.branches) == 1 and len(vessel.segments) == 1
    assert vessel.branches[0].points[1] == pytest.approx([0.0, 3.0], abs=1e-15)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_br=18), "at most 2\\^16 branches"),
        (dict(n_br=0), "n_br must be between 1"),
        (dict(n_br=3.0), "n_br must be an integer"),
        (dict(n_br=True), "n_br must be an integer"),
        (dict(lambda1=0.0), "lambda1 must be a positive"),
        (dict(lambda2=float("nan")), "lambda2 must be a positive"),
        (dict(root_length_cm=-1.0), "root_length_cm must be a positive"),
        (dict(phi1_deg=float("inf")), "phi1_deg must be a finite"),
    ],
)
def test_tree_params_are_checked(kwargs, match):
    base = dict(n_br=3, lambda1=0.7, lambda2=0.8, phi1_deg=30.0, phi2_deg=-30.0, root_length_cm=4.0)
    with pytest.raises(ValueError, match=match):
        FractalTreeParams(**{**base, **kwargs})


def test_single_centerline_vessel():
    pts = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    vessel = Vessel.from_centerline("line", pts, radius_cm=[0.2, 0.2, 0.3])
    assert vessel.branch_ids == ("main",)
    assert [s.id for s in vessel.segments] == [""]
    assert vessel.segments[0].children == ()
    assert not vessel.is_tree
    assert vessel.branch("main").length_cm == pytest.approx(2.0)
    pts[0, 0] = 5.0  # the vessel holds its own copy
    assert vessel.branch("main").points[0, 0] == 0.0
    assert vessel == Vessel.from_centerline(
        "line", [[0, 0], [0, 1], [1, 1]], radius_cm=[0.2, 0.2, 0.3]
    )


@pytest.mark.parametrize(
    "points, match",
    [
        ([[0.0, 0.0]], "at least 2 points"),
        ([[0.0, 0.0], [0.0, 0.0]], "two distinct points"),
        ([[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]], r"shape \(N, 2\) or \(N, 3\)"),
        ([[0.0, 0.0], [np.nan, 1.0]], "finite"),
    ],
)
def test_branch_rejects_bad_points(points, match):
    with pytest.raises(ValueError, match=match):
        Branch("main", np.array(points))


def test_segment_rejects_bad_depth():
    with pytest.raises(ValueError, match="depth"):
        TreeSegment("", np.array([[0.0, 0.0], [1.0, 0.0]]), 0)
