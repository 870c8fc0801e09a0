"""What ``select`` and ``track`` share as runs that survive: the results-folder options
(``--out``, ``--resume``, ``--overwrite``), the settings a resumed run takes from its
store, the optimiser resolved once, and the exit status of a run that stopped early.

A run's folder is checked, locked and opened before any work
(:class:`catsim.io.run_folder.RunFolder`); every finished unit of work is stored as it
finishes; ``--resume DIR`` continues a run killed at any moment with the settings it
was started with (settings given again must match them) and ends with the same
results as an uninterrupted run.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catsim.cli.common import EXIT_INTERRUPTED, UsageError, check_optimizer, load_scenario

if TYPE_CHECKING:
    from catsim.optimizers import OptimizerChoice
    from catsim.scenario import Scenario

__all__ = [
    "EXIT_TERMINATED",
    "EXIT_WORKER_LOST",
    "RunSettings",
    "add_folder_options",
    "stop_status",
]

#: SIGTERM: 128 + 15, as shells report a process ended by it.
EXIT_TERMINATED = 143
#: A worker process died twice on one task (the rest of the run is kept).
EXIT_WORKER_LOST = 1


def add_folder_options(p: argparse.ArgumentParser) -> None:
    """``--resume`` and ``--overwrite`` (``--out`` is a run option)."""
    p.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the run stored in DIR (killed, interrupted or complete) with the "
        "settings it was started with; settings given again must match them",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the results of an earlier run in --out (without it such a folder is refused)",
    )


class RunSettings:
    """The settings of a run: from the command line, else from the resumed run's
    store, else from the scenario."""

    def __init__(self, args: argparse.Namespace, scenario_arg: str | None) -> None:
        from catsim.io.run_folder import RunFolder

        self.args = args
        self.stored: dict[str, Any] | None = None
        if args.resume is not None:
            if args.overwrite:
                raise UsageError("--resume and --overwrite exclude each other")
            if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
                raise UsageError(
                    f"--out {args.out!r} and --resume {args.resume!r} name different folders"
                )
            self.stored = RunFolder.stored_header(args.resume)
            if self.stored.get("kind") == "sweep":
                raise UsageError(
                    f"--resume {args.resume!r} holds a sweep; continue it with "
                    f"'catsim sweep STUDY.toml --resume {args.resume}'"
                )
        self.scenario = self._scenario(scenario_arg)

    def _scenario(self, scenario_arg: str | None) -> Scenario:
        from catsim.cli.scenario_flags import scenario_from_args, uses_scenario_flags

        if uses_scenario_flags(self.args):
            return scenario_from_args(self.args, scenario_arg)
        if scenario_arg is not None:
            return load_scenario(scenario_arg)
        if self.stored is None:
            raise UsageError(
                "name the scenario (--tree / --scenario, or --centerline FILE) or give --resume DIR"
            )
        from catsim.scenario import scenario_from_dict

        source = self.stored.get("provenance", {}).get("source")
        return scenario_from_dict({**self.stored["scenario"], "source": source})

    def setting(self, given: Any, key: str, default: Any) -> Any:
        """``given`` if set on the command line, else the stored run's, else ``default``."""
        if given is not None:
            return given
        if self.stored is not None and key in self.stored.get("settings", {}):
            return self.stored["settings"][key]
        return default

    def seed(self) -> int:
        if self.args.seed is not None:
            return int(self.args.seed)
        return int(self.stored["seed"]) if self.stored is not None else self.scenario.seed

    def optimizer(self, cli_options: Mapping[str, Any]) -> OptimizerChoice:
        """The optimiser, validated once: name and options from the command line
        (merged over the scenario's), else those of the resumed run."""
        if self.stored is not None and self.args.optimizer is None and not cli_options:
            stored = self.stored["optimizer"]
            return check_optimizer(stored["name"], stored["options"])
        name = self.args.optimizer or self.scenario.optimizer.name
        return check_optimizer(name, {**dict(self.scenario.optimizer.options), **cli_options})

    def folder(self, default_name: str) -> Path:
        from catsim.io import default_out_dir

        if self.args.resume is not None:
            return Path(self.args.resume)
        return Path(self.args.out) if self.args.out else default_out_dir(default_name)


def stop_status(stopped_by: str | None) -> int | None:
    """The exit status of a run that stopped early (None: it did not)."""
    if stopped_by is None:
        return None
    if stopped_by == "SIGINT":
        return EXIT_INTERRUPTED
    if stopped_by == "SIGTERM":
        return EXIT_TERMINATED
    return EXIT_WORKER_LOST
