"""Seed robustness of a selection (issue 14 item 6; catsim.planning.seeds)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from catsim.planning.designs import Design
from catsim.planning.records import SelectionResult, StepFailure, TrackResult
from catsim.planning.seeds import SeedsResult, parse_seeds, select_seeds
from catsim.planning.selection import select
from catsim.scenario import load_scenario


@pytest.fixture(scope="module")
def tree_a():
    return load_scenario("tree_a")


def test_parse_seeds():
    assert parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert parse_seeds("0,3,7") == (0, 3, 7)
    assert parse_seeds(" 0-2, 9 ") == (0, 1, 2, 9)
    assert parse_seeds("5") == (5,)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("4-1", "--seeds: the range '4-1' runs backwards in '4-1'"),
        ("a", "--seeds: expected seeds as a range 0-4 or a list 0,3,7 of integers >= 0, got 'a'"),
        ("-1", "--seeds: expected seeds as a range 0-4 or a list 0,3,7 of integers >= 0, got '-1'"),
        ("", "--seeds: expected seeds as a range 0-4 or a list 0,3,7 of integers >= 0, got ''"),
        ("1,0-2", "--seeds: seed 1 is given twice in '1,0-2'"),
        ("0-100", "--seeds: at most 100 seeds, got more in '0-100'"),
    ],
)
def test_parse_seeds_refuses(text, message):
    with pytest.raises(ValueError) as info:
        parse_seeds(text)
    assert str(info.value) == message


def _run(scenario, seed, passed):
    """A SelectionResult of designs 1 and 2 where ``passed[d]`` lists the tracked branches."""
    ids = [b.id for b in scenario.vessel.branches]
    result = SelectionResult(scenario, "ga", {}, seed, (1, 2), True, 1)
    for d in (1, 2):
        result.tracks[Design(d)] = {}
        for b in ids:
            t = TrackResult(b, d, 0)
            if b not in passed[d]:
                t.failure = StepFailure(1, 0.0, 1.0, 1.0, 1.0, ("d_tip",), (0.0,), 1, 0.0)
            result.tracks[Design(d)][b] = t
    return result


def test_union_of_certificates_selects_what_no_seed_selects_alone(tree_a):
    ids = [b.id for b in tree_a.vessel.branches]
    half = len(ids) // 2
    # Seed 0 tracks the first half with 1 actuator, seed 1 the second half: neither
    # selects 1 alone, together they certify every branch. 2 actuators: all, seed 0 only.
    runs = [
        _run(tree_a, 0, {1: set(ids[:half]), 2: set(ids)}),
        _run(tree_a, 1, {1: set(ids[half:]), 2: set()}),
    ]
    result = SeedsResult((0, 1), runs)
    assert result.per_seed_selected() == [Design(2), None]
    assert result.selected_design == Design(1)
    shares = result.shares(Design(1))
    assert all(shares[b] == 0.5 for b in ids)
    assert all(v == 0.5 for v in result.shares(Design(2)).values())
    assert result.certificate(Design(1), ids[0])[0] == 0
    assert result.certificate(Design(1), ids[-1])[0] == 1
    rows = result.summary()
    assert [(r.n, r.branches_passed) for r in rows] == [(1, len(ids)), (2, len(ids))]
    data = result.to_dict()
    assert data["selected"] == "1"
    assert data["per_seed_selected"] == ["2", None]
    assert data["designs"]["1"]["branches_passed_by_seed"] == [half, len(ids) - half]
    assert data["designs"]["1"]["certified_by_seed"][ids[-1]] == 1


def test_a_branch_no_seed_tracks_is_lost(tree_a):
    ids = [b.id for b in tree_a.vessel.branches]
    runs = [_run(tree_a, s, {1: set(ids[1:]), 2: set(ids[1:])}) for s in (3, 4)]
    result = SeedsResult((3, 4), runs)
    assert result.selected_design is None
    assert result.shares(Design(1))[ids[0]] == 0.0
    assert result.certificate(Design(2), ids[0]) is None


def test_seeds_reproduce_single_runs_whatever_the_workers(tree_a):
    kw = {"actuator_counts": [1, 2], "optimizer": "ga", "max_evaluations": 200}
    serial = select_seeds(tree_a, [0, 1], workers=1, **kw)
    pooled = select_seeds(tree_a, [0, 1], workers=2, **kw)
    alone = select(tree_a, seed=1, workers=1, **kw)

    def plans(run):
        return {
            (str(d), b): [s.moment_change for s in t.steps]
            for d, by in run.tracks.items()
            for b, t in by.items()
        }

    assert [plans(r) for r in serial.runs] == [plans(r) for r in pooled.runs]
    assert plans(serial.runs[1]) == plans(alone)
    assert serial.to_dict() == pooled.to_dict()


def test_select_seeds_refuses_no_or_repeated_seeds(tree_a):
    with pytest.raises(ValueError, match="give one seed at least"):
        select_seeds(tree_a, [])
    with pytest.raises(ValueError, match=r"a seed is given twice in \[1, 1\]"):
        select_seeds(tree_a, [1, 1])


def _cli(*argv, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "catsim", *argv], capture_output=True, text=True, cwd=cwd
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--seeds", "x"], "--seeds: expected seeds as a range 0-4"),
        (["--seeds", "1", "--seed", "2"], "--seed and --seeds exclude each other"),
    ],
)
def test_cli_refuses_bad_seeds(tmp_path, argv, message):
    done = _cli("select", "--tree", "tree_a", "--out", str(tmp_path / "out"), *argv)
    assert done.returncode == 2
    assert message in done.stderr
    assert not (tmp_path / "out").exists()


def test_cli_seeds_writes_each_seed_and_the_union(tmp_path):
    out = tmp_path / "out"
    done = _cli(
        "select", "--tree", "tree_a", "--actuators", "1", "--seeds", "0,2", "--opt",
        "max_evaluations=100", "--out", str(out), "--quiet", "--workers", "1",
    )  # fmt: skip
    assert done.returncode in (0, 3), done.stderr
    data = json.loads((out / "seeds.json").read_text())
    assert data["seeds"] == [0, 2]
    assert (out / "seed-0" / "results.json").is_file()
    assert (out / "seed-2" / "results.json").is_file()
    per_seed = [json.loads((out / f"seed-{s}" / "results.json").read_text()) for s in (0, 2)]
    assert [r["seed"] for r in per_seed] == [0, 2]
    tracked = [{b for b, t in r["tracks"]["1"].items() if t["success"]} for r in per_seed]
    shares = data["designs"]["1"]["share_of_seeds"]
    for b, v in shares.items():
        assert v == ((b in tracked[0]) + (b in tracked[1])) / 2
    assert "some seed's plan tracks it" in done.stdout
