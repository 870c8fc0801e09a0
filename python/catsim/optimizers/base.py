"""Compatibility module: plugins written against ``catsim.optimizers.base`` keep working.

``catsim.optimizers.base`` used to hold the whole plugin interface. It now lives in
:mod:`catsim.optimizers.problem`, :mod:`~catsim.optimizers.ranking`,
:mod:`~catsim.optimizers.options` and :mod:`~catsim.optimizers.registry`; import from
:mod:`catsim.optimizers` instead. This module only re-exports the package's public
names (a superset of the ones it used to define), so that old imports keep working.
"""

from __future__ import annotations

from catsim.optimizers import *  # noqa: F403
from catsim.optimizers import __all__  # noqa: F401
