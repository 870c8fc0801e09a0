"""Scenario files: built-in scenarios, schema, defaults, validation messages, summary."""

from __future__ import annotations

import json
import math
import pickle
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from catsim.scenario import (
    CatheterSpec,
    OptimizerSpec,
    Scenario,
    ScenarioError,
    TrackingSettings,
    builtin_scenarios,
    describe,
    load_scenario,
    scenario_from_dict,
)
from catsim.vessels.files import PlanarApproximationWarning
from catsim.vessels.tree import Vessel

DATA = Path(__file__).parent / "data"
BAD = sorted((DATA / "bad_scenarios").glob("*.toml"))

# method.md section 6, copied by hand: l, r, E, M_max, d_tip, d_body, points/spacing, S, γ.
PAPER_TABLE = {
    "scenario_1": (10.0, 0.5, 1e8, 1.0, 0.5, 2.0, ("n_points", 18), 100, 1.0),
    "scenario_2": (1.5, 0.4, 1e8, 10.0, 0.2, 0.5, ("n_points", 26), 100, 1.0),
    "tree_a": (2.0, 0.4, 1e8, 5.0, 0.1, 0.2, ("spacing_cm", 0.2), 100, 1.0),
    "tree_b": (2.0, 0.4, 1e8, 5.0, 0.1, 0.2, ("spacing_cm", 0.2), 100, 1.0),
}


def test_builtin_scenarios_are_the_four_paper_cases():
    found = builtin_scenarios()
    assert set(PAPER_TABLE) <= set(found)
    for name, path in found.items():
        assert path.suffix == ".toml" and path.stem == name and path.is_file()


@pytest.mark.parametrize("name", sorted(PAPER_TABLE))
def test_builtin_values_match_method_table(name):
    s = load_scenario(name)
    length, radius, modulus, m_max, d_tip, d_body, (key, value), samples, gamma = PAPER_TABLE[name]
    assert s.name == name and s.source == builtin_scenarios()[name]
    assert (s.catheter.length_cm, s.catheter.radius_cm, s.catheter.youngs_modulus_pa) == (
        length,
        radius,
        modulus,
    )
    assert s.catheter.actuator_counts == (1, 2, 3, 4)
    assert s.tracking.moment_step_max_Nm == m_max
    assert s.tracking.moment_limit_Nm is None  # off in the paper
    assert (s.tracking.tip_threshold_cm, s.tracking.body_threshold_cm) == (d_tip, d_body)
    assert getattr(s.tracking, key) == value
    other = "n_points" if key == "spacing_cm" else "spacing_cm"
    assert getattr(s.tracking, other) is None
    assert (s.tracking.body_samples, s.tracking.gamma) == (samples, gamma)
    assert (s.tracking.sample_scheme, s.tracking.body_metric, s.tracking.base_motion) == (
        "grid",
        "max",
        "rail",
    )
    assert s.optimizer.name == "slsqp" and dict(s.optimizer.options) == {}
    assert s.seed == 0


@pytest.mark.parametrize("name", ["tree_a", "tree_b"])
def test_tree_files_state_catsim_choices(name):
    text = builtin_scenarios()[name].read_text(encoding="utf-8")
    # L0 = 4 cm and spacing 0.2 cm are not in the paper: the file must say so.
    assert re.search(r"paper does not give the root length", text)
    assert re.search(r"paper does not give the nominal point spacing", text)
    tree = load_scenario(name).vessel_spec["tree"]
    assert tree["root_length_cm"] == 4.0 and tree["root_heading_deg"] == 90.0


def test_ei_check_value_from_method():
    # method.md section 0: r = 0.4 cm, E = 1e8 Pa gives EI = 0.020106 N·m².
    cat = load_scenario("tree_a").catheter
    assert cat.bending_stiffness_nm2 == pytest.approx(1e8 * math.pi * 0.004**4 / 4, rel=1e-12)
    assert cat.bending_stiffness_nm2 == pytest.approx(0.020106, abs=1e-6)


def test_file_path_works_like_a_builtin_name(tmp_path, monkeypatch):
    copy = tmp_path / "my_tree.toml"
    shutil.copy(builtin_scenarios()["tree_a"], copy)
    by_path = load_scenario(copy)
    by_str = load_scenario(str(copy))
    by_name = load_scenario("tree_a")
    assert by_path.name == "my_tree" and by_path.source == copy
    assert by_path.vessel.branch_ids == by_name.vessel.branch_ids
    for a, b in zip(by_path.vessel.branches, by_name.vessel.branches, strict=True):
        assert a.points.tobytes() == b.points.tobytes()
    assert by_str.catheter == by_name.catheter and by_str.tracking == by_name.tracking
    monkeypatch.chdir(tmp_path)  # a bare file name in the cwd works too
    assert load_scenario("my_tree.toml").name == "my_tree"


def test_minimal_file_gets_the_defaults():
    s = load_scenario(DATA / "scenarios" / "minimal.toml")
    assert s.catheter.actuator_counts == (1, 2, 3, 4)
    assert dict(s.catheter.section_lengths_cm) == {}
    assert s.catheter.sections_for(4) == (2.5, 2.5, 2.5, 2.5)
    t = s.tracking
    assert (t.body_samples, t.gamma, t.sample_scheme, t.body_metric, t.base_motion) == (
        100,
        1.0,
        "grid",
        "max",
        "rail",
    )
    assert t.moment_limit_Nm is None
    assert s.optimizer == OptimizerSpec("slsqp", {})
    assert (s.seed, s.description) == (0, "")
    assert s.vessel.name == "minimal" and s.vessel.branch_ids == ("main",)


def test_centerline_file_scenario_relative_path_and_units():
    s = load_scenario(DATA / "scenarios" / "quarter_circle_mm.toml")
    # Quarter circle of radius 50 mm = 5 cm, vessel radius 2 mm = 0.2 cm.
    main = s.vessel.branch("main")
    # Resampled points lie on the file's 1-degree chords: within R(1 - cos 0.5°) of the circle.
    sagitta = 5.0 * (1.0 - math.cos(math.radians(0.5)))
    radii = np.linalg.norm(main.points, axis=1)
    assert np.all(radii <= 5.0 + 1e-12) and np.all(radii >= 5.0 - sagitta - 1e-12)
    np.testing.assert_allclose(main.points[0], [5.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(main.points[-1], [0.0, 5.0], atol=1e-12)
    assert main.length_cm == pytest.approx(5.0 * math.pi / 2, rel=1e-4)
    np.testing.assert_allclose(main.radius_cm, 0.2)
    steps = np.linalg.norm(np.diff(main.points, axis=0), axis=1)
    assert steps.max() <= 0.1 and steps.max() - steps.min() < 1e-3  # resampled uniformly
    c, t, o = s.catheter, s.tracking, s.optimizer
    assert c.actuator_counts == (2, 4)
    assert c.sections_for(2) == (0.5, 1.5) and c.sections_for(4) == (0.5,) * 4
    assert (t.spacing_cm, t.n_points, t.moment_limit_Nm) == (0.5, None, 20.0)
    assert (t.sample_scheme, t.body_metric, t.base_motion, t.body_samples, t.gamma) == (
        "mc",
        "mean",
        "straight",
        50,
        0.5,
    )
    assert o.name == "cobyla" and dict(o.options) == {"maxeval": 200, "rhobeg": 0.5}
    assert s.seed == 7


HELIX_SCENARIO = """
[catheter]
length_cm = 2.0
radius_cm = 0.4
youngs_modulus_pa = 1.0e8

[vessel]
projection = "best_fit_plane"
[vessel.centerline]
file = "{file}"
units = "cm"

[tracking]
tip_threshold_cm = 0.1
body_threshold_cm = {body}
moment_step_max_Nm = 5.0
spacing_cm = 0.2
"""


@pytest.mark.parametrize("body, warns", [(0.2, True), (1.0, False)])
def test_3d_centerline_warns_above_body_threshold(tmp_path, body, warns):
    t = np.linspace(0.0, 4 * math.pi, 400)
    sub = tmp_path / "vessels"
    sub.mkdir()
    np.save(sub / "helix.npy", np.column_stack((np.cos(t), np.sin(t), 0.1 * t)))
    path = tmp_path / "helix.toml"
    path.write_text(HELIX_SCENARIO.format(file="vessels/helix.npy", body=body))
    if warns:
        with pytest.warns(
            PlanarApproximationWarning,
            match=r"helix\.toml: vessel\.centerline\.file.*best-fit plane",
        ) as record:
            s = load_scenario(path)
        assert record[0].filename == __file__  # points at the caller, not at catsim
    else:
        s = load_scenario(path)  # warnings are errors in this suite
    assert s.vessel_spec["source_file"]["is_3d"] is True
    assert s.vessel_spec["source_file"]["projection"] == "best_fit_plane"
    assert s.vessel_spec["source_file"]["out_of_plane_cm"] > 0.2
    assert s.vessel.dim == 2


def test_inline_points_vessel(tmp_path):
    path = tmp_path / "inline.toml"
    path.write_text(
        HELIX_SCENARIO.replace(
            '[vessel]\nprojection = "best_fit_plane"\n'
            '[vessel.centerline]\nfile = "{file}"\nunits = "cm"',
            "[vessel]\nname = 'L'\npoints_cm = [[0, 0], [0, 1], "
            "[0, 1], [1, 1]]\nradius_cm = [0.3, 0.3, 0.3, 0.2]",
        ).format(body=0.2)
    )
    s = load_scenario(path)
    np.testing.assert_array_equal(s.vessel.branch("main").points, [[0, 0], [0, 1], [1, 1]])
    np.testing.assert_array_equal(s.vessel.branch("main").radius_cm, [0.3, 0.3, 0.2])
    assert s.vessel.name == "L"


@pytest.mark.parametrize("name", [*sorted(PAPER_TABLE), "quarter_circle_mm"])
def test_to_dict_is_json_and_round_trips(name):
    s = load_scenario(name if name in PAPER_TABLE else DATA / "scenarios" / f"{name}.toml")
    d = s.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert "numpy" not in text
    again = scenario_from_dict(json.loads(text))
    assert again == s
    assert again.name == s.name and again.source == s.source


def test_to_dict_of_hand_built_scenario():
    vessel = Vessel.from_centerline("v", [[0.0, 0.0], [0.0, 3.0]])
    s = Scenario(
        "hand",
        None,
        "",
        CatheterSpec(1.0, 0.1, 1e8, (1, 3)),
        vessel,
        TrackingSettings(0.1, 0.2, 1.0, n_points=3),
        OptimizerSpec(),
        5,
    )
    d = s.to_dict()
    assert d["catheter"]["actuator_counts"] == [1, 3]
    assert d["vessel"] == {"name": "v", "points_cm": [[0.0, 0.0], [0.0, 3.0]]}
    assert "moment_limit_Nm" not in d["tracking"] and "spacing_cm" not in d["tracking"]
    assert "moment_limit_nm" not in d["tracking"]
    assert d["tracking"]["moment_step_max_Nm"] == 1.0 and "moment_step_max_nm" not in d["tracking"]
    assert scenario_from_dict(d).vessel == vessel


def test_describe_summarises_on_one_screen():
    text = describe(load_scenario("tree_b"))
    lines = text.splitlines()
    assert len(lines) <= 24 and max(map(len, lines)) <= 100
    for needle in (
        "tree_b",
        "256 branches",
        "EI = 0.020106 N·m²",
        "l = 2 cm",
        "r = 0.4 cm",
        "n_br = 9",
        "d_tip <= 0.1 cm",
        "d_body (max) <= 0.2 cm",
        "M_max = 5 N·m",
        "spacing 0.2 cm",
        "S = 100",
        "slsqp",
        "Seed       0",
    ):
        assert needle in text, needle
    one = describe(load_scenario("scenario_1"))
    assert "1 branch, length 36" in one and "n_points = 18 -> 18 nominal points" in one
    assert "line 3.373" in one


def test_sections_for():
    spec = CatheterSpec(10.0, 0.5, 1e8, (1, 2, 3), {2: (4.0, 6.0)})
    assert spec.sections_for(1) == (10.0,)
    assert spec.sections_for(2) == (4.0, 6.0)
    assert spec.sections_for(3) == pytest.approx((10 / 3,) * 3)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="positive integer"):
            spec.sections_for(bad)


def test_tracking_settings_checks_its_own_fields():
    with pytest.raises(ValueError, match="exactly one of spacing_cm and n_points"):
        TrackingSettings(0.1, 0.2, 1.0)
    with pytest.raises(ValueError, match="sample_scheme"):
        TrackingSettings(0.1, 0.2, 1.0, spacing_cm=0.2, sample_scheme="random")
    np.testing.assert_allclose(
        TrackingSettings(0.1, 0.2, 1.0, spacing_cm=0.4).nominal_arc_lengths(1.0), [0.4, 0.8, 1.0]
    )


def expectations(path: Path) -> tuple[str, str | None]:
    text = path.read_text(encoding="utf-8")
    field = re.search(r"^# expect-field: (.+)$", text, re.M)
    message = re.search(r"^# expect-message: (.+)$", text, re.M)
    assert field, f"{path.name} has no '# expect-field:' line"
    return field.group(1).strip(), message.group(1).strip() if message else None


def test_there_are_enough_bad_scenarios():
    assert len(BAD) >= 20


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_scenario_names_file_and_field(path):
    field, message = expectations(path)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    text = str(err)
    assert path.name in text
    assert err.field == field
    assert f": {field}" in text
    if message is not None:
        assert message in text
    assert err.file == path


def test_error_format_from_the_contract(tmp_path):
    path = tmp_path / "tree_a.toml"
    text = builtin_scenarios()["tree_a"].read_text(encoding="utf-8")
    path.write_text(text.replace("radius_cm = 0.4", "radius_cm = -0.4"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).endswith(
        "tree_a.toml: catheter.radius_cm = -0.4: must be a positive number (cm)"
    )
    assert info.value.value == -0.4 and isinstance(info.value, ValueError)


def test_unknown_name_lists_builtins():
    with pytest.raises(
        ScenarioError, match=r"tree_a, tree_a_3d, tree_b, tree_b_3d.*did you mean 'tree_a'"
    ) as info:
        load_scenario("tre_a")
    assert info.value.field is None


@pytest.mark.parametrize(
    "name, content, match",
    [
        ("syntax.toml", "[catheter\nlength_cm = 1\n", "not valid TOML"),
        ("dup.toml", "a = 1\na = 2\n", "not valid TOML"),
        ("latin1.toml", None, "not a UTF-8"),
        ("vessel.csv", "x,y\n0,0\n", "must be a .toml file"),
    ],
)
def test_whole_file_problems(tmp_path, name, content, match):
    path = tmp_path / name
    if content is None:
        path.write_bytes(b'description = "caf\xe9"\n')
    else:
        path.write_text(content)
    with pytest.raises(ScenarioError, match=match) as info:
        load_scenario(path)
    assert name in str(info.value) and info.value.field is None


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"nothing\.toml: scenario file not found"):
        load_scenario(tmp_path / "nothing.toml")


def test_from_dict_errors_name_the_field():
    d = load_scenario("scenario_1").to_dict()
    d["tracking"]["gamma"] = float("nan")
    with pytest.raises(ScenarioError, match=r"<dict>: tracking\.gamma = nan") as info:
        scenario_from_dict(d)
    assert info.value.file is None and info.value.field == "tracking.gamma"


def test_modules_do_not_need_the_compiled_core():
    code = (
        "import sys, catsim.scenario, catsim.vessels.tree, catsim.vessels.pieces;"
        "import catsim.vessels.files;"
        "catsim.scenario.load_scenario('tree_b');"
        "assert 'catsim._core' not in sys.modules, 'core imported'"
    )
    python_dir = Path(__file__).resolve().parents[1] / "python"
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(python_dir), "PATH": ""},
        timeout=60,
    )
    assert result.returncode == 0, result.stderr


def test_errors_survive_pickling():
    # Worker processes hand errors back pickled: file, field and value must survive.
    with pytest.raises(ScenarioError) as info:
        load_scenario(DATA / "bad_scenarios" / "negative_radius.toml")
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value)
    assert (again.file, again.field, again.value) == (info.value.file, "catheter.radius_cm", -0.4)


OLD_KEYS_TRACKING = (
    "[tracking]\ntip_threshold_cm = 0.1\nbody_threshold_cm = 0.2\n"
    "moment_step_max_nm = 5.0\nmoment_limit_nm = 7.5\nspacing_cm = 0.2\n"
)
NEW_KEYS_TRACKING = OLD_KEYS_TRACKING.replace("_nm =", "_Nm =")
PIECES_HEAD = (
    "[catheter]\nlength_cm = 2.0\nradius_cm = 0.4\nyoungs_modulus_pa = 1.0e8\n"
    '[vessel]\npieces = ["line 5"]\n'
)


def test_old_moment_keys_load_with_a_warning_naming_the_new_key(tmp_path):
    old, new = tmp_path / "old.toml", tmp_path / "new.toml"
    old.write_text(PIECES_HEAD + OLD_KEYS_TRACKING)
    new.write_text(PIECES_HEAD + NEW_KEYS_TRACKING)
    with pytest.warns(FutureWarning) as record:
        s_old = load_scenario(old)
    messages = sorted(str(w.message) for w in record)
    assert messages == [
        f"{old}: tracking.moment_limit_nm is deprecated ('nm' reads as nanometres): "
        "write tracking.moment_limit_Nm (N·m)",
        f"{old}: tracking.moment_step_max_nm is deprecated ('nm' reads as nanometres): "
        "write tracking.moment_step_max_Nm (N·m)",
    ]
    assert record[0].filename == __file__  # points at the caller, not at catsim
    s_new = load_scenario(new)  # no warning: warnings are errors in this suite
    assert s_old.tracking == s_new.tracking
    assert (s_new.tracking.moment_step_max_Nm, s_new.tracking.moment_limit_Nm) == (5.0, 7.5)
    d = s_old.to_dict()["tracking"]
    assert (d["moment_step_max_Nm"], d["moment_limit_Nm"]) == (5.0, 7.5)
    assert "moment_step_max_nm" not in d and "moment_limit_nm" not in d


def test_old_moment_keys_from_a_dict_load_silently():
    # An old results.json records the scenario with the old keys.
    d = load_scenario("tree_a").to_dict()
    d["tracking"]["moment_step_max_nm"] = d["tracking"].pop("moment_step_max_Nm")
    d["tracking"]["moment_limit_nm"] = 3.0
    again = scenario_from_dict(d)  # warnings are errors in this suite
    assert again.tracking.moment_step_max_Nm == 5.0 and again.tracking.moment_limit_Nm == 3.0


def test_old_moment_key_errors_name_the_key_as_written(tmp_path):
    d = load_scenario("tree_a").to_dict()
    d["tracking"]["moment_step_max_nm"] = d["tracking"].pop("moment_step_max_Nm") * -1
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    assert str(info.value) == (
        "<dict>: tracking.moment_step_max_nm = -5.0: must be a positive number (N·m)"
    )
    d["tracking"]["moment_step_max_Nm"] = 5.0
    with pytest.raises(ScenarioError) as both:
        scenario_from_dict(d)
    assert str(both.value) == (
        "<dict>: tracking.moment_step_max_nm = -5.0: give only "
        "tracking.moment_step_max_Nm; moment_step_max_nm is its old name"
    )
    del d["tracking"]["moment_step_max_nm"], d["tracking"]["moment_step_max_Nm"]
    with pytest.raises(ScenarioError) as missing:
        scenario_from_dict(d)
    assert str(missing.value) == (
        "<dict>: tracking.moment_step_max_Nm: missing required key "
        "(M_max in N·m, bound on each step's moment change)"
    )
    d["tracking"]["moment_step_max_NM"] = 5.0
    with pytest.raises(ScenarioError, match="did you mean 'moment_step_max_Nm'"):
        scenario_from_dict(d)


def test_choices_are_str_enums():
    from catsim.scenario import BaseMotion, BodyMetric, SampleScheme

    t = TrackingSettings(0.1, 0.2, 1.0, spacing_cm=0.2, sample_scheme="mc", base_motion="straight")
    assert t.sample_scheme is SampleScheme.MC and t.base_motion is BaseMotion.STRAIGHT
    assert t.body_metric is BodyMetric.MAX
    assert t.base_motion == "straight" and "straight" == t.base_motion
    assert f"{t.base_motion}|{t.sample_scheme:>4}" == "straight|  mc"
    assert str(t.body_metric) == "max" and json.dumps(t.base_motion) == '"straight"'
    d = t.to_dict()
    assert type(d["base_motion"]) is str and d["base_motion"] == "straight"
    assert pickle.loads(pickle.dumps(t)) == t
    assert TrackingSettings(
        0.1, 0.2, 1.0, spacing_cm=0.2, sample_scheme=SampleScheme.MC
    ) == t.__class__(0.1, 0.2, 1.0, spacing_cm=0.2, sample_scheme="mc")
    with pytest.raises(ValueError, match=r"base_motion must be one of \('rail', 'straight'\)"):
        TrackingSettings(0.1, 0.2, 1.0, spacing_cm=0.2, base_motion="curvy")


def test_schema_and_records_list_the_same_keys():
    from catsim.scenario import fields

    assert [f.key for f in fields.TRACKING] == list(TrackingSettings.file_keys())
    assert set(TrackingSettings(0.1, 0.2, 1.0, n_points=3).to_dict()) <= {
        f.key for f in fields.TRACKING
    }
    assert {f.key for f in fields.CATHETER} >= set(
        CatheterSpec(1.0, 0.1, 1e8, (1, 3), {3: (0.2, 0.3, 0.5)}).to_dict()
    )


def test_scenario_errors_are_catsim_errors():
    from catsim.errors import CatsimError

    err = ScenarioError(None, "tracking.gamma", "must be a number >= 0", -1.0)
    assert isinstance(err, CatsimError)
    assert str(err) == "<scenario>: tracking.gamma = -1.0: must be a number >= 0"
    assert (err.file, err.field, err.value, err.reason) == (
        None,
        "tracking.gamma",
        -1.0,
        "must be a number >= 0",
    )
    whole = ScenarioError("a.toml", None, "not valid TOML")
    assert str(whole) == "a.toml: not valid TOML" and whole.value is None
    again = pickle.loads(pickle.dumps(whole))
    assert str(again) == str(whole) and again.file == Path("a.toml")


def test_huge_tree_depth_is_refused_at_once():
    d = load_scenario("tree_a").to_dict()
    d["vessel"]["tree"]["n_br"] = 10**20  # 2^(n_br - 1) is not spelled out
    with pytest.raises(ScenarioError, match=r"would create 2\^99999999999999999999 branches"):
        scenario_from_dict(d)
    d["vessel"]["tree"]["n_br"] = 18
    with pytest.raises(ScenarioError, match=r"would create 2\^17 = 131072 branches, more"):
        scenario_from_dict(d)


def test_missing_value_survives_pickling():
    with pytest.raises(ScenarioError) as info:
        load_scenario(DATA / "bad_scenarios" / "missing_radius.toml")
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value) and again.value is None
