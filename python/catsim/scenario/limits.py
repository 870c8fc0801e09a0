"""Checks of the quantities a scenario implies, made while it loads.

A scenario whose every key is a valid number can still describe something catsim
cannot compute: a bending stiffness that underflows to 0, a fractal tree whose
deepest segments are shorter than a float can resolve, a line of 1e300 cm, or a
spacing that asks for a billion steps a branch. Each check here names the key
that causes the problem, the numbers and the limit (:mod:`catsim.scenario.spec`
defines the limits):

* bending stiffness EI = E·π·r⁴/4 from ``MIN_STIFFNESS_NM2`` to ``MAX_STIFFNESS_NM2``;
* the bend of one step's moment change, M_max·l/EI, at most ``MAX_STEP_BEND_RAD``;
* every vessel segment at least ``MIN_LENGTH_CM`` long, every branch at most
  ``MAX_LENGTH_CM`` long, every coordinate within ±``MAX_LENGTH_CM``;
* at most ``MAX_BRANCHES`` branches and ``MAX_VERTICES`` vertices;
* no 180° reversal between consecutive segments of a 3-D vessel;
* at most ``MAX_STEPS_PER_BRANCH`` nominal points on a branch and
  ``MAX_TOTAL_STEPS`` on all of them.

The vessel is checked twice: before it is built, from the keys (so that a line of
1e300 cm or an arc of a million turns is never drawn), then once built, from its
points (every form, files included).

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from catsim.errors import NO_VALUE
from catsim.scenario.checker import Context, caller_stacklevel, join
from catsim.scenario.spec import (
    MAX_BRANCHES,
    MAX_LENGTH_CM,
    MAX_STEP_BEND_RAD,
    MAX_STEPS_PER_BRANCH,
    MAX_STIFFNESS_NM2,
    MAX_TOTAL_STEPS,
    MAX_VERTICES,
    MIN_LENGTH_CM,
    MIN_STIFFNESS_NM2,
    CatheterSpec,
    TrackingSettings,
    nominal_point_count,
)
from catsim.units import bending_stiffness
from catsim.vessels.pieces import ArcPiece, LinePiece, Piece, _arc_step_rad, pieces_to_polyline
from catsim.vessels.tree import Vessel

__all__ = [
    "arc_chord_count",
    "check_catheter",
    "check_centerline_rows",
    "check_pieces",
    "check_resampling",
    "check_tree",
    "check_vessel",
    "check_work",
    "limits_text",
    "warn_implausible_sizes",
]


def arc_chord_count(piece: ArcPiece) -> float:
    """The chords :func:`~catsim.vessels.pieces.pieces_to_polyline` draws an arc with
    (a float: ``inf`` for an absurd turn), computed by its own rule without drawing."""
    sagitta = pieces_to_polyline.__kwdefaults__["max_sagitta_cm"]
    ratio = abs(math.radians(piece.angle_deg)) / _arc_step_rad(piece.radius_cm, sagitta)
    return float(max(1, math.ceil(ratio))) if math.isfinite(ratio) else math.inf


def _g(x: float) -> str:
    return f"{x:.6g}"


def limits_text() -> str:
    """The work limits in a few words, for summaries and docs."""
    return (
        f"at most {MAX_STEPS_PER_BRANCH} steps per branch ({MAX_TOTAL_STEPS} in all), "
        f"{MAX_BRANCHES} branches, {MAX_VERTICES} vertices; lengths and coordinates "
        f"from {MIN_LENGTH_CM:g} to {MAX_LENGTH_CM:g} cm"
    )


# ------------------------------------------------------------------------ catheter


def check_catheter(ctx: Context, catheter: CatheterSpec, tracking: TrackingSettings) -> None:
    """EI representable, and the bend of one step's moment change bounded."""
    try:
        ei = bending_stiffness(catheter.radius_cm, catheter.youngs_modulus_pa)
    except OverflowError:
        ei = math.inf
    if not MIN_STIFFNESS_NM2 <= ei <= MAX_STIFFNESS_NM2:
        raise ctx.error(
            "catheter.youngs_modulus_pa",
            f"gives a bending stiffness EI = E·π·r⁴/4 = {ei:.3g} N·m² with "
            f"catheter.radius_cm = {_g(catheter.radius_cm)}; EI must be from "
            f"{MIN_STIFFNESS_NM2:g} to {MAX_STIFFNESS_NM2:g} N·m²",
            catheter.youngs_modulus_pa,
        )
    length_m = catheter.length_cm / 100.0
    for key in ("moment_step_max_Nm", "moment_limit_Nm"):
        moment = getattr(tracking, key)
        if moment is None:
            continue
        bend = moment * length_m / ei
        if not bend <= MAX_STEP_BEND_RAD:
            raise ctx.error(
                join("tracking", key),
                f"would bend the catheter by M·l/EI = {bend:.3g} rad (l = "
                f"{_g(catheter.length_cm)} cm, EI = {ei:.3g} N·m²); at most "
                f"{MAX_STEP_BEND_RAD:g} rad, i.e. {key} <= "
                f"{MAX_STEP_BEND_RAD * ei / length_m:.3g} N·m",
                moment,
            )


# --------------------------------------------------------------- vessel, from keys


def _too_long(ctx: Context, field: str, what: str, length: float, value: Any = NO_VALUE) -> None:
    if not length <= MAX_LENGTH_CM:
        raise ctx.error(
            field,
            f"{what} {length:.3g} cm long, more than the limit of {MAX_LENGTH_CM:g} cm (10 km)",
            value,
        )


def check_tree(ctx: Context, prefix: str, n_br: int, values: Mapping[str, float]) -> None:
    """The shortest segment and the longest branch of a fractal tree, from its keys."""
    root = values["root_length_cm"]
    lam = {"lambda1": values["lambda1"], "lambda2": values["lambda2"]}
    small_key = min(lam, key=lambda k: lam[k])
    big_key = max(lam, key=lambda k: lam[k])
    # Lengths along the branch that always takes the shorter (longer) child.
    shortest, longest, length_short, length_long = root, 0.0, root, root
    for _ in range(n_br):
        longest += length_long
        shortest = min(shortest, length_short)
        length_short *= lam[small_key]
        length_long *= lam[big_key]
    if shortest < MIN_LENGTH_CM:
        raise ctx.error(
            join(prefix, small_key),
            f"makes the deepest segments {shortest:.3g} cm long (root_length_cm = "
            f"{_g(root)} times {small_key}^{n_br - 1}); every segment must be at least "
            f"{MIN_LENGTH_CM:g} cm",
            lam[small_key],
        )
    key = big_key if lam[big_key] > 1.0 else "root_length_cm"
    _too_long(ctx, join(prefix, key), "makes the longest branch", longest, values[key])


def check_pieces(
    ctx: Context, field: str, pieces: Sequence[Piece], raw: Sequence[Any], start: Sequence[float]
) -> None:
    """Every piece's length, segment length and vertex count, and the start point."""
    for i, x in enumerate(start):
        if not abs(x) <= MAX_LENGTH_CM:
            raise ctx.error(
                f"vessel.start_cm[{i}]",
                f"must be within ±{MAX_LENGTH_CM:g} cm (10 km) of the origin",
                x,
            )
    total, vertices = 0.0, 1
    for i, piece in enumerate(pieces):
        where = f"{field}[{i}]"
        if isinstance(piece, LinePiece):
            _too_long(ctx, where, "is", piece.length_cm, raw[i])
            if piece.length_cm < MIN_LENGTH_CM:
                raise ctx.error(where, f"a line must be at least {MIN_LENGTH_CM:g} cm long", raw[i])
            total += piece.length_cm
            vertices += 1
            continue
        assert isinstance(piece, ArcPiece)
        if not MIN_LENGTH_CM <= piece.radius_cm <= MAX_LENGTH_CM:
            raise ctx.error(
                where,
                f"an arc radius must be from {MIN_LENGTH_CM:g} to {MAX_LENGTH_CM:g} cm",
                raw[i],
            )
        _too_long(ctx, where, "is", piece.length_cm, raw[i])
        chords = arc_chord_count(piece)
        if chords > MAX_VERTICES:
            raise ctx.error(
                where,
                f"would take {chords:.3g} vertices to draw, more than the limit of {MAX_VERTICES}",
                raw[i],
            )
        total += piece.length_cm
        vertices += int(chords)
    _too_long(ctx, field, "make a vessel", total, list(raw))
    if vertices > MAX_VERTICES:
        raise ctx.error(
            field, f"make {vertices} vertices, more than the limit of {MAX_VERTICES}", list(raw)
        )


def check_centerline_rows(
    ctx: Context, field: str, points_cm: np.ndarray, value: Any, *, inline: bool
) -> None:
    """The vertex count and coordinates of raw centerline points (in cm), before
    they are projected, cleaned or resampled: the rows of a file (``value`` is the
    file name; rows are counted from 1) or inline points (``field[i]`` is named)."""
    rows = "points" if inline else "data rows"
    if points_cm.shape[0] > MAX_VERTICES:
        raise ctx.error(
            field,
            f"has {points_cm.shape[0]} {rows}, more than the limit of {MAX_VERTICES} vertices",
            value,
        )
    far = np.flatnonzero(~(np.abs(points_cm) <= MAX_LENGTH_CM).all(axis=1))
    if far.size:
        i = int(far[0])
        beyond = f"beyond ±{MAX_LENGTH_CM:g} cm (10 km) of the origin"
        if inline:
            raise ctx.error(f"{field}[{i}]", f"lies {beyond}", points_cm[i].tolist())
        raise ctx.error(
            field, f"data row {i + 1}: the point {points_cm[i].tolist()} cm lies {beyond}", value
        )


def check_resampling(ctx: Context, field: str, length_cm: float, spacing_cm: float) -> None:
    """The vertex count resampling a centerline of ``length_cm`` would make."""
    count = length_cm / spacing_cm + 1.0
    if not count <= MAX_VERTICES:
        raise ctx.error(
            field,
            f"would resample the {_g(length_cm)} cm centerline to {count:.3g} vertices, "
            f"more than the limit of {MAX_VERTICES}",
            spacing_cm,
        )


# -------------------------------------------------------------- vessel, once built


def check_vessel(ctx: Context, vessel: Vessel, field: str, value: Any = NO_VALUE) -> None:
    """Branch count, vertex count, coordinates, branch and segment lengths of a
    built vessel; ``field`` (= ``value``) is the key that made it."""
    if len(vessel.branches) > MAX_BRANCHES:
        raise ctx.error(
            field,
            f"has {len(vessel.branches)} branches, more than the limit of {MAX_BRANCHES}",
            value,
        )
    vertices = sum(b.points.shape[0] for b in vessel.branches)
    if vertices > MAX_VERTICES:
        raise ctx.error(
            field, f"has {vertices} vertices, more than the limit of {MAX_VERTICES}", value
        )
    for b in vessel.branches:
        name = "the centerline" if len(vessel.branches) == 1 else f"branch {b.id!r}"
        pts = b.points
        if not np.all(np.abs(pts) <= MAX_LENGTH_CM):
            i = int(np.flatnonzero(~(np.abs(pts) <= MAX_LENGTH_CM).all(axis=1))[0])
            raise ctx.error(
                field,
                f"{name}: vertex {i} {pts[i].tolist()} cm lies beyond ±{MAX_LENGTH_CM:g} cm "
                f"(10 km) of the origin",
                value,
            )
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        short = np.flatnonzero(~(seg >= MIN_LENGTH_CM))
        if short.size:
            i = int(short[0])
            raise ctx.error(
                field,
                f"{name}: the segment from vertex {i} to {i + 1} is {seg[i]:.3g} cm long; "
                f"every segment must be at least {MIN_LENGTH_CM:g} cm",
                value,
            )
        _too_long(ctx, field, f"{name} is", float(np.sum(seg)), value)
        if pts.shape[1] == 3:
            _check_reversal(ctx, field, name, pts, seg, value)


#: Consecutive 3-D segments whose directions t_a, t_b have 1 + t_a·t_b at most this
#: turn back on themselves: the parallel-transport frame (method.md section 7) is not
#: defined there.
REVERSAL_TOLERANCE = 1e-12


def _check_reversal(
    ctx: Context, field: str, name: str, pts: np.ndarray, seg: np.ndarray, value: Any
) -> None:
    t = np.diff(pts, axis=0) / seg[:, None]
    back = np.flatnonzero(1.0 + np.einsum("ij,ij->i", t[:-1], t[1:]) <= REVERSAL_TOLERANCE)
    if back.size:
        i = int(back[0]) + 1
        raise ctx.error(
            field,
            f"{name}: the path turns back on itself at vertex {i} {pts[i].tolist()} cm (a "
            "180° reversal); a 3-D path needs a defined turn at every vertex",
            value,
        )


def warn_implausible_sizes(ctx: Context, vessel: Vessel, field: str) -> None:
    """Warn (:class:`~catsim.vessels.planar.ImplausibleSizeWarning`) when a vessel read
    from data has a lumen radius above 2 cm or a branch longer than 2 m, with the
    numbers: usually a unit slip (a file in mm read as cm)."""
    from catsim.vessels.planar import (
        PLAUSIBLE_PATH_CM,
        PLAUSIBLE_RADIUS_CM,
        ImplausibleSizeWarning,
    )

    found = []
    longest = max(vessel.branches, key=lambda b: b.length_cm)
    if longest.length_cm > PLAUSIBLE_PATH_CM:
        name = "the path" if len(vessel.branches) == 1 else f"branch {longest.id!r}"
        found.append(
            f"{name} is {longest.length_cm:.4g} cm long (more than {PLAUSIBLE_PATH_CM:g} cm)"
        )
    radii = [(float(b.radius_cm.max()), b.id) for b in vessel.branches if b.radius_cm is not None]
    if radii:
        widest, which = max(radii)
        if widest > PLAUSIBLE_RADIUS_CM:
            name = "" if len(vessel.branches) == 1 else f" (branch {which!r})"
            found.append(
                f"a lumen radius reaches {widest:.4g} cm{name} (more than "
                f"{PLAUSIBLE_RADIUS_CM:g} cm)"
            )
    if found:
        warnings.warn(
            f"{ctx.display}: {field}: {'; '.join(found)}: implausible for a blood vessel; "
            'check the unit (imaging data are usually in mm: units = "mm")',
            ImplausibleSizeWarning,
            stacklevel=caller_stacklevel(),
        )


def check_work(ctx: Context, vessel: Vessel, tracking: TrackingSettings) -> None:
    """Nominal points (steps) per branch and in all."""
    key = "tracking.spacing_cm" if tracking.spacing_cm is not None else "tracking.n_points"
    value = tracking.spacing_cm if tracking.spacing_cm is not None else tracking.n_points
    total = 0.0
    for b in vessel.branches:
        count = nominal_point_count(
            b.length_cm, spacing_cm=tracking.spacing_cm, n_points=tracking.n_points
        )
        if count > MAX_STEPS_PER_BRANCH:
            name = "the centerline" if len(vessel.branches) == 1 else f"branch {b.id!r}"
            raise ctx.error(
                key,
                f"gives {count:.6g} nominal points (steps) on {name} "
                f"({_g(b.length_cm)} cm long), more than the limit of "
                f"{MAX_STEPS_PER_BRANCH} steps per branch",
                value,
            )
        total += count
    if total > MAX_TOTAL_STEPS:
        raise ctx.error(
            key,
            f"gives {total:.6g} nominal points (steps) on the {len(vessel.branches)} "
            f"branches, more than the limit of {MAX_TOTAL_STEPS} in all",
            value,
        )
