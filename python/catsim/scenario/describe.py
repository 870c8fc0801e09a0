"""A one-screen human summary of a scenario (``catsim describe``).

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import textwrap

import numpy as np

from catsim.errors import show_value
from catsim.scenario.limits import limits_text
from catsim.scenario.spec import Scenario

__all__ = ["describe"]


def _g(x: float) -> str:
    return f"{x:.6g}"


#: Branches listed one per line in a network summary (the rest are counted).
_MAX_BRANCH_LINES = 12


def _network_lines(s: Scenario, source: dict) -> list[str]:
    """Per branch: tracked and 3-D length, lumen radius range, out-of-plane distance;
    then warnings: branches farther from the plane than their lumen, and impassable
    parts (lumen radius <= catheter radius)."""
    from catsim.vessels.network_vessel import impassable_parts

    oop = source.get("branch_out_of_plane_cm") or {}
    full = source.get("lengths_3d_cm") or {}
    branches = s.vessel.branches
    width = max(6, *(len(b.id) for b in branches[:_MAX_BRANCH_LINES]))
    out = [f"           {'branch':<{width}}  length cm  3-D cm  lumen radius cm  off plane cm"]
    warn = []
    for k, b in enumerate(branches):
        radius = "-"
        if b.radius_cm is not None:
            radius = f"{float(b.radius_cm.min()):.3g}..{float(b.radius_cm.max()):.3g}"
        full_text = f"{full[b.id]:.4g}" if b.id in full else "-"
        off = f"{oop[b.id]:.3g}" if b.id in oop else "-"
        if k < _MAX_BRANCH_LINES:
            out.append(
                f"           {b.id:<{width}}  {b.length_cm:<9.4g}  {full_text:<6}  "
                f"{radius:<15}  {off}"
            )
        projected = source.get("projection", "best_fit_plane") == "best_fit_plane"
        narrowest = None if b.radius_cm is None else float(b.radius_cm.min())
        if projected and b.id in oop and narrowest is not None and oop[b.id] > narrowest:
            warn.append(
                f"warning: {b.id!r} up to {oop[b.id]:.4g} cm off the plane > "
                f"narrowest lumen {float(b.radius_cm.min()):.4g} cm"
            )
    if len(s.vessel.branches) > _MAX_BRANCH_LINES:
        out.append(f"           ... ({len(s.vessel.branches) - _MAX_BRANCH_LINES} more branches)")
    if "out_of_plane_cm" in source:
        radii = [float(b.radius_cm.min()) for b in s.vessel.branches if b.radius_cm is not None]
        versus = f"; narrowest lumen {min(radii):.4g} cm" if radii else ""
        out.append(
            f"Planarity  up to {source['out_of_plane_cm']:.4g} cm off the best-fit plane" + versus
        )
    r = s.catheter.radius_cm
    for part in impassable_parts(s.vessel, r, s.tracking.wall_margin_cm):
        span = (
            f"at s = {part.start_cm:.4g} cm"
            if part.start_cm == part.end_cm
            else f"from s = {part.start_cm:.4g} to {part.end_cm:.4g} cm"
        )
        limit = r + s.tracking.wall_margin_cm
        warn.append(
            f"warning: branch {part.branch!r} is impassable for r = {_g(r)} cm: lumen radius "
            f"<= {_g(limit)} cm {span}\n             ({part.radius_cm:.4g} cm at s = "
            f"{part.at_cm:.4g} cm)"
        )
    return out + ["           " + w for w in warn]


def _bending_lines(s: Scenario) -> list[str]:
    """The bending designs, when they are not just today's planar catheters."""
    c = s.catheter
    if c.bending_patterns == ("planar",) and not c.bending_directions_deg:
        return []
    text = "           bending patterns " + ", ".join(c.bending_patterns)
    if c.bending_directions_deg:
        custom = "; ".join(
            f"n={n}: [{', '.join(_g(x) for x in psi)}]°"
            for n, psi in c.bending_directions_deg.items()
        )
        text += f"; custom {custom}"
    return [text, f"           {len(c.designs())} designs (count, pattern)"]


def _target_text(target: dict) -> str:
    parts = []
    if target.get("reverse"):
        parts.append("reversed")
    if target.get("start_offset_cm"):
        parts.append(f"start at s = {_g(target['start_offset_cm'])} cm")
    if target.get("stop_at_arc_cm") is not None:
        parts.append(f"stop at s = {_g(target['stop_at_arc_cm'])} cm")
    if target.get("stop_near_cm") is not None:
        near = ", ".join(_g(x) for x in target["stop_near_cm"])
        parts.append(f"stop nearest [{near}] cm")
    for branch, stop in (target.get("branch") or {}).items():
        what = (
            f"s = {_g(stop['stop_at_arc_cm'])} cm"
            if "stop_at_arc_cm" in stop
            else f"nearest [{', '.join(_g(x) for x in stop['stop_near_cm'])}] cm"
        )
        parts.append(f"{branch} stops at {what}")
    return "Target     " + ("; ".join(parts) if parts else "each branch start to outlet")


def describe(scenario: Scenario) -> str:
    """A one-screen human summary of a scenario.

    Covers the catheter (with EI), the vessel (kind, branch count and lengths),
    the tracking settings (thresholds, spacing and nominal points, sampling) and
    the optimiser.
    """
    s = scenario
    c = s.catheter
    t = s.tracking
    v = s.vessel
    from catsim.scenario import builtin_scenarios  # the package imports this module

    # Built-in files live deep inside site-packages: name them, don't print the path.
    builtin = s.source is not None and builtin_scenarios().get(s.name) == s.source
    where = "  (built-in)" if builtin else (f"  ({s.source})" if s.source else "")
    lines = [f"Scenario {s.name}{where}"]
    if s.description:
        lines.append(f"  {s.description}")

    counts = c.actuator_counts
    count_text = (
        f"{counts[0]}..{counts[-1]}"
        if list(counts) == list(range(counts[0], counts[-1] + 1))
        else ", ".join(map(str, counts))
    )
    lines.append(
        f"Catheter   l = {_g(c.length_cm)} cm, r = {_g(c.radius_cm)} cm, "
        f"E = {c.youngs_modulus_pa:.4g} Pa, EI = {c.bending_stiffness_nm2:.5g} N·m²"
    )
    explicit = ", ".join(
        f"n={n}: [{', '.join(_g(x) for x in ls)}]" for n, ls in c.section_lengths_cm.items()
    )
    lines.append(
        f"           actuators {count_text}; sections equal (l/n)"
        + (f" except {explicit} cm" if explicit else "")
    )
    lines.extend(_bending_lines(s))

    spec = dict(s.vessel_spec or {})
    planarity = None
    lengths = np.array([b.length_cm for b in v.branches])
    if "tree" in spec:
        tr = spec["tree"]
        kind = (
            f"fractal tree: n_br = {tr['n_br']}, L0 = {_g(tr['root_length_cm'])} cm, "
            f"λ = {_g(tr['lambda1'])} / {_g(tr['lambda2'])}, "
            f"φ = {_g(tr['phi1_deg'])}° / {_g(tr['phi2_deg'])}°"
        )
        if tr.get("twist_deg") is not None:
            kind += f", twist β = {_g(tr['twist_deg'])}° (3-D)"
    elif "pieces" in spec:
        kind = f"{len(spec['pieces'])} pieces: " + ", ".join(spec["pieces"])
    elif "network" in spec:
        source = spec["network"].get("source") or {}
        files = source.get("files") or []
        projected = source.get("projection", "best_fit_plane") == "best_fit_plane"
        kind = "centerline network" + (
            f": {files[0] if len(files) == 1 else f'{len(files)} files'} "
            f"({source.get('units', '?')}), "
            + ("projected onto its best-fit plane" if projected else "in 3-D")
            if files
            else f" (inline {'3-D' if v.dim == 3 else 'planar'} branches)"
        )
    elif "source_file" in spec and "file" in spec["source_file"]:
        sf = spec["source_file"]
        kind = f"centerline file {sf['file']} ({sf.get('units', 'cm')})"
        if sf.get("is_3d"):
            kind += ", 3-D, " + (
                "projected onto its best-fit plane" if v.dim == 2 else "tracked in 3-D"
            )
            planarity = f"Planarity  up to {sf['out_of_plane_cm']:.4g} cm off the best-fit plane"
            radius = v.branches[0].radius_cm
            if radius is not None:
                narrow = float(radius.min())
                planarity += f"; narrowest lumen {narrow:.4g} cm"
                if v.dim == 2 and sf["out_of_plane_cm"] > narrow:
                    planarity += (
                        "\n           warning: the projection moves the path farther than the lumen"
                    )
    else:
        kind = "inline centerline" + (" (3-D)" if v.dim == 3 else "")
    # Long piece lists and file paths wrap; three lines at most keep it to one screen.
    wrapped = textwrap.wrap(f"{v.name}: {kind}", width=78, break_long_words=True)
    if len(wrapped) > 3:
        wrapped = [*wrapped[:2], wrapped[2][:74] + " ..."]
    lines.append("Vessel     " + "\n           ".join(wrapped))
    n_vertices = sum(b.points.shape[0] for b in v.branches)
    if len(v.branches) == 1:
        lines.append(
            f"           1 branch, length {_g(lengths[0])} cm, "
            f"{v.branches[0].points.shape[0]} vertices"
        )
    else:
        lines.append(
            f"           {len(v.branches)} branches ({len(v.segments)} segments, "
            f"{n_vertices} branch vertices)"
        )
        lines.append(
            f"           branch length min {_g(lengths.min())} / mean "
            f"{_g(lengths.mean())} / max {_g(lengths.max())} cm"
        )

    if "network" in spec:
        lines.extend(_network_lines(s, dict(spec["network"].get("source") or {})))
    if planarity is not None:
        lines.append(planarity)
    if v.reference_normal is not None:
        lines.append(
            "           reference normal "
            f"[{', '.join(_g(float(x)) for x in v.reference_normal)}] (e1 of the start frame)"
        )
    if "target" in spec:
        lines.append(_target_text(dict(spec["target"])))

    n_nominal = [t.nominal_arc_lengths(float(x)).size for x in lengths]
    nominal = (
        f"{min(n_nominal)}"
        if min(n_nominal) == max(n_nominal)
        else f"{min(n_nominal)}..{max(n_nominal)}"
    )
    spacing = (
        f"spacing {_g(t.spacing_cm)} cm" if t.spacing_cm is not None else f"n_points = {t.n_points}"
    )
    limit = "no |M| limit" if t.moment_limit_Nm is None else f"|M| <= {_g(t.moment_limit_Nm)} N·m"
    if s.uses_lumen:
        r = s.catheter.radius_cm
        lines.append(f"Tracking   d_tip <= {_g(t.tip_threshold_cm)} cm, lumen clearance:")
        lines.append(
            f"           every body sample b_j <= rho(s*_j) - r - m, r = {_g(r)} cm, "
            f"m = {_g(t.wall_margin_cm)} cm"
        )
    else:
        lines.append(
            f"Tracking   d_tip <= {_g(t.tip_threshold_cm)} cm, d_body ({t.body_metric}) <= "
            f"{_g(t.body_threshold_cm)} cm"
        )
    lines.append(f"           M_max = {_g(t.moment_step_max_Nm)} N·m per step, {limit}")
    lines.append(f"           {spacing} -> {nominal} nominal points per branch")
    lines.append(
        f"           S = {t.body_samples} body samples ({t.sample_scheme}), "
        f"γ = {_g(t.gamma)}, base motion {t.base_motion}"
    )
    if t.roll or v.dim == 3 or not c.is_planar:
        lines.append(
            f"           roll {'on' if t.roll else 'off'}"
            + (f", |Δα| <= {_g(t.roll_step_max_deg)}° per step" if t.roll else "")
        )
    options = ", ".join(f"{k} = {show_value(val, 30)}" for k, val in s.optimizer.options.items())
    lines.append(
        f"Optimiser  {s.optimizer.name}" + (f" ({options})" if options else " (default options)")
    )
    lines.append(f"Seed       {s.seed}")
    lines.extend(
        textwrap.wrap("Limits     " + limits_text(), width=79, subsequent_indent="           ")
    )
    return "\n".join(lines)
