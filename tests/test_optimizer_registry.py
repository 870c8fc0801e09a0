"""Optimiser options and the plugin registry.

Options: coercion of loosely typed values, range checks and error messages. Registry:
entry-point loading, broken and duplicate plugins, one validation per choice
(:func:`resolve_optimizer`) and the compatibility module ``catsim.optimizers.base``.
The optimisers themselves are tested in ``test_optimizers.py``.
"""

from __future__ import annotations

import inspect
import multiprocessing
import operator
import pickle
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path

import pytest

import catsim.optimizers
from catsim.optimizers import (
    ENTRY_POINT_GROUP,
    OptimizerChoice,
    OptimizerOptions,
    OptimizerPluginWarning,
    available_optimizers,
    create_optimizer,
    resolve_optimizer,
)
from catsim.optimizers import registry as opt_registry
from catsim.optimizers.cmaes import CMAES
from catsim.optimizers.cobyla import Cobyla
from catsim.optimizers.ga import GAOptions, GeneticAlgorithm

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
BUILTINS = {"ga": GeneticAlgorithm, "cmaes": CMAES, "cobyla": Cobyla}
ALL = pytest.mark.parametrize("name", sorted(BUILTINS))


# ------------------------------------------------------------------------- options


def test_options_are_coerced_from_strings():
    ga = GeneticAlgorithm(
        population_size="80", crossover_fraction="0.7", max_generations="none", blend=1
    )
    o = ga.options
    assert o.population_size == 80 and type(o.population_size) is int
    assert o.crossover_fraction == 0.7 and o.max_generations is None
    assert o.blend == 1.0 and type(o.blend) is float
    # dashes as on a command line, integral floats and exponents for ints
    o = GAOptions.from_mapping({"population-size": 60.0, "stall_generations": "1e2"})
    assert (o.population_size, o.stall_generations) == (60, 100)
    cob = create_optimizer("cobyla", {"stop_when_feasible": "false", "random_starts": "3"})
    assert cob.options.stop_when_feasible is False and cob.options.random_starts == 3


def test_custom_options_class_coercion():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Opts(OptimizerOptions):
        flag: bool = False
        label: str = "x"
        count: int | None = 3

    assert Opts.from_mapping({"flag": "yes"}).flag is True
    assert Opts.from_mapping({"flag": "OFF"}).flag is False
    assert Opts.from_mapping({"flag": 1}).flag is True
    assert Opts.from_mapping({"count": "null"}).count is None
    assert Opts.from_mapping({"label": "abc"}).as_dict() == {
        "flag": False,
        "label": "abc",
        "count": 3,
    }
    for key, value, msg in [
        ("flag", "maybe", "must be a boolean"),
        ("count", "8.5", "must be an integer"),
        ("count", True, "must be an integer"),
        ("label", 5, "must be a string"),
    ]:
        with pytest.raises(ValueError, match=f"my.toml: option '{key}' {msg}"):
            Opts.from_mapping({key: value}, context="my.toml")


def test_malformed_option_tables():
    with pytest.raises(ValueError, match="option 'population_size' is given twice"):
        GAOptions.from_mapping({"population_size": 60, "population-size": 70})
    with pytest.raises(ValueError, match="options must be a table"):
        create_optimizer("ga", [("population_size", 60)])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="options must be a table"):
        GAOptions.from_mapping("population_size=60")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"crossover_fraction": "abc"}, "option 'crossover_fraction' must be a number"),
        ({"crossover_fraction": "nan"}, "must be finite"),
        ({"crossover_fraction": 1.5}, r"'crossover_fraction' must lie in \[0, 1\]"),
        ({"population_size": 1}, "'population_size' must be >= 2"),
        ({"population_size": 10, "elite_count": 10}, "'elite_count' .* smaller"),
        ({"stall_generations": 0}, "'stall_generations' must be > 0"),
    ],
)
def test_bad_option_values_name_the_option(options, match):
    with pytest.raises(ValueError, match=f"optimizer 'ga': .*{match}"):
        create_optimizer("ga", options)


# The messages of the lower-bound checks, as the code before check_at_least wrote them
# (recorded from commit c706fec); option -1 is below every bound.
LOWER_BOUNDS = [
    ("ga", "population_size", "must be >= 2, got -1"),
    ("ga", "elite_count", "must be >= 0, got -1"),
    ("ga", "function_tolerance", "must be >= 0, got -1.0"),
    ("ga", "restart_tolerance", "must be >= 0, got -1.0"),
    ("ga", "blend", "must be >= 0, got -1.0"),
    ("cmaes", "population_size", "must be >= 4, got -1"),
    ("cmaes", "max_restarts", "must be >= 0, got -1"),
    ("cmaes", "population_growth", "must be >= 1, got -1.0"),
    ("cobyla", "random_starts", "must be >= 0, got -1"),
    ("cobyla", "function_tolerance", "must be >= 0, got -1.0"),
    ("cobyla", "constraint_margin", "must be >= 0, got -1.0"),
    ("cobyla", "restart_samples", "must be >= 1, got -1"),
]


@pytest.mark.parametrize(("name", "option", "message"), LOWER_BOUNDS)
def test_lower_bound_messages(name, option, message):
    with pytest.raises(ValueError) as info:
        create_optimizer(name, {option: -1})
    assert str(info.value) == f"optimizer {name!r}: option {option!r} {message}"


def test_lower_bound_checks_skip_none_and_accept_the_bound():
    assert create_optimizer("ga", {"population_size": 2, "elite_count": 0}).options.elite_count == 0
    assert create_optimizer("cmaes", {"population_size": None}).options.population_size is None
    assert create_optimizer("cobyla", {"restart_samples": 1}).options.restart_samples == 1


@ALL
def test_unknown_option_lists_valid_ones(name):
    cls = BUILTINS[name]
    with pytest.raises(ValueError) as info:
        create_optimizer(name, {"max_evals": 10})
    msg = str(info.value)
    assert "unknown option 'max_evals'" in msg
    assert "did you mean 'max_evaluations'" in msg
    # every declared option is listed
    opts_cls = type(cls().options)
    assert all(field in msg for field in opts_cls.field_names())


# ------------------------------------------------------------------------ registry


def test_builtin_entry_points_match_pyproject():
    with open(ROOT / "pyproject.toml", "rb") as fh:
        declared = tomllib.load(fh)["project"]["entry-points"][ENTRY_POINT_GROUP]
    assert set(declared) == {"ga", "cmaes", "cobyla", "slsqp"}
    installed = {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}
    assert {k: installed.get(k) for k in declared} == declared


def test_available_and_create_through_entry_points():
    found = available_optimizers()
    assert {"ga", "cmaes", "cobyla"} <= set(found)
    for name, cls in BUILTINS.items():
        assert found[name] == inspect.getdoc(cls).splitlines()[0]
        obj = create_optimizer(name)
        assert type(obj) is cls and obj.name == name


def test_package_does_not_import_plugins_directly():
    code = (
        "import sys, catsim.optimizers as o; "
        "print(sorted(m for m in sys.modules if m.startswith('catsim.optimizers.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    # The interface modules only; no built-in plugin, and not the compatibility module.
    assert out.stdout.strip() == (
        "['catsim.optimizers.options', 'catsim.optimizers.problem', "
        "'catsim.optimizers.ranking', 'catsim.optimizers.registry']"
    )


def test_unknown_optimizer_lists_available_ones():
    with pytest.raises(ValueError, match=r"unknown optimizer 'gaa' \(did you mean 'ga'\?\)") as e:
        create_optimizer("gaa")
    assert "available optimizers: cmaes, cobyla, ga" in str(e.value)


@pytest.fixture
def extra_plugins(monkeypatch):
    """Add entry points to the real ones: two broken plugins and a bad factory."""
    real = opt_registry.entry_points
    extra = [
        EntryPoint("broken", "catsim_no_such_module:Optimizer", ENTRY_POINT_GROUP),
        EntryPoint("typo", "catsim.optimizers.ga:NoSuchClass", ENTRY_POINT_GROUP),
        EntryPoint("notanoptimizer", "builtins:dict", ENTRY_POINT_GROUP),
    ]

    def fake(**kwargs):
        return [*real(**kwargs), *extra]

    monkeypatch.setattr(opt_registry, "entry_points", fake)


def test_broken_plugin_warns_and_others_still_work(extra_plugins):
    with pytest.warns(OptimizerPluginWarning) as record:
        found = available_optimizers()
    messages = " ".join(str(w.message) for w in record)
    assert "'broken'" in messages and "ModuleNotFoundError" in messages
    assert "'typo'" in messages and "AttributeError" in messages
    assert {"ga", "cmaes", "cobyla"} <= set(found)
    assert "broken" not in found and "typo" not in found
    # Creating a working plugin loads only that one: no warning at all.
    assert isinstance(create_optimizer("ga"), GeneticAlgorithm)
    with pytest.warns(OptimizerPluginWarning), pytest.raises(ValueError, match="failed to load"):
        create_optimizer("broken")
    with pytest.raises(TypeError, match="no minimize"):
        create_optimizer("notanoptimizer")


def test_duplicate_plugin_name_warns(monkeypatch):
    real = opt_registry.entry_points

    def fake(**kwargs):
        return [*real(**kwargs), EntryPoint("ga", "other_pkg:GA", ENTRY_POINT_GROUP)]

    monkeypatch.setattr(opt_registry, "entry_points", fake)
    with pytest.warns(OptimizerPluginWarning, match="registered twice"):
        obj = create_optimizer("ga")
    assert isinstance(obj, GeneticAlgorithm)  # the first registration wins


def test_warnings_point_at_the_caller(extra_plugins):
    with pytest.warns(OptimizerPluginWarning) as record:
        available_optimizers()
    assert {w.filename for w in record} == {__file__}
    with pytest.warns(OptimizerPluginWarning) as record, pytest.raises(ValueError):
        resolve_optimizer("broken")
    assert {w.filename for w in record} == {__file__}


# ------------------------------------------------------------- one validation per choice


@pytest.fixture
def ga_constructions(monkeypatch):
    """Count the GeneticAlgorithm instances built (the entry point loads this class)."""
    built: list[GeneticAlgorithm] = []
    init = GeneticAlgorithm.__init__

    def counting_init(self, **options):
        init(self, **options)
        built.append(self)

    monkeypatch.setattr(GeneticAlgorithm, "__init__", counting_init)
    return built


def test_resolve_builds_once_and_creates_without_a_lookup(ga_constructions, monkeypatch):
    given = {"population-size": "60", "blend": 0}
    choice = resolve_optimizer("ga", given)
    assert len(ga_constructions) == 1  # validated by building it once
    assert isinstance(choice, OptimizerChoice)
    assert choice.name == "ga" and choice.plugin == "catsim.optimizers.ga:GeneticAlgorithm"
    assert choice.options == given and type(choice.options) is dict
    given["blend"] = 5  # the choice keeps its own copy
    assert choice.options["blend"] == 0
    # every declared option, coerced, defaults included
    assert set(choice.resolved_options) == set(GAOptions.field_names())
    assert choice.resolved_options["population_size"] == 60
    assert choice.resolved_options["blend"] == 0.0
    assert choice.resolved_options["crossover_fraction"] == 0.8
    assert choice.resolved_options["max_generations"] is None

    def no_lookup(**kwargs):
        raise AssertionError("create() must not look the plugin up again")

    monkeypatch.setattr(opt_registry, "entry_points", no_lookup)
    a, b = choice.create(), choice.create()
    assert len(ga_constructions) == 3
    assert type(a) is GeneticAlgorithm and a is not b
    assert a.options.population_size == 60 and a.options.blend == 0.0


def test_resolve_without_declared_options(monkeypatch):
    # A plugin whose instances have no ``options.as_dict()``: nothing to resolve.
    monkeypatch.setattr(GeneticAlgorithm, "options", None, raising=False)
    monkeypatch.setattr(GeneticAlgorithm, "__init__", lambda self, **options: None)
    choice = resolve_optimizer("ga")
    assert choice.options == {} and choice.resolved_options is None


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("gaa", None),
        (3, None),
        ("ga", {"max_evals": 10}),
        ("ga", {"population_size": 1}),
        ("ga", [("population_size", 60)]),
        ("cobyla", {"stop_when_feasible": "perhaps"}),
    ],
)
def test_resolve_raises_what_create_raises(name, options):
    with pytest.raises((ValueError, TypeError)) as created:
        create_optimizer(name, options)
    with pytest.raises(type(created.value)) as resolved:
        resolve_optimizer(name, options)
    assert str(resolved.value) == str(created.value)


def test_choice_pickles_by_name(monkeypatch):
    choice = resolve_optimizer("cobyla", {"random_starts": "3"})
    real = opt_registry.entry_points

    def no_lookup(**kwargs):
        raise AssertionError("unpickling a resolved choice must not scan the entry points")

    monkeypatch.setattr(opt_registry, "entry_points", no_lookup)
    back = pickle.loads(pickle.dumps(choice))
    monkeypatch.setattr(opt_registry, "entry_points", real)
    assert back == choice  # name, options and resolved options
    assert back.factory is Cobyla and back.plugin == choice.plugin
    assert back.create().options.random_starts == 3
    # Whatever the factory (here a closure, which pickle cannot store), the receiving
    # process looks the plugin up by name.
    odd = OptimizerChoice("ga", {}, None, lambda **o: GeneticAlgorithm(**o), "x")
    assert pickle.loads(pickle.dumps(odd)).factory is GeneticAlgorithm


def test_choice_builds_optimizers_in_a_fresh_worker_process():
    # What selection does: send the choice to a worker (spawned, so nothing is
    # inherited) and build the optimiser there.
    choice = resolve_optimizer("ga", {"population_size": "30"})
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        built = pool.submit(operator.methodcaller("create"), choice).result(timeout=120)
    assert type(built) is GeneticAlgorithm and built.options.population_size == 30


def test_base_module_reexports_for_compatibility():
    import catsim.optimizers.base as base

    # The names catsim.optimizers.base exported before the split, all still there and
    # the very objects the package exports.
    old = {
        "ENTRY_POINT_GROUP", "BatchEvaluation", "Incumbent", "Optimizer", "OptimizerOptions",
        "OptimizerPluginWarning", "OptimizerResult", "StepProblem", "available_optimizers",
        "check_fraction", "check_positive", "create_optimizer", "feasible_first_order",
        "reflect_into_unit_box", "total_violation",
    }  # fmt: skip
    assert set(base.__all__) == set(catsim.optimizers.__all__) >= old
    assert all(getattr(base, n) is getattr(catsim.optimizers, n) for n in old)
