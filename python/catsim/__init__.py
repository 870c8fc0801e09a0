"""catsim: simulator and planner for multi-actuator soft catheter robots.

The public API is Python; the numeric core is the private extension
``catsim._core``. Heavy names are imported lazily so that ``catsim --help`` and
pure-Python modules (scenario files, trees) load without touching the extension.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "Catheter": "catsim.model.catheter",
    "Centerline": "catsim.model.centerline",
    "load_scenario": "catsim.scenario",
    "Scenario": "catsim.scenario",
    "ScenarioError": "catsim.scenario",
    "track": "catsim.planning.tracking",
    "TrackResult": "catsim.planning.tracking",
    "select": "catsim.planning.selection",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'catsim' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(__all__)
