"""Finding optimiser plugins by name: entry points, validation and construction.

Built-in and third-party optimisers alike register an entry point in the group
``catsim.optimizers`` (:data:`ENTRY_POINT_GROUP`) naming a class or factory that is
called with the user's options as keyword arguments. Plugins are imported lazily:
:func:`available_optimizers` imports all of them, the other functions only the one
asked for. A plugin that fails to import gives an :class:`OptimizerPluginWarning`
and never breaks the others.

Callers that check a user's choice early and build optimisers later (one per
tracker, possibly in worker processes) call :func:`resolve_optimizer` once and keep
the :class:`OptimizerChoice`; :func:`create_optimizer` is the one-off shortcut.
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from catsim._checks import did_you_mean
from catsim.optimizers.problem import Optimizer

__all__ = [
    "ENTRY_POINT_GROUP",
    "OptimizerChoice",
    "OptimizerPluginWarning",
    "available_optimizers",
    "create_optimizer",
    "resolve_optimizer",
]

ENTRY_POINT_GROUP = "catsim.optimizers"
"""Entry-point group under which optimiser plugins register."""


class OptimizerPluginWarning(UserWarning):
    """An optimiser plugin is registered but cannot be loaded (the others still work)."""


# Warnings name the caller of the public function: warn <- helper <- public <- caller.
_CALLER = 3


def _entry_points(stacklevel: int = _CALLER) -> dict[str, EntryPoint]:
    """Registered plugin entry points by name (first registration of a name wins)."""
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        other = found.get(ep.name)
        if other is None:
            found[ep.name] = ep
        elif other.value != ep.value:
            warnings.warn(
                f"optimizer plugin name {ep.name!r} is registered twice ({other.value!r} and "
                f"{ep.value!r}); using {other.value!r}",
                OptimizerPluginWarning,
                stacklevel=stacklevel,
            )
    return found


def _load(ep: EntryPoint, stacklevel: int = _CALLER) -> Any | None:
    """Load an entry point; on any failure warn and return None."""
    try:
        obj = ep.load()
    except Exception as exc:  # a broken plugin must not break the others
        warnings.warn(
            f"optimizer plugin {ep.name!r} ({ep.value}) failed to load and is skipped: "
            f"{type(exc).__name__}: {exc}",
            OptimizerPluginWarning,
            stacklevel=stacklevel,
        )
        return None
    if not callable(obj):
        warnings.warn(
            f"optimizer plugin {ep.name!r} ({ep.value}) is not callable and is skipped",
            OptimizerPluginWarning,
            stacklevel=stacklevel,
        )
        return None
    return obj


def _describe(obj: Any) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.strip().splitlines()[0].strip() if doc.strip() else ""


def available_optimizers() -> dict[str, str]:
    """Optimisers that can be loaded now, with a one-line description each.

    Every registered plugin is imported (lazily, at this call). A plugin that fails to
    import gives an :class:`OptimizerPluginWarning` and is left out.

    Returns
    -------
    dict
        Name -> first line of the plugin's docstring, sorted by name.
    """
    out: dict[str, str] = {}
    for name, ep in sorted(_entry_points().items()):
        obj = _load(ep)
        if obj is not None:
            out[name] = _describe(obj)
    return out


def _factory(name: str) -> tuple[EntryPoint, Callable[..., Any]]:
    """The entry point and loaded factory of plugin ``name``; only that plugin is imported.

    Called from a public function, so warnings point one frame further up.
    """
    eps = _entry_points(_CALLER + 1)
    registered = sorted(eps)
    listing = ", ".join(registered) if registered else "(none registered)"
    ep = eps.get(name) if isinstance(name, str) else None
    if ep is None:
        close = did_you_mean(name, registered, cutoff=0.5)
        hint = f" (did you mean {close!r}?)" if close else ""
        raise ValueError(f"unknown optimizer {name!r}{hint}; available optimizers: {listing}")
    factory = _load(ep, _CALLER + 1)
    if factory is None:
        raise ValueError(
            f"optimizer {name!r} ({ep.value}) is registered but failed to load "
            f"(see the OptimizerPluginWarning); registered optimizers: {listing}"
        )
    return ep, factory


def _instantiate(
    name: str, plugin: str, factory: Callable[..., Any], options: Mapping[str, Any] | None
) -> Optimizer:
    """Call ``factory(**options)`` and check that the result can ``minimize``."""
    if options is not None and not isinstance(options, Mapping):
        raise ValueError(
            f"optimizer {name!r}: options must be a table of name = value, "
            f"got {type(options).__name__}"
        )
    opts = dict(options or {})
    try:
        obj = factory(**opts)
    except TypeError as exc:
        # Typically a third-party factory without **options given an unknown keyword.
        raise ValueError(f"optimizer {name!r}: invalid options {sorted(opts)}: {exc}") from exc
    if not callable(getattr(obj, "minimize", None)):
        raise TypeError(
            f"optimizer plugin {name!r} ({plugin}) produced {type(obj).__name__!r}, "
            "which has no minimize(problem) method"
        )
    return obj


def create_optimizer(name: str, options: Mapping[str, Any] | None = None) -> Optimizer:
    """Instantiate the optimiser plugin registered as ``name``.

    Only the requested plugin is imported. To check a choice once and build
    optimisers from it later, use :func:`resolve_optimizer`.

    Parameters
    ----------
    name : str
        Entry-point name in the group ``catsim.optimizers`` (e.g. ``"ga"``).
    options : mapping, optional
        Keyword options passed to the plugin (values may be strings).

    Returns
    -------
    Optimizer
        The plugin instance.

    Raises
    ------
    ValueError
        Unknown name (the message lists the registered ones), a plugin that failed
        to load, or invalid options.
    TypeError
        The plugin produced an object without a ``minimize`` method.
    """
    ep, factory = _factory(name)
    return _instantiate(name, ep.value, factory, options)


@dataclass(frozen=True)
class OptimizerChoice:
    """An optimiser name with options that are known to be valid.

    Made by :func:`resolve_optimizer`, which builds the optimiser once to check the
    options; :meth:`create` then builds as many as needed without looking the
    plugin up again. A choice pickles by name and options (the plugin is looked up,
    not built, in the receiving process), so it can be sent to worker processes
    whatever kind of factory the plugin registered.

    Attributes
    ----------
    name : str
        Entry-point name of the plugin.
    options : dict
        The options as given (names and values not yet coerced), a plain copy.
    resolved_options : dict or None
        Every option the plugin declares with its coerced value, defaults included,
        when the plugin exposes ``options.as_dict()`` (all
        :class:`~catsim.optimizers.OptimizerOptions` users do); else None.
    factory : callable
        The plugin's registered class or factory.
    plugin : str
        The entry point's target, ``"module:attribute"``, for messages.
    """

    name: str
    options: dict[str, Any]
    resolved_options: dict[str, Any] | None
    factory: Callable[..., Any] = field(repr=False, compare=False)
    plugin: str = field(default="", compare=False)

    def create(self) -> Optimizer:
        """A new optimiser instance with these options."""
        return _instantiate(self.name, self.plugin, self.factory, self.options)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_choice_here, (self.name, self.options, self.resolved_options, self.plugin))


def _choice_here(
    name: str, options: dict[str, Any], resolved_options: dict[str, Any] | None, plugin: str
) -> OptimizerChoice:
    """Rebuild an unpickled choice with this process's factory for ``name``.

    The entry point's target is imported directly (scanning every installed
    distribution for entry points costs ~10 ms); if that fails the plugin is looked
    up by name, with the registry's usual errors.
    """
    try:
        factory = EntryPoint(name, plugin, ENTRY_POINT_GROUP).load()
    except Exception:  # no target recorded, or it moved: look the name up
        ep, factory = _factory(name)
        plugin = ep.value
    return OptimizerChoice(name, options, resolved_options, factory, plugin)


def resolve_optimizer(name: str, options: Mapping[str, Any] | None = None) -> OptimizerChoice:
    """Check that plugin ``name`` loads and accepts ``options``; return the choice.

    The plugin is instantiated exactly once, to validate the options (a plugin's
    constructor is where its options are checked). Errors are those of
    :func:`create_optimizer`, with the same messages.

    Parameters
    ----------
    name : str
        Entry-point name in the group ``catsim.optimizers`` (e.g. ``"ga"``).
    options : mapping, optional
        Keyword options for the plugin (values may be strings).

    Returns
    -------
    OptimizerChoice
        Name, options as a plain dict, the plugin's resolved options and its factory.

    Raises
    ------
    ValueError
        Unknown name, a plugin that failed to load, or invalid options.
    TypeError
        The plugin produced an object without a ``minimize`` method.
    """
    ep, factory = _factory(name)
    instance = _instantiate(name, ep.value, factory, options)
    declared = getattr(instance, "options", None)
    resolved = declared.as_dict() if callable(getattr(declared, "as_dict", None)) else None
    return OptimizerChoice(name, dict(options or {}), resolved, factory, ep.value)
