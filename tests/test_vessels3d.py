"""3-D vessels: twisted fractal trees (method.md section 7), 3-D branches, reference normals.

Expected vertices are written out by hand (cross products of unit axes) or computed
by an independent reading of section 7 that carries each fork plane as a normal
vector and turns it with an explicit Rodrigues matrix, never by the code under test.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from catsim.vessels.fractal import FractalTreeParams, fractal_tree
from catsim.vessels.tree import Branch, TreeSegment, Vessel

TREE_A = dict(n_br=6, lambda1=0.75, lambda2=0.8, phi1_deg=75.0, phi2_deg=-30.0, root_length_cm=4.0)
# phi = +-90 degrees and lambda = 1/2 make every vertex a small exact number.
SQUARE = dict(n_br=4, lambda1=0.5, lambda2=0.5, phi1_deg=90.0, phi2_deg=-90.0, root_length_cm=4.0)


def rotation(axis, angle):
    """Rodrigues' rotation matrix cos a I + sin a [k]x + (1 - cos a) k k^T."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return (
        math.cos(angle) * np.eye(3)
        + math.sin(angle) * cross
        + (1 - math.cos(angle)) * np.outer(k, k)
    )


def oracle_tree(
    n_br, lambda1, lambda2, phi1_deg, phi2_deg, root_length_cm, twist_deg, heading=90.0
):
    """leaf id -> vertices, from (direction t, normal n of the fork plane) per segment.

    A child of a segment with direction t in the fork plane of normal n has direction
    R(n, phi) t; the fork at the end of a segment of depth >= 2 has the normal of the
    plane the segment was created in, turned by R(t, beta); the first fork has +z.
    """
    beta = math.radians(twist_deg)
    t0 = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading)), 0.0])
    leaves = ["".join(c) for c in itertools.product("01", repeat=n_br - 1)]
    paths = {}
    for leaf in leaves:
        pts = [np.zeros(3)]
        start, t, n, length = np.zeros(3), t0, np.array([0.0, 0.0, 1.0]), root_length_cm
        pts.append(start + length * t)
        start = pts[-1]
        for depth, side in enumerate(leaf, start=1):
            fork = n if depth == 1 else rotation(t, beta) @ n
            lam, phi = ((lambda1, phi1_deg), (lambda2, phi2_deg))[int(side)]
            t = rotation(fork, math.radians(phi)) @ t
            n = fork
            length *= lam
            start = start + length * t
            pts.append(start)
        paths[leaf] = np.array(pts)
    return paths


def test_without_twist_the_tree_is_planar_and_2d():
    vessel = fractal_tree(FractalTreeParams(**TREE_A))
    assert vessel.dim == 2 and all(b.points.shape[1] == 2 for b in vessel.branches)


def test_twist_zero_gives_the_2d_vertices_exactly_with_z_zero():
    flat = fractal_tree(FractalTreeParams(**TREE_A))
    tree = fractal_tree(FractalTreeParams(**TREE_A, twist_deg=0.0))
    assert tree.dim == 3 and tree.branch_ids == flat.branch_ids
    for b2, b3 in zip(flat.branches, tree.branches, strict=True):
        assert b3.points.shape == (7, 3)
        assert np.array_equal(b3.points[:, :2], b2.points)  # bit for bit
        assert np.all(b3.points[:, 2] == 0.0)
    for s2, s3 in zip(flat.segments, tree.segments, strict=True):
        assert s3.id == s2.id and s3.children == s2.children
        assert np.array_equal(s3.points[:, :2], s2.points) and np.all(s3.points[:, 2] == 0.0)


def test_twist_90_on_a_depth_4_tree_against_vertices_by_hand():
    # Root (0,0,0) -> (0,4,0). First fork in z = 0: "0" along -x, "1" along +x
    # (length 2). Fork 2 at the end of "0" (t = -x): the plane z = 0 turned about -x
    # by 90 degrees has the left normal t x (z x t) = z, so "00" goes +z, "01" -z
    # (length 1). Fork 3 at the end of "00" (t = +z, created in the plane of normal
    # y): left normal y x z = x, turned: z x x = y, so "000" goes +y, "001" -y
    # (length 0.5). The other leaves follow the same way.
    tree = fractal_tree(FractalTreeParams(**SQUARE, twist_deg=90.0))
    root = [(0, 0, 0), (0, 4, 0)]
    expected = {
        "000": [*root, (-2, 4, 0), (-2, 4, 1), (-2, 4.5, 1)],
        "001": [*root, (-2, 4, 0), (-2, 4, 1), (-2, 3.5, 1)],
        "010": [*root, (-2, 4, 0), (-2, 4, -1), (-2, 4.5, -1)],
        "011": [*root, (-2, 4, 0), (-2, 4, -1), (-2, 3.5, -1)],
        "100": [*root, (2, 4, 0), (2, 4, 1), (2, 3.5, 1)],
        "101": [*root, (2, 4, 0), (2, 4, 1), (2, 4.5, 1)],
        "110": [*root, (2, 4, 0), (2, 4, -1), (2, 3.5, -1)],
        "111": [*root, (2, 4, 0), (2, 4, -1), (2, 4.5, -1)],
    }
    assert tree.branch_ids == tuple(sorted(expected))
    for leaf, verts in expected.items():
        np.testing.assert_allclose(tree.branch(leaf).points, np.array(verts, float), atol=1e-14)


@pytest.mark.parametrize("twist", [90.0, 37.0, -120.0])
def test_twisted_tree_a_against_the_rodrigues_oracle(twist):
    tree = fractal_tree(FractalTreeParams(**TREE_A, twist_deg=twist))
    expected = oracle_tree(**TREE_A, twist_deg=twist)
    assert len(tree.branches) == 32
    for b in tree.branches:
        np.testing.assert_allclose(b.points, expected[b.id], rtol=0, atol=1e-12)


def test_twist_keeps_lengths_and_branch_angles_and_turns_fork_planes_by_beta():
    beta = 90.0
    tree = fractal_tree(FractalTreeParams(**TREE_A, twist_deg=beta))
    b = tree.branch("01101")
    steps = np.diff(b.points, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    ratios = [0.75 if c == "0" else 0.8 for c in "01101"]
    np.testing.assert_allclose(lengths, 4.0 * np.cumprod([1.0, *ratios]), rtol=1e-13)
    t = steps / lengths[:, None]
    phis = [75.0 if c == "0" else -30.0 for c in "01101"]
    for k, phi in enumerate(phis):
        assert float(t[k] @ t[k + 1]) == pytest.approx(math.cos(math.radians(phi)), abs=1e-13)
    normals = np.cross(t[:-1], t[1:])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    assert np.allclose(normals[0], [0, 0, np.sign(normals[0][2])])  # first fork in z = 0
    for k in range(1, len(normals)):  # plane k turned about t[k] relative to plane k-1
        cosine = abs(float(normals[k] @ normals[k - 1]))
        assert cosine == pytest.approx(abs(math.cos(math.radians(beta))), abs=1e-12)


def test_branches_of_a_3d_tree_share_their_prefix_vertices_bit_for_bit():
    tree = fractal_tree(FractalTreeParams(**TREE_A, twist_deg=90.0))
    for a in tree.branches:
        for b in tree.branches:
            k = 0
            while k < len(a.id) and a.id[k] == b.id[k]:
                k += 1
            # Root start and end, then one vertex per shared choice.
            assert np.array_equal(a.points[: k + 2], b.points[: k + 2])
            if k < len(a.id):
                assert not np.array_equal(a.points[k + 2], b.points[k + 2])


def test_tree_segments_of_a_3d_tree_are_its_branch_pieces():
    tree = fractal_tree(FractalTreeParams(**TREE_A, twist_deg=90.0))
    b = tree.branch("10110")
    for k in range(len(b.id) + 1):
        seg = tree.segment(b.id[:k])
        assert seg.depth == k + 1 and np.array_equal(seg.points, b.points[k : k + 2])


def test_bad_twist_is_rejected():
    for bad in (math.nan, math.inf, "90", True):
        with pytest.raises(ValueError, match="twist_deg must be a finite number"):
            FractalTreeParams(**TREE_A, twist_deg=bad)


# ------------------------------------------------------------------- 3-D branches


def test_branches_take_3d_points_and_reject_other_widths():
    b = Branch("main", [[0, 0, 0], [0, 0, 1.0]])
    assert b.dim == 3 and b.length_cm == 1.0
    with pytest.raises(ValueError, match=r"shape \(N, 2\) or \(N, 3\), got \(2, 4\)"):
        Branch("main", np.zeros((2, 4)))
    with pytest.raises(ValueError, match="mix 2-D and 3-D"):
        Vessel(
            "v",
            (Branch("a", [[0, 0, 0], [0, 0, 1.0]]), Branch("b", [[0, 0], [0, 1.0]])),
            (TreeSegment("", [[0, 0], [0, 1.0]], 1),),
        )


def test_reference_normal_is_kept_and_checked_against_the_first_tangent():
    v = Vessel.from_centerline("v", [[0, 0, 0], [0, 0, 1.0], [1, 0, 2]], reference_normal=[1, 0, 0])
    assert v.reference_normal.tolist() == [1.0, 0.0, 0.0] and not v.reference_normal.flags.writeable
    # A planar vessel's tangent is taken in z = 0: +z is a valid reference normal.
    Vessel.from_centerline("flat", [[0, 0], [0, 1.0]], reference_normal=[0, 0, 1])
    with pytest.raises(ValueError, match=r"parallel to the first tangent \[0.0, 0.0, 1.0\]"):
        Vessel.from_centerline("v", [[0, 0, 0], [0, 0, 1.0]], reference_normal=[0, 0, -2])
    with pytest.raises(ValueError, match="parallel to the first tangent"):
        Vessel.from_centerline("flat", [[0, 0], [0, 1.0]], reference_normal=[0, 3, 0])
    with pytest.raises(ValueError, match="must not be zero"):
        Vessel.from_centerline("v", [[0, 0, 0], [0, 0, 1.0]], reference_normal=[0, 0, 0])
    for bad in ([1, 0], [1, math.nan, 0]):
        with pytest.raises(ValueError, match="three finite numbers"):
            Vessel.from_centerline("v", [[0, 0, 0], [0, 0, 1.0]], reference_normal=bad)
