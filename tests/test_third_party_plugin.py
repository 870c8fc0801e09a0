"""A third-party optimiser plugin, installed as a real distribution, is found by name.

The example plugin in ``tests/plugins/catsim_randomsearch`` is built and installed
with pip (offline, no build isolation) into a temporary directory; putting that
directory on ``sys.path`` makes its entry point visible to ``importlib.metadata``,
exactly as for a plugin installed into site-packages.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from catsim.optimizers import (
    BatchEvaluation,
    StepProblem,
    available_optimizers,
    create_optimizer,
)

PLUGIN_SRC = Path(__file__).resolve().parent / "plugins" / "catsim_randomsearch"


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Install the example plugin into a fresh directory and return that directory."""
    work = tmp_path_factory.mktemp("randomsearch")
    # Build from a copy: setuptools writes build/ and *.egg-info next to the sources.
    src = work / "src"
    shutil.copytree(PLUGIN_SRC, src)
    target = work / "site"
    cmd = [
        sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
        "--no-index", "--disable-pip-version-check", "-q", "--target", str(target), str(src),
    ]  # fmt: skip
    env = {**os.environ, "PIP_ROOT_USER_ACTION": "ignore"}  # running as root in CI
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert proc.returncode == 0, f"pip install failed:\n{proc.stdout}\n{proc.stderr}"
    assert list(target.glob("catsim_randomsearch-*.dist-info/entry_points.txt"))
    return target


@pytest.fixture
def plugin_on_path(plugin_site: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.syspath_prepend(str(plugin_site))
    importlib.invalidate_caches()
    yield plugin_site
    sys.modules.pop("catsim_randomsearch", None)


def test_plugin_not_visible_before_install():
    assert "randomsearch" not in available_optimizers()
    with pytest.raises(ValueError, match="unknown optimizer 'randomsearch'"):
        create_optimizer("randomsearch")


def test_installed_plugin_is_listed_and_solves_by_name(plugin_on_path):
    found = available_optimizers()
    assert found["randomsearch"] == "Adaptive random search (example third-party plugin)."
    assert {"ga", "cmaes", "cobyla"} <= set(found)  # the built-ins are still there

    # It comes from the temporary installation, not from the source tree.
    opt = create_optimizer("randomsearch", {"batch_size": "64", "patience": "3"})
    module = sys.modules[type(opt).__module__]
    assert Path(module.__file__).is_relative_to(plugin_on_path)
    assert opt.name == "randomsearch" and opt.options.batch_size == 64

    # Minimise |x - a| subject to |x - b| <= 1 in 3-D; a is outside the ball, so the
    # optimum is x* = b + (a - b)/|a - b| with J* = |a - b| - 1 = 3 - 1 = 2.
    a = np.array([2.0, 2.0, 1.0])  # |a - b| = 3
    b = np.zeros(3)
    sizes: list[int] = []

    def evaluate(X: np.ndarray) -> BatchEvaluation:
        sizes.append(len(X))
        c = np.linalg.norm(X - b, axis=1) - 1.0
        return BatchEvaluation(np.linalg.norm(X - a, axis=1), np.stack((c, c - 1.0), axis=1))

    problem = StepProblem(
        lower=-np.full(3, 3.0),
        upper=np.full(3, 3.0),
        warm_start=np.zeros(3),
        evaluate=evaluate,
        rng=np.random.default_rng(1),
        max_evaluations=5000,
    )
    res = opt.minimize(problem)
    assert res.feasible
    assert res.evaluations == sum(sizes) <= 5000
    assert res.objective == pytest.approx(2.0, abs=0.05)
    np.testing.assert_allclose(res.x, a / 3.0, atol=0.2)


def test_plugin_options_are_validated(plugin_on_path):
    with pytest.raises(ValueError, match=r"unknown option 'batchsize'.*did you mean 'batch_size'"):
        create_optimizer("randomsearch", {"batchsize": 10})
    with pytest.raises(ValueError, match="option 'spread' must be > 0"):
        create_optimizer("randomsearch", {"spread": "0"})


def test_installed_plugin_tracks_a_trajectory_by_name(plugin_on_path):
    """A whole trajectory with the third-party optimiser, chosen by name only."""
    from catsim import Catheter, Centerline
    from catsim.planning.tracking import track
    from catsim.scenario import TrackingSettings

    settings = TrackingSettings(
        tip_threshold_cm=0.1, body_threshold_cm=0.2, moment_step_max_Nm=5.0, spacing_cm=0.2
    )
    # A straight vessel 2 cm long: 10 targets at 0.2 cm; pushing by d_TN with the
    # moments kept (the warm start every optimiser evaluates) is exact here.
    result = track(
        Centerline([[0.0, 0.0], [0.0, 2.0]]),
        Catheter(2.0, 0.4, 1e8, n_actuators=2),
        settings,
        create_optimizer("randomsearch"),
        seed=0,
    )
    assert result.success and result.steps_completed == 10
    assert result.steps[-1].tip == pytest.approx((0.0, 2.0), abs=0.1)
    assert all(s.d_tip <= 0.1 and s.d_body_max <= 0.2 for s in result.steps)
