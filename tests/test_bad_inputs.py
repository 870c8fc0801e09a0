"""Every bad input of issue 12 ("Tracebacks" and "Lenient or wrong values"): exit
status 2 with the field named (command line, run in-process), or a TypeError /
ValueError naming the argument (API). Expected fields and reasons are literal."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from catsim.cli import main
from catsim.cli.args import MAX_WORKERS, cap_workers, workers_arg
from catsim.model import Catheter, Centerline
from catsim.planning.selection import select
from catsim.scenario import ScenarioError, load_scenario

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

TREE_A = Path(__file__).resolve().parents[1] / "scenarios" / "tree_a.toml"
QUARTER = Path(__file__).resolve().parent / "data" / "centerlines" / "quarter_circle_mm.csv"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return repr(v)


def _write_toml(data: dict[str, Any], path: Path) -> Path:
    """A small TOML writer (tables of scalars, arrays and inline tables)."""
    lines = []

    def table(prefix: str, t: dict[str, Any]) -> None:
        scalars = {k: v for k, v in t.items() if not isinstance(v, dict) or prefix == "optimizer"}
        subs = {k: v for k, v in t.items() if k not in scalars}
        if prefix and (scalars or not subs):
            lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in scalars.items())
        for k, v in subs.items():
            table(f"{prefix}.{k}" if prefix else k, v)

    table("", data)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _tree_a() -> dict[str, Any]:
    with TREE_A.open("rb") as f:
        return tomllib.load(f)


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


def _validate(data: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """``catsim validate`` of ``data`` written as a file: must exit 2; returns stderr."""
    path = _write_toml(data, tmp_path / "bad.toml")
    code, err = _run(["validate", str(path)], capsys)
    assert code == 2, err
    assert "Traceback" not in err
    return err


def _set(table: str, key: str, value: Any) -> Any:
    def edit(d: dict[str, Any]) -> None:
        node = d
        for part in table.split("."):
            node = node[part]
        node[key] = value

    return edit


def _n_points(value: int) -> Any:
    def edit(d: dict[str, Any]) -> None:
        del d["tracking"]["spacing_cm"]
        d["tracking"]["n_points"] = value

    return edit


def _pieces(*pieces: str) -> Any:
    def edit(d: dict[str, Any]) -> None:
        d["vessel"] = {"pieces": list(pieces)}

    return edit


def _centerline(csv_text: str | None, **keys: Any) -> Any:
    def edit(d: dict[str, Any], folder: Path) -> None:
        if csv_text is None:
            file = str(QUARTER)
        else:
            file = "line.csv"
            (folder / file).write_text(csv_text, encoding="utf-8")
        d["vessel"] = {"centerline": {"file": file, **keys}}
        d["catheter"]["length_cm"] = 1.0

    return edit


# (edit, field, reason fragment): validate accepted, then select crashed, or
# validate itself crashed or ran for ever.
SCENARIO_CASES = [
    pytest.param(
        _set("catheter", "youngs_modulus_pa", 5e-324),
        "catheter.youngs_modulus_pa",
        "bending stiffness EI = E·π·r⁴/4 = 0 N·m²",
        id="E-5e-324",
    ),
    pytest.param(
        _set("catheter", "radius_cm", 1e-300),
        "catheter.radius_cm",
        "must be from 1e-06 to 1e+06 cm",
        id="radius-1e-300",
    ),
    pytest.param(
        _set("catheter", "length_cm", 1e-300),
        "catheter.length_cm",
        "must be from 1e-06 to 1e+06 cm",
        id="length-1e-300",
    ),
    pytest.param(
        _set("vessel.tree", "lambda1", 1e-6),
        "vessel.tree.lambda1",
        "makes the deepest segments 4e-30 cm long",
        id="lambda1-1e-6",
    ),
    pytest.param(
        _set("tracking", "moment_step_max_Nm", 1e308),
        "tracking.moment_step_max_Nm",
        "at most 1e+06 rad",
        id="M_max-1e308",
    ),
    pytest.param(
        _set("vessel.tree", "n_br", 20000),
        "vessel.tree.n_br",
        "allowed: an integer from 1 to 17",
        id="n_br-20000",
    ),
    pytest.param(
        _set("vessel.tree", "n_br", 2**63 - 1),
        "vessel.tree.n_br",
        "allowed: an integer from 1 to 17",
        id="n_br-2^63-1",
    ),
    pytest.param(
        _set("catheter", "radius_cm", 1e100),
        "catheter.radius_cm",
        "must be from 1e-06 to 1e+06 cm",
        id="radius-1e100",
    ),
    pytest.param(
        _set("vessel.tree", "lambda1", 1e300),
        "vessel.tree.lambda1",
        "more than the limit of 1e+06 cm",
        id="lambda1-1e300",
    ),
    pytest.param(
        _set("vessel.tree", "root_length_cm", 1e308),
        "vessel.tree.root_length_cm",
        "must be from 1e-06 to 1e+06 cm",
        id="root_length-1e308",
    ),
    pytest.param(
        _pieces("line 1e300"),
        "vessel.pieces[0]",
        "is 1e+300 cm long, more than the limit of 1e+06 cm",
        id="line-1e300",
    ),
    pytest.param(
        _pieces("line 8", "arc 1e-9 90"),
        "vessel.pieces[1]",
        "an arc radius must be from 1e-06 to 1e+06 cm",
        id="arc-radius-1e-9",
    ),
    pytest.param(
        _pieces("line 8", "arc 10 1e300"),
        "vessel.pieces[1]",
        "arc angle must be non-zero and at most 360 degrees in magnitude",
        id="arc-1e300-degrees",
    ),
    pytest.param(
        _pieces("line 8", "arc 1e6 360"),
        "vessel.pieces[1]",
        "is 6.28e+06 cm long, more than the limit of 1e+06 cm",
        id="arc-too-long",
    ),
    pytest.param(
        _pieces(*["arc 1000 360"] * 100),
        "vessel.pieces",
        "make 2221501 vertices, more than the limit of 2000000",
        id="pieces-too-many-vertices",
    ),
    pytest.param(
        _set("tracking", "spacing_cm", 1e-9),
        "tracking.spacing_cm",
        "more than the limit of 100000 steps per branch",
        id="spacing-1e-9",
    ),
    pytest.param(
        _set("tracking", "spacing_cm", 1e-5),
        "tracking.spacing_cm",
        "gives 1.31523e+06 nominal points (steps) on branch '00000'",
        id="spacing-1e-5",
    ),
    pytest.param(
        _set("tracking", "spacing_cm", 1e-7),
        "tracking.spacing_cm",
        "more than the limit of 100000 steps per branch",
        id="spacing-1e-7",
    ),
    pytest.param(
        _n_points(1_000_000),
        "tracking.n_points",
        "must be an integer from 1 to 100000 (at most 100000 steps per branch)",
        id="n_points-1e6",
    ),
]


@pytest.mark.parametrize(("edit", "field", "reason"), SCENARIO_CASES)
def test_validate_refuses_what_cannot_be_computed(
    edit: Any, field: str, reason: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _tree_a()
    edit(data)
    err = _validate(data, tmp_path, capsys)
    assert f": {field} = " in err
    assert reason in err


CENTERLINE_CASES = [
    pytest.param(
        "x,y\n0,0\n1e301,0\n2e301,1\n",
        {"units": "cm"},
        "vessel.centerline.file",
        "data row 2: the point [1e+301, 0.0] cm lies beyond ±1e+06 cm",
        id="csv-1e301",
    ),
    pytest.param(
        None,
        {"units": "mm", "resample_spacing_cm": 1e-9},
        "vessel.centerline.resample_spacing_cm",
        "must be from 1e-06 to 1e+06 cm",
        id="resample-1e-9",
    ),
    pytest.param(
        None,
        {"units": "mm", "resample_spacing_cm": 1e-6},
        "vessel.centerline.resample_spacing_cm",
        "to 7.85e+06 vertices, more than the limit of 2000000",
        id="resample-1e-6",
    ),
    pytest.param(
        "x,y\n0,0\n1e-9,0\n5,0\n",
        {"units": "cm"},
        "vessel.centerline.file",
        "the segment from vertex 0 to 1 is 1e-09 cm long",
        id="csv-tiny-segment",
    ),
]


@pytest.mark.parametrize(("csv_text", "keys", "field", "reason"), CENTERLINE_CASES)
def test_validate_refuses_extreme_centerline_files(
    csv_text: str | None,
    keys: dict[str, Any],
    field: str,
    reason: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    data = _tree_a()
    _centerline(csv_text, **keys)(data, tmp_path)
    err = _validate(data, tmp_path, capsys)
    assert f": {field} = " in err
    assert reason in err


def test_inline_points_beyond_the_coordinate_limit(tmp_path: Path) -> None:
    data = _tree_a()
    data["vessel"] = {"points_cm": [[0.0, 0.0], [0.0, 5.0], [0.0, 2e6]]}
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write_toml(data, tmp_path / "points.toml"))
    assert info.value.field == "vessel.points_cm[2]"
    assert "lies beyond ±1e+06 cm (10 km) of the origin" in info.value.reason


@pytest.mark.parametrize(
    ("optimizer", "field", "reason"),
    [
        ({"name": "nope"}, "optimizer.name", "unknown optimizer 'nope'"),
        (
            {"name": "ga", "options": {"population_size": -5}},
            "optimizer.options.population_size",
            "option 'population_size' must be >= 2, got -5",
        ),
        # The options this session added (issue 14): sized search and escalation.
        (
            {"name": "cmaes", "options": {"useful_steps": 0}},
            "optimizer.options.useful_steps",
            "option 'useful_steps' must be > 0, got 0.0",
        ),
        (
            {"name": "cobyla", "options": {"escalate_factor": 1}},
            "optimizer.options.escalate_factor",
            "option 'escalate_factor' must be > 1, got 1.0",
        ),
        (
            {"name": "slsqp", "options": {"random_evaluations_per_start": 0}},
            "optimizer.options.random_evaluations_per_start",
            "option 'random_evaluations_per_start' must be > 0, got 0",
        ),
    ],
)
def test_validate_resolves_the_optimizer(
    optimizer: dict[str, Any],
    field: str,
    reason: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    data = _tree_a()
    data["optimizer"] = optimizer
    err = _validate(data, tmp_path, capsys)
    assert f": {field} = " in err and reason in err


def test_the_work_limits_are_in_the_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "tree_a"]) == 0
    out = capsys.readouterr().out
    assert "at most 100000 steps per branch (20000000 in all), 65536 branches" in out


# ------------------------------------------------------------------ --workers


@pytest.mark.parametrize(
    ("value", "reason"),
    [
        ("99999999999999999999", "must be from 1 to "),
        ("1" * 40, "got a 40-digit number"),
        ("0", "got 0"),
        ("2.5", "expected a positive integer, got '2.5'"),
    ],
)
def test_workers_argument_is_bounded(
    value: str, reason: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = _run(["select", "--tree", "tree_a", "--workers", value], capsys)
    assert code == 2
    assert "argument --workers: " in err and reason in err


@pytest.mark.parametrize(
    ("value", "reason"),
    [
        ("1025", f"must be from 1 to {MAX_WORKERS}, got 1025"),
        ("99999999999999999999", f"must be from 1 to {MAX_WORKERS}, got 99999999999999999999"),
        ("1" * 40, f"must be from 1 to {MAX_WORKERS}, got a 40-digit number"),
        ("0", f"must be from 1 to {MAX_WORKERS}, got 0"),
        ("two", "expected a positive integer, got 'two'"),
    ],
)
def test_workers_arg(value: str, reason: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError) as info:
        workers_arg(value)
    assert str(info.value) == reason
    assert workers_arg("1024") == MAX_WORKERS


def test_cap_workers() -> None:
    assert cap_workers(1000, 2, 32) == (
        2,
        "note: --workers 1000 lowered to 2 (2 cores, 32 units of work)",
    )
    assert cap_workers(8, 16, 3) == (
        3,
        "note: --workers 8 lowered to 3 (16 cores, 3 units of work)",
    )
    assert cap_workers(4, 16, 32) == (4, None)
    assert cap_workers(None, 8, 4) == (4, None)  # the default is not a request
    assert cap_workers(None, None, 5) == (1, None)
    assert cap_workers(2, 1, 1) == (1, "note: --workers 2 lowered to 1 (1 core, 1 unit of work)")
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        cap_workers(0, 4, 4)


def test_empty_actuators_is_refused_not_read_as_the_default(capsys) -> None:
    from catsim.cli import main

    assert main(["select", "--tree", "tree_a", "--actuators", "", "--quiet"]) == 2
    assert "--actuators '': expected a count" in capsys.readouterr().err


# ------------------------------------------------------- corrupted results.json


@pytest.fixture(scope="module")
def results_folder(small_tree_file: Any, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete selection over the 4-branch test tree (1 and 2 actuators)."""
    scenario = small_tree_file("tree")
    out = tmp_path_factory.mktemp("run") / "results"
    assert (
        main(["select", "--tree", str(scenario), "--workers", "1", "--quiet", "--out", str(out)])
        == 0
    )
    return out


def _corrupt(results_folder: Path, tmp_path: Path, edit: Any) -> Path:
    out = tmp_path / "copy"
    shutil.copytree(results_folder, out)
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    edit(data)
    (out / "results.json").write_text(json.dumps(data), encoding="utf-8")
    return out


RESULTS_CASES = [
    pytest.param(
        lambda d: d.__setitem__("scenario", {}),
        "scenario.catheter",
        "missing required table",
        id="scenario-empty",
    ),
    pytest.param(
        lambda d: d["scenario"].pop("tracking"),
        "scenario.tracking",
        "missing required table",
        id="no-tracking",
    ),
    pytest.param(
        lambda d: d["scenario"]["tracking"].__setitem__("tip_threshold_cm", "x"),
        "scenario.tracking.tip_threshold_cm",
        "must be a positive number (cm), got string",
        id="tracking-bad-value",
    ),
    pytest.param(
        lambda d: d["by_actuators"][0].__setitem__("n", "x"),
        "by_actuators[0].n",
        "expected an integer, got 'x'",
        id="summary-n-x",
    ),
    pytest.param(
        lambda d: d["by_actuators"][0].__setitem__("n", 9),
        "by_actuators[0].n",
        "must be one of the run's actuator_counts [1, 2], got 9",
        id="summary-n-9",
    ),
    pytest.param(
        lambda d: d.__setitem__("branch_ids", []),
        "branch_ids",
        "must not be empty",
        id="branch-ids-empty",
    ),
    pytest.param(
        lambda d: d.__setitem__("actuator_counts", []),
        "actuator_counts",
        "must not be empty",
        id="counts-empty",
    ),
    pytest.param(
        lambda d: d.__setitem__("selected_actuators", 7),
        "selected_actuators",
        "must be null or one of the run's actuator_counts [1, 2], got 7",
        id="selected-7",
    ),
    pytest.param(
        lambda d: d.__setitem__("selected_actuators", 1),
        "selected_actuators",
        "is 1, but by_actuators says the smallest count that passed every branch is 2",
        id="selected-1",
    ),
    pytest.param(
        lambda d: d["tracks"].__setitem__("x", {}),
        "tracks.x",
        "must be one of the run's actuator_counts [1, 2], got 'x'",
        id="tracks-key-x",
    ),
    pytest.param(
        lambda d: d["tracks"]["2"]["01"]["steps"][1].__setitem__("d_tip", "far"),
        "tracks.2.01.steps[1].d_tip",
        "not a valid trajectory record: expected a number or null, got 'far'",
        id="step-d_tip",
    ),
]


@pytest.mark.parametrize(("edit", "field", "reason"), RESULTS_CASES)
@pytest.mark.parametrize("command", ["report", "report-plan", "plot"])
def test_report_and_plot_refuse_corrupted_results(
    edit: Any,
    field: str,
    reason: str,
    command: str,
    results_folder: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    folder = _corrupt(results_folder, tmp_path, edit)
    argv = {
        "report": ["report", str(folder)],
        "report-plan": ["report", str(folder), "--actuators", "1"],
        "plot": ["plot", str(folder), "--out", str(tmp_path / "figures")],
    }[command]
    code, err = _run(argv, capsys)
    assert code == 2, err
    assert f"results.json: {field}: {reason}" in err


def test_plot_of_an_interrupted_run_shows_what_exists(
    results_folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupt(d: dict[str, Any]) -> None:
        d["complete"] = False
        d["selected_actuators"] = None
        d["tracks"]["2"] = {}  # the largest count has no tracks yet

    folder = _corrupt(results_folder, tmp_path, interrupt)
    code = main(["plot", str(folder), "--out", str(tmp_path / "figures")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert (
        "note: interrupted run (4 of 8 trajectories): no trajectory with 2 actuators, "
        "branch '00'; showing 1 actuators, branch '00'"
    ) in captured.err
    assert (tmp_path / "figures" / "plan_n1_00.png").is_file()

    def nothing(d: dict[str, Any]) -> None:
        interrupt(d)
        d["tracks"] = {}

    folder = _corrupt(results_folder, tmp_path / "b", nothing)
    assert main(["plot", str(folder), "--out", str(tmp_path / "fig2")]) == 0
    err = capsys.readouterr().err
    assert "no trajectory was tracked: tree figure only" in err
    assert sorted(p.name for p in (tmp_path / "fig2").iterdir()) == ["tree.png", "tree.svg"]


# --------------------------------------------------------------- strict API


@pytest.fixture(scope="module")
def catheter() -> Catheter:
    return Catheter(2.0, 0.4, 1e8, n_actuators=2)


@pytest.mark.parametrize(
    ("call", "exc", "message"),
    [
        (
            lambda c: c.tip([1 + 2j, 0.0]),
            TypeError,
            "moments must be an array of numbers, got complex numbers",
        ),
        (
            lambda c: c.shape(np.array([1 + 0j, 0.0])),
            TypeError,
            "moments must be an array of numbers, got complex",
        ),
        (
            lambda c: c.tip(["1", "2"]),
            TypeError,
            "moments must be an array of numbers, got strings",
        ),
        (
            lambda c: c.tip([True, False]),
            TypeError,
            "moments must be an array of numbers, got booleans",
        ),
        (
            lambda c: c.shape([0.0, 0.0], s=[0.5j]),
            TypeError,
            "s must be an array of numbers, got complex",
        ),
        (
            lambda c: c.tip([0.0, 0.0], heading=1j),
            TypeError,
            "heading must be a number, got complex",
        ),
        (
            lambda c: c.tip([0.0, 0.0], base=[True, 0.0]),
            TypeError,
            "base must be an array of numbers, got booleans",
        ),
        (
            # The core refuses a pose that is not finite, at the binding boundary.
            lambda c: c.tip([1e308, 1e308]),
            ValueError,
            "moments, base or heading too large: the tip pose is not finite",
        ),
    ],
)
def test_catheter_calls_take_real_numbers_only(
    catheter: Catheter, call: Any, exc: type[Exception], message: str
) -> None:
    with pytest.raises(exc) as info:
        call(catheter)
    assert message in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "exc", "message"),
    [
        ({"length": 2.0 + 0j}, TypeError, "length must be a number, got complex"),
        ({"radius": True}, TypeError, "radius must be a number, got bool"),
        ({"youngs_modulus": "1e8"}, TypeError, "youngs_modulus must be a number, got str"),
        ({"n_actuators": 1.7}, TypeError, "n_actuators must be an integer, got 1.7"),
        ({"youngs_modulus": 5e-324}, ValueError, "bending stiffness EI = E·π·r⁴/4 = 0.0 N·m²"),
        ({"radius": 1e100}, ValueError, "bending stiffness EI = E·π·r⁴/4 = inf N·m²"),
        (
            {"n_actuators": None, "section_lengths": [1 + 0j, 1.0]},
            TypeError,
            "section_lengths must be an array of numbers, got complex",
        ),
    ],
)
def test_catheter_constructor_is_strict(
    kwargs: dict[str, Any], exc: type[Exception], message: str
) -> None:
    args = {"length": 2.0, "radius": 0.4, "youngs_modulus": 1e8, "n_actuators": 2, **kwargs}
    with pytest.raises(exc) as info:
        Catheter(**args)
    assert message in str(info.value)


@pytest.mark.parametrize(
    ("call", "exc", "message"),
    [
        (
            lambda: Centerline([[0, 0], [1j, 0]]),
            TypeError,
            "points must be an array of numbers, got complex",
        ),
        (
            lambda: Centerline([["0", "0"], ["1", "0"]]),
            TypeError,
            "points must be an array of numbers, got strings",
        ),
        (
            lambda: Centerline([[0, 0], [1e200, 0]]),  # refused by the core's binding
            ValueError,
            "vertices 0 and 1 are too far apart",
        ),
        (
            lambda: Centerline([[0, 0], [1, 0]]).point(0.5j),
            TypeError,
            "s must be an array of numbers, got complex",
        ),
        (
            lambda: Centerline([[0, 0], [1, 0]]).point(True),
            TypeError,
            "s must be an array of numbers, got booleans",
        ),
        (
            lambda: Centerline([[0, 0], [1, 0]]).distance([[0, 0]], s_max=1j),
            TypeError,
            "s_max must be a number, got complex",
        ),
    ],
)
def test_centerline_is_strict(call: Any, exc: type[Exception], message: str) -> None:
    with pytest.raises(exc) as info:
        call()
    assert message in str(info.value)


@pytest.fixture(scope="module")
def small_scenario(small_tree_file: Any) -> Any:
    return load_scenario(small_tree_file("api"))


@pytest.mark.parametrize(
    ("kwargs", "exc", "message"),
    [
        (
            {"actuator_counts": (1.7,)},
            TypeError,
            "actuator_counts[0] must be an integer, got float 1.7",
        ),
        (
            {"actuator_counts": (True,)},
            TypeError,
            "actuator_counts[0] must be an integer, got bool",
        ),
        (
            {"actuator_counts": (0,)},
            ValueError,
            "actuator_counts[0] must be an integer from 1 to 64, got 0",
        ),
        ({"actuator_counts": ()}, ValueError, "actuator_counts must not be empty"),
        (
            {"actuator_counts": "12"},
            TypeError,
            "actuator_counts must be a sequence of integers, got str",
        ),
        ({"workers": 0}, ValueError, "workers must be an integer >= 1, got 0"),
        ({"workers": 2.0}, TypeError, "workers must be an integer, got float 2.0"),
        ({"seed": 1.5}, TypeError, "seed must be an integer, got float 1.5"),
        ({"seed": -1}, ValueError, "seed must be an integer from 0 to 9223372036854775807, got -1"),
        ({"max_evaluations": "10"}, TypeError, "max_evaluations must be an integer, got str"),
        ({"shared_prefixes": "no"}, TypeError, "shared_prefixes must be True or False, got str"),
    ],
)
def test_select_checks_its_arguments(
    small_scenario: Any, kwargs: dict[str, Any], exc: type[Exception], message: str
) -> None:
    with pytest.raises(exc) as info:
        select(small_scenario, **kwargs)
    assert message in str(info.value)
