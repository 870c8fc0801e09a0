"""``catsim plot DIR --html``: the interactive page, its data, and the page rendered in
headless Chromium (no console errors, a plot that is not blank, the slider and dropdowns
working).

Under CI (``CI=true``) a missing browser fails the test; locally it skips with the reason.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from catsim.cli import main

try:
    import plotly  # noqa: F401  (the page needs it: skip or fail below)
except ImportError:
    if os.environ.get("CI", "").lower() == "true":
        raise  # the test extra installs catsim[html]: under CI a missing plotly is an error
    pytest.skip("catsim[html] (plotly) is not installed", allow_module_level=True)

from catsim.io import load_results
from catsim.plotting.html import page_data

CHROMEDRIVER = "/usr/bin/chromedriver"


@pytest.fixture(scope="module")
def run(small_tree_file: Callable[..., Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real ``catsim select --tree`` run on the 4-branch test tree (1 and 2 actuators)."""
    out = tmp_path_factory.mktemp("html") / "run"
    assert main(["select", "--tree", str(small_tree_file()), "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def raw(run: Path) -> dict[str, Any]:
    return json.loads((run / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def page(run: Path) -> Path:
    out = run / "page" / "catsim.html"
    assert main(["plot", str(run), "--html", str(out)]) == 0
    return out


def test_default_path(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(run), "--html"]) == 0
    printed = capsys.readouterr().out.strip()
    assert printed == str(run / "figures" / "catsim.html")
    assert Path(printed).is_file()


def test_page_is_self_contained(page: Path) -> None:
    text = page.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert not re.search(r"<script[^>]*\bsrc=", text), "no external script"
    assert "<link" not in text
    assert re.search(r"plotly\.js v\d+\.\d+", text), "plotly.js is inlined"
    assert len(re.findall(r"<script", text)) == 3  # plotly.js, the data, the page script


def test_page_data_is_the_records(run: Path, raw: dict[str, Any]) -> None:
    data = page_data(load_results(run))
    assert data["dim"] == 2 and data["branches"] == raw["branch_ids"]
    assert [d["key"] for d in data["designs"]] == ["1", "2"]
    assert data["default_design"] == "2"  # the selected design
    assert data["default_branch"] == raw["branch_ids"][0]
    # The scene's fixed ranges hold every recorded tip and the vessel start.
    lo, hi = np.array(data["bounds"][0]), np.array(data["bounds"][1])
    tips = [
        s["tip"] + [0.0] for t in raw["tracks"].values() for b in t.values() for s in b["steps"]
    ]
    assert np.all(lo <= np.array(tips)) and np.all(np.array(tips) <= hi)
    assert np.all(lo <= 0.0) and np.all(hi >= 0.0)
    for n in ("1", "2"):
        for b in raw["branch_ids"]:
            steps = raw["tracks"][n][b]["steps"]
            page_steps = data["trajectories"][f"{n}|{b}"]["steps"]
            assert len(page_steps) == len(steps) + 1  # step 0 = the initial state
            assert page_steps[0]["tip"] == [[0.0], [0.0], [0.0]]  # the vessel start
            assert page_steps[0]["moments"] == [0.0] * int(n)
            # Coordinates are written with 5 decimals (cm): within 5e-6 cm of the record.
            for rec, shown in zip(steps, page_steps[1:], strict=True):
                np.testing.assert_allclose(shown["moments"], rec["moments"], rtol=1e-5)
                np.testing.assert_allclose(
                    [c[0] for c in shown["tip"]], [*rec["tip"], 0.0], rtol=0, atol=5e-6
                )
                # The drawn catheter ends at the recorded tip; the 2D run lies in z = 0.
                np.testing.assert_allclose(
                    [c[-1] for c in shown["shape"]], [*rec["tip"], 0.0], rtol=0, atol=5e-6
                )
                assert set(shown["shape"][2]) == {0.0}
                assert shown["d_tip"] == pytest.approx(rec["d_tip"], rel=1e-5, abs=1e-12)


def _page_json(path: Path) -> dict[str, Any]:
    text = path.read_text(encoding="utf-8")
    (found,) = re.findall(r'<script id="catsim-data" type="application/json">(.*?)</script>', text)
    return json.loads(found)


def test_page_stores_shared_steps_once(run: Path, page: Path) -> None:
    written = _page_json(page)
    expected = page_data(load_results(run))
    pool = written["step_pool"]
    total = sum(len(t["steps"]) for t in expected["trajectories"].values())
    # Every branch of a design starts from the same initial state, and the tree's
    # branches share their first steps: fewer distinct steps than steps.
    assert len(pool) < total - len(expected["designs"]) * (len(expected["branches"]) - 1) + 1
    for key, traj in expected["trajectories"].items():
        resolved = [pool[i] for i in written["trajectories"][key]["steps"]]
        assert resolved == json.loads(json.dumps(traj["steps"]))


def test_page_opens_at_the_asked_trajectory(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "p.html"
    assert main(["plot", str(run), "--html", str(out), "--actuators", "1", "--branch", "11"]) == 0
    content = _page_json(out)
    assert (content["default_design"], content["default_branch"]) == ("1", "11")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--every", "3"], "--every = 3: --every applies to the figures; --html writes"),
        (["--animate", "00"], '--animate = "00": --animate applies to the figures'),
        (["--branch", "zz"], "no branch 'zz' (branches with 2 actuators: '00', '01', '10', '11')"),
        (["--actuators", "7"], "no trajectories with 7 actuators (actuator counts here: 1, 2)"),
    ],
)
def test_bad_html_arguments(
    run: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    assert main(["plot", str(run), "--html", str(run / "bad.html"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (run / "bad.html").exists()


def test_html_out_that_cannot_be_written(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(run), "--html", str(run)]) == 2
    assert f'--html = "{run}": is a folder; give the page\'s file name' in capsys.readouterr().err
    assert main(["plot", str(run), "--html", str(run / "results.json" / "x.html")]) == 2
    assert "--html: cannot write the page: " in capsys.readouterr().err


def test_missing_plotly_is_a_clear_error(
    run: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "plotly", None)
    monkeypatch.setitem(sys.modules, "plotly.offline", None)
    assert main(["plot", str(run), "--html", str(run / "x.html")]) == 2
    err = capsys.readouterr().err
    assert "needs the plotly package: pip install catsim[html]" in err
    assert not (run / "x.html").exists()


# ---------------------------------------------------------------- in the browser


def _browser_missing() -> str | None:
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed"
    if shutil.which("chromium") is None and not Path("/usr/bin/chromium").exists():
        return "chromium is not installed (apt-get install chromium chromium-driver)"
    if not Path(CHROMEDRIVER).exists():
        return f"{CHROMEDRIVER} is missing (apt-get install chromium-driver)"
    return None


def _require_browser() -> None:
    """Fail under CI (CI=true) when the browser is missing, skip with the reason locally."""
    reason = _browser_missing()
    if reason is not None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"the page test needs a headless browser under CI: {reason}")
        pytest.skip(reason)


def test_missing_browser_fails_under_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys.modules[__name__], "CHROMEDRIVER", "/nonexistent/chromedriver")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="needs a headless browser under CI: "):
        _require_browser()
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception, match="/nonexistent/chromedriver is missing"):
        _require_browser()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    _require_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--window-size=1400,900",
        "--use-angle=swiftshader",  # software WebGL for plotly's 3D scene
        "--enable-unsafe-swiftshader",
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()


def _wait(driver: Any, script: str) -> Any:
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, 30).until(lambda d: d.execute_script(script))


def _pixels(png: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64)


def _catheter_end(driver: Any) -> list[float]:
    return driver.execute_script(
        "const t = document.getElementById('plot').data.find(d => d.name.startsWith('catheter'));"
        "return [t.x[t.x.length - 1], t.y[t.y.length - 1], t.z[t.z.length - 1]];"
    )


def test_page_in_headless_chromium(
    browser: Any, page: Path, raw: dict[str, Any], tmp_path: Path
) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    browser.get_log("browser")  # drop anything from before
    browser.get(page.resolve().as_uri())
    _wait(browser, "return document.querySelector('#plot .main-svg') !== null")
    _wait(browser, "return document.querySelector('#plot canvas') !== null")

    # The DOM: the plot, the slider at the last step of the default trajectory, dropdowns.
    steps = raw["tracks"]["2"]["00"]["steps"]
    slider = browser.find_element(By.ID, "step")
    assert slider.get_attribute("type") == "range"
    assert int(slider.get_attribute("max")) == len(steps)
    assert int(slider.get_attribute("value")) == len(steps)
    design, branch = (
        Select(browser.find_element(By.ID, "design")),
        Select(browser.find_element(By.ID, "branch")),
    )
    assert [o.text for o in design.options] == ["1 actuator", "2 actuators"]
    assert [o.text for o in branch.options] == raw["branch_ids"]
    np.testing.assert_allclose(_catheter_end(browser), [*steps[-1]["tip"], 0.0], atol=1e-5)

    # Not blank: the plot area has structure (pixel variance) and the catheter's red.
    shot = _pixels(browser.find_element(By.ID, "plot").screenshot_as_png)
    assert shot.std() > 10.0, f"the plot looks blank (pixel std {shot.std():.2f})"
    red = (shot[..., 0] > 180) & (shot[..., 1] < 80) & (shot[..., 2] < 80)
    assert red.sum() > 50, "the catheter (red) is not drawn"
    (tmp_path / "page.png").write_bytes(browser.get_screenshot_as_png())

    # Interaction: 1 actuator on branch "11" at step 2 shows that step's records.
    design.select_by_value("1")
    branch.select_by_value("11")
    track = raw["tracks"]["1"]["11"]
    assert len(track["steps"]) >= 2
    assert int(slider.get_attribute("max")) == len(track["steps"])
    browser.execute_script(
        "const s = document.getElementById('step'); s.value = 2;"
        "s.dispatchEvent(new Event('input'));"
    )
    info = browser.find_element(By.ID, "info").text
    rec = track["steps"][1]
    assert info.startswith("1 actuator, branch 11: ")
    assert f"step 2 / {track['n_targets']}" in info
    (m1,) = re.findall(r"M1 = (\S+)", info)
    assert float(m1.rstrip(",")) == pytest.approx(rec["moments"][0], rel=1e-3)
    (d_tip,) = re.findall(r"d_tip = (\S+) cm", info)
    assert float(d_tip) == pytest.approx(rec["d_tip"], rel=1e-3, abs=1e-12)
    np.testing.assert_allclose(_catheter_end(browser), [*rec["tip"], 0.0], atol=1e-5)

    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert errors == [], errors


def test_3d_page_in_headless_chromium(browser: Any, tmp_path: Path) -> None:
    # The page of a 3D trajectory with a lumen (records built as in test_plot3d): the
    # lumen tube is drawn as a WebGL surface, the roll is shown, nothing errs.
    from selenium.webdriver.common.by import By

    from catsim.plotting.html import page_content, render_page, trajectory_data
    from test_plot3d import K, _geometry

    geo, _ = _geometry(radius=np.linspace(0.6, 0.15, 8), fail=True)
    content = page_content(
        title="3D test",
        dim=3,
        vessel=geo.vessel,
        designs=[{"key": "2", "label": "2 actuators"}],
        branches=["b3"],
        default_design="2",
        default_branch="b3",
        tip_threshold_cm=0.1,
        body_threshold_cm=0.2,
        trajectories={"2|b3": trajectory_data(geo)},
    )
    page = tmp_path / "page3d.html"
    page.write_text(render_page(content, "3D test"), encoding="utf-8")
    browser.get_log("browser")
    browser.get(page.resolve().as_uri())
    _wait(browser, "return document.querySelector('#plot canvas') !== null")
    types = browser.execute_script(
        "return document.getElementById('plot').data.map(d => d.type + ':' + d.name);"
    )
    assert "surface:lumen wall" in types and "scatter3d:failed target" in types
    assert "scatter3d:impassable (lumen 0.150 cm)" in types
    assert browser.find_element(By.ID, "title").text == "3D test (3D run)"
    info = browser.find_element(By.ID, "info").text
    assert "roll = 40.00 deg" in info  # the last step's recorded roll (10 deg per step)
    assert f"failed at step {K + 1}" in info
    np.testing.assert_allclose(_catheter_end(browser), geo.tips[-1], atol=1e-5)
    shot = _pixels(browser.find_element(By.ID, "plot").screenshot_as_png)
    assert shot.std() > 10.0
    (tmp_path / "page3d.png").write_bytes(browser.get_screenshot_as_png())
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert errors == [], errors
