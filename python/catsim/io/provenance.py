"""How a run was made, as recorded in ``results.json``: versions, the optimiser with
its resolved options, the time of writing."""

from __future__ import annotations

import datetime
import platform
from collections.abc import Mapping
from importlib import metadata
from typing import Any

__all__ = ["now", "optimizer_record", "versions"]


def versions() -> dict[str, str]:
    """Versions of catsim, numpy, cma, nlopt and Python, and the platform string."""
    from catsim import __version__

    out: dict[str, str] = {"catsim": __version__}  # the code actually imported
    for name in ("numpy", "cma", "nlopt", "rich", "matplotlib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = platform.python_version()
    out["platform"] = platform.platform()
    return out


def optimizer_record(name: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """Optimiser name, options as given, and the plugin's full resolved options if known."""
    record: dict[str, Any] = {"name": name, "options": dict(options)}
    try:
        from catsim.optimizers import create_optimizer

        opts = getattr(create_optimizer(name, options), "options", None)
        if opts is not None and hasattr(opts, "as_dict"):
            record["resolved_options"] = opts.as_dict()
    except (ValueError, TypeError):  # results of a plugin no longer installed
        pass
    return record


def now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
