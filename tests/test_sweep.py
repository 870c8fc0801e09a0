"""``catsim sweep``: the study file, its cases, the work estimate, the serial sweep, the
results folder and ``catsim report`` on it (issue 13). Cluster runs: test_dask.py."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from catsim.cli import main
from catsim.planning.records import StepRecord, TrackResult
from catsim.sweep import StudyError, load_study
from catsim.sweep.figures import pareto_front, pareto_points
from catsim.sweep.folder import is_sweep_folder, read_sweep
from catsim.sweep.run import estimate
from catsim.sweep.summary import TABLE_HEADER, headline, max_strain

NETWORK = Path(__file__).parent / "data" / "networks" / "y_network.vtp"


@pytest.fixture(scope="module")
def tree(small_tree_file) -> Path:
    return small_tree_file("tree")


def write(folder: Path, text: str, name: str = "study.toml") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------ study and cases


def test_a_grid_is_the_product_of_its_keys_in_file_order(tree, tmp_path) -> None:
    study = load_study(
        write(
            tmp_path,
            f'[vessels]\nscenarios = ["{tree}"]\n[designs]\n'
            "grid = {radius_cm = [0.3, 0.4], youngs_modulus_pa = [1e8, 2e8]}\n",
        )
    )
    assert [(d.id, dict(d.values)) for d in study.designs] == [
        ("g0", {"radius_cm": 0.3, "youngs_modulus_pa": 1e8}),
        ("g1", {"radius_cm": 0.3, "youngs_modulus_pa": 2e8}),
        ("g2", {"radius_cm": 0.4, "youngs_modulus_pa": 1e8}),
        ("g3", {"radius_cm": 0.4, "youngs_modulus_pa": 2e8}),
    ]
    # Each case is the vessel's scenario with the design applied; the seed is the file's (1).
    assert [c.key for c in study.cases] == ["g0|tree|1", "g1|tree|1", "g2|tree|1", "g3|tree|1"]
    cat = study.cases[3].scenario.catheter
    assert (cat.radius_cm, cat.youngs_modulus_pa, cat.length_cm) == (0.4, 2e8, 2.0)


def test_a_design_list_sets_counts_sections_and_limits_seeds_multiply(tree, tmp_path) -> None:
    study = load_study(
        write(
            tmp_path,
            f'seeds = [3, 4]\n[vessels]\nscenarios = ["{tree}"]\nbuiltin = ["tree_a"]\n'
            '[[designs.list]]\nname = "two"\nactuator_counts = [2]\n'
            "section_lengths_cm = {2 = [1.5, 0.5]}\nmoment_limit_Nm = 7.5\n"
            "[[designs.list]]\nactuator_count_max = 3\n",
        )
    )
    # Vessels in the order builtin, scenarios, networks; seeds innermost.
    assert [c.key for c in study.cases] == [
        "two|tree_a|3",
        "two|tree_a|4",
        "two|tree|3",
        "two|tree|4",
        "l1|tree_a|3",
        "l1|tree_a|4",
        "l1|tree|3",
        "l1|tree|4",
    ]
    two = study.cases[0].scenario
    assert two.catheter.actuator_counts == (2,)
    assert two.catheter.sections_for(2) == (1.5, 0.5)
    assert two.tracking.moment_limit_Nm == 7.5
    assert two.seed == 3 and two.vessel.branches[0].id == "00000"  # tree_a's 32 branches
    # actuator_count_max alone keeps the vessel's minimum (1).
    assert study.cases[4].scenario.catheter.actuator_counts == (1, 2, 3)


def test_without_designs_one_nominal_design_runs_each_vessel_as_it_is(tree, tmp_path) -> None:
    study = load_study(write(tmp_path, f'[vessels]\nscenarios = ["{tree}"]\n'))
    assert [c.key for c in study.cases] == ["nominal|tree|1"]
    assert study.cases[0].optimizer.name == "cobyla"  # the vessel scenario's optimiser


def test_a_network_vessel_uses_the_base_scenario(tree, tmp_path) -> None:
    study = load_study(
        write(
            tmp_path,
            f'[vessels]\nbase = "{tree}"\n[[vessels.networks]]\nname = "y"\n'
            f'files = "{NETWORK}"\nunits = "mm"\nprojection = "best_fit_plane"\n',
        )
    )
    (case,) = study.cases
    assert case.key == "nominal|y|1"
    assert len(case.scenario.vessel.branches) == 2
    assert case.scenario.tracking.spacing_cm == 0.4  # from the base scenario


def test_dry_run_counts_tasks_and_steps_by_hand(tree, tmp_path, capsys) -> None:
    path = write(
        tmp_path,
        f'[vessels]\nscenarios = ["{tree}"]\nbase = "{tree}"\n[[vessels.networks]]\nname = "y"\n'
        f'files = "{NETWORK}"\nunits = "mm"\nprojection = "best_fit_plane"\n'
        "[designs]\ngrid = {radius_cm = [0.3, 0.4]}\n",
    )
    work = estimate(load_study(path))
    # 2 designs x 2 vessels = 4 cases, 2 counts each (1, 2): 8 selections.
    # The tree (4 branches): root group, 2 pairs, 4 singles = 7 units per count;
    # the Y network (2 branches): 1 + 2 = 3. Per design: 2 x (7 + 3) = 20.
    # Steps at spacing 0.4 cm: tree branches 2.3125, 2.35, 2.4, 2.44 cm long give
    # 6, 6, 6, 7 points (25); each Y branch is 4 + 3 = 7 cm long: 18 points (36).
    assert (work.cases, work.selections, work.max_units) == (4, 8, 40)
    assert work.trajectories == 2 * 2 * (4 + 2)
    assert work.max_steps == 2 * 2 * (25 + 36)
    assert main(["sweep", str(path), "--dry-run"]) == 0
    assert capsys.readouterr().out == (
        "study: 4 cases (2 designs x 2 vessels)\n"
        "tasks: 8 selections (case x actuator count), at most 40 branch-group tasks\n"
        "work: 24 trajectories, at most 244 step problems (each branch tracked alone to "
        "its end; shared prefixes are solved once)\n"
    )


BAD_STUDIES = [
    (
        "[vessels]\nscenarios = ['{tree}']\n[designs]\ngrid = {{radius_cm = [-1.0]}}\n",
        "study.toml: designs.grid.radius_cm = -1.0: must be a positive number (cm) "
        "(design 'g0' on vessel 'tree')",
    ),
    (
        "[vessels]\nscenarios = ['{tree}']\n[designs]\ngrid = {{radius = [1.0]}}\n",
        "study.toml: designs.grid.radius: unknown key; did you mean 'radius_cm'? allowed here: ",
    ),
    (
        "[vessels]\nscenarios = ['{tree}']\n[[designs.list]]\nname = 'x'\n"
        "section_lengths_cm = {{2 = [1.0, 0.5]}}\n",
        "study.toml: designs.list[0].section_lengths_cm.2 = [1.0, 0.5]: sections sum to 1.5 cm "
        "but catheter.length_cm is 2 cm",
    ),
    (
        "[vessels]\nbuiltin = ['tree_c']\n",
        'study.toml: vessels.builtin[0] = "tree_c": unknown scenario: not a built-in name',
    ),
    ("[vessels]\nbuiltin = []\n", "study.toml: vessels: names no vessel"),
    ("seeds = [1, -2]\n[vessels]\nbuiltin = ['tree_a']\n", "study.toml: seeds = [1, -2]: must be"),
    (
        "[vessels]\nbuiltin = ['tree_a']\n[optimizer]\nname = 'gaa'\n",
        "study.toml: optimizer.name = \"gaa\": unknown optimizer 'gaa' (did you mean 'ga'?)",
    ),
    (
        "[vessels]\nnetworks = [{{files = 'a.vtp'}}]\n",
        "study.toml: vessels.base: required with networks",
    ),
    (
        "[vessels]\nbuiltin = ['tree_a']\n[uncertainty]\nmodulus = 0.1\n",
        "study.toml: uncertainty.modulus: unknown key; did you mean 'modulus_rel_sd'? allowed "
        "here: modulus_rel_sd, radius_rel_sd,",
    ),
    (
        "[vessels]\nscenarios = ['{tree}']\n[[designs.list]]\nname = 'a'\n[[designs.list]]\n"
        "name = 'a'\n",
        "study.toml: designs.list[1].name = \"a\": design 'a' is already defined",
    ),
]


@pytest.mark.parametrize(("text", "message"), BAD_STUDIES)
def test_a_bad_study_names_file_field_value_and_reason(tree, tmp_path, text, message) -> None:
    path = write(tmp_path, text.format(tree=tree))
    with pytest.raises(StudyError) as info:
        load_study(path)
    assert str(info.value).startswith(str(tmp_path / message))


def test_a_bad_study_is_exit_status_2_with_one_line(tmp_path, capsys) -> None:
    path = write(tmp_path, "[vessels]\nbuiltin = ['tree_a']\nextra = 1\n")
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"catsim sweep: error: {path}: vessels.extra: unknown key; "
        "allowed here: builtin, scenarios, networks, base\n"
    )


# ------------------------------------------------------------------ summaries


def _step(moments: tuple[float, ...]) -> StepRecord:
    return StepRecord(
        step=1,
        target_arc=0.2,
        target=(0.0, 0.2),
        moments=moments,
        moment_change=moments,
        insertion_step=0.2,
        depth=0.2,
        tip=(0.0, 0.2),
        tip_heading=0.0,
        d_tip=0.0,
        d_body_mean=0.0,
        d_body_max=0.0,
        objective=0.0,
        evaluations=1,
        time_s=0.0,
    )


def test_max_strain_is_r_m_over_ei_at_the_method_check_value() -> None:
    # method.md section 0: r = 0.4 cm, E = 1e8 Pa: EI = 0.020106 N m^2; M = 5 N m gives
    # kappa = 248.7 1/m, so the surface strain is 0.004 m x 248.7 1/m = 0.9947.
    ei = math.pi * 0.004**4 / 4 * 1e8
    track = TrackResult("0", 2, 2, [_step((1.0, -2.0)), _step((-5.0, 3.0))])
    assert max_strain(track, 0.4, ei) == pytest.approx(0.004 * 5.0 / 0.020106193, rel=1e-7)
    assert max_strain(TrackResult("0", 2, 2), 0.4, ei) == 0.0


def test_the_headline_is_the_selected_count_or_the_best() -> None:
    rows = {
        "1": {"passed": 1, "total": 4, "max_strain": 0.1},
        "2": {"passed": 4, "total": 4, "max_strain": 0.2},
        "3": {"passed": 4, "total": 4, "max_strain": 0.3},
    }
    assert headline({"by_count": rows, "selected": 2}) == (1.0, 2, 0.2)
    rows["2"]["passed"] = rows["3"]["passed"] = 3
    assert headline({"by_count": rows, "selected": None}) == (0.75, None, 0.2)


def test_the_pareto_front_keeps_the_undominated_design_counts() -> None:
    summaries = {
        "a": {"design": "a", "by_count": {"1": {"passed": 1, "total": 4}}},
        "b": {"design": "b", "by_count": {"1": {"passed": 2, "total": 4}}},
        "c": {
            "design": "c",
            "by_count": {"2": {"passed": 2, "total": 4}, "3": {"passed": 4, "total": 4}},
        },
    }
    points = pareto_points(summaries)
    assert points == {("a", 1): 0.25, ("b", 1): 0.5, ("c", 2): 0.5, ("c", 3): 1.0}
    # a is beaten by b at one actuator; c at 2 adds nothing over b at 1.
    assert pareto_front(points) == [("b", 1), ("c", 3)]


# ------------------------------------------------------------------ the serial sweep


@pytest.fixture(scope="module")
def swept(tree, tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    study = write(
        folder,
        f'name = "tiny"\n[vessels]\nscenarios = ["{tree}"]\n[designs]\n'
        "grid = {radius_cm = [0.3, 0.4]}\n",
    )
    out = folder / "out"
    status = main(["sweep", str(study), "--workers", "1", "--out", str(out), "--quiet"])
    return study, out, status


def test_a_serial_sweep_prints_the_design_by_vessel_table(swept, capsys) -> None:
    _, out, status = swept
    assert status == 0
    record = read_sweep(out)
    assert record.complete and record.order == ["g0|tree|1", "g1|tree|1"]
    for summary in record.summaries.values():
        # The tiny tree needs two actuators (conftest.small_tree_toml).
        assert summary["selected"] == 2
        assert summary["by_count"]["2"]["passed"] == summary["by_count"]["2"]["total"] == 4
    with (out / "sweep.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == TABLE_HEADER
    assert [r[:5] for r in rows[1:]] == [
        ["g0", "tree", "1", "100 %", "2"],
        ["g1", "tree", "1", "100 %", "2"],
    ]
    for name in ("heatmap", "pareto"):
        assert (out / "figures" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (out / "figures" / f"{name}.svg").read_bytes()[:400]


def test_report_on_a_sweep_folder_rebuilds_table_and_figures(swept, capsys) -> None:
    _, out, _ = swept
    assert is_sweep_folder(out)
    (out / "sweep.csv").unlink()
    (out / "figures" / "pareto.svg").unlink()
    assert main(["report", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].split(" | ")[:3] == ["design", "vessel", "seed"]
    assert [line.split("|")[0].strip() for line in printed[2:]] == ["g0", "g1"]
    assert (out / "sweep.csv").is_file() and (out / "figures" / "pareto.svg").is_file()


def test_a_sweep_folder_is_never_silently_overwritten(swept, capsys) -> None:
    study, out, _ = swept
    before = (out / "results.sqlite").read_bytes()
    assert main(["sweep", str(study), "--workers", "1", "--out", str(out)]) == 2
    assert "holds the results of an earlier run; give --resume" in capsys.readouterr().err
    assert (out / "results.sqlite").read_bytes() == before


def test_resuming_a_finished_sweep_computes_nothing(swept, capsys) -> None:
    study, out, _ = swept
    assert main(["sweep", str(study), "--workers", "1", "--resume", str(out)]) == 0
    assert "(0 units computed" in capsys.readouterr().err


def test_resuming_with_another_study_names_the_difference(swept, tmp_path, capsys) -> None:
    study, out, _ = swept
    other = write(tmp_path, study.read_text().replace("0.3, 0.4", "0.3, 0.5"))
    assert main(["sweep", str(other), "--workers", "1", "--resume", str(out)]) == 2
    err = capsys.readouterr().err
    assert "was made with other settings" in err and "radius_cm: 0.4 before, 0.5 now" in err


def test_the_readme_study_example_is_a_valid_study(tmp_path, capsys) -> None:
    import re

    from network_oracle import AORTA

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text(encoding="utf-8")
    (study,) = re.findall(
        r"## Design studies and running on a cluster.*?```toml\n(.*?)```", text, re.S
    )
    # Its paths are relative to a study file in the repository's top folder.
    study = (
        study.replace('"scenarios/', f'"{root}/scenarios/')
        .replace('"examples/', f'"{root}/examples/')
        .replace('"../shared/data/vmtk-aorta/aorta-centerline.vtp"', f'"{AORTA}"')
    )
    path = write(tmp_path, study)
    assert main(["sweep", str(path), "--dry-run"]) == 0
    # 2 radii x 2 count ranges = 4 grid designs, 1 listed; 3 vessels; 2 seeds.
    assert capsys.readouterr().out.startswith(
        "sections: 30 cases (5 designs x 3 vessels x 2 seeds)"
    )


def test_a_sweep_folder_is_not_taken_for_a_select_run_and_back(
    swept, tree, tmp_path, capsys
) -> None:
    study, out, _ = swept
    assert main(["select", "--resume", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"catsim select: error: --resume '{out}' holds a sweep; continue it with "
        f"'catsim sweep STUDY.toml --resume {out}'\n"
    )
    assert main(["plot", str(out)]) == 2
    assert (
        f"{out} holds a sweep: 'catsim report {out}' draws its figures" in capsys.readouterr().err
    )
    selection = tmp_path / "sel"
    assert main(["select", "--tree", str(tree), "--workers", "1", "--out", str(selection)]) == 0
    capsys.readouterr()
    assert main(["sweep", str(study), "--resume", str(selection)]) == 2
    assert f"--resume '{selection}' holds a selection run, not a sweep" in capsys.readouterr().err
