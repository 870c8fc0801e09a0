"""A scenario from flags, without TOML (issue 11 item 6): ``--centerline FILE --units ...``.

The expectation for each flag run is the same run from a scenario file that the test
writes by hand: the two must give identical plans.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from catsim import cli

CATHETER_FLAGS = [
    "--catheter-length", "2", "--catheter-radius", "0.1", "--youngs-modulus", "1e6",
    "--tip-threshold", "0.1", "--body-threshold", "0.2", "--moment-step-max", "2e-5",
    "--spacing", "0.5",
]  # fmt: skip

TOML = """\
[catheter]
length_cm = 2.0
radius_cm = 0.1
youngs_modulus_pa = 1.0e6
actuator_count_min = 1
actuator_count_max = 2
[vessel]
name = "{name}"
[vessel.centerline]
file = "{file}"
units = "{units}"
[tracking]
tip_threshold_cm = 0.1
body_threshold_cm = 0.2
moment_step_max_Nm = 2.0e-5
spacing_cm = 0.5
gamma = 0.5
"""


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


def plans(folder: Path) -> dict[str, list[dict]]:
    """Per design and branch, the plan steps without the timings."""
    data = json.loads((folder / "results.json").read_text())
    out = {}
    for n, tracks in data["tracks"].items():
        for branch, track in tracks.items():
            out[f"{n}/{branch}"] = [
                {k: v for k, v in step.items() if k != "time_s"} for step in track["steps"]
            ]
    return out


@pytest.fixture(scope="module")
def curve(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A gentle S-curve, 6 cm long, saved in cm and (x 10) in mm."""
    d = tmp_path_factory.mktemp("flags")
    s = np.linspace(0.0, 6.0, 61)
    pts = np.column_stack([2.0 * np.sin(s / 3.0), s])
    np.save(d / "curve_cm.npy", pts)
    np.save(d / "curve_mm.npy", 10.0 * pts)
    return {"dir": d, "cm": d / "curve_cm.npy", "mm": d / "curve_mm.npy"}


def test_flags_give_the_plans_of_the_same_scenario_file(curve: dict[str, Path]) -> None:
    d = curve["dir"]
    toml = d / "by_hand.toml"
    toml.write_text(TOML.format(name="curve_cm", file=curve["cm"], units="cm"))
    code, _, err = run(["select", "--tree", str(toml), "--out", str(d / "from_file"), "--quiet"])
    assert code == 0, err
    code, _, err = run(
        ["select", "--centerline", str(curve["cm"]), "--units", "cm", *CATHETER_FLAGS,
         "--set", "tracking.gamma=0.5", "--set", "catheter.actuator_count_max=2",
         "--out", str(d / "from_flags"), "--quiet"]
    )  # fmt: skip
    assert code == 0, err
    from_file, from_flags = plans(d / "from_file"), plans(d / "from_flags")
    assert set(from_file) == {"1/main", "2/main"}
    assert from_flags == from_file


def test_set_changes_a_scenario_file_as_editing_it_would(curve: dict[str, Path]) -> None:
    d = curve["dir"]
    toml = d / "by_hand.toml"
    toml.write_text(TOML.format(name="curve_cm", file=curve["cm"], units="cm"))
    edited = d / "edited.toml"
    edited.write_text(
        TOML.format(name="curve_cm", file=curve["cm"], units="cm").replace(
            "gamma = 0.5", "gamma = 2.0"
        )
    )
    code, _, err = run(["select", "--tree", str(edited), "--out", str(d / "edited"), "--quiet"])
    assert code == 0, err
    code, _, err = run(
        ["select", "--tree", str(toml), "--set", "tracking.gamma=2.0",
         "--out", str(d / "set"), "--quiet"]
    )  # fmt: skip
    assert code == 0, err
    assert plans(d / "set") == plans(d / "edited")
    code, _, err = run(["select", "--tree", str(toml), "--out", str(d / "plain"), "--quiet"])
    assert code == 0, err
    assert plans(d / "plain") != plans(d / "set")  # gamma matters: the setting took effect


def test_the_same_curve_in_mm_and_cm_gives_the_same_plan(curve: dict[str, Path]) -> None:
    d = curve["dir"]
    for units in ("cm", "mm"):
        code, _, err = run(
            ["select", "--centerline", str(curve[units]), "--units", units, *CATHETER_FLAGS,
             "--set", "catheter.actuator_count_max=2", "--out", str(d / f"in_{units}"),
             "--quiet"]
        )  # fmt: skip
        assert code == 0, err
    in_cm, in_mm = plans(d / "in_cm"), plans(d / "in_mm")
    assert set(in_cm) == set(in_mm)
    for key, steps in in_cm.items():
        assert len(in_mm[key]) == len(steps) > 0
        for a, b in zip(steps, in_mm[key], strict=True):
            # the mm file is the cm file x 10, read back x 0.1: equal up to that rounding
            np.testing.assert_allclose(a["moments"], b["moments"], rtol=1e-6, atol=1e-12)
            np.testing.assert_allclose(a["tip"], b["tip"], rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--centerline", "{cm}", "--units", "cm"], "catheter.length_cm: missing required key"),
        (["--centerline", "{cm}", "--units", "cm"], "(give --catheter-length)"),
        (["--centerline", "{cm}", "--units", "cm", *CATHETER_FLAGS, "--catheter-radius", "-1"],
         "catheter.radius_cm = -1.0: "),
        (["--centerline", "{cm}", "--units", "cm", *CATHETER_FLAGS, "--set", "tracking.gamma=abc"],
         'tracking.gamma = "abc": must be a number >= 0, got string'),
        (["--centerline", "{cm}", "--set", "gamma"], "give --set TABLE.KEY=VALUE"),
        (["--centerline", "{cm}", "--set", "tracking.gamma=1", "--set", "tracking.gamma.x=1"],
         "tracking.gamma is a value, not a table"),
        (["--tree", "tree_a", "--centerline", "{cm}"], "exclude each other"),
        (["--tree", "tree_a", "--set", "tracking.gamma=-1"],
         "tree_a.toml (with command-line settings): tracking.gamma = -1: must be a number >= 0"),
        (["--catheter-length", "2"], "the scenario flags need a vessel: --centerline FILE"),
        (["--centerline", "{dir}/network.vtp", "--units", "mm", *CATHETER_FLAGS,
          "--set", "vessel.network.projection=best_fit_plane"], "network.vtp"),
    ],
)  # fmt: skip
def test_bad_flags_exit_2_naming_the_field(
    curve: dict[str, Path], argv: list[str], message: str
) -> None:
    argv = [a.format(cm=curve["cm"], dir=curve["dir"]) for a in argv]
    code, _, err = run(["select", *argv, "--out", str(curve["dir"] / "never")])
    assert code == 2
    assert message in err
    assert "Traceback" not in err
    assert not (curve["dir"] / "never").exists()
