"""Scenario keys of the 3-D model (method.md section 7) and of issue 11 items 3 and 5.

[catheter] bending_directions_deg / bending_patterns, [tracking] roll /
roll_step_max_deg, [vessel] reference_normal / projection, [vessel.tree] twist_deg,
the built-in 3-D trees, and centerline files of shape (N, 3). Expected values are
written out by hand or come from NumPy directly.
"""

from __future__ import annotations

import copy
import json
import math
import warnings
from typing import Any

import numpy as np
import pytest

from catsim.scenario import (
    PlanarApproximationWarning,
    ScenarioError,
    builtin_scenarios,
    describe,
    load_scenario,
    scenario_from_dict,
)
from catsim.scenario.bending import pattern_directions
from catsim.vessels.planar import ImplausibleSizeWarning
from test_vessels3d import TREE_A, oracle_tree


def base(vessel: dict[str, Any] | None = None, **catheter: Any) -> dict[str, Any]:
    """A small valid scenario as a dict (2 cm catheter on a 10 cm line)."""
    return {
        "catheter": {"length_cm": 2.0, "radius_cm": 0.1, "youngs_modulus_pa": 1e6, **catheter},
        "vessel": vessel or {"pieces": ["line 10"]},
        "tracking": {
            "tip_threshold_cm": 0.1,
            "body_threshold_cm": 0.2,
            "moment_step_max_Nm": 1e-4,
            "spacing_cm": 0.5,
        },
    }


def error_of(data: dict[str, Any], **kw: Any) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, **kw)
    return info.value


def round_trip(s):
    return scenario_from_dict(json.loads(json.dumps(s.to_dict(), allow_nan=False)))


# ------------------------------------------------------------------ built-in 3-D trees


@pytest.mark.parametrize("name, flat", [("tree_a_3d", "tree_a"), ("tree_b_3d", "tree_b")])
def test_builtin_3d_trees_are_the_paper_trees_with_twist_90(name, flat):
    assert name in builtin_scenarios()
    s3, s2 = load_scenario(name), load_scenario(flat)
    text = builtin_scenarios()[name].read_text(encoding="utf-8")
    assert "twist_deg = 90" in text and "beta = 90 is catsim's choice" in text
    tree3, tree2 = dict(s3.vessel_spec["tree"]), dict(s2.vessel_spec["tree"])
    assert tree3.pop("twist_deg") == 90.0 and tree3 == tree2
    assert s3.catheter.length_cm == s2.catheter.length_cm and s3.tracking.roll is True
    assert s3.vessel.dim == 3 and len(s3.vessel.branches) == len(s2.vessel.branches)
    assert s3.catheter.bending_patterns == ("planar", "alternating", "helical")


def test_tree_a_3d_vertices_against_the_rodrigues_oracle():
    expected = oracle_tree(**TREE_A, twist_deg=90.0)
    for b in load_scenario("tree_a_3d").vessel.branches:
        np.testing.assert_allclose(b.points, expected[b.id], rtol=0, atol=1e-12)


def test_twist_zero_tree_is_3d_with_the_2d_vertices_and_round_trips():
    d = json.loads(json.dumps(load_scenario("tree_a").to_dict()))
    d["vessel"]["tree"]["twist_deg"] = 0.0
    s = scenario_from_dict(d)
    flat = load_scenario("tree_a").vessel
    assert s.vessel.dim == 3
    for b2, b3 in zip(flat.branches, s.vessel.branches, strict=True):
        assert np.array_equal(b3.points[:, :2], b2.points) and np.all(b3.points[:, 2] == 0.0)
    assert round_trip(s).vessel == s.vessel


def test_old_scenarios_keep_their_records():
    # The 2-D records have exactly today's keys: no 3-D key appears at its default.
    d = load_scenario("tree_a").to_dict()
    assert list(d["catheter"]) == [
        "length_cm",
        "radius_cm",
        "youngs_modulus_pa",
        "actuator_count_min",
        "actuator_count_max",
    ]
    assert "roll" not in d["tracking"] and "roll_step_max_deg" not in d["tracking"]
    assert "twist_deg" not in d["vessel"]["tree"]
    assert "reference_normal" not in d["vessel"] and "target" not in d["vessel"]


# ------------------------------------------------------------------ bending directions


def test_named_patterns_by_hand():
    assert pattern_directions("planar", 3) == (0.0, 0.0, 0.0)
    assert pattern_directions("alternating", 5) == (0.0, 90.0, 0.0, 90.0, 0.0)
    assert pattern_directions("helical", 6) == (0.0, 90.0, 180.0, 270.0, 0.0, 90.0)
    with pytest.raises(ValueError, match="did you mean 'alternating'"):
        pattern_directions("alternate", 2)


def test_patterns_agree_with_the_model():
    from catsim.model import catheter as model_catheter

    for name in ("planar", "alternating", "helical"):
        for n in range(1, 7):
            expected = pattern_directions(name, n)
            assert tuple(model_catheter.bending_directions(name, n)) == expected


def test_designs_are_count_and_pattern_with_custom_directions_replacing_patterns():
    d = base(
        actuator_counts=[1, 2, 3],
        bending_patterns=["planar", "helical"],
        bending_directions_deg={"3": [0, 45, -30.5]},
    )
    s = scenario_from_dict(d)
    c = s.catheter
    assert c.designs() == (
        (1, "planar"),
        (1, "helical"),
        (2, "planar"),
        (2, "helical"),
        (3, "custom"),
    )
    assert c.directions_for(2, "helical") == (0.0, 90.0)
    assert c.directions_for(3, "custom") == (0.0, 45.0, -30.5)
    assert not c.is_planar
    assert round_trip(s).catheter == c
    assert s.to_dict()["catheter"]["bending_directions_deg"] == {"3": [0.0, 45.0, -30.5]}
    assert scenario_from_dict(base()).catheter.is_planar


@pytest.mark.parametrize(
    ("catheter", "field", "reason"),
    [
        (
            {"bending_directions_deg": {"2": [0.0]}},
            "catheter.bending_directions_deg.2",
            "array of 2 bending directions in degrees (one per actuator), got 1 values",
        ),
        ({"bending_directions_deg": {"2": 90}}, "catheter.bending_directions_deg.2", "got integer"),
        (
            {"bending_directions_deg": {"2": [0, math.nan]}},
            "catheter.bending_directions_deg.2[1]",
            "NaN and inf are not allowed",
        ),
        (
            {"bending_directions_deg": {"2": [0, True]}},
            "catheter.bending_directions_deg.2[1]",
            "must be a number (degrees), got boolean",
        ),
        (
            {"bending_directions_deg": {"7": [0] * 7}},
            "catheter.bending_directions_deg.7",
            "not among the scenario's actuator counts [1, 2, 3, 4]",
        ),
        (
            {"bending_directions_deg": {"two": [0, 0]}},
            "catheter.bending_directions_deg.two",
            "key must be an actuator count",
        ),
        ({"bending_directions_deg": [0, 90]}, "catheter.bending_directions_deg", "must be a table"),
        ({"bending_patterns": ["planr"]}, "catheter.bending_patterns[0]", "did you mean 'planar'?"),
        (
            {"bending_patterns": [[0, 90]]},
            "catheter.bending_patterns[0]",
            "explicit directions go in [catheter.bending_directions_deg]",
        ),
        (
            {"bending_patterns": ["helical", "helical"]},
            "catheter.bending_patterns[1]",
            "is listed twice",
        ),
        ({"bending_patterns": []}, "catheter.bending_patterns", "non-empty array of pattern names"),
        ({"bending_patterns": 3}, "catheter.bending_patterns", "non-empty array of pattern names"),
    ],
)
def test_bad_bending_keys_name_the_field(catheter, field, reason):
    err = error_of(base(**catheter))
    assert err.field == field and reason in err.reason


# ------------------------------------------------------------------------------- roll


def test_roll_keys():
    s = scenario_from_dict(base())
    assert s.tracking.roll is False and s.tracking.roll_step_max_deg == 45.0
    d = base()
    d["tracking"].update(roll=True, roll_step_max_deg=180.0)
    s = scenario_from_dict(d)
    assert s.tracking.roll is True and s.tracking.roll_step_max_deg == 180.0
    assert s.to_dict()["tracking"]["roll"] is True
    assert round_trip(s).tracking == s.tracking
    assert "roll on, |Δα| <= 180° per step" in describe(s)


@pytest.mark.parametrize(
    ("key", "value", "reason"),
    [
        ("roll", 1, "must be true or false, got integer"),
        ("roll_step_max_deg", -5.0, "must be a positive number (degrees)"),
        ("roll_step_max_deg", 180.5, "must be from 0 to 180 degrees"),
        ("roll_step_max_deg", math.inf, "NaN and inf are not allowed"),
        ("roll_step_max_deg", "45", "got string"),
    ],
)
def test_bad_roll_keys(key, value, reason):
    d = base()
    d["tracking"][key] = value
    err = error_of(d)
    assert err.field == f"tracking.{key}" and reason in err.reason


# ---------------------------------------------------------------- reference normal


def test_reference_normal_reaches_the_vessel_and_its_record():
    s = scenario_from_dict(base({"pieces": ["line 10"], "reference_normal": [0, 0, 1]}))
    assert s.vessel.reference_normal.tolist() == [0.0, 0.0, 1.0]
    assert s.vessel_spec["reference_normal"] == [0.0, 0.0, 1.0]
    assert round_trip(s).vessel == s.vessel
    assert "reference normal [0, 0, 1]" in describe(s)


@pytest.mark.parametrize(
    ("normal", "field", "reason"),
    [
        ([0, 3, 0], "vessel.reference_normal", "is parallel to the first tangent [0.0, 1.0, 0.0]"),
        ([0, 0, 0], "vessel.reference_normal", "must not be zero"),
        ([1, 0], "vessel.reference_normal", "three numbers"),
        ([1, "x", 0], "vessel.reference_normal[1]", "finite number"),
        ([1, math.nan, 0], "vessel.reference_normal[1]", "finite number"),
    ],
)
def test_bad_reference_normal(normal, field, reason):
    err = error_of(base({"pieces": ["line 10"], "reference_normal": normal}))
    assert err.field == field and reason in err.reason


# ------------------------------------------------------------ 3-D centerlines, projection


def helix_csv(path, scale=1.0, radius=None):
    """(cos t, sin t, 0.1 t) cm for t in [0, 4π]: 4π·sqrt(1.01) cm long."""
    t = np.linspace(0.0, 4 * math.pi, 401)
    xyz = np.column_stack((np.cos(t), np.sin(t), 0.1 * t)) * scale
    cols = [xyz] if radius is None else [xyz, np.full((401, 1), radius * scale)]
    header = "x,y,z" + ("" if radius is None else ",radius")
    rows = "\n".join(",".join(repr(float(v)) for v in r) for r in np.hstack(cols))
    path.write_text(f"{header}\n{rows}\n", encoding="utf-8")
    return xyz / scale


def test_3d_centerline_file_is_tracked_in_3d_by_default(tmp_path):
    xyz = helix_csv(tmp_path / "helix.csv", scale=10.0)  # mm
    s = scenario_from_dict(
        base({"centerline": {"file": "helix.csv", "units": "mm"}}), base_dir=tmp_path
    )
    b = s.vessel.branch("main")
    assert s.vessel.dim == 3 and b.points.shape == (401, 3)
    np.testing.assert_allclose(b.points, xyz, rtol=1e-14, atol=1e-14)
    assert s.vessel_spec["source_file"]["projection"] == "none"
    assert "3-D, tracked in 3-D" in " ".join(describe(s).split())
    assert round_trip(s).vessel == s.vessel


def test_best_fit_plane_compares_its_distance_with_the_lumen(tmp_path):
    helix_csv(tmp_path / "helix.csv", radius=0.05)
    d = base({"centerline": {"file": "helix.csv", "units": "cm"}, "projection": "best_fit_plane"})
    with pytest.warns(
        PlanarApproximationWarning, match="more than its narrowest lumen radius 0.05 cm"
    ):
        s = scenario_from_dict(d, base_dir=tmp_path)
    assert s.vessel.dim == 2
    text = " ".join(describe(s).split())
    assert "projected onto its best-fit plane" in text
    assert "off the best-fit plane; narrowest lumen 0.05 cm" in text
    assert "warning: the projection moves the path farther than the lumen" in text
    # A lumen wider than the out-of-plane distance: no warning.
    helix_csv(tmp_path / "wide.csv", radius=1.9)
    d["vessel"]["centerline"]["file"] = "wide.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scenario_from_dict(d, base_dir=tmp_path)


def test_inline_3d_points_stay_3d_and_projection_is_for_centerlines_only():
    pts = [[0, 0, 0], [0, 0, 5], [3, 0, 9]]
    s = scenario_from_dict(base({"points_cm": pts}))
    assert s.vessel.dim == 3 and s.vessel.branch("main").points.tolist() == pts
    err = error_of(base({"pieces": ["line 10"], "projection": "none"}))
    assert err.field == "vessel.projection" and "only allowed with vessel.centerline" in err.reason
    err = error_of(base({"points_cm": pts, "projection": "flat"}))
    assert err.field == "vessel.projection" and '"none" | "best_fit_plane"' in err.reason


def test_four_wide_points_are_rejected_naming_the_file_and_field(tmp_path):
    err = error_of(base({"points_cm": [[0, 0, 0, 1], [0, 0, 5, 1]]}))
    assert err.field == "vessel.points_cm[0]" and "[x, y] or [x, y, z]" in err.reason
    np.save(tmp_path / "wide.npy", np.zeros((5, 5)))
    err = error_of(base({"centerline": {"file": "wide.npy", "units": "cm"}}), base_dir=tmp_path)
    assert err.field == "vessel.centerline.file" and "wide.npy" in str(err)
    assert "array of shape (5, 5)" in err.reason


# ---------------------------------------------------------------------------- units


def test_a_centerline_file_must_state_its_unit(tmp_path):
    helix_csv(tmp_path / "helix.csv")
    err = error_of(base({"centerline": {"file": "helix.csv"}}), base_dir=tmp_path)
    assert err.field == "vessel.centerline.units"
    assert 'give units = "mm" for imaging data' in err.reason


def test_the_same_file_in_mm_and_in_cm_gives_the_same_vessel(tmp_path):
    helix_csv(tmp_path / "mm.csv", scale=10.0, radius=0.2)
    helix_csv(tmp_path / "cm.csv", scale=1.0, radius=0.2)
    a = scenario_from_dict(
        base({"centerline": {"file": "mm.csv", "units": "mm"}}), base_dir=tmp_path
    )
    b = scenario_from_dict(
        base({"centerline": {"file": "cm.csv", "units": "cm"}}), base_dir=tmp_path
    )
    np.testing.assert_allclose(
        a.vessel.branches[0].points, b.vessel.branches[0].points, rtol=1e-14, atol=1e-15
    )
    np.testing.assert_allclose(a.vessel.branches[0].radius_cm, [0.2] * 401, rtol=1e-14)


def test_a_mm_file_read_as_cm_warns_with_the_numbers(tmp_path):
    # The helix in mm (12.63 cm long, lumen 3 mm) read as cm: 126.3 cm, radius 3 cm.
    helix_csv(tmp_path / "mm.csv", scale=10.0, radius=0.3)
    d = base({"centerline": {"file": "mm.csv", "units": "cm"}})
    length = 10 * 4 * math.pi * math.sqrt(1.01)
    with pytest.warns(ImplausibleSizeWarning) as record:
        scenario_from_dict(d, base_dir=tmp_path)
    text = str(record[0].message)
    assert "vessel.centerline.file" in text and "a lumen radius reaches 3 cm" in text
    assert 'units = "mm"' in text and "the path" not in text  # 126 cm < 2 m
    # A path above 2 m: the same helix drawn in metres-as-cm (x 20).
    helix_csv(tmp_path / "long.csv", scale=20.0)
    d["vessel"]["centerline"]["file"] = "long.csv"
    with pytest.warns(ImplausibleSizeWarning, match=rf"the path is {2 * length:.4g} cm long"):
        scenario_from_dict(d, base_dir=tmp_path)


def test_a_network_in_mm_read_as_cm_warns():
    from network_oracle import AORTA

    d = base({"network": {"files": str(AORTA), "units": "cm"}})
    d["catheter"]["length_cm"] = 2.0
    with pytest.warns(ImplausibleSizeWarning, match=r"line '[01]' has a lumen radius of 7.578 cm"):
        scenario_from_dict(copy.deepcopy(d))


def test_describe_a_3d_network_reports_planarity_without_a_projection_warning():
    from network_oracle import ARCH

    d = base({"network": {"files": str(ARCH), "units": "mm", "inlet": ["(14)", "end"]}})
    d["vessel"]["network"]["outlets"] = ["LCCA", "RCCA", "LVA", "RVA"]
    d["vessel"]["reference_normal"] = [1.0, 0.0, 0.0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 3-D: no PlanarApproximationWarning
        s = scenario_from_dict(d)
    assert s.vessel.dim == 3 and s.vessel.branch_ids == ("LCCA", "RCCA", "LVA", "RVA")
    text = describe(s)
    assert "(mm), in 3-D" in text and "Planarity  up to" in text
    assert "off the plane >" not in text  # the projection warning is for projections
    assert round_trip(s).vessel == s.vessel


@pytest.mark.parametrize(
    ("vessel", "field", "reason"),
    [
        (
            {"points_cm": [[0, 0, 0], [0, 0, 5], [0, 0, 1]]},
            "vessel.points_cm",
            "the centerline: the path turns back on itself at vertex 1 [0.0, 0.0, 5.0] cm",
        ),
        (
            {"points_cm": [[0, 0, 0], [0, 0, 5], [0, 0, 5 + 1e-9], [1, 0, 5]]},
            "vessel.points_cm",
            "the segment from vertex 1 to 2 is 1e-09 cm long",
        ),
        (
            {
                "tree": {
                    "n_br": 2,
                    "lambda1": 0.5,
                    "lambda2": 0.5,
                    "phi1_deg": 180.0,
                    "phi2_deg": 30.0,
                    "root_length_cm": 8.0,
                    "twist_deg": 90.0,
                }
            },
            "vessel.tree",
            "branch '0': the path turns back on itself at vertex 1",
        ),
    ],
)
def test_3d_reversal_and_zero_length_segments_are_rejected(vessel, field, reason):
    err = error_of(base(vessel))
    assert err.field == field and reason in err.reason


def test_2d_scenarios_have_todays_designs_and_pickle():
    import pickle

    s = load_scenario("tree_a")
    assert s.catheter.designs() == tuple((n, "planar") for n in (1, 2, 3, 4))
    assert s.catheter.bending_directions_deg is None and s.catheter.is_planar
    assert s.vessel.dim == 2 and s.vessel.reference_normal is None
    s3 = load_scenario("tree_a_3d")
    again = pickle.loads(pickle.dumps(s3))
    assert again.vessel == s3.vessel and again.catheter == s3.catheter
