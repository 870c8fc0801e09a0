"""Robustness under uncertainty (issue 13, item 3): the ``[uncertainty]`` table, the
Wilson interval, the open-loop and re-planned readings of a sweep, against values the
tests compute themselves (hand values, the documented sampling rule redrawn with
NumPy and SciPy, the nominal plans replayed through the NumPy reference)."""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from catsim.cli import main
from catsim.io.store import RunStore
from catsim.planning.selection import select
from catsim.planning.tracking import Tracker
from catsim.sweep import load_study
from catsim.sweep.folder import read_sweep
from catsim.sweep.run import run_sweep
from catsim.sweep.summary import plan_digest, without_times
from catsim.sweep.uncertainty import wilson_interval
from catsim.testing import reference as ref


@pytest.fixture(scope="module")
def tree(small_tree_file) -> Path:
    return small_tree_file("tree")


def write(folder: Path, text: str) -> Path:
    path = folder / "study.toml"
    path.write_text(text, encoding="utf-8")
    return path


def sweep(study: Path, out: Path, *extra: str) -> dict:
    assert main(["sweep", str(study), "--out", str(out), "--quiet", *extra]) == 0
    return read_sweep(out).summaries


# ------------------------------------------------------------------ Wilson interval


def test_the_wilson_interval_matches_hand_computed_values() -> None:
    # z = 1.959964, z^2 = 3.841459; n = 10: 1 + z^2/n = 1.3841459.
    # k = 0: centre = half = (z^2/20) / 1.3841459, so the upper end is
    #        (z^2/10) / 1.3841459 = 0.3841459 / 1.3841459 = 0.277533 -> [0, 0.277533].
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.277533), abs=1e-6)
    # k = 5: centre 0.5, half = z sqrt(0.025 + 0.00960365) / 1.3841459
    #        = 1.959964 * 0.1860206 / 1.3841459 = 0.263407 -> [0.236593, 0.763407].
    assert wilson_interval(5, 10) == pytest.approx((0.236593, 0.763407), abs=1e-6)
    # k = 10: the mirror of k = 0.
    assert wilson_interval(10, 10) == pytest.approx((0.722467, 1.0), abs=1e-6)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_the_pareto_front_uses_the_robust_success_when_present() -> None:
    from catsim.sweep.figures import pareto_front, pareto_points, robust_reading

    def case(design: str, robust: dict) -> dict:
        rows = {n: {"passed": 4, "total": 4} for n in robust}
        return {"design": design, "by_count": rows, "robust_success": robust}

    def p(open_loop: float, replanned: float) -> dict:
        return {"open_loop": open_loop, "replanned": replanned}

    summaries = {
        "a|v|0": case("a", {"1": p(0.5, 0.75), "2": p(0.9, 1.0)}),
        "a|w|0": case("a", {"1": p(0.3, 0.25), "2": p(0.7, 1.0)}),
        "b|v|0": case("b", {"1": p(0.6, 0.5)}),
        "b|w|0": case("b", {"1": p(0.6, 0.7)}),
    }
    assert robust_reading(summaries) == "replanned"
    # Means over the cases: a1 = (0.75 + 0.25) / 2 = 0.5, a2 = 1.0, b1 = 0.6.
    points = pareto_points(summaries)
    assert points == pytest.approx({("a", 1): 0.5, ("a", 2): 1.0, ("b", 1): 0.6})
    assert pareto_front(points) == [("b", 1), ("a", 2)]
    summaries["b|w|0"]["robust_success"]["1"]["replanned"] = None
    assert robust_reading(summaries) == "open_loop"
    assert pareto_points(summaries)[("a", 2)] == pytest.approx(0.8)  # (0.9 + 0.7) / 2
    del summaries["b|w|0"]["robust_success"]
    assert robust_reading(summaries) is None
    assert pareto_points(summaries)[("a", 2)] == 1.0  # the share of branches tracked


# ------------------------------------------------------------------ the table


BAD = [
    ("modulus_rel_sd = -0.1", "uncertainty.modulus_rel_sd = -0.1: must be >= 0"),
    ("radius_rel_sd = 0.4", "uncertainty.radius_rel_sd = 0.4: must be below 1/3"),
    ("samples = 0", "uncertainty.samples = 0: must be an integer from 1 to 10000"),
    ("samples = 10001", "uncertainty.samples = 10001: must be an integer from 1 to 10000"),
    ("samples = 2.5", "uncertainty.samples = 2.5: must be an integer from 1 to 10000"),
    (
        "modulus_sd = 0.1",
        "uncertainty.modulus_sd: unknown key; did you mean 'modulus_rel_sd'? allowed here: ",
    ),
    ("centerline_correlation_cm = 0", "uncertainty.centerline_correlation_cm = 0: must be > 0"),
    ('replanned = "yes"', 'uncertainty.replanned = "yes": must be true or false'),
    ("moment_offset_sd_Nm = nan", "uncertainty.moment_offset_sd_Nm = nan: must be a finite"),
]


@pytest.mark.parametrize(("line", "message"), BAD)
def test_bad_uncertainty_values_exit_2_naming_file_field_value(
    tmp_path, capsys, line, message
) -> None:
    path = write(tmp_path, f'[vessels]\nbuiltin = ["tree_a"]\n[uncertainty]\n{line}\n')
    assert main(["sweep", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"catsim sweep: error: {path}: {message}"), err
    assert err.count("\n") == 1


def test_the_dry_run_counts_the_robustness_tasks(tree, tmp_path, capsys) -> None:
    path = write(
        tmp_path,
        f'[vessels]\nscenarios = ["{tree}"]\n[uncertainty]\nmodulus_rel_sd = 0.1\nsamples = 7\n',
    )
    assert main(["sweep", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    # 1 case, 2 counts, 4 branches: 7 x 2 x 4 = 56 open-loop plans; 7 re-planned
    # selections of 2 counts each (14 root tasks), each as large as the nominal one.
    assert "robustness: 7 samples per case: 56 open-loop plan executions (evaluation only), " in out
    assert "7 re-planned selections (14 root tasks, at most " in out


# ------------------------------------------------------------------ zero spreads


def test_zero_spreads_give_the_nominal_result_exactly(tree, tmp_path, capsys) -> None:
    study = write(
        tmp_path,
        f'[vessels]\nscenarios = ["{tree}"]\n[uncertainty]\nsamples = 3\nseed = 5\n',
    )
    (summary,) = sweep(study, tmp_path / "out", "--workers", "1").values()
    case = load_study(study).cases[0]
    nominal = select(case.scenario, optimizer=case.optimizer, seed=case.seed, workers=1)
    assert summary["plan_digest"] == plan_digest(nominal)
    robust = summary["robust"]
    # Re-planned: every sample's plans are the nominal plans, number for number.
    assert robust["sample_plan_digests"] == [plan_digest(nominal)] * 3
    for n in (1, 2):
        tracks = nominal.tracks[n]
        for reading in ("open_loop", "replanned"):
            branches = robust["by_design"][str(n)][reading]["branches"]
            # Every sample succeeds exactly where the nominal plan succeeded.
            assert {b: v["successes"] for b, v in branches.items()} == {
                b: 3 * t.success for b, t in tracks.items()
            }
        share = sum(t.success for t in tracks.values()) / len(tracks)
        assert summary["robust_success"][str(n)] == {"open_loop": share, "replanned": share}
    assert 0 < sum(t.success for t in nominal.tracks[1].values()) < 4  # not a trivial case
    # The report: the robust columns for the selected design (2 actuators, every branch
    # 3 / 3). Wilson for 3 of 3: 1 + z^2/3 = 2.280486, centre (1 + z^2/6) / 2.280486 =
    # 0.719252, half (z^2/6) / 2.280486 = 0.280749: [0.438503, 1].
    capsys.readouterr()
    assert main(["report", str(tmp_path / "out")]) == 0
    header, _, row = capsys.readouterr().out.splitlines()[:3]
    assert [c.strip() for c in header.split(" | ")[-2:]] == [
        "robust open loop",
        "robust re-planned",
    ]
    assert [c.strip() for c in row.split(" | ")[-2:]] == ["1.00; worst 1.00 [0.44, 1.00]"] * 2
    assert wilson_interval(3, 3) == pytest.approx((0.438503, 1.0), abs=1e-6)
    # robust.csv: one row per (count, branch, reading), 2 counts x 4 branches x 2 readings.
    import csv

    with (tmp_path / "out" / "robust.csv").open(newline="", encoding="utf-8") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 16
    row = next(r for r in table if r["count"] == "2" and r["reading"] == "replanned")
    assert (row["successes"], row["samples"], row["probability"]) == ("3", "3", "1.0")


# ------------------------------------------------------------------ a stiffness spread


def by_reference(tracker: Tracker, track, ei: float) -> bool:
    """The nominal plan replayed through the NumPy reference with bending stiffness
    ``ei``: every step's tip distance and largest body distance within the thresholds."""
    if not track.success:
        return False
    settings = tracker.settings
    lengths = np.asarray(tracker.catheter.section_lengths) / 100.0
    vertices = np.asarray(tracker.path.points) / 100.0
    access = tracker.access / 100.0
    count = settings.body_samples
    samples = (np.arange(count) + 0.5) * (lengths.sum() / count)  # the grid scheme
    d = vertices[1] - vertices[0]
    base, heading, depth = vertices[0], math.atan2(d[1], d[0]), 0.0
    moments = np.zeros(lengths.size)
    for step in track.steps:
        action = np.array([*step.moment_change, step.insertion_step / 100.0])
        target = access + step.target_arc / 100.0
        out = ref.reference_evaluate(
            lengths, ei, vertices, moments, depth, base, heading, target, samples,
            action[None, :], settings.gamma, str(settings.base_motion),
        )  # fmt: skip
        if out["d_tip"][0] * 100.0 > settings.tip_threshold_cm:
            return False
        if out["d_body_max"][0] * 100.0 > settings.body_threshold_cm:
            return False
        base, heading = ref.reference_base_after(
            vertices, depth, base, heading, action[-1], target, str(settings.base_motion)
        )
        moments = moments + action[:-1]
        depth += action[-1]
    return True


def test_a_stiffness_spread_open_loop_agrees_with_a_direct_computation(tree, tmp_path) -> None:
    samples, seed, sd = 12, 11, 0.3
    study = write(
        tmp_path,
        f'[vessels]\nscenarios = ["{tree}"]\n[uncertainty]\nmodulus_rel_sd = {sd}\n'
        f"samples = {samples}\nseed = {seed}\nreplanned = false\n",
    )
    (summary,) = sweep(study, tmp_path / "out", "--workers", "1").values()
    case = load_study(study).cases[0]
    scenario = case.scenario
    nominal = select(scenario, optimizer=case.optimizer, seed=case.seed, workers=1)
    assert summary["plan_digest"] == plan_digest(nominal)
    assert scenario.tracking.moment_limit_Nm is None and scenario.tracking.strain_max is None

    # The documented rule: u from stream (j, 0), z = Phi^-1(Phi(-3) + u (Phi(3) - Phi(-3))),
    # Phi from the error function, its inverse by bisection (no code of catsim's).
    def phi(x: float) -> float:
        return 0.5 * math.erfc(-x / math.sqrt(2.0))

    def phi_inv(q: float) -> float:
        lo, hi = -10.0, 10.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if phi(mid) < q else (lo, mid)
        return 0.5 * (lo + hi)

    moduli = []
    for j in range(samples):
        u = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(j, 0))).random()
        z = phi_inv(phi(-3.0) + u * (phi(3.0) - phi(-3.0)))
        moduli.append(scenario.catheter.youngs_modulus_pa * (1.0 + sd * z))
    r = scenario.catheter.radius_cm / 100.0
    total = 0
    for n in (1, 2):
        got = summary["robust"]["by_design"][str(n)]["open_loop"]["branches"]
        for branch in scenario.vessel.branches:
            tracker = Tracker.from_scenario(scenario, n, branch, None)
            track = nominal.tracks[n][branch.id]
            k = sum(by_reference(tracker, track, e * math.pi * r**4 / 4.0) for e in moduli)
            assert got[branch.id]["successes"] == k, (n, branch.id)
            assert got[branch.id]["samples"] == samples
            low, high = wilson_interval(k, samples)
            assert (got[branch.id]["low"], got[branch.id]["high"]) == pytest.approx((low, high))
            total += k
    assert 0 < total < samples * 8  # the spread decides some samples, not all
    assert "replanned" not in summary["robust"]["by_design"]["2"]
    assert summary["robust_success"]["2"]["replanned"] is None


# ------------------------------------------------------------------ reproducible, resumable


SPREAD = (
    "[uncertainty]\nmodulus_rel_sd = 0.1\nradius_rel_sd = 0.05\nsection_length_rel_sd = 0.1\n"
    "moment_gain_rel_sd = 0.1\nmoment_offset_sd_Nm = 0.02\ncenterline_amplitude_cm = 0.05\n"
    "centerline_correlation_cm = 1.5\nsamples = 3\nseed = 2\n"
)


def test_every_spread_is_reproducible_serial_equals_local_cluster_and_resumes(
    tree, tmp_path
) -> None:
    study = write(tmp_path, f'[vessels]\nscenarios = ["{tree}"]\n{SPREAD}')
    serial = sweep(study, tmp_path / "serial", "--workers", "1")
    again = sweep(study, tmp_path / "again", "--workers", "1")
    cluster = sweep(study, tmp_path / "cluster", "--workers", "2")
    (key,) = serial
    assert without_times(serial[key]) == without_times(again[key]) == without_times(cluster[key])
    robust = serial[key]["robust"]
    # Perturbed samples re-plan to other plans than the nominal ones.
    assert all(d != serial[key]["plan_digest"] for d in robust["sample_plan_digests"])
    # A sweep stopped after some samples: drop the case and some samples from a copy of
    # the store, resume, and get the same summary, computing only what was dropped.
    folder = tmp_path / "resumed"
    folder.mkdir()
    with RunStore.create(folder, load_study(study).header()) as store:
        with sqlite3.connect(tmp_path / "serial" / "results.sqlite") as db:
            rows = db.execute("SELECT kind, key, value FROM units").fetchall()
        import json

        for kind, k, value in rows:
            if kind == "case" or k.endswith("/s2") or "/s2/" in k or k.endswith("/s1"):
                continue
            store.put(kind, k, json.loads(value))
        outcome = run_sweep(load_study(study), store)
        assert outcome.complete
        assert 0 < outcome.computed_units
    resumed = read_sweep(folder).summaries[key]
    assert without_times(resumed) == without_times(serial[key])


# ------------------------------------------------------------------ the draws


def test_a_sample_moves_the_vessel_by_the_documented_field_and_shared_prefixes_alike(
    tree,
) -> None:
    from catsim.scenario import load_scenario
    from catsim.sweep.uncertainty import Uncertainty, perturbed_scenario

    scenario = load_scenario(tree)
    spec = Uncertainty(centerline_amplitude_cm=0.2, centerline_correlation_cm=1.5, seed=9)
    moved = perturbed_scenario(spec, 4, scenario)
    assert moved.catheter == scenario.catheter
    # The field, redrawn from the rule: stream (4, 2); W, b, V in this order; F = 64.
    g = np.random.default_rng(np.random.SeedSequence(9, spawn_key=(4, 2)))
    w = g.standard_normal((64, 2)) / 1.5
    b = g.uniform(0.0, 2.0 * math.pi, 64)
    v = g.standard_normal((64, 2))

    def f(x: np.ndarray) -> np.ndarray:
        return math.sqrt(2.0 / 64) * np.cos(x @ w.T + b) @ v

    x0 = scenario.vessel.branches[0].points[0]
    for before, after in zip(scenario.vessel.branches, moved.vessel.branches, strict=True):
        expected = before.points + 0.2 * (f(before.points) - f(x0[None, :]))
        assert np.allclose(after.points, expected, rtol=0, atol=1e-12)
        assert np.array_equal(after.points[0], before.points[0])  # the insertion point stays
        assert np.max(np.abs(after.points - before.points)) > 1e-3  # and the rest moves
    # Branches that share vertices share them bitwise after the move (shared prefixes).
    a, c = (b.points for b in scenario.vessel.branches[:2])
    common = int(np.flatnonzero(np.any(a[: len(c)] != c[: len(a)], axis=1))[0])
    assert common >= 2  # the root segment and more
    a2, c2 = (b.points for b in moved.vessel.branches[:2])
    assert np.array_equal(a2[:common], c2[:common])


def test_a_sample_catheter_follows_the_rule_and_keeps_its_length(tree) -> None:
    from statistics import NormalDist

    from catsim.scenario import load_scenario
    from catsim.sweep.uncertainty import Uncertainty, perturbed_scenario

    scenario = load_scenario(tree)
    spec = Uncertainty(modulus_rel_sd=0.1, radius_rel_sd=0.05, section_length_rel_sd=0.2, seed=3)
    cat = perturbed_scenario(spec, 1, scenario).catheter
    u = np.random.default_rng(np.random.SeedSequence(3, spawn_key=(1, 0))).random(66)
    nd = NormalDist()
    z = [nd.inv_cdf(nd.cdf(-3) + x * (nd.cdf(3) - nd.cdf(-3))) for x in u[:4]]
    nominal = scenario.catheter
    assert cat.youngs_modulus_pa == pytest.approx(nominal.youngs_modulus_pa * (1 + 0.1 * z[0]))
    assert cat.radius_cm == pytest.approx(nominal.radius_cm * (1 + 0.05 * z[1]))
    # Two sections of 1 cm each moved by 20 % sd, then scaled to the 2 cm length.
    raw = [1.0 * (1 + 0.2 * z[2]), 1.0 * (1 + 0.2 * z[3])]
    assert cat.sections_for(2) == pytest.approx(tuple(2.0 * r / sum(raw) for r in raw))
    assert cat.sections_for(1) == pytest.approx((2.0,))
    assert cat.length_cm == nominal.length_cm
    # Zero spreads leave the scenario itself.
    assert perturbed_scenario(Uncertainty(), 1, scenario) is scenario


@pytest.mark.slow
def test_a_robustness_sweep_sigkilled_mid_sample_resumes_to_the_same_summary(
    tree, tmp_path, capsys
) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    import catsim

    study = write(tmp_path, f'[vessels]\nscenarios = ["{tree}"]\n{SPREAD}')
    (serial,) = sweep(study, tmp_path / "serial", "--workers", "1").values()
    out = tmp_path / "killed"
    env = dict(os.environ)
    source = str(Path(catsim.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([source, *filter(None, [env.get("PYTHONPATH")])])
    command = [sys.executable, "-m", "catsim", "sweep", str(study), "--workers", "1"]
    proc = subprocess.Popen(
        [*command, "--out", str(out), "--quiet"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def replanned_units() -> int:
        try:
            # Read-only: a plain connect would create an empty results.sqlite in the
            # window between the sweep making its folder and its store, and the sweep
            # would then refuse the folder as an earlier run's (exit 2).
            with sqlite3.connect(
                f"file:{out / 'results.sqlite'}?mode=ro", uri=True, timeout=0.1
            ) as db:
                return db.execute(
                    "SELECT count(*) FROM units WHERE kind = 'replanned_unit'"
                ).fetchone()[0]
        except sqlite3.Error:
            return 0

    try:
        deadline = time.monotonic() + 300
        while replanned_units() < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    with RunStore.open(out) as store:
        assert store.units("case") == {}  # killed mid-case, inside a re-planned sample
        assert len(store.units("open_loop")) == 3  # the open loop runs before re-planning
    capsys.readouterr()
    assert main(["sweep", str(study), "--resume", str(out), "--workers", "1", "--quiet"]) == 0
    (resumed,) = read_sweep(out).summaries.values()
    assert without_times(resumed) == without_times(serial)
