"""The ``catsim`` command line, run in-process through ``main(argv)`` and once
through ``python -m catsim``."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from catsim import cli
from catsim.cli import render
from catsim.scenario import describe, load_scenario

HEADER = (
    "actuators | success rate (%) | mean time / branch (s) | mean discrepancy (cm) | "
    "max |M| (N·m) | max strain (%) | branches passed"
)


def run(argv: list[str]) -> tuple[int, str, str]:
    """Run the CLI in-process; stdout and stderr are captured (not terminals)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


def run_select(tree: Path | str, out: Path, *options: str) -> tuple[int, str, str]:
    """``catsim select --tree TREE --workers 1 --out OUT [options]``, in-process."""
    return run(["select", "--tree", str(tree), "--workers", "1", "--out", str(out), *options])


def run_track(scenario: Path | str, out: Path, *options: str) -> tuple[int, str, str]:
    """``catsim track --scenario SCENARIO --out OUT [options]``, in-process."""
    return run(["track", "--scenario", str(scenario), "--out", str(out), *options])


@pytest.fixture(scope="module")
def files(small_tree_file: Callable[..., Path]) -> dict[str, Path]:
    return {
        # A sharp fork: 1 actuator fails some branches, 2 track all.
        "sharp": small_tree_file("sharp"),
        # A body threshold of 0.1 mm: no design tracks anything.
        "none": small_tree_file("none", body_threshold_cm=0.01),
        "typo": small_tree_file("typo", edit=lambda text: text.replace("radius_cm", "radius_mm")),
    }


@pytest.fixture(scope="module")
def selected(
    files: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> tuple[int, str, str, Path]:
    out = tmp_path_factory.mktemp("runs") / "sharp"
    return (*run_select(files["sharp"], out), out)


@pytest.fixture(scope="module")
def tracked(
    files: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> tuple[int, str, str, Path]:
    """One trajectory, branch 10 with two actuators (``catsim track --quiet``)."""
    out = tmp_path_factory.mktemp("runs") / "track"
    return (*run_track(files["sharp"], out, "--actuators", "2", "--branch", "10", "--quiet"), out)


def expected_table(results_dir: Path) -> list[str]:
    """The table rows computed by hand from the raw per-branch records of results.json."""
    data = json.loads((results_dir / "results.json").read_text(encoding="utf-8"))
    lines = []
    for n in data["actuator_counts"]:
        tracks = list(data["tracks"][str(n)].values())
        passed = sum(t["failure"] is None and len(t["steps"]) == t["n_targets"] for t in tracks)
        rate = 100.0 * passed / len(data["branch_ids"])
        time_s = np.mean([t["time_share_s"] for t in tracks])
        disc = np.mean([np.mean([s["d_body_mean"] for s in t["steps"]]) for t in tracks])
        # Largest |M_i| of every plan, and the surface strain r |M| / (E I) (method.md 9).
        moment = max(abs(m) for t in tracks for s in t["steps"] for m in s["moments"])
        r_m = data["scenario"]["catheter"]["radius_cm"] / 100.0
        ei = data["scenario"]["catheter"]["youngs_modulus_pa"] * math.pi * r_m**4 / 4.0
        lines.append(
            [
                str(n),
                f"{rate:.1f}",
                f"{time_s:.3f}",
                f"{disc:.4f}",
                f"{moment:.4g}",
                f"{100 * r_m * moment / ei:.3g}",
                f"{passed} / {len(data['branch_ids'])}",
            ]
        )
    return [" | ".join(c.strip() for c in row) for row in lines]


def cells(line: str) -> str:
    return " | ".join(c.strip() for c in line.split("|"))


# ---------------------------------------------------------------------------- select


def test_select_prints_table_and_selection(selected: tuple[int, str, str, Path]) -> None:
    code, stdout, _, out = selected
    lines = stdout.splitlines()
    assert code == cli.EXIT_OK
    assert lines[0] == HEADER
    assert set(lines[1]) <= {"-", "+"}
    assert [cells(x) for x in lines[2:4]] == expected_table(out)
    # Selected design by hand: the smallest n whose rows pass every branch.
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    full = [
        n
        for n in data["actuator_counts"]
        if all(
            t["failure"] is None and len(t["steps"]) == t["n_targets"]
            for t in data["tracks"][str(n)].values()
        )
    ]
    assert full and full[0] == 2
    assert lines[4] == "selected design: 2 actuators (smallest count with 100 % success)"


def test_select_non_tty_stdout_holds_only_table_and_selection(
    selected: tuple[int, str, str, Path],
) -> None:
    _, stdout, stderr, out = selected
    assert len(stdout.splitlines()) == 2 + 2 + 1  # header, rule, 2 rows, selection
    assert "results saved to" not in stdout
    assert f"results saved to {out}" in stderr
    assert "━" not in stderr  # no progress bar when stderr is not a terminal


def test_select_writes_results_files(selected: tuple[int, str, str, Path]) -> None:
    out = selected[3]
    for name in (
        "results.json",
        "summary.csv",
        "branches.csv",
        "plans/n1/branch_00.csv",
        "plans/n2/branch_11.csv",
    ):
        assert (out / name).is_file(), name
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert data["command"][:2] == ["catsim", "select"]
    assert data["complete"] is True


@pytest.mark.parametrize("folder", ["selected", "tracked"])
def test_report_reproduces_the_run(request: pytest.FixtureRequest, folder: str) -> None:
    # The table of a selection, the plan of a track run: the same stdout again.
    _, printed, _, out = request.getfixturevalue(folder)
    code, again, _ = run(["report", str(out)])
    assert code == cli.EXIT_OK
    assert again == printed


def test_report_prints_one_plan(selected: tuple[int, str, str, Path]) -> None:
    out = selected[3]
    code, stdout, _ = run(["report", str(out), "--actuators", "1", "--branch", "00"])
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    t = data["tracks"]["1"]["00"]
    assert code == cli.EXIT_OK
    lines = stdout.splitlines()
    assert len(lines) == 2 + len(t["steps"]) + 1
    assert f"failed at step {t['failure']['step']} of {t['n_targets']}" in lines[-1]


def test_select_quiet(
    files: dict[str, Path], tmp_path: Path, selected: tuple[int, str, str, Path]
) -> None:
    code, stdout, stderr = run_select(files["sharp"], tmp_path / "q", "--quiet")
    assert code == cli.EXIT_OK
    assert stderr == ""
    lines = stdout.splitlines()
    assert lines[0] == HEADER and len(lines) == 5
    # Same numbers as the first run except the timing column (deterministic seeds).
    strip_time = [[c for i, c in enumerate(cells(x).split(" | ")) if i != 2] for x in lines[2:]]
    first = [
        [c for i, c in enumerate(cells(x).split(" | ")) if i != 2]
        for x in selected[1].splitlines()[2:]
    ]
    assert strip_time == first


def test_select_no_design_exits_3(files: dict[str, Path], tmp_path: Path) -> None:
    code, stdout, _ = run_select(files["none"], tmp_path / "none", "--actuators", "1-2", "--quiet")
    assert code == cli.EXIT_NONE
    rows = stdout.splitlines()[2:4]
    assert [r.split("|")[-1].strip() for r in rows] == ["0 / 4", "0 / 4"]
    assert stdout.splitlines()[-1].startswith("selected design: none up to n = 2")
    data = json.loads((tmp_path / "none" / "results.json").read_text(encoding="utf-8"))
    assert data["selected_actuators"] is None


def test_select_actuator_list_and_independent(files: dict[str, Path], tmp_path: Path) -> None:
    code, stdout, _ = run_select(
        files["sharp"],
        tmp_path / "i",
        *("--actuators", "2", "--independent", "--seed", "1"),
        *("--opt", "random_starts=2", "--quiet"),
    )
    assert code == cli.EXIT_OK
    assert [cells(x).split(" | ")[0] for x in stdout.splitlines()[2:-1]] == ["2"]
    data = json.loads((tmp_path / "i" / "results.json").read_text(encoding="utf-8"))
    assert data["shared_prefixes"] is False
    assert data["optimizer"]["options"]["random_starts"] == "2"


def test_select_interrupted_saves_partial_results(
    files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from catsim.planning import selection

    real = selection.select

    def interrupted(*args: object, **kwargs: object) -> selection.SelectionResult:
        # Ctrl-C after the first branches are final: select() catches it itself.
        def progress(n: int, k: int) -> None:
            raise KeyboardInterrupt

        kwargs["on_progress"] = progress
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(selection, "select", interrupted)
    out = tmp_path / "ctrl-c"
    code, stdout, stderr = run_select(files["sharp"], out)
    assert code == cli.EXIT_INTERRUPTED
    assert stdout.splitlines()[0] == HEADER
    assert "run interrupted" in stdout.splitlines()[-1]
    assert "partial results saved" in stderr
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert data["complete"] is False and data["selected_actuators"] is None
    done = {n: len(v) for n, v in data["tracks"].items()}
    assert sum(done.values()) < 8
    # Partial rows say how many branches were finished.
    for line in stdout.splitlines()[2:-1]:
        n = line.split("|")[0].strip()
        if done[n] < 4:
            assert line.rstrip().endswith(f"({done[n]} done)")
    assert run(["report", str(out)])[1] == stdout


def test_real_ctrl_c_exits_130_with_partial_results(tmp_path: Path) -> None:
    # A real SIGINT to a running `python -m catsim select` (two workers).
    out = tmp_path / "sigint"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "catsim",
            "select",
            "--tree",
            "tree_a",
            "--actuators",
            "2",
            # ga: about 3 s on 2 idle cores, long enough to be interrupted after 1 s
            # (cobyla, sized by the useful step, now ends in about 0.4 s).
            "--optimizer",
            "ga",
            "--workers",
            "2",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        # Background jobs may inherit an ignored SIGINT; restore the default.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        assert proc.stderr is not None
        first = proc.stderr.readline()  # printed just before the tree walk starts
        assert first.startswith("catsim select: tree_a"), first
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == cli.EXIT_INTERRUPTED, stderr
    assert stdout.splitlines()[0] == HEADER
    assert "run interrupted" in stdout
    assert "Traceback" not in stderr
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert data["complete"] is False
    assert len(data["tracks"]["2"]) < 32


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--actuators", "1-"], "--actuators '1-': expected a count"),
        (["--actuators", "a"], "--actuators 'a': expected a count"),
        (["--actuators", "0"], "--actuators '0': expected a count"),
        (["--actuators", "3-1"], "runs backwards"),
        (["--actuators", "1,,2"], "expected a count"),
        (["--optimizer", "nosuch"], "unknown optimizer 'nosuch'"),
        (["--opt", "nonsense=1"], "unknown option 'nonsense'"),
        (["--opt", "random_starts=many"], "option 'random_starts' must be an integer"),
        (["--opt", "novalue"], "--opt 'novalue': expected KEY=VALUE"),
    ],
)
def test_select_bad_input_exits_2(
    files: dict[str, Path], tmp_path: Path, argv: list[str], message: str
) -> None:
    code, stdout, stderr = run_select(files["sharp"], tmp_path / "x", *argv)
    assert code == cli.EXIT_USAGE
    assert stdout == ""
    assert message in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert "Traceback" not in stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("tree", "messages"),
    [
        ("typo", ("typo.toml", "catheter.radius_mm")),  # names the file and the field
        ("no_such_scenario", ("unknown scenario",)),
    ],
)
def test_select_bad_scenario_exits_2(
    files: dict[str, Path], tree: str, messages: tuple[str, ...]
) -> None:
    code, _, stderr = run(["select", "--tree", str(files.get(tree, tree))])
    assert code == cli.EXIT_USAGE
    for message in messages:
        assert message in stderr
    assert len(stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["select"], "--tree"),
        (["track", "--scenario", "x", "--actuators", "zero"], "expected an integer"),
        (["select", "--tree", "x", "--workers", "0"], "must be from 1 to 1024, got 0"),
        (["select", "--tree", "x", "--seed", "-3"], "--seed"),
    ],
)
def test_argparse_errors_are_one_line(argv: list[str], message: str) -> None:
    code, _, stderr = run(argv)
    assert code == cli.EXIT_USAGE
    assert message in stderr and len(stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("text", "counts"),
    [
        ("1-4", (1, 2, 3, 4)),
        ("2", (2,)),
        ("1,3,4", (1, 3, 4)),
        ("4,1", (1, 4)),
        ("1-2,4", (1, 2, 4)),
        (" 2 - 3 ", (2, 3)),
    ],
)
def test_parse_actuators(text: str, counts: tuple[int, ...]) -> None:
    assert cli.parse_actuators(text) == counts


def test_rich_table_when_stdout_is_a_terminal(
    selected: tuple[int, str, str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(render, "is_tty", lambda stream: True)
    monkeypatch.setenv("COLUMNS", "160")  # wide enough that rich wraps no header
    code, stdout, _ = run(["report", str(selected[3])])
    assert code == cli.EXIT_OK
    assert "┃" in stdout or "│" in stdout  # a rich box, not the plain table
    for word in ("actuators", "success rate", "discrepancy", "passed"):
        assert word in stdout
    assert stdout.splitlines()[-1].startswith("selected design: 2 actuators")


# ----------------------------------------------------------------------------- track


def test_track_prints_plan_and_writes_files(files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "t"
    code, stdout, stderr = run_track(files["sharp"], out, "--actuators", "2", "--branch", "11")
    assert code == cli.EXIT_OK
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert data["kind"] == "track" and list(data["tracks"]["2"]) == ["11"]
    t = data["tracks"]["2"]["11"]
    lines = stdout.splitlines()
    header = [c.strip() for c in lines[0].split("|")]
    assert header == [
        "step",
        "target s (cm)",
        "M_1 (N·m)",
        "M_2 (N·m)",
        "Δd (cm)",
        "depth (cm)",
        "d_tip (cm)",
        "d_body mean (cm)",
        "d_body max (cm)",
    ]
    assert len(lines) == 2 + t["n_targets"] + 1
    for line, s in zip(lines[2:-1], t["steps"], strict=True):
        c = [x.strip() for x in line.split("|")]
        assert c[0] == str(s["step"])
        assert float(c[2]) == pytest.approx(s["moments"][0], abs=5e-5)
        assert float(c[3]) == pytest.approx(s["moments"][1], abs=5e-5)
        assert float(c[5]) == pytest.approx(s["depth"], abs=5e-5)
        assert float(c[6]) == pytest.approx(s["d_tip"], abs=5e-5)
        assert float(c[8]) == pytest.approx(s["d_body_max"], abs=5e-5)
    assert lines[-1].startswith(f"branch 11, 2 actuators: success, {t['n_targets']} / ")
    assert (out / "plans" / "n2" / "branch_11.csv").is_file()
    assert f"results saved to {out}" in stderr


def test_track_failure_reports_step_and_threshold(files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "f"
    code, stdout, _ = run_track(files["sharp"], out, "--actuators", "1", "--quiet")
    assert code == cli.EXIT_NONE
    f = json.loads((out / "results.json").read_text(encoding="utf-8"))["tracks"]["1"]["00"]
    f = f["failure"]
    last = stdout.splitlines()[-1]
    assert last.startswith(f"branch 00, 1 actuator: failed at step {f['step']} of ")
    assert f"best d_tip = {f['d_tip']:.4f} cm" in last
    if "d_tip" in f["broken"]:
        assert f"d_tip {f['d_tip']:.4f} > 0.1 cm" in last
    if "d_body" in f["broken"]:
        assert f"d_body (max) {f['d_body_max']:.4f} > 0.2 cm" in last


def test_track_bad_branch_lists_valid_ids(files: dict[str, Path]) -> None:
    code, stdout, stderr = run(
        ["track", "--scenario", str(files["sharp"]), "--actuators", "1", "--branch", "22"]
    )
    assert code == cli.EXIT_USAGE and stdout == ""
    assert "no branch '22'" in stderr and "'00'" in stderr


def test_report_bad_folder(tmp_path: Path) -> None:
    code, _, stderr = run(["report", str(tmp_path)])
    assert code == cli.EXIT_USAGE and "no results.json" in stderr


# -------------------------------------------------------------------- other commands


def test_plot_command_writes_figures(selected: tuple[int, str, str, Path], tmp_path: Path) -> None:
    code, stdout, _ = run(
        ["plot", str(selected[3]), "--out", str(tmp_path / "fig"), "--branch", "01", "--every", "2"]
    )
    assert code == cli.EXIT_OK
    written = [Path(p) for p in stdout.split()]
    names = sorted(p.name for p in written)
    assert names == [
        "plan_n2_01.png",
        "plan_n2_01.svg",
        "shapes_n2_01.png",
        "shapes_n2_01.svg",
        "tree.png",
        "tree.svg",
    ]
    assert all(p.stat().st_size > 1000 for p in written)
    code, _, stderr = run(["plot", str(selected[3]), "--actuators", "3"])
    assert code == cli.EXIT_USAGE and "no trajectories with 3 actuators" in stderr


def test_list(monkeypatch: pytest.MonkeyPatch) -> None:
    code, stdout, _ = run(["list"])
    assert code == cli.EXIT_OK
    names = {line.split()[0] for line in stdout.splitlines() if line.startswith("  ")}
    assert {"tree_a", "tree_b", "scenario_1", "scenario_2"} <= names
    assert {"cmaes", "cobyla", "ga"} <= names
    tree_a = next(line for line in stdout.splitlines() if line.split()[:1] == ["tree_a"])
    assert "[32 branches]" in tree_a  # 2^(6 - 1)


def test_validate(files: dict[str, Path]) -> None:
    code, stdout, _ = run(["validate", str(files["sharp"])])
    assert code == cli.EXIT_OK
    assert stdout.rstrip("\n") == describe(load_scenario(files["sharp"]))
    assert "4 branches" in stdout
    code, stdout, stderr = run(["validate", str(files["typo"])])
    assert code == cli.EXIT_USAGE and stdout == ""
    assert "typo.toml" in stderr and "radius_mm" in stderr and "Traceback" not in stderr


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


@pytest.mark.parametrize(
    "command", ["select", "track", "report", "plot", "list", "validate", "sweep", "design"]
)
def test_help_of_every_subcommand(command: str) -> None:
    code, stdout, _ = run([command, "--help"])
    assert code == cli.EXIT_OK
    assert stdout.startswith(f"usage: catsim {command}")
    sub = _subcommands()[command]
    for action in sub._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help, f"{command}: {action.option_strings or action.dest} has no help"
        for opt in action.option_strings:
            assert opt in stdout


def test_main_help_and_version() -> None:
    assert set(_subcommands()) == {
        "select",
        "track",
        "report",
        "plot",
        "list",
        "validate",
        "sweep",
        "design",
    }
    code, stdout, _ = run(["--help"])
    assert code == cli.EXIT_OK
    for command in _subcommands():
        assert command in stdout
    assert "examples:" in stdout
    code, stdout, _ = run(["--version"])
    assert code == cli.EXIT_OK and stdout.strip() == f"catsim {metadata.version('catsim')}"
    code, _, stderr = run([])
    assert code == cli.EXIT_USAGE and "usage: catsim" in stderr


# ------------------------------------------------------------------------ subprocess


def _env() -> dict[str, str]:
    # The installed catsim, as a user runs it (never the source tree: its
    # extension module is built only into the installed package).
    return dict(os.environ)


def test_python_dash_m_catsim(
    files: dict[str, Path], tmp_path: Path, selected: tuple[int, str, str, Path]
) -> None:
    # Two workers: the process pool path, end to end; results equal the in-process run.
    out = tmp_path / "sub"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "catsim",
            "select",
            "--tree",
            str(files["sharp"]),
            "--workers",
            "2",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=_env(),
        check=False,
    )
    assert proc.returncode == cli.EXIT_OK, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == HEADER and len(lines) == 5
    assert [cells(x) for x in lines[2:4]] == expected_table(out)
    first = json.loads((selected[3] / "results.json").read_text(encoding="utf-8"))
    again = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert [r["branches_passed"] for r in again["by_actuators"]] == [
        r["branches_passed"] for r in first["by_actuators"]
    ]
    assert again["workers"] == 2


def test_cli_import_is_light() -> None:
    # `catsim --help` must not pay for matplotlib, the selection runner or the core.
    code = (
        "import sys, catsim.cli; "
        "print(sorted(m for m in ('matplotlib', 'catsim.planning.selection', 'catsim._core', "
        "'catsim.plotting', 'rich') if m in sys.modules))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        env=_env(),
        check=True,
    )
    assert proc.stdout.strip() == "[]"


def test_warnings_print_as_one_catsim_line_without_source(tmp_path: Path) -> None:
    """A warning about the input reads ``catsim: warning: <message>``, not Python's
    ``file.py:NN: Category: message`` followed by a source line. The path is
    sqrt(1 + 0.25) * 2 + 1 = 3.236 m: over the 2 m of a plausible vessel path."""
    path = tmp_path / "long.csv"
    path.write_text("X,Y,Z\n0,0,0\n1,0,0\n2,0.5,0\n3,1,0\n", encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "catsim", "validate", str(path), "--units", "m"],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == (
        f"catsim: warning: {path}: line '0' is 323.6 cm long read in 'm' (more than 200 cm "
        "for one vessel path): is the unit right?\n"
    )
