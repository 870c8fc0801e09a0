"""A sweep case is the selection ``select`` runs (issue 13 design debt): the monotone
staging, impassable branches and bending patterns included, so that its numbers (the
plan digest) equal ``select``'s on the same scenario."""

from __future__ import annotations

from pathlib import Path

from catsim.cli import main
from catsim.planning.selection import select
from catsim.sweep import load_study
from catsim.sweep.folder import read_sweep
from catsim.sweep.summary import plan_digest

NETWORKS = Path(__file__).parent / "data" / "networks"


def sweep_and_select(study: Path, out: Path) -> list[tuple[dict, object]]:
    """Each case's stored summary beside ``select`` run serially on its scenario."""
    assert main(["sweep", str(study), "--workers", "1", "--out", str(out), "--quiet"]) == 0
    summaries = read_sweep(out).summaries
    pairs = []
    for case in load_study(study).cases:
        result = select(case.scenario, optimizer=case.optimizer, seed=case.seed, workers=1)
        pairs.append((summaries[case.key], result))
    return pairs


def test_tree_a_with_two_actuators_gets_the_monotone_staging(tmp_path, capsys) -> None:
    study = tmp_path / "study.toml"
    study.write_text(
        '[vessels]\nbuiltin = ["tree_a"]\n[[designs.list]]\nname = "n12"\n'
        "actuator_counts = [1, 2]\n",
        encoding="utf-8",
    )
    ((summary, result),) = sweep_and_select(study, tmp_path / "out")
    # 23 of 32 with 2n hinted by n (README); the sweep's own walk, without it, gave 22.
    assert summary["by_count"]["2"]["passed"] == 23
    assert summary["by_count"]["1"]["passed"] == 1
    assert summary["plan_digest"] == plan_digest(result)


def test_a_lumen_case_fails_its_impassable_branch_as_select_does(tmp_path, capsys) -> None:
    # The Y network with the right branch narrowed to 0.9 mm at its end: a catheter of
    # radius 1 mm cannot pass it (rho <= r + m, method.md section 8), the left one it can.
    rows = (NETWORKS / "y_network_line_id.csv").read_text(encoding="utf-8").splitlines()
    out_rows = [rows[0]]
    right = [r for r in rows[1:] if r.startswith("right,")]
    for r in rows[1:]:
        if r.startswith("right,"):
            k = right.index(r)
            radius = 4.0 - 3.1 * k / (len(right) - 1)
            r = ",".join([*r.split(",")[:4], repr(radius)])
        out_rows.append(r)
    (tmp_path / "y.csv").write_text("\n".join(out_rows) + "\n", encoding="utf-8")
    study = tmp_path / "study.toml"
    study.write_text(
        '[vessels]\nbase = "tree_a"\n[[vessels.networks]]\nname = "y"\nfiles = "y.csv"\n'
        'units = "mm"\nprojection = "best_fit_plane"\n'
        '[[designs.list]]\nname = "thin"\nradius_cm = 0.1\nactuator_counts = [1, 2]\n',
        encoding="utf-8",
    )
    ((summary, result),) = sweep_and_select(study, tmp_path / "out")
    assert result.scenario.uses_lumen
    tracks = result.tracks[1]
    failed = {b: t.failure.broken for b, t in tracks.items() if t.failure is not None}
    assert failed.get("right") == ("impassable",)
    assert summary["by_count"]["1"]["total"] == 2
    assert summary["plan_digest"] == plan_digest(result)
