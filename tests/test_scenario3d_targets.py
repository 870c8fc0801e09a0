"""Targets (issue 11 item 3): stop at an arc length or near a landmark, start offset,
reverse; ``[vessel.target]`` and its per-branch tables. Cut points by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from catsim.scenario import ScenarioError, describe, load_scenario, scenario_from_dict
from catsim.vessels.targets import Target, apply_targets, nearest_arc_length
from catsim.vessels.tree import Vessel
from network_oracle import AORTA, expected_second_branch, polyline_length, vtk_lines_mm
from test_scenario3d import base

# An L: 4 cm up the y axis, then 3 cm along +x (7 cm), radius 0.3 -> 0.3 -> 0.1 cm.
L_POINTS = [[0.0, 0.0], [0.0, 4.0], [3.0, 4.0]]
L_RADIUS = [0.3, 0.3, 0.1]


def l_scenario(target, points=L_POINTS, radius=L_RADIUS):
    return scenario_from_dict(base({"points_cm": points, "radius_cm": radius, "target": target}))


def main_points(s):
    return s.vessel.branch("main").points


def test_stop_at_an_arc_length_interpolates_the_cut():
    s = l_scenario({"stop_at_arc_cm": 5.5})  # 1.5 cm into the second leg
    np.testing.assert_array_equal(main_points(s), [[0, 0], [0, 4], [1.5, 4]])
    # The radius at s = 5.5: 0.3 + (1.5 / 3) (0.1 - 0.3) = 0.2.
    np.testing.assert_allclose(s.vessel.branch("main").radius_cm, [0.3, 0.3, 0.2], rtol=1e-15)


def test_start_offset_and_stop():
    s = l_scenario({"start_offset_cm": 1.0, "stop_at_arc_cm": 5.5})
    np.testing.assert_array_equal(main_points(s), [[0, 1], [0, 4], [1.5, 4]])
    assert s.vessel.branch("main").length_cm == pytest.approx(4.5)


def test_a_cut_on_a_vertex_uses_the_vertex():
    s = l_scenario({"start_offset_cm": 4.0})
    np.testing.assert_array_equal(main_points(s), [[0, 4], [3, 4]])


def test_stop_near_a_landmark():
    # (2, 10) is nearest to (2, 4) on the second leg: s = 4 + 2 = 6.
    s = l_scenario({"stop_near_cm": [2.0, 10.0]})
    np.testing.assert_array_equal(main_points(s), [[0, 0], [0, 4], [2, 4]])
    np.testing.assert_allclose(
        s.vessel.branch("main").radius_cm, [0.3, 0.3, 0.3 + (2 / 3) * (0.1 - 0.3)], rtol=1e-15
    )
    assert "stop nearest [2, 10] cm" in describe(s)


def test_reverse_walks_from_the_end():
    s = l_scenario({"reverse": True, "stop_at_arc_cm": 4.0})
    np.testing.assert_array_equal(main_points(s), [[3, 4], [0, 4], [0, 3]])
    np.testing.assert_allclose(s.vessel.branch("main").radius_cm, [0.1, 0.3, 0.3])
    assert "reversed; stop at s = 4 cm" in describe(s)


def test_targets_in_3d_and_the_record_reloads_to_the_same_vessel():
    pts = [[0, 0, 0], [0, 0, 4], [0, 3, 4], [5, 3, 4]]
    d = base({"points_cm": pts, "target": {"start_offset_cm": 2.0, "stop_near_cm": [1, 9, 9]}})
    s = scenario_from_dict(d)
    # Nearest to (1, 9, 9): on the third leg (x from 0 to 5 at y = 3, z = 4), at x = 1.
    np.testing.assert_array_equal(main_points(s), [[0, 0, 2], [0, 0, 4], [0, 3, 4], [1, 3, 4]])
    again = scenario_from_dict(json.loads(json.dumps(s.to_dict())))
    assert again.vessel == s.vessel  # the uncut points and the target: cut once


def test_nearest_arc_length_is_the_first_of_equally_near_points():
    # A U: the landmark (1, 1) is 1 cm from both legs; the first along the path wins.
    at, dist = nearest_arc_length([[0, 0], [0, 2], [2, 2], [2, 0]], [1.0, 1.0])
    assert (at, dist) == (1.0, 1.0)


def test_apply_targets_leaves_a_vessel_alone_without_one():
    v = Vessel.from_centerline("v", L_POINTS)
    assert apply_targets(v, Target()) is v


@pytest.mark.parametrize(
    ("target", "field", "reason"),
    [
        (
            {"stop_at_arc_cm": 9.0},
            "vessel.target.stop_at_arc_cm",
            "beyond the end of branch 'main', which is 7 cm long",
        ),
        (
            {"start_offset_cm": 7.0},
            "vessel.target.start_offset_cm",
            "leaves nothing to track on branch 'main'",
        ),
        (
            {"start_offset_cm": 3.0, "stop_at_arc_cm": 2.0},
            "vessel.target.start_offset_cm",
            "start at s = 3 cm and stop at s = 2 cm",
        ),
        (
            {"stop_near_cm": [1, 2, 3]},
            "vessel.target.stop_near_cm",
            "must be [x, y]: 2 finite numbers in cm (the vessel is 2-D)",
        ),
        ({"stop_near_cm": [1, math.nan]}, "vessel.target.stop_near_cm[1]", "finite number"),
        (
            {"stop_at_arc_cm": 2.0, "stop_near_cm": [1, 2]},
            "vessel.target.stop_near_cm",
            "at most one of",
        ),
        (
            {"stop_at_arc_cm": -1.0},
            "vessel.target.stop_at_arc_cm",
            "must be a positive number (cm)",
        ),
        ({"start_offset_cm": -1.0}, "vessel.target.start_offset_cm", "must be a number >= 0 (cm)"),
        ({"reverse": "yes"}, "vessel.target.reverse", "must be true or false"),
        ({"stop_at": 2.0}, "vessel.target.stop_at", "did you mean 'stop_at_arc_cm'?"),
        (
            {"branch": {"left": {"stop_at_arc_cm": 2.0}}},
            "vessel.target.branch.left",
            "no such branch",
        ),
    ],
)
def test_bad_targets_name_the_field(target, field, reason):
    with pytest.raises(ScenarioError) as info:
        l_scenario(target)
    assert info.value.field == field and reason in info.value.reason


def test_a_cut_shorter_than_the_catheter_is_refused():
    with pytest.raises(ScenarioError, match="shorter than the catheter"):
        l_scenario({"stop_at_arc_cm": 1.5})  # the catheter is 2 cm long


def test_no_targets_on_fractal_trees():
    d = json.loads(json.dumps(load_scenario("tree_a").to_dict()))
    d["vessel"]["target"] = {"stop_at_arc_cm": 5.0}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    assert info.value.field == "vessel.target" and "a fractal tree is tracked" in info.value.reason


# ---------------------------------------------------------------------------- networks


@pytest.fixture(scope="module")
def aorta_cm():
    """The two merged iliac paths in cm (3-D), computed from vtk's arrays directly."""
    (a, b), (ra, rb) = vtk_lines_mm(AORTA)
    b_merged, _, fork = expected_second_branch(a, ra, b, rb)
    return a / 10.0, b_merged / 10.0, fork


def test_per_branch_stop_on_a_network_keeps_the_trunk_shared(aorta_cm):
    a, b, fork = aorta_cm
    d = base({"network": {"files": str(AORTA), "units": "mm"}})
    d["vessel"]["target"] = {"branch": {"1": {"stop_at_arc_cm": 6.0}}}
    s = scenario_from_dict(d)
    b0, b1 = s.vessel.branch("0"), s.vessel.branch("1")
    assert b0.length_cm == pytest.approx(polyline_length(a), rel=1e-12)  # uncut
    assert b1.length_cm == pytest.approx(6.0, rel=1e-12)
    # The cut point by hand: on the merged second path at arc length 6.
    s_b = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(b, axis=0), axis=1))))
    k = int(np.searchsorted(s_b, 6.0)) - 1
    expected = b[k] + (6.0 - s_b[k]) / (s_b[k + 1] - s_b[k]) * (b[k + 1] - b[k])
    np.testing.assert_allclose(b1.points[-1], expected, rtol=0, atol=1e-12)
    trunk = fork + 1
    assert np.array_equal(b0.points[:trunk], b1.points[:trunk])
    assert [seg.id for seg in s.vessel.segments] == ["", "0", "1"]
    assert "1 stops at s = 6 cm" in describe(s)
    again = scenario_from_dict(json.loads(json.dumps(s.to_dict())))
    assert again.vessel == s.vessel


def test_network_target_errors():
    d = base({"network": {"files": str(AORTA), "units": "mm"}})
    d["vessel"]["target"] = {"reverse": True}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    assert (
        info.value.field == "vessel.target.reverse" and "vessel.network.inlet" in info.value.reason
    )
    d["vessel"]["target"] = {"branch": {"1": {"stop_at_arc_cm": 60.0}}}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    assert info.value.field == "vessel.target.branch.1.stop_at_arc_cm"
    assert "beyond the end of branch '1'" in info.value.reason
    d["vessel"]["target"] = {"branch": {"2": {"stop_at_arc_cm": 6.0}}}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    assert (
        info.value.field == "vessel.target.branch.2" and "branches: '0', '1'" in info.value.reason
    )
