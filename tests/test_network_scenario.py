"""Centerline networks as scenario vessels: ``[vessel.network]`` (issue 11, method.md 5, 8).

Expected values come from the vtk package and NumPy directly (the merge rule of
method.md section 8 written out in ``test_network.expected_second_branch``, the
best-fit plane by an SVD here), never from catsim's readers, tree or projection.

The realistic catheter of the aorta runs: length 2 cm, radius 0.1 cm (a 6 F
catheter), E = 1 MPa (a soft elastomer), EI = 7.85e-7 N m^2. The aorta's
narrowest lumen radius is 0.278 cm (read below from the file), so the body
threshold 0.15 cm keeps the catheter's surface inside every lumen
(0.15 + 0.1 < 0.278); the tip threshold is 0.1 cm; M_max = 5e-5 N m per step
(a 2 cm bend radius needs EI / 0.02 m = 3.9e-5 N m).
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from catsim import cli
from catsim.planning.selection import select
from catsim.scenario import (
    PlanarApproximationWarning,
    ScenarioError,
    describe,
    load_scenario,
    scenario_from_dict,
)
from network_oracle import AORTA, ARCH, expected_second_branch, polyline_length, vtk_lines_mm

OUTLETS = ["LCCA", "RCCA", "LVA", "RVA"]

CATHETER = """\
[catheter]
length_cm = 2.0
radius_cm = 0.1
youngs_modulus_pa = 1.0e6
actuator_count_min = 1
actuator_count_max = 2
"""
TRACKING = """\
[tracking]
tip_threshold_cm = 0.1
body_threshold_cm = 0.15
moment_step_max_Nm = 5.0e-5
spacing_cm = 0.5
"""


def scenario_file(tmp_path: Path, network: str, name: str = "net") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f"{CATHETER}\n[vessel.network]\n{network}\n{TRACKING}", encoding="utf-8")
    return path


def aorta_toml(tmp_path: Path) -> Path:
    network = f'files = "{AORTA}"\nunits = "mm"\nprojection = "best_fit_plane"\n'
    return scenario_file(tmp_path, network, "aorta")


def without_repeats(p: np.ndarray) -> np.ndarray:
    keep = np.concatenate(([True], np.any(np.diff(p, axis=0) != 0.0, axis=1)))
    return p[keep]


def plane_of(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroid, normal and an in-plane basis (2 x 3) of the least-squares plane."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c)
    return c, vt[2], vt[:2]


# ----------------------------------------------------------------------------- the aorta


@pytest.fixture(scope="module")
def aorta_expected():
    """The two inlet-to-iliac paths, the merge rule applied by hand, in cm (3-D)."""
    (a, b), (ra, rb) = vtk_lines_mm(AORTA)
    b_merged, rb_merged, fork = expected_second_branch(a, ra, b, rb)
    # Each distinct vertex once: line 0, then the second path beyond the fork.
    vertices = np.vstack([a, b_merged[fork + 1 :]]) / 10.0
    return {
        "points": [a / 10.0, b_merged / 10.0],
        "radii": [ra / 10.0, rb_merged / 10.0],
        "fork": fork,
        "vertices": vertices,
    }


def test_aorta_network_scenario_is_two_branches_sharing_a_trunk(tmp_path, aorta_expected):
    s = load_scenario(aorta_toml(tmp_path))  # no PlanarApproximationWarning (strict)
    v = s.vessel
    assert v.branch_ids == ("0", "1")
    exp = aorta_expected
    c, normal, basis = plane_of(exp["vertices"])
    for branch, pts, rad in zip(v.branches, exp["points"], exp["radii"], strict=True):
        flat = without_repeats(pts @ basis.T)  # any in-plane basis: the same lengths
        assert branch.points.shape == flat.shape
        assert branch.length_cm == pytest.approx(polyline_length(flat), rel=1e-12)
        assert branch.radius_cm.min() == pytest.approx(rad.min(), rel=1e-6)
        assert branch.radius_cm.max() == pytest.approx(rad.max(), rel=1e-6)
    # The trunk: the fork + 1 leading vertices of line 0, less its repeated ones.
    trunk = without_repeats(exp["points"][0][: exp["fork"] + 1]).shape[0]
    b0, b1 = (b.points for b in v.branches)
    assert np.array_equal(b0[:trunk], b1[:trunk])  # bit for bit after the projection
    assert not np.array_equal(b0[trunk], b1[trunk])
    assert [seg.id for seg in v.segments] == ["", "0", "1"]
    assert v.segment("").points.shape[0] == trunk
    # The record: 3-D lengths from vtk's arrays, planarity from the SVD here.
    source = s.vessel_spec["network"]["source"]
    for name, pts in zip(("0", "1"), exp["points"], strict=True):
        assert source["lengths_3d_cm"][name] == pytest.approx(polyline_length(pts), rel=1e-12)
    oop = float(np.max(np.abs((exp["vertices"] - c) @ normal)))
    assert source["out_of_plane_cm"] == pytest.approx(oop, rel=1e-9)
    assert source["units"] == "mm" and source["projection"] == "best_fit_plane"
    # The numbers the report quotes (lengths 7.78 / 7.79 cm in 3-D; 0.189 cm out of
    # the plane, less than the narrowest lumen, 0.278 cm).
    assert oop == pytest.approx(0.1894, abs=1e-4)
    assert min(r.min() for r in exp["radii"]) == pytest.approx(0.2776, abs=1e-4)


def test_aorta_scenario_dict_rebuilds_the_scenario(tmp_path):
    s = load_scenario(aorta_toml(tmp_path))
    d = json.loads(json.dumps(s.to_dict()))  # results.json
    assert "files" not in d["vessel"]["network"]  # inline: the files are not needed
    again = scenario_from_dict(d)
    assert again == s
    assert again.vessel == s.vessel and dict(again.vessel_spec) == dict(s.vessel_spec)


def test_files_are_relative_to_the_scenario_file(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    (data / "aorta.vtp").write_bytes(AORTA.read_bytes())
    sub = tmp_path / "scenarios"
    sub.mkdir()
    network = 'files = ["../data/aorta.vtp"]\nunits = "mm"\nprojection = "best_fit_plane"\n'
    s = load_scenario(scenario_file(sub, network))
    assert s.vessel.branch_ids == ("0", "1")
    assert s.vessel_spec["network"]["source"]["files"] == [str((data / "aorta.vtp").resolve())]


def test_validate_summarises_the_aorta_network(tmp_path):
    text = describe(load_scenario(aorta_toml(tmp_path)))
    assert "centerline network" in text
    rows = {line.split()[0]: line.split() for line in text.splitlines()[1:] if line.strip()}
    assert rows["0"][1:4] == ["7.738", "7.781", "0.337..0.758"]
    assert rows["1"][1:4] == ["7.73", "7.793", "0.278..0.758"]
    assert "Planarity  up to 0.1894 cm off the best-fit plane; narrowest lumen 0.2776 cm" in (text)
    assert "warning" not in text


def cli_run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


def test_select_on_the_aorta_prints_the_table_for_both_branches(tmp_path):
    path = aorta_toml(tmp_path)
    out = tmp_path / "out"
    code, stdout, stderr = cli_run(
        ["select", "--tree", str(path), "--actuators", "1-2", "--workers", "1", "--out", str(out)]
    )
    assert code in (0, 3)  # a design was selected, or none was: both finish
    assert "aorta, 2 branches, actuators 1, 2" in stderr  # the progress header
    rows = [line for line in stdout.splitlines() if re.match(r"\s+[12] \|", line)]
    assert len(rows) == 2
    assert all(row.rstrip().endswith("/ 2") for row in rows)
    branches = (out / "branches.csv").read_text(encoding="utf-8").splitlines()
    assert sorted(row.split(",")[:2] for row in branches[1:]) == [
        ["1", "0"],
        ["1", "1"],
        ["2", "0"],
        ["2", "1"],
    ]


def test_the_trunk_steps_are_shared_and_change_nothing(tmp_path):
    s = load_scenario(aorta_toml(tmp_path))
    shared = select(s, [1], workers=1)
    alone = select(s, [1], workers=1, shared_prefixes=False)
    for branch in ("0", "1"):
        a, b = shared.tracks[1][branch], alone.tracks[1][branch]
        assert a.success == b.success and len(a.steps) == len(b.steps)
        for x, y in zip(a.steps, b.steps, strict=True):
            assert x.moments == y.moments and x.depth == y.depth and x.d_tip == y.d_tip
    assert shared.steps_solved[1] < alone.steps_solved[1]


# ----------------------------------------------------------------------------- Slicer


def test_slicer_network_with_named_outlets(tmp_path):
    network = (
        f'files = "{ARCH}"\nunits = "mm"\ninlet = ["(14)", "end"]\n'
        f'outlets = {json.dumps(OUTLETS)}\nprojection = "best_fit_plane"\n'
    )
    with pytest.warns(PlanarApproximationWarning, match=r"from its best-fit plane.*'RVA'"):
        s = load_scenario(scenario_file(tmp_path, network))
    v = s.vessel
    assert v.branch_ids == tuple(OUTLETS)
    # The arch is shared by all four: one root segment; LCCA, RCCA and RVA part later.
    assert v.segments[0].id == ""
    assert {seg.id for seg in v.segments} >= set(OUTLETS)
    root = v.segments[0].points.shape[0]
    for b in v.branches[1:]:
        assert np.array_equal(b.points[:root], v.branches[0].points[:root])
    # RCCA and RVA run together beyond LCCA's fork (the brachiocephalic trunk).
    rcca, rva = v.branch("RCCA").points, v.branch("RVA").points
    common = int(np.argmin(np.all(rcca[: len(rva)] == rva[: len(rcca)], axis=1)))
    assert common > root
    text = describe(s)
    assert "warning: 'RVA' up to 3.908 cm off the plane > narrowest lumen" in text


# ----------------------------------------------------------------------------- errors


def test_missing_units_is_an_error_that_suggests_mm(tmp_path):
    path = scenario_file(tmp_path, f'files = "{AORTA}"\nprojection = "best_fit_plane"\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == "vessel.network.units"
    assert 'units = "mm"' in str(info.value) and "net.toml" in str(info.value)


def test_a_network_without_projection_is_3d_and_shares_its_trunk(tmp_path, aorta_expected):
    path = scenario_file(tmp_path, f'files = "{AORTA}"\nunits = "mm"\n')
    s = load_scenario(path)  # 3-D: no planar warning
    v = s.vessel
    assert v.dim == 3 and v.branch_ids == ("0", "1")
    exp = aorta_expected
    for branch, pts in zip(v.branches, exp["points"], strict=True):
        np.testing.assert_allclose(branch.points, without_repeats(pts), rtol=0, atol=1e-12)
        assert branch.length_cm == pytest.approx(polyline_length(pts), rel=1e-12)
    trunk = without_repeats(exp["points"][0][: exp["fork"] + 1]).shape[0]
    b0, b1 = (b.points for b in v.branches)
    assert np.array_equal(b0[:trunk], b1[:trunk]) and not np.array_equal(b0[trunk], b1[trunk])
    assert s.vessel_spec["network"]["source"]["projection"] == "none"
    # The record reloads to the same 3-D vessel.
    again = scenario_from_dict(json.loads(json.dumps(s.to_dict())))
    assert again.vessel == v


def test_vessel_projection_applies_to_a_network_and_must_agree(tmp_path):
    path = tmp_path / "net.toml"
    body = f'{CATHETER}\n[vessel]\nprojection = "best_fit_plane"\n[vessel.network]\n'
    path.write_text(f'{body}files = "{AORTA}"\nunits = "mm"\n{TRACKING}', encoding="utf-8")
    assert load_scenario(path).vessel.dim == 2
    path.write_text(
        f'{body}files = "{AORTA}"\nunits = "mm"\nprojection = "none"\n{TRACKING}',
        encoding="utf-8",
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == "vessel.network.projection"
    assert "differs from vessel.projection = 'best_fit_plane'" in str(info.value)


@pytest.mark.parametrize(
    ("network", "field", "match"),
    [
        ('units = "mm"\nprojection = "best_fit_plane"', "vessel.network", "exactly one of"),
        ('files = "nope.vtp"\nunits = "mm"\nprojection = "best_fit_plane"', "files", "no such"),
        ("files = []\nunits = 'mm'\nprojection = 'best_fit_plane'", "files", "non-empty"),
        (f'files = "{AORTA}"\nunits = "inch"\nprojection = "best_fit_plane"', "units", "one of"),
        (
            f'files = "{AORTA}"\nunits = "mm"\nprojection = "flat"',
            "projection",
            '"none" | "best_fit_plane"',
        ),
        (
            f'files = "{AORTA}"\nunits = "mm"\nprojection = "best_fit_plane"\ninlet = "first"',
            "inlet",
            '"auto"',
        ),
        (
            f'files = "{AORTA}"\nunits = "mm"\nprojection = "best_fit_plane"\noutlets = ["2"]',
            "outlets",
            "no line named '2'",
        ),
        (
            f'files = "{AORTA}"\nunits = "mm"\nprojection = "best_fit_plane"\n'
            'radius_array = "Radius"',
            "files",
            "no point array 'Radius'",
        ),
        (
            f'files = "{AORTA}"\nunits = "mm"\nprojection = "best_fit_plane"\n'
            "merge_tolerance_cm = -1",
            "merge_tolerance_cm",
            ">= 0",
        ),
        (
            f'files = "{AORTA}"\nunits = "mm"\nprojection = "best_fit_plane"\nsource = {{}}',
            "source",
            "only allowed with vessel.network.branches",
        ),
        ("branches = [{id = 'a', points_cm = [[0, 0]]}]", "branches[0].points_cm", "two"),
        (
            "branches = [{id = 'a', points_cm = [[0, 0], [0, 9]]}, "
            "{id = 'b', points_cm = [[1, 0], [1, 9]]}]",
            "branches",
            "not at the inlet",
        ),
        (
            "branches = [{id = 'a', points_cm = [[0, 0], [0, 9]]}]\nunits = 'mm'",
            "units",
            "only allowed with vessel.network.files",
        ),
    ],
)
def test_bad_network_tables_name_the_field(tmp_path, network, field, match):
    path = scenario_file(tmp_path, network)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    want = field if field.startswith("vessel") else f"vessel.network.{field}"
    assert info.value.field == want
    assert match in str(info.value)
    assert str(info.value).startswith(str(path))


# ----------------------------------------------------------------------------- impassable


def y_csv(path: Path) -> None:
    """A planar Y (z = 0, cm): trunk (0,0)-(0,5), then 'left' to (-4, 9), 'right' to (4, 9).

    The right branch narrows to 0.08 and 0.05 cm at its 2nd and 3rd vertices past
    the fork; every other radius is 0.3 cm.
    """
    trunk = [(0.0, float(y)) for y in range(6)]
    rows = ["line_id,X,Y,Z,MaximumInscribedSphereRadius"]
    for name, sign, narrow in (("left", -1.0, {}), ("right", 1.0, {2: 0.08, 3: 0.05})):
        pts = trunk + [(sign * k, 5.0 + k) for k in range(1, 5)]
        for i, (x, y) in enumerate(pts):
            r = narrow.get(i - 5, 0.3) if i > 5 else 0.3
            rows.append(f"{name},{x!r},{y!r},0.0,{r!r}")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


def test_validate_reports_where_a_branch_is_impassable(tmp_path):
    y_csv(tmp_path / "y.csv")
    network = 'files = "y.csv"\nunits = "cm"\nprojection = "best_fit_plane"\n'
    s = load_scenario(scenario_file(tmp_path, network))
    assert s.vessel.branch_ids == ("left", "right")
    text = describe(s)
    # By hand: the fork is at s = 5; the narrow vertices are the 2nd and 3rd
    # diagonal steps of length sqrt(2): s = 5 + 2 sqrt(2) = 7.828 and 5 + 3 sqrt(2) = 9.243.
    assert (
        "warning: branch 'right' is impassable for r = 0.1 cm: lumen radius <= 0.1 cm "
        "from s = 7.828 to 9.243 cm\n             (0.05 cm at s = 9.243 cm)"
    ) in text
    assert "'left' is impassable" not in text
    assert "Planarity  up to 0 cm" in text
    code, stdout, _ = cli_run(["validate", str(tmp_path / "net.toml")])
    assert code == 0 and "branch 'right' is impassable" in stdout


def test_a_network_far_from_its_plane_warns_against_the_lumen_radius(tmp_path):
    # The Y above with the right branch lifted out of the plane by 0.5 cm at its end.
    y_csv(tmp_path / "y.csv")
    text = (tmp_path / "y.csv").read_text(encoding="utf-8").replace("4.0,9.0,0.0", "4.0,9.0,1.5")
    (tmp_path / "y.csv").write_text(text, encoding="utf-8")
    network = 'files = "y.csv"\nunits = "cm"\nprojection = "best_fit_plane"\n'
    with pytest.warns(PlanarApproximationWarning, match=r"'right' [0-9.]+ cm > its smallest"):
        load_scenario(scenario_file(tmp_path, network))


# ----------------------------------------------------------------------------- examples

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    ("example", "branches"),
    [("aorta_network.toml", ("0", "1")), ("aortic_arch_network.toml", tuple(OUTLETS))],
)
def test_the_network_examples_load(tmp_path, example, branches):
    # The examples name the data relative to the repository (../../shared/data);
    # the test points them at the copy it found.
    text = (EXAMPLES / example).read_text(encoding="utf-8")
    assert '"../../shared/data/' in text
    data = AORTA.parents[1]
    (tmp_path / example).write_text(
        text.replace('"../../shared/data/', f'"{data.as_posix()}/'), encoding="utf-8"
    )
    with contextlib.ExitStack() as stack:
        if example.startswith("aortic_arch"):
            stack.enter_context(pytest.warns(PlanarApproximationWarning))
        s = load_scenario(tmp_path / example)
    assert s.vessel.branch_ids == branches
