"""What the commands print: tables (plain text or ``rich``), the selected-design
sentence, a trajectory's plan and outcome, and progress bars on stderr.

Tables are drawn with ``rich`` when stdout is a terminal and as plain aligned text
otherwise, from the same rows; ``rich`` is imported only then.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    from catsim.planning.records import ActuatorSummary, StepRecord, TrackResult

__all__ = [
    "SUMMARY_HEADER",
    "actuators",
    "impassable_notes",
    "is_tty",
    "look_ahead_lines",
    "moment",
    "plain_table",
    "plan_table",
    "plan_title",
    "print_summary",
    "print_table",
    "print_track",
    "progress",
    "rescue_lines",
    "seed_lines",
    "selection_line",
    "strain_notes",
    "summary_header",
    "summary_rows",
    "track_outcome",
]

SUMMARY_HEADER = (
    "actuators",
    "success rate (%)",
    "mean time / branch (s)",
    "mean discrepancy (cm)",
    "max |M| (N·m)",
    "max strain (%)",
    "branches passed",
)


def summary_header(patterned: bool) -> tuple[str, ...]:
    """The summary table's header: with a ``bending`` column after the count when the
    run has non-planar designs (method.md section 7)."""
    return (SUMMARY_HEADER[0], "bending", *SUMMARY_HEADER[1:]) if patterned else SUMMARY_HEADER


def is_tty(stream: TextIO) -> bool:
    """Whether ``stream`` is an interactive terminal (patched in tests)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def actuators(n: int) -> str:
    """``"1 actuator"``, ``"3 actuators"`` (the count of a design)."""
    count = int(n)
    return f"{count} actuator{'s' if count != 1 else ''}"


def _fmt(value: float, spec: str, missing: str = "n/a") -> str:
    return missing if value is None or not math.isfinite(value) else format(value, spec)


def moment(value: float) -> str:
    """A moment (N·m) with 5 significant digits at any scale: ``+1.2346`` from 0.01
    to 1e4 N·m as before, scientific notation (``+1.0000e-05``) outside, so that the
    moments of a realistic soft catheter (~1e-5 N·m) never print as ``+0.0000``."""
    if value is None or not math.isfinite(value):
        return "n/a"
    if value == 0.0 or 1e-2 <= abs(value) < 1e4:
        return f"{value:+.4f}"
    return f"{value:+.4e}"


def _magnitude(value: float) -> str:
    """A nonnegative quantity at any scale with 4 significant digits (``0.1234``,
    ``1.234e-05``)."""
    return _fmt(value, ".4g")


# -------------------------------------------------------------------------------- tables


def plain_table(
    header: Sequence[str], rows: Sequence[Sequence[str]], left: Sequence[int] = ()
) -> str:
    """An aligned plain-text table: ``|`` between columns, values right-aligned.

    Columns whose index is in ``left`` are left-aligned.
    """
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(header)]

    def line(cells: Sequence[str]) -> str:
        parts = [
            c.ljust(w) if i in left else c.rjust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ]
        return " | ".join(parts).rstrip()

    # Header cells are left-aligned so that the header line reads the same
    # whatever the width of the values below it.
    head = " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()
    out = [head, "-+-".join("-" * w for w in widths), *(line(r) for r in rows)]
    return "\n".join(out)


def print_table(
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    *,
    title: str | None,
    left: Sequence[int] = (),
) -> None:
    """Print a table on stdout: a ``rich`` table on a terminal, else :func:`plain_table`."""
    out = sys.stdout
    if is_tty(out):
        from rich.console import Console
        from rich.table import Table

        table = Table(title=title, header_style="bold")
        for i, h in enumerate(header):
            table.add_column(h, justify="left" if i in left else "right")
        for r in rows:
            table.add_row(*r)
        Console(file=out).print(table)
    else:
        print(plain_table(header, rows, left), file=out)


# ----------------------------------------------------------------------- the selection


def summary_rows(
    rows: Sequence[ActuatorSummary], done: Mapping[int, int] | None = None
) -> list[list[str]]:
    """Cells of the summary table, one list per design (see :func:`summary_header`).

    ``done`` (design -> branches finished) marks a partial run: rates are still over
    all branches, and the last cell says how many were finished.
    """
    patterned = any(r.pattern != "planar" for r in rows)
    out = []
    for r in rows:
        passed = f"{r.branches_passed} / {r.branches_total}"
        finished = 0 if done is None else done.get(r.design, 0)
        if done is not None and finished < r.branches_total:
            passed += f" ({finished} done)"
        out.append(
            [str(r.n)]
            + ([r.pattern] if patterned else [])
            + [
                _fmt(r.success_rate, ".1f"),
                _fmt(r.mean_time_s, ".3f"),
                _fmt(r.mean_discrepancy_cm, ".4f"),
                _magnitude(r.max_moment_Nm),
                _fmt(100.0 * r.max_strain, ".3g"),
                passed,
            ]
        )
    return out


def selection_line(rows: Sequence[ActuatorSummary], selected: int | None, complete: bool) -> str:
    """The sentence naming the selected design (or why there is none)."""
    if not complete:
        return (
            "selected design: none (run interrupted before every branch was tracked; "
            "partial results)"
        )
    patterned = any(r.pattern != "planar" for r in rows)
    if selected is not None:
        if not patterned:
            return f"selected design: {actuators(selected)} (smallest count with 100 % success)"
        pattern = getattr(selected, "pattern", "planar")
        return (
            f"selected design: {actuators(selected)}, {pattern} bending (fewest actuators "
            "with 100 % success; among those, the lowest mean discrepancy)"
        )
    top = max((r.n for r in rows), default=0)
    what = "design" if patterned else "actuator count"
    return f"selected design: none up to n = {top} (no {what} reaches 100 % success)"


def strain_notes(
    tracks: Mapping[int, Mapping[str, TrackResult]], per_moment: float, strain_max: float
) -> list[str]:
    """One line per design with plans whose largest strain r |M| / (E I) exceeds
    ``strain_max`` (a fraction), naming the worst branch; [] when none does."""
    lines = []
    for design, by_branch in tracks.items():
        above = [
            (t.max_moment_Nm * per_moment, b)
            for b, t in by_branch.items()
            if t.steps and t.max_moment_Nm * per_moment > strain_max
        ]
        if not above:
            continue
        worst, branch = max(above)
        label = getattr(design, "label", actuators(int(design)))
        lines.append(
            f"strain above {100 * strain_max:.3g} %: {label}: {len(above)} of "
            f"{len(by_branch)} plan{'s' if len(by_branch) != 1 else ''} (largest "
            f"{100 * worst:.3g} %, branch {branch})"
        )
    return lines


def impassable_notes(tracks: Mapping[int, Mapping[str, TrackResult]]) -> list[str]:
    """One line per branch that failed without tracking because its lumen is too
    narrow for the catheter (method.md section 8); [] when none did."""
    seen: dict[str, str] = {}
    for by_branch in tracks.values():
        for b, t in by_branch.items():
            p = None if t.failure is None else t.failure.impassable
            if p is not None and b not in seen:
                seen[b] = (
                    f"branch {b}: failed (impassable) for every design: lumen radius "
                    f"{p.radius_cm:.4g} cm <= r + m = {p.limit_cm:.4g} cm at s = "
                    f"{p.at_cm:.4g} cm (from s = {p.start_cm:.4g} to {p.end_cm:.4g} cm); "
                    "not tracked"
                )
    return list(seen.values())


def print_summary(
    rows: Sequence[ActuatorSummary],
    selected: int | None,
    complete: bool,
    title: str | None,
    done: Mapping[int, int],
    non_monotone: Sequence[Mapping[str, Any]] = (),
) -> None:
    """The summary table, the selected-design sentence and, when success was lost with
    more actuators, the non-monotone notes (:func:`monotone_lines`), on stdout."""
    header = summary_header(any(r.pattern != "planar" for r in rows))
    print_table(header, summary_rows(rows, None if complete else done), title=title)
    print(selection_line(rows, selected, complete), file=sys.stdout)
    for line in monotone_lines({}, non_monotone):
        print(line, file=sys.stdout)


def seed_lines(result: Any) -> list[str]:
    """Under the table of a selection over seeds (a
    :class:`~catsim.planning.seeds.SeedsResult`): the rule, each seed's own choice,
    and per design how many branches every seed, some seeds and no seed track, with
    the seed-sensitive branches and their share of seeds."""
    picked = ", ".join(
        f"seed {s}: {'none' if d is None else d}"
        for s, d in zip(result.seeds, result.per_seed_selected(), strict=False)
    )
    lines = [
        "note: a design tracks a branch when some seed's plan tracks it (a plan is a "
        "certificate: every step was checked); the selection uses that union",
        f"note: each seed's own selection: {picked}",
    ]
    for d in result.designs:
        shares = result.shares(d)
        every = sum(v == 1.0 for v in shares.values())
        none = sum(v == 0.0 for v in shares.values())
        mixed = {b: v for b, v in shares.items() if 0.0 < v < 1.0}
        text = ", ".join(f"{b} {100 * v:.0f} %" for b, v in list(mixed.items())[:8])
        more = f", ... ({len(mixed)} in all)" if len(mixed) > 8 else ""
        lines.append(
            f"{d}: tracked by every seed {every}, by some seeds only {len(mixed)}, by none {none}"
            + (f"; share of seeds: {text}{more}" if mixed else "")
        )
    return lines


def rescue_lines(result: Any) -> list[str]:
    """Per design with rescued branches (``plan_source`` "rescue: ...",
    :mod:`catsim.planning.rescue`): how many, and which."""
    lines = []
    for d in result.designs:
        got = sorted(
            b for b, t in result.tracks.get(d, {}).items() if t.plan_source.startswith("rescue")
        )
        if got:
            shown = ", ".join(got[:8]) + (f", ... ({len(got)} in all)" if len(got) > 8 else "")
            lines.append(
                f"rescue: {d.label}: {len(got)} branch{'es' if len(got) != 1 else ''} the greedy "
                f"walk failed near the end, tracked by re-planning its last steps ({shown})"
            )
    return lines


def look_ahead_lines(result: Any) -> list[str]:
    """With look-ahead (``result.plan`` not greedy): per design, the branches the
    greedy walk failed and the look-ahead tracked."""
    if getattr(result, "plan", "greedy") == "greedy":
        return []
    lines = []
    for d in result.designs:
        got = list(result.look_ahead.get(d, []))
        failed = sum(not t.success for t in result.tracks.get(d, {}).values()) + len(got)
        shown = ", ".join(got[:8]) + (f", ... ({len(got)} in all)" if len(got) > 8 else "")
        lines.append(
            f"{result.plan}: {d.label}: greedy fails {failed} branch"
            f"{'es' if failed != 1 else ''}, look-ahead tracks {len(got)}"
            + (f" ({shown})" if got else "")
        )
    return lines


def monotone_lines(
    embedded: Mapping[Any, Any], non_monotone: Sequence[Mapping[str, Any]]
) -> list[str]:
    """Notes under the selection table: which designs embed which (success can only
    grow from one to the other), and every pair of counts where it did not."""
    lines = []
    if embedded:
        pairs = ", ".join(
            f"success({large}) ⊇ success({small})" for large, small in embedded.items()
        )
        lines.append(
            f"note: monotone by construction: {pairs} (twice the sections, each tried with "
            "the smaller design's plan)"
        )
    for row in non_monotone:
        lost = list(row["branches"])
        shown = ", ".join(lost[:6]) + (f", ... ({len(lost)} in all)" if len(lost) > 6 else "")
        lines.append(
            f"note: non-monotone in the count: {row['more']} actuators lose "
            f"{len(lost)} branch{'es' if len(lost) != 1 else ''} that {row['fewer']} "
            f"track ({shown}); these counts do not embed each other"
        )
    return lines


# ---------------------------------------------------------------------- one trajectory

#: The plan table: (header, cell) per column; the moment column repeats per actuator.
_PLAN_BEFORE_MOMENTS: tuple[tuple[str, Callable[[StepRecord], str]], ...] = (
    ("step", lambda s: str(s.step)),
    ("target s (cm)", lambda s: f"{s.target_arc:.3f}"),
)
_PLAN_AFTER_MOMENTS: tuple[tuple[str, Callable[[StepRecord], str]], ...] = (
    ("Δd (cm)", lambda s: f"{s.insertion_step:.4f}"),
    ("depth (cm)", lambda s: f"{s.depth:.4f}"),
    ("d_tip (cm)", lambda s: f"{s.d_tip:.4f}"),
    ("d_body mean (cm)", lambda s: f"{s.d_body_mean:.4f}"),
    ("d_body max (cm)", lambda s: f"{s.d_body_max:.4f}"),
)


def plan_table(track: TrackResult) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a trajectory's plan, one row per completed step."""
    moments = [f"M_{i} (N·m)" for i in range(1, track.n_actuators + 1)]
    roll = any(s.is_3d and (s.roll_deg != 0.0 or s.roll_change_deg != 0.0) for s in track.steps)
    after = [h for h, _ in _PLAN_AFTER_MOMENTS] + (["roll (deg)", "Δroll (deg)"] if roll else [])
    header = [h for h, _ in _PLAN_BEFORE_MOMENTS] + moments + after
    rows = [
        [cell(s) for _, cell in _PLAN_BEFORE_MOMENTS]
        + [moment(m) for m in s.moments]
        + [cell(s) for _, cell in _PLAN_AFTER_MOMENTS]
        + ([f"{s.roll_deg:+.2f}", f"{s.roll_change_deg:+.2f}"] if roll else [])
        for s in track.steps
    ]
    return header, rows


def track_outcome(
    track: TrackResult, tracking: Mapping[str, Any], per_moment: float = math.nan
) -> str:
    """The outcome of one trajectory: success, or the failing step with its best
    distances and which threshold was broken. ``tracking`` is the scenario's
    ``tracking`` table as in ``results.json``; ``per_moment`` = r / (E I) in
    1/(N·m) adds the plan's largest strain."""
    tip_limit = float(tracking["tip_threshold_cm"])
    body_limit = float(tracking["body_threshold_cm"])
    metric = str(tracking.get("body_metric", "max"))
    head = f"branch {track.branch}, {track.design.label}: "
    if track.success:
        return (
            head + f"success, {track.steps_completed} / {track.n_targets} steps, "
            f"discrepancy {_fmt(track.discrepancy, '.4f')} cm, "
            f"max |M| {_magnitude(track.max_moment_Nm)} N·m"
            + _strain_words(track, per_moment)
            + f", time {track.total_time_s:.3f} s"
        )
    f = track.failure
    if f is None:
        return head + (
            f"incomplete (interrupted), {track.steps_completed} / {track.n_targets} steps done"
        )
    if f.impassable is not None:  # not tracked: too narrow (method.md section 8)
        p = f.impassable
        return head + (
            f"failed (impassable): lumen radius {p.radius_cm:.4g} cm <= r + m = "
            f"{p.limit_cm:.4g} cm at s = {p.at_cm:.4g} cm (narrow from s = {p.start_cm:.4g} to "
            f"{p.end_cm:.4g} cm); not tracked"
        )
    d_body = f.d_body_max if metric == "max" else f.d_body_mean

    def words(b: str) -> str:
        if b == "d_tip":
            return f"d_tip {_fmt(f.d_tip, '.4f')} > {tip_limit:g} cm"
        if b == "d_wall":
            wall = math.nan if f.wall_excess is None else f.wall_excess
            return f"d_wall (lumen clearance) {_fmt(wall, '.4f')} > 0 cm"
        return f"d_body ({metric}) {_fmt(d_body, '.4f')} > {body_limit:g} cm"

    broken = ", ".join(words(b) for b in f.broken)
    return (
        head + f"failed at step {f.step} of {track.n_targets} (target at s = "
        f"{f.target_arc:.3f} cm): best d_tip = {_fmt(f.d_tip, '.4f')} cm, "
        f"d_body mean / max = {_fmt(f.d_body_mean, '.4f')} / "
        f"{_fmt(f.d_body_max, '.4f')} cm; broken: {broken}"
    )


def _strain_words(track: TrackResult, per_moment: float) -> str:
    if not math.isfinite(per_moment):
        return ""
    return f" (strain {_fmt(100.0 * track.max_moment_Nm * per_moment, '.3g')} %)"


def print_track(
    track: TrackResult,
    tracking: Mapping[str, Any],
    title: str | None,
    per_moment: float = math.nan,
) -> None:
    """A trajectory's plan table and its outcome, on stdout (``per_moment`` = r / (E I)
    in 1/(N·m) adds the plan's largest strain)."""
    header, rows = plan_table(track)
    print_table(header, rows, title=title)
    print(track_outcome(track, tracking, per_moment), file=sys.stdout)
    if track.plan_source != "search":
        print(f"plan: {track.plan_source}", file=sys.stdout)


def plan_title(scenario_name: str, track: TrackResult) -> str:
    """The title of a plan table (shown by ``rich`` only)."""
    return f"{scenario_name}: plan for branch {track.branch}, {track.design.label}"


# ------------------------------------------------------------------------------ progress


@contextmanager
def progress(
    enabled: bool, tasks: Sequence[tuple[Any, str, int]]
) -> Iterator[Callable[[Any, int], None]]:
    """A rich progress display on stderr, one bar per task ``(key, label, total)``.

    Yields ``advance(key, k)``; a no-op when ``enabled`` is False.
    """
    if not enabled:
        yield lambda key, k: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bars = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("elapsed"), TimeElapsedColumn(), TextColumn("remaining"),
        TimeRemainingColumn(), console=Console(stderr=True),
    )  # fmt: skip
    with bars:
        ids = {key: bars.add_task(label, total=total) for key, label, total in tasks}
        yield lambda key, k: bars.advance(ids[key], k)
