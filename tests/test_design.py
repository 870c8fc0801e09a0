"""``catsim design`` (issue 13, item 4): the search space, the lexicographic ranking,
the CMA-ES run over sweep cases, its folder and resume, and bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from catsim.cli import main
from catsim.sweep.design import Score, rank, score
from catsim.sweep.design_space import DesignError, DesignSpace, parse_bounds, parse_vary

BASE = {"length_cm": 2.0, "radius_cm": 0.4, "youngs_modulus_pa": 1e8}


def space(count: int = 2, vary=("section_lengths",), **kw) -> DesignSpace:
    return DesignSpace.build(count, vary, BASE, **kw)


# ------------------------------------------------------------------ the search space


def test_zero_is_equal_sections_and_logits_are_shares_against_the_last() -> None:
    s = space(2, min_section_cm=0.2)
    assert s.dimension == 1
    assert s.decode([0.0]) == {"section_lengths_cm": {"2": [1.0, 1.0]}}
    # w = softmax(ln 3, 0) = (3/4, 1/4); l = 0.2 + (2 - 2 * 0.2) w = (1.4, 0.6).
    lengths = s.decode([math.log(3.0)])["section_lengths_cm"]["2"]
    assert lengths == pytest.approx([1.4, 0.6], rel=1e-12)


def test_every_vector_keeps_the_length_and_the_minimum_section() -> None:
    s = space(4)  # default minimum: a tenth of an equal section, 0.05 cm
    assert s.min_section_cm == pytest.approx(0.05)
    rng = np.random.default_rng(7)
    for x in rng.normal(0.0, 30.0, size=(200, 3)):
        lengths = s.decode(x)["section_lengths_cm"]["4"]
        assert math.fsum(lengths) == pytest.approx(2.0, rel=1e-12)
        assert min(lengths) >= 0.05 - 1e-15


def test_encode_inverts_decode() -> None:
    s = space(3, ("section_lengths", "bending_directions", "radius", "modulus"))
    values = {
        "section_lengths_cm": {"3": [0.5, 1.2, 0.3]},
        "bending_directions_deg": {"3": [0.0, 90.0, -45.0]},
        "radius_cm": 0.45,
        "youngs_modulus_pa": 1.1e8,
    }
    back = s.decode(s.encode(values))
    assert back["section_lengths_cm"]["3"] == pytest.approx([0.5, 1.2, 0.3], rel=1e-12)
    assert back["bending_directions_deg"]["3"] == pytest.approx([0.0, 90.0, -45.0], abs=1e-12)
    assert back["radius_cm"] == pytest.approx(0.45, rel=1e-12)
    assert back["youngs_modulus_pa"] == pytest.approx(1.1e8, rel=1e-12)


def test_directions_are_periodic_and_bounded_parameters_map_their_unit_interval() -> None:
    s = space(1, ("bending_directions", "radius", "modulus"), bounds={"modulus": (1e8, 4e8)})
    # 2.5 x 90 = 225 degrees = -135; radius default bounds 0.4 +/- 25 %: u = 0.5 -> 0.4;
    # the modulus is geometric: u = 0.5 -> sqrt(1e8 * 4e8) = 2e8.
    out = s.decode([2.5, 0.5, 0.5])
    assert out["bending_directions_deg"]["1"] == pytest.approx([-135.0])
    assert out["radius_cm"] == pytest.approx(0.4)
    assert out["youngs_modulus_pa"] == pytest.approx(2e8)
    assert s.decode([-1.5, 0.0, 1.0])["bending_directions_deg"]["1"] == pytest.approx([-135.0])
    assert s.cma_bounds() == ([-math.inf, 0.0, 0.0], [math.inf, 1.0, 1.0])


# ------------------------------------------------------------------ the objective


def test_rank_is_lexicographic_branches_then_robust_then_strain() -> None:
    scores = [
        Score(31, 32, None, 0.1),  # fewer branches: worst whatever its strain
        Score(32, 32, None, 1.2),
        Score(32, 32, None, 0.9),  # same branches, smaller strain: best
        Score(32, 32, None, 0.9),  # a tie shares the rank
    ]
    assert rank(scores) == [3, 2, 0, 0]
    robust = [Score(32, 32, 0.8, 0.1), Score(32, 32, 0.9, 2.0), Score(30, 32, 1.0, 0.0)]
    assert rank(robust) == [1, 0, 2]
    assert rank([Score(4, 4, None, math.nan), Score(4, 4, None, 5.0)]) == [1, 0]


def _summary(passed: int, total: int, strain: float, robust=None) -> dict:
    s = {"by_count": {"2": {"passed": passed, "total": total, "max_strain": strain}}}
    if robust is not None:
        s["robust_success"] = {"2": robust}
    return s


def test_score_sums_the_cohort_and_reads_the_replanned_robust_success_first() -> None:
    a = _summary(3, 4, 0.5, {"open_loop": 0.5, "replanned": 0.75})
    b = _summary(10, 10, 0.7, {"open_loop": 0.25, "replanned": None})
    assert score([a, b], "2") == Score(13, 14, (0.75 + 0.25) / 2, 0.7)
    # A case without the robust reading: no robust criterion at all.
    assert score([a, _summary(1, 1, 0.1)], "2").robust is None


def test_score_reads_each_summary_under_its_design_text() -> None:
    # A case tracked with explicit directions is keyed "2/custom", not "2": its row and
    # its robust reading are those of that key (the planar "2" row here is a decoy).
    custom = {
        "by_count": {
            "2": {"passed": 0, "total": 4, "max_strain": 9.0},
            "2/custom": {"passed": 3, "total": 4, "max_strain": 0.25},
        },
        "robust_success": {"2": {"open_loop": 0.0}, "2/custom": {"open_loop": 0.5}},
    }
    planar = _summary(4, 4, 0.5, {"open_loop": 1.0, "replanned": None})
    assert score([custom, planar], ["2/custom", "2"]) == Score(7, 8, 0.75, 0.5)
    with pytest.raises(ValueError, match="2 summaries but 1 design texts"):
        score([custom, planar], ["2/custom"])


# ------------------------------------------------------------------ flags


def test_parse_vary_and_bounds() -> None:
    assert parse_vary("radius,section_lengths") == ("section_lengths", "radius")
    assert parse_bounds("radius=0.3:0.5, modulus=5e7:2e8") == {
        "radius": (0.3, 0.5),
        "modulus": (5e7, 2e8),
    }
    with pytest.raises(DesignError, match="did you mean 'radius'"):
        parse_vary("radis")
    with pytest.raises(DesignError, match="inverted"):
        parse_bounds("radius=0.5:0.3")


@pytest.fixture(scope="module")
def small_study(small_tree_file, tmp_path_factory) -> Path:
    """A study of the 4-branch test tree (2 actuators track it; cobyla)."""
    tree = small_tree_file("tree")
    folder = tmp_path_factory.mktemp("design")
    path = folder / "study.toml"
    path.write_text(f'[vessels]\nscenarios = ["{tree}"]\n', encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--vary", "lengths"], '--vary = "lengths": unknown parameter'),
        (["--count", "0"], "argument --count: must be from 1 to 64, got 0"),
        (["--count", "65"], "argument --count: must be from 1 to 64, got 65"),
        (
            ["--vary", "radius", "--bounds", "radius=0.5:0.3"],
            '--bounds = "radius=0.5:0.3": bounds inverted',
        ),
        (["--bounds", "radius=0.3:0.5"], "bounds radius, but --vary does not name it"),
        (["--min-section", "1.5"], "2 sections of at least 1.5 cm do not fit"),
        (["--population", "1"], "--population 1: must be at least 2"),
    ],
)
def test_bad_flags_exit_2_naming_the_flag(small_study, extra, message, capsys, tmp_path) -> None:
    argv = ["design", str(small_study), "--count", "2", "--out", str(tmp_path / "o"), *extra]
    if extra[0] == "--count":
        argv = ["design", str(small_study), "--out", str(tmp_path / "o"), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_the_study_and_the_count_are_required(small_study, capsys) -> None:
    assert main(["design"]) == 2
    assert "the following arguments are required: STUDY.toml" in capsys.readouterr().err
    assert main(["design", str(small_study)]) == 2
    assert "--count is required" in capsys.readouterr().err


def test_a_cohort_of_catheters_of_different_lengths_is_refused(
    small_tree_file, tmp_path, capsys
) -> None:
    short = small_tree_file("short", edit=lambda t: t.replace("length_cm = 2.0", "length_cm = 1.5"))
    long = small_tree_file("long")
    study = tmp_path / "two.toml"
    study.write_text(f'[vessels]\nscenarios = ["{short}", "{long}"]\n', encoding="utf-8")
    assert main(["design", str(study), "--count", "2", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "vessels = {short = 1.5, long = 2.0}: the vessels' catheters have different" in err


def test_a_budget_is_whole_generations_of_the_population(small_study) -> None:
    import argparse

    from catsim.cli.design import settings_from
    from catsim.sweep import load_study

    study = load_study(small_study)
    args = argparse.Namespace(
        count=2, vary="section_lengths", bounds=None, min_section=None, seed=3
    )
    one = settings_from(argparse.Namespace(**vars(args), population=3, budget=7), study)
    assert (one.population, one.generations) == (3, 2)  # 7 // 3
    # Default population for d = 1 parameter: 4 + int(3 ln 1) = 4; a budget below it: 1.
    two = settings_from(argparse.Namespace(**vars(args), population=None, budget=2), study)
    assert (two.population, two.generations) == (4, 1)


def test_one_actuator_has_no_sections_to_vary(small_study, capsys, tmp_path) -> None:
    assert main(["design", str(small_study), "--count", "1", "--out", str(tmp_path)]) == 2
    assert "one actuator has one section" in capsys.readouterr().err


def test_a_study_without_vessels_exits_2(tmp_path, capsys) -> None:
    path = tmp_path / "empty.toml"
    path.write_text('name = "x"\n', encoding="utf-8")
    assert main(["design", str(path), "--count", "2"]) == 2
    err = capsys.readouterr().err
    assert "vessels" in err and "missing" in err


# ------------------------------------------------------------------ runs


def _select_branches(
    scenario: str | Path, sections: list[float], directions: list[float] | None = None
) -> int:
    """Branches tracked with 2 actuators, these sections (and bending directions),
    through select itself."""
    from catsim.planning.selection import select
    from catsim.scenario import load_scenario, scenario_from_dict

    loaded = load_scenario(scenario)
    assert loaded.source is not None
    data = loaded.to_dict()
    data.pop("source")
    name = data.pop("name")
    data["catheter"].pop("actuator_count_min", None)
    data["catheter"].pop("actuator_count_max", None)
    data["catheter"]["actuator_counts"] = [2]
    data["catheter"]["section_lengths_cm"] = {"2": sections}
    if directions is not None:
        data["catheter"]["bending_directions_deg"] = {"2": directions}
    result = select(scenario_from_dict(data, name=name, base_dir=loaded.source.parent), workers=1)
    (row,) = result.summary()
    return row.branches_passed


def test_a_small_run_reports_a_best_design_select_confirms_and_resumes(
    small_study, small_tree_file, tmp_path, capsys
) -> None:
    out = tmp_path / "run"
    argv = ["design", str(small_study), "--count", "2", "--population", "3"]
    argv += ["--generations", "2", "--workers", "1", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    report = json.loads((out / "design.json").read_text(encoding="utf-8"))
    best, equal = report["best"], report["equal_sections"]
    assert report["evaluations"] == 1 + 3 * 2  # equal sections + population x generations
    assert equal["values"]["section_lengths_cm"] == {"2": [1.0, 1.0]}
    assert best["score"]["tracked"] >= equal["score"]["tracked"]
    sections = best["values"]["section_lengths_cm"]["2"]
    assert math.fsum(sections) == pytest.approx(2.0, rel=1e-12)
    assert min(sections) >= 0.1 - 1e-15
    # The reported numbers, tracked again with select on the scenario with those sections.
    assert best["vessels"][0]["vessel"] == "tree"
    scenario_file = Path(small_study.read_text().split('"')[1])
    assert _select_branches(scenario_file, sections) == best["vessels"][0]["passed"]
    assert f"best design {best['design']}: section lengths" in printed
    assert "improvement over equal sections" in printed
    # Never overwritten; --resume replays every candidate from the store.
    assert main(argv) == 2
    assert "give --resume to continue it or --overwrite" in capsys.readouterr().err
    assert main([*argv, "--resume", str(out)]) == 0
    err = capsys.readouterr().err
    assert "(0 units computed)" in err
    assert json.loads((out / "design.json").read_text()) == report
    # Flags left out on --resume are the stored run's.
    assert main(["design", str(small_study), "--workers", "1", "--resume", str(out)]) == 0
    assert "(0 units computed)" in capsys.readouterr().err
    assert json.loads((out / "design.json").read_text()) == report
    # A resume with other settings is refused, naming the setting.
    assert main([*argv[:-2], "--seed", "5", "--resume", str(out)]) == 2
    assert "settings.seed: 0 before, 5 now" in capsys.readouterr().err
    # catsim report on the folder prints the result again.
    assert main(["report", str(out)]) == 0
    assert f"best design {best['design']}" in capsys.readouterr().out
    # catsim sweep --resume on it names the command that continues it.
    assert main(["sweep", str(small_study), "--resume", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"holds a design run, not a sweep; continue it with 'catsim design {small_study} " in err
    assert f"--resume {out}'" in err


def _twisted(text: str) -> str:
    """The test tree twisted out of its plane, the base free to roll (3D tracking)."""
    return text.replace("root_length_cm = 1.0", "root_length_cm = 1.0\ntwist_deg = 90.0").replace(
        "[tracking]", "[tracking]\nroll = true"
    )


def test_varied_bending_directions_are_tracked_as_select_tracks_them(
    small_tree_file, tmp_path, capsys
) -> None:
    """--vary bending_directions on a 3D tree: the candidates are "2/custom" designs,
    and the best one re-run through select with its directions tracks what is reported."""
    tree = small_tree_file("twisted", edit=_twisted)
    study = tmp_path / "study.toml"
    study.write_text(f'[vessels]\nscenarios = ["{tree}"]\n', encoding="utf-8")
    out = tmp_path / "run"
    argv = ["design", str(study), "--count", "2", "--vary", "bending_directions"]
    argv += ["--population", "3", "--generations", "1", "--workers", "1", "--out", str(out)]
    assert main(argv) == 0
    assert "bending directions [" in capsys.readouterr().out
    report = json.loads((out / "design.json").read_text(encoding="utf-8"))
    candidates = [h for h in report["history"] if h["design"].startswith("g")]
    assert len(candidates) == 3
    best = report["best"]
    (row,) = best["vessels"]
    directions = best["values"]["bending_directions_deg"]["2"]
    # The planar baseline tracks fewer branches of the twisted tree (through select):
    # a bent candidate wins, and its number is not a planar stand-in's.
    planar = _select_branches(tree, [1.0, 1.0])
    (equal_row,) = report["equal_sections"]["vessels"]
    assert (equal_row["design"], equal_row["passed"]) == ("2", planar)
    assert best["design"] != "equal" and row["design"] == "2/custom" and len(directions) == 2
    assert best["values"]["section_lengths_cm"] == {"2": [1.0, 1.0]}
    assert _select_branches(tree, [1.0, 1.0], directions) == row["passed"] > planar


def test_a_base_with_several_bending_patterns_is_refused(small_tree_file, tmp_path, capsys) -> None:
    tree = small_tree_file(
        "patterns",
        edit=lambda t: t.replace(
            "actuator_count_max = 2",
            'actuator_count_max = 2\nbending_patterns = ["planar", "helical"]',
        ),
    )
    study = tmp_path / "study.toml"
    study.write_text(f'[vessels]\nscenarios = ["{tree}"]\n', encoding="utf-8")
    out = tmp_path / "o"
    assert main(["design", str(study), "--count", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert 'catheter.bending_patterns = ["planar", "helical"]: the base design has 2 designs' in err
    assert "Traceback" not in err and not out.exists()


def test_the_robust_success_reported_is_that_of_a_plain_sweep_of_the_best_design(
    small_tree_file, tmp_path, capsys
) -> None:
    """With an [uncertainty] table the design run reads the robust success of each
    candidate; a catsim sweep of a study whose one design is the best's values reports
    the same number."""
    from catsim.io.store import RunStore

    tree = small_tree_file("tree")
    table = "[uncertainty]\nmodulus_rel_sd = 0.01\nsamples = 3\nseed = 2\nreplanned = false\n"
    study = tmp_path / "study.toml"
    study.write_text(f'[vessels]\nscenarios = ["{tree}"]\n{table}', encoding="utf-8")
    out = tmp_path / "run"
    argv = ["design", str(study), "--count", "2", "--population", "2", "--generations", "1"]
    assert main([*argv, "--workers", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "robust success" in printed
    best = json.loads((out / "design.json").read_text(encoding="utf-8"))["best"]
    reported = best["score"]["robust_success"]
    assert reported is not None and best["vessels"][0]["robust_success"] == reported
    assert 0.0 < reported < 1.0  # some perturbed plans fail, some do not: a real reading
    sections = best["values"]["section_lengths_cm"]["2"]
    plain = tmp_path / "plain.toml"
    plain.write_text(
        f'[vessels]\nscenarios = ["{tree}"]\n[[designs.list]]\nname = "best"\n'
        f"actuator_counts = [2]\nsection_lengths_cm = {{2 = [{sections[0]!r}, {sections[1]!r}]}}\n"
        + table,
        encoding="utf-8",
    )
    swept = tmp_path / "swept"
    assert main(["sweep", str(plain), "--workers", "1", "--out", str(swept), "--quiet"]) == 0
    with RunStore.open(swept) as store:
        (summary,) = store.units("case").values()
    assert summary["robust_success"]["2"] == {"open_loop": reported, "replanned": None}
    assert summary["by_count"]["2"]["passed"] == best["score"]["tracked"]


@pytest.mark.slow
def test_tree_a_two_actuators_tracks_at_least_as_many_branches_as_equal_sections(
    tmp_path, capsys
) -> None:
    """The issue's acceptance: tree_a, 2 actuators; the best design re-run through select."""
    study = tmp_path / "tree_a.toml"
    study.write_text('[vessels]\nbuiltin = ["tree_a"]\n', encoding="utf-8")
    out = tmp_path / "run"
    argv = ["design", str(study), "--count", "2", "--budget", "8", "--population", "4"]
    assert main([*argv, "--workers", "2", "--out", str(out)]) == 0
    report = json.loads((out / "design.json").read_text(encoding="utf-8"))
    best, equal = report["best"], report["equal_sections"]
    assert equal["score"]["total"] == 32
    assert best["score"]["tracked"] >= equal["score"]["tracked"]
    sections = best["values"]["section_lengths_cm"]["2"]
    assert _select_branches("tree_a", sections) == best["score"]["tracked"]
    equal_sections = equal["values"]["section_lengths_cm"]["2"]
    assert _select_branches("tree_a", equal_sections) == equal["score"]["tracked"]


def _cases(folder: Path) -> dict:
    from catsim.io.store import RunStore
    from catsim.sweep.summary import without_times

    with RunStore.open(folder) as store:
        return {k: without_times(v) for k, v in store.units("case").items()}


@pytest.mark.slow
def test_serial_a_local_cluster_and_a_sigkilled_resumed_run_agree(small_study, tmp_path) -> None:
    """Same seed: the same candidates, cases and best design in this process, on a
    LocalCluster of 2, and when the run is SIGKILLed mid-generation and resumed."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import catsim
    from catsim.io.store import RunStore, StoreError

    argv = ["design", str(small_study), "--count", "2", "--population", "3"]
    argv += ["--generations", "3", "--quiet"]
    serial, cluster, killed = tmp_path / "serial", tmp_path / "cluster", tmp_path / "killed"
    assert main([*argv, "--workers", "1", "--out", str(serial)]) == 0
    assert main([*argv, "--workers", "2", "--out", str(cluster)]) == 0
    expected = json.loads((serial / "design.json").read_text(encoding="utf-8"))
    assert json.loads((cluster / "design.json").read_text(encoding="utf-8")) == expected
    assert _cases(cluster) == _cases(serial)

    env = dict(os.environ)
    source = str(Path(catsim.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([source, *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.Popen(
        [sys.executable, "-m", "catsim", *argv, "--workers", "1", "--out", str(killed)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                with RunStore.open(killed) as store:
                    if "g1.0" in store.units("candidate"):  # generation 0 done, 1 started
                        break
            except StoreError:  # not there yet, or being created
                pass
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (killed / "design.json").exists()
    assert main(["report", str(killed)]) == 2  # unfinished: says so, prints no best design
    assert main([*argv, "--workers", "1", "--out", str(killed), "--resume", str(killed)]) == 0
    assert json.loads((killed / "design.json").read_text(encoding="utf-8")) == expected
    assert _cases(killed) == _cases(serial)


def test_candidates_do_not_depend_on_other_draws_from_numpys_global_generator(
    small_study, tmp_path
) -> None:
    """CMA-ES draws from a stream of its own: draws elsewhere in the process between
    its asks (here one per finished case) leave its candidates as they were."""
    from catsim.io.store import RunStore
    from catsim.sweep import load_study
    from catsim.sweep.design import DesignSettings, base_cases, run_design

    study = load_study(small_study)
    cat = base_cases(study)[0].scenario.catheter
    base = {"length_cm": cat.length_cm, "radius_cm": 0.4, "youngs_modulus_pa": 1e8}
    settings = DesignSettings(DesignSpace.build(2, ("section_lengths",), base), 3, 2, 4)

    def candidates(folder: Path, on_case) -> dict:
        folder.mkdir()
        with RunStore.create(folder, {"kind": "test"}) as store:
            run_design(study, settings, store, on_case=on_case)
            return store.units("candidate")

    plain = candidates(tmp_path / "a", None)
    noisy = candidates(tmp_path / "b", lambda key, summary: np.random.random(5))  # noqa: NPY002
    assert noisy == plain
    assert len(plain) == 3 * 2
