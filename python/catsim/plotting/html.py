"""``catsim plot DIR --html``: one self-contained interactive page of a run (plotly).

The page holds the vessel in a 3D scene the user turns with the mouse (a 2D run lies
in z = 0), a slider over the steps of the plan (catheter shape, tip, target, moments
and distances at that step) and dropdowns for the branch and the design (actuator
count, and bending pattern where the run has several). plotly.js is inlined: the page
works offline. Everything drawn is read from the run's records through
:func:`~catsim.plotting.geometry.trajectory_geometry`, like the static figures.

plotly is an optional dependency (``pip install catsim[html]``).
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from catsim.errors import CatsimError
from catsim.io.results import RunResults
from catsim.plotting.geometry import TrajectoryGeometry, trajectory_geometry
from catsim.plotting.tree import design_label, run_designs
from catsim.plotting.views import as_dim, tube_surface

__all__ = ["page_content", "page_data", "render_page", "trajectory_data", "write_html"]

#: Significant digits of the coordinates written into the page (cm).
DIGITS = 6
#: Decimals of the coordinates written into the page (cm): 1e-5 cm = 0.1 µm.
DECIMALS = 5
#: Points per catheter section in the page's shapes (at least 17 per shape): each
#: section is an arc, drawn as a polyline; a page of tree_b holds about 10^5 shapes.
SAMPLES_PER_SECTION = 10


def _plotly() -> Any:
    try:
        import plotly.offline
    except ImportError:
        raise CatsimError(
            "the interactive page needs the plotly package: pip install catsim[html] "
            "(or pip install plotly)",
            field="--html",
        ) from None
    return plotly.offline


def _num(x: float) -> float | None:
    """A JSON number (None for NaN / inf), rounded to :data:`DIGITS` significant digits."""
    x = float(x)
    return float(f"{x:.{DIGITS}g}") if math.isfinite(x) else None


def _coord(x: float) -> float | None:
    """A coordinate (cm): :data:`DIGITS` significant digits and at most
    :data:`DECIMALS` decimals (rounding noise such as 6e-17 cm becomes 0)."""
    x = float(x)
    return float(f"{round(x, DECIMALS) + 0.0:.{DIGITS}g}") if math.isfinite(x) else None


def _xyz(points: NDArray[np.float64]) -> list[list[float | None]]:
    """(N, 2 or 3) points as [xs, ys, zs] (z = 0 for 2D), NaN rows as gaps (null)."""
    pts = as_dim(np.atleast_2d(points), 3)
    return [[_coord(v) for v in pts[:, k]] for k in range(3)]


def _gapped(lines: list[NDArray[np.float64]]) -> list[list[float | None]]:
    """Several polylines as one trace: rows of NaN between them."""
    parts: list[NDArray[np.float64]] = []
    for line in lines:
        parts += [as_dim(line, 3), np.full((1, 3), np.nan)]
    return _xyz(np.vstack(parts)) if parts else [[], [], []]


def trajectory_data(geo: TrajectoryGeometry) -> dict[str, Any]:
    """One trajectory of the page: centerline, lumen tube, targets, outcome, steps."""
    track = geo.track
    steps = []
    for t, shape in enumerate(geo.shapes):
        rec = track.steps[t - 1] if t > 0 else None
        steps.append(
            {
                "shape": _xyz(shape),
                "tip": _xyz(geo.tips[t]),
                "base": _xyz(geo.bases[t]),
                "target": _xyz(geo.targets[t - 1]) if rec is not None else None,
                "moments": [_num(m) for m in (rec.moments if rec else [0.0] * track.n_actuators)],
                "depth": _num(rec.depth) if rec else 0.0,
                "insertion_step": _num(rec.insertion_step) if rec else None,
                "target_arc": _num(rec.target_arc) if rec else None,
                "d_tip": _num(rec.d_tip) if rec else None,
                "d_body_mean": _num(rec.d_body_mean) if rec else None,
                "d_body_max": _num(rec.d_body_max) if rec else None,
                "roll_deg": _num(getattr(rec, "roll_deg", 0.0) or 0.0) if rec else 0.0,
            }
        )
    lumen = None
    if geo.radius is not None:
        tube = tube_surface(as_dim(geo.centerline, 3), geo.radius, around=16)
        lumen = [[[_coord(v) for v in row] for row in tube[..., k]] for k in range(3)]
    f = track.failure
    if track.success:
        outcome = "success"
    elif f is not None:
        outcome = f"failed at step {f.step} (broken: {', '.join(f.broken) or 'none'})"
    else:
        outcome = "interrupted" if track.interrupted else "incomplete"
    failure = geo.failure_point
    narrow = geo.impassable_point
    return {
        "centerline": _xyz(geo.centerline),
        "access": _xyz(geo.access),
        "targets": _xyz(geo.targets),
        "lumen": lumen,
        "failure": None if failure is None else _xyz(failure),
        "impassable": None if narrow is None else _xyz(narrow),
        "narrowest_cm": None if narrow is None else _num(float(geo.radius[geo.narrow].min())),  # type: ignore[index]
        "n_targets": track.n_targets,
        "outcome": outcome,
        "steps": steps,
    }


def _design_key(key: Any) -> str:
    return "-".join(str(k) for k in key) if isinstance(key, tuple) else str(key)


def page_data(
    data: RunResults,
    samples: int | None = None,
    design: Any = None,
    branch: str | None = None,
) -> dict[str, Any]:
    """Everything the page shows, as JSON-ready data (coordinates in cm, z = 0 in 2D).

    The page opens at ``design`` (a key of ``data.tracks``; default the run's default
    actuator count) and ``branch`` (default the first).

    ``trajectories`` maps ``"<design>|<branch>"`` to the trajectory's centerline,
    lumen tube (or None), targets, outcome and per step (step 0 = the initial state)
    the catheter shape, tip, base, target, moments, depth and distances.
    """
    scenario = data.build_scenario()
    tracking = scenario.tracking
    designs = []
    trajectories: dict[str, Any] = {}
    dim = 2
    for key in [d for d in run_designs(data) if d in data.tracks] or sorted(data.tracks):
        dkey = _design_key(key)
        designs.append({"key": dkey, "label": design_label(key)})
        n = key[0] if isinstance(key, tuple) else key
        for bid, track in data.tracks[key].items():
            k = samples or SAMPLES_PER_SECTION * int(n) + 1
            geo = trajectory_geometry(data, n, bid, samples=max(k, 17), track=track)
            dim = max(dim, geo.dim)
            trajectories[f"{dkey}|{bid}"] = trajectory_data(geo)
    default = data.default_actuators if design is None else design
    return page_content(
        title=f"{scenario.name}: {len(scenario.vessel.branches)} branches",
        dim=dim,
        vessel=[np.asarray(s.points) for s in scenario.vessel.segments],
        designs=designs,
        branches=list(data.branch_ids),
        default_design=_design_key(default),
        default_branch=data.branch_ids[0] if branch is None else branch,
        tip_threshold_cm=tracking.tip_threshold_cm,
        body_threshold_cm=tracking.body_threshold_cm,
        trajectories=trajectories,
    )


def page_content(
    *,
    title: str,
    dim: int,
    vessel: list[NDArray[np.float64]],
    designs: list[dict[str, str]],
    branches: list[str],
    default_design: str,
    default_branch: str,
    tip_threshold_cm: float,
    body_threshold_cm: float,
    trajectories: dict[str, dict[str, Any]],
) -> dict[str, Any]:
    """The page's data from its parts: ``vessel`` the segment polylines ((m, 2 or 3),
    cm), ``designs`` ``{"key", "label"}`` entries, ``trajectories`` by
    ``"<design key>|<branch>"`` (:func:`trajectory_data`). Adds the scene's bounds."""
    return {
        "title": title,
        "dim": int(dim),
        "vessel": _gapped(vessel),
        "bounds": _bounds(vessel, trajectories.values()),
        "designs": designs,
        "branches": branches,
        "default_design": default_design,
        "default_branch": default_branch,
        "tip_threshold_cm": _num(tip_threshold_cm),
        "body_threshold_cm": _num(body_threshold_cm),
        "trajectories": trajectories,
    }


def _bounds(vessel: list[NDArray[np.float64]], trajectories: Any) -> list[list[float | None]]:
    """[lo, hi] (each x, y, z, cm) of the vessel, the lumen tubes and every catheter shape,
    with a margin of 5 % of the largest span."""
    parts = [as_dim(np.asarray(points, dtype=np.float64), 3) for points in vessel]
    for traj in trajectories:
        blocks = [traj["centerline"], traj["access"], *(st["shape"] for st in traj["steps"])]
        if traj["lumen"] is not None:
            blocks.append([np.ravel(c) for c in traj["lumen"]])
        for xyz in blocks:
            parts.append(np.array(xyz, dtype=np.float64).T)
    pts = np.vstack(parts)
    lo, hi = np.nanmin(pts, axis=0), np.nanmax(pts, axis=0)
    pad = 0.05 * float(np.max(hi - lo)) + 1e-9
    return [[_coord(v) for v in lo - pad], [_coord(v) for v in hi + pad]]


def write_html(
    data: RunResults, path: str | Path, *, design: Any = None, branch: str | None = None
) -> Path:
    """Write the interactive page of ``data`` to ``path`` (one file, plotly.js inlined),
    opened at ``design`` and ``branch`` (see :func:`page_data`).

    Raises
    ------
    CatsimError
        When plotly is not installed (it says how to install it).
    """
    page = render_page(page_data(data, design=design, branch=branch), data.build_scenario().name)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")
    return out


def render_page(content: dict[str, Any], title: str) -> str:
    """The page's HTML for ``content`` (the dict of :func:`page_data`)."""
    offline = _plotly()
    text = json.dumps(_pooled(content), separators=(",", ":"), allow_nan=False)
    text = text.replace("</", "<\\/")  # "</" may not appear inside a <script> element
    return (
        _template()
        .replace("@@TITLE@@", _escape(title))
        .replace("@@PLOTLY@@", offline.get_plotlyjs())
        .replace("@@DATA@@", text)
    )


def _pooled(content: dict[str, Any]) -> dict[str, Any]:
    """``content`` with every distinct step written once, in ``step_pool``: a trajectory's
    ``steps`` become indices into it (branches of a tree share the steps of their common
    prefix, and every branch of a design its initial state). The page resolves them."""
    pool: list[Any] = []
    index: dict[str, int] = {}
    trajectories = {}
    for key, traj in content["trajectories"].items():
        ids = []
        for step in traj["steps"]:
            text = json.dumps(step, separators=(",", ":"), allow_nan=False)
            ids.append(index.setdefault(text, len(pool)))
            if ids[-1] == len(pool):
                pool.append(step)
        trajectories[key] = {**traj, "steps": ids}
    return {**content, "trajectories": trajectories, "step_pool": pool}


def _template() -> str:
    """The page (``page.html`` next to this module). ``@@TITLE@@``, ``@@PLOTLY@@``
    (plotly.js) and ``@@DATA@@`` (the JSON of :func:`page_data`) are replaced when the
    page is written. Its script draws with ``Plotly.react`` on every change of the
    dropdowns or the slider; ``uirevision`` keeps the user's camera across redraws."""
    return resources.files("catsim.plotting").joinpath("page.html").read_text(encoding="utf-8")


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
