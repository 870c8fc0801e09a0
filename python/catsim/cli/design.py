"""``catsim design``: optimise the continuous parameters of a catheter design for one
actuator count with CMA-ES, every evaluation a sweep case (:mod:`catsim.sweep.design`)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from catsim.cli import render
from catsim.cli.args import add_command, count_arg, workers_arg
from catsim.cli.common import EXIT_OK, UsageError, note
from catsim.cli.runs import EXIT_WORKER_LOST, add_folder_options, stop_status

#: The machine-readable result in the run's folder.
RESULT_FILE = "design.json"
#: Default CMA-ES generations (with --population, or CMA-ES's own 4 + 3 ln d).
DEFAULT_GENERATIONS = 4
MAX_POPULATION = 10_000
MAX_GENERATIONS = 10_000

EPILOG = """\
The study file gives the cohort (its vessels: built-in scenarios, scenario files,
network files), the base design (its first design; default each vessel's catheter),
the step optimiser and seeds. CMA-ES varies, for --count N actuators:
  section_lengths     N lengths that keep the catheter length, each >= --min-section
                      (softmax weights: every vector is a valid design)
  bending_directions  N directions in degrees (periodic; start: the base's pattern),
                      tracked with the 3D model as select tracks a custom design
  radius, modulus     within --bounds (default the base value +/- 25 %)
and ranks designs by: branches tracked over the whole cohort, then the robust success
probability (with an [uncertainty] table: the re-planned reading, else the open
loop), then the smallest largest strain. A design is one catheter: a base with
several bending_patterns is refused (set one in the study's design). The
equal-sections design and the base design are evaluated too. Each generation's
designs x vessels are sweep cases on a Dask LocalCluster (one worker per core), an
existing cluster (--scheduler) or this process (--workers 1), stored in
DIR/results.sqlite as they finish; the best design goes to DIR/design.json.

examples:
  catsim design study.toml --count 2 --out results/d2
  catsim design study.toml --count 3 --vary section_lengths,radius --bounds radius=0.3:0.5
  catsim design study.toml --count 2 --budget 24 --population 6 --seed 1
  catsim design study3d.toml --count 2 --vary section_lengths,bending_directions
  catsim design study.toml --resume results/d2    continue a killed run (its settings)

exit status: 0 done, 2 bad input, 130 interrupted, 143 terminated (SIGTERM),
1 Dask gave up on a task whose workers kept dying
"""


def _positive(limit: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if not 1 <= value <= limit:
            raise argparse.ArgumentTypeError(f"must be from 1 to {limit}, got {value}")
        return value

    return parse


def _seed(text: str) -> int:
    from catsim.sweep.design import MAX_SEED

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be from 0 to {MAX_SEED}, got {value}")
    return value


def _length(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive length in cm, got {text!r}")
    return value


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``design`` to the subcommands."""
    p = add_command(
        sub,
        "design",
        run,
        summary="optimise a catheter design (CMA-ES over sweep cases)",
        description="Optimise section lengths (and optionally bending directions, radius, "
        "modulus) for a given actuator count over the vessels of a study file, and "
        "report the best design against equal sections.",
        epilog=EPILOG,
    )
    p.add_argument("study", metavar="STUDY.toml", help="the study file (vessels, base design)")
    p.add_argument(
        "--count",
        type=count_arg,
        metavar="N",
        help="actuator count (required, except with --resume: the stored run's)",
    )
    p.add_argument(
        "--vary",
        metavar="LIST",
        help="parameters to optimise, comma-separated: section_lengths, bending_directions, "
        "radius, modulus (default section_lengths)",
    )
    p.add_argument(
        "--bounds",
        metavar="SPEC",
        help="bounds of radius (cm) and modulus (Pa): radius=0.3:0.5,modulus=5e7:2e8",
    )
    p.add_argument(
        "--min-section",
        type=_length,
        metavar="CM",
        help="shortest section length in cm (default a tenth of an equal section)",
    )
    p.add_argument(
        "--population",
        type=_positive(MAX_POPULATION),
        metavar="P",
        help="CMA-ES population (default 4 + 3 ln d, d the number of parameters; at least 2)",
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--generations",
        type=_positive(MAX_GENERATIONS),
        metavar="G",
        help=f"CMA-ES generations (default {DEFAULT_GENERATIONS})",
    )
    group.add_argument(
        "--budget",
        type=_positive(MAX_POPULATION * MAX_GENERATIONS),
        metavar="B",
        help="designs CMA-ES may evaluate (generations = B // population, at least 1); "
        "the baselines are extra",
    )
    p.add_argument("--seed", type=_seed, metavar="S", help="CMA-ES seed (default 0)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    p.add_argument(
        "--workers",
        type=workers_arg,
        metavar="N",
        help="LocalCluster worker processes (default: one per core); 1 = in this process",
    )
    p.add_argument("--out", metavar="DIR", help="results folder; default results/<study>-design")
    add_folder_options(p)
    p.add_argument("--quiet", action="store_true", help="no notes: print only the result")


def with_stored(args: argparse.Namespace, stored: dict[str, Any]) -> argparse.Namespace:
    """``args`` with the flags not given taken from a stored run's settings (--resume)."""
    out = argparse.Namespace(**vars(args))
    if out.count is None:
        out.count = stored["count"]
    if out.vary is None:
        out.vary = ",".join(stored["vary"])
    if out.bounds is None and stored["bounds"]:
        out.bounds = ",".join(f"{k}={lo!r}:{hi!r}" for k, (lo, hi) in stored["bounds"].items())
    if out.min_section is None:
        out.min_section = stored["min_section_cm"]
    if out.population is None:
        out.population = stored["population"]
    if out.generations is None and out.budget is None:
        out.generations = stored["generations"]
    if out.seed is None:
        out.seed = stored["seed"]
    return out


def settings_from(args: argparse.Namespace, study: Any) -> Any:
    """The :class:`~catsim.sweep.design.DesignSettings` of the command line."""
    from catsim.sweep.design import DesignSettings, base_cases, check_cohort
    from catsim.sweep.design_space import DesignError, DesignSpace, parse_bounds, parse_vary

    if args.count is None:
        raise UsageError("--count is required (the actuator count to design for)")
    vary = parse_vary(args.vary if args.vary is not None else "section_lengths")
    bounds = parse_bounds(args.bounds) if args.bounds is not None else None
    cohort = base_cases(study)
    lengths = {c.vessel.id: c.scenario.catheter.length_cm for c in cohort}
    if len(set(lengths.values())) > 1:
        raise DesignError(
            "the vessels' catheters have different lengths; a design is one catheter: "
            "set length_cm in the study's design",
            file=study.file,
            field="vessels",
            value=lengths,
        )
    base = cohort[0].scenario.catheter
    space = DesignSpace.build(
        args.count,
        vary,
        {
            "length_cm": base.length_cm,
            "radius_cm": base.radius_cm,
            "youngs_modulus_pa": base.youngs_modulus_pa,
        },
        bounds,
        args.min_section,
    )
    check_cohort(study, space)
    population = args.population or 4 + int(3 * math.log(space.dimension))
    if population < 2:
        raise UsageError(
            f"--population {population}: must be at least 2 (CMA-ES ranks its candidates)"
        )
    generations = (
        max(1, args.budget // population)
        if args.budget is not None
        else args.generations or DEFAULT_GENERATIONS
    )
    return DesignSettings(space, population, generations, args.seed or 0)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Run the optimisation; print and save the best design; exit 0 when it finished."""
    from catsim.cli.sweep import StudyCluster, check_study_flags, study_folder
    from catsim.io.atomic import atomic_open
    from catsim.io.encoding import strict_json
    from catsim.io.run_folder import RunFolder
    from catsim.planning.process_guard import sigterm_as_interrupt
    from catsim.sweep import load_study
    from catsim.sweep.design import run_design

    check_study_flags(args)
    study = load_study(args.study)
    out = study_folder(args, f"{study.name}-design")
    if args.resume is not None:  # the flags not given are the stored run's
        stored = RunFolder.stored_header(out, field="--resume")
        if stored.get("kind") != "design":
            raise UsageError(
                f"--resume {args.resume!r} holds a {stored.get('kind', 'catsim')} run, "
                "not a design run"
            )
        args = with_stored(args, stored["settings"])
    settings = settings_from(args, study)
    if len(study.designs) > 1:
        note(args, f"note: the study has {len(study.designs)} designs; the first is the base")
    header = study.header()
    header["kind"] = "design"
    header["settings"] = strict_json(settings.to_dict())
    with (
        sigterm_as_interrupt(),
        StudyCluster(args) as client,
        RunFolder.open(
            out,
            header,
            resume=args.resume is not None,
            overwrite=args.overwrite,
            field="--resume" if args.resume is not None else "--out",
        ) as rf,
    ):
        space = settings.space
        note(
            args,
            f"catsim design: {study.name}, {space.count} actuators, varying "
            f"{', '.join(space.vary)}; {settings.generations} generations of "
            f"{settings.population} x {len(study.vessels)} vessel(s), seed {settings.seed}"
            + (f"; resuming {out}" if rf.resumed else ""),
        )

        def on_generation(g: int, results: list[Any]) -> None:
            best = min(results, key=lambda r: r.score.key())
            s = best.score
            note(
                args,
                f"  generation {g}: best {best.id} tracks {s.tracked}/{s.total}, "
                f"largest strain {_percent(s.max_strain)}",
            )

        outcome = run_design(study, settings, rf.store, client=client, on_generation=on_generation)
        status = stop_status(outcome.stopped_by)
        if status is None:
            report = strict_json(outcome.report(settings))
            rf.store.put("result", "design", report)
            with atomic_open(out / RESULT_FILE) as fh:
                json.dump(report, fh, indent=2)
            rf.store.mark_complete(True)
    if status is not None:
        reason = "interrupted" if status != EXIT_WORKER_LOST else outcome.stopped_by
        print(f"catsim design: {reason}: finished work kept in {out}", file=sys.stderr)
        print(f"  continue with: catsim design {args.study} --resume {out}", file=sys.stderr)
        return status
    print_report(report)
    note(
        args,
        f"results saved to {out / RESULT_FILE} ({outcome.computed_units} units computed)",
    )
    return EXIT_OK


def _percent(x: float | None) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100.0 * x:.1f} %"


def _values_text(values: dict[str, Any], count: int) -> str:
    n = str(count)
    parts = []
    if "section_lengths_cm" in values:
        parts.append(
            "section lengths ["
            + ", ".join(f"{v:.3f}" for v in values["section_lengths_cm"][n])
            + "] cm"
        )
    if "bending_directions_deg" in values:
        dirs = values["bending_directions_deg"][n]
        parts.append("bending directions [" + ", ".join(f"{v:.1f}" for v in dirs) + "] deg")
    if "radius_cm" in values:
        parts.append(f"radius {values['radius_cm']:.4g} cm")
    if "youngs_modulus_pa" in values:
        parts.append(f"modulus {values['youngs_modulus_pa']:.4g} Pa")
    return ", ".join(parts)


def print_report(report: dict[str, Any]) -> None:
    """Print a design run's result (``design.json``): best design, table, improvement."""
    count = report["settings"]["count"]
    best, equal = report["best"], report["equal_sections"]
    print(f"best design {best['design']}: {_values_text(best['values'], count)}")
    pairs = (("best", best), ("equal sections", equal))
    robust = any(v.get("robust_success") is not None for _, e in pairs for v in e["vessels"])
    rows = []
    for label, entry in pairs:
        for v in entry["vessels"]:
            rows.append(
                [
                    label,
                    str(v["vessel"]),
                    f"{v['passed']}/{v['total']}",
                    "none" if v["selected"] is None else str(v["selected"]),
                    _percent(v["max_strain"]),
                ]
                + ([_percent(v.get("robust_success"))] if robust else [])
            )
    render.print_table(
        ["design", "vessel", "branches tracked", "selected", "largest strain"]
        + (["robust success"] if robust else []),
        rows,
        title=f"{count} actuators: best design and equal sections",
        left=(0, 1),
    )
    gain = report["improvement_over_equal_sections"]
    b, e = best["score"], equal["score"]
    robust_text = (
        ""
        if gain["robust_success"] is None
        else f", robust success {_percent(e['robust_success'])} -> {_percent(b['robust_success'])}"
    )
    print(
        f"improvement over equal sections: {gain['branches']:+d} branches "
        f"({e['tracked']}/{e['total']} -> {b['tracked']}/{b['total']}){robust_text}, "
        f"largest strain {_percent(e['max_strain'])} -> {_percent(b['max_strain'])} "
        f"({report['evaluations']} designs evaluated)"
    )


def is_design_folder(folder: str | Path) -> bool:
    """True when ``folder`` holds the store of a ``catsim design`` run."""
    from catsim.io.store import STORE_FILE, RunStore, StoreError

    if not (Path(folder) / STORE_FILE).is_file():
        return False
    try:
        with RunStore.open(folder) as store:
            return store.header.get("kind") == "design"
    except StoreError:
        return False


def report_design(folder: str | Path) -> int:
    """``catsim report DIR`` on a design folder: print its result again (from the store)."""
    from catsim.io.store import RunStore

    with RunStore.open(folder) as store:
        result = store.units("result").get("design")
    if result is None:
        raise UsageError(
            f"{folder}: the design run did not finish; continue it with catsim design --resume"
        )
    print_report(result)
    return EXIT_OK
