"""The model's public handles (issue 9): from_spec, core handles, the extended path, StepModel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from catsim import Catheter, Centerline
from catsim.model.step_model import StepModel
from catsim.scenario import CatheterSpec, load_scenario
from catsim.units import bending_stiffness


def test_from_spec_builds_the_design_with_n_sections() -> None:
    spec = CatheterSpec(
        length_cm=2.0, radius_cm=0.4, youngs_modulus_pa=1e8, section_lengths_cm={2: (0.5, 1.5)}
    )
    equal = Catheter.from_spec(spec, 4)
    assert equal.n_actuators == 4
    assert equal.section_lengths.tolist() == [0.5, 0.5, 0.5, 0.5]
    assert (equal.length, equal.radius, equal.youngs_modulus) == (2.0, 0.4, 1e8)
    assert equal.bending_stiffness == bending_stiffness(0.4, 1e8)
    given = Catheter.from_spec(spec, 2)
    assert given.section_lengths.tolist() == [0.5, 1.5]
    # The same catheter as built by hand: same tip for the same moments.
    by_hand = Catheter(2.0, 0.4, 1e8, section_lengths=[0.5, 1.5])
    moments = [0.3, -0.1]
    assert given.tip(moments)[0].tolist() == by_hand.tip(moments)[0].tolist()


def test_from_spec_of_a_builtin_scenario() -> None:
    spec = load_scenario("tree_a").catheter
    cat = Catheter.from_spec(spec, 3)
    assert cat.n_actuators == 3
    assert cat.length == spec.length_cm
    assert cat.section_lengths.sum() == pytest.approx(spec.length_cm, rel=1e-12)


def test_core_handles_are_public_and_in_metres() -> None:
    line = Centerline([[0.0, 0.0], [0.0, 3.0], [4.0, 3.0]])
    # Vertex arc lengths 0, 3, 7 cm = 0, 0.03, 0.07 m, as the core computed them.
    assert line.arc_lengths_m.tolist() == pytest.approx([0.0, 0.03, 0.07], abs=1e-15)
    assert line.arc_lengths_m.tolist() == list(line.core_polyline.arc_lengths)
    assert line.arc_lengths.tolist() == pytest.approx([0.0, 3.0, 7.0], abs=1e-12)
    with pytest.raises(ValueError, match="read-only"):
        line.arc_lengths_m[0] = 1.0
    assert line.core_polyline.length == pytest.approx(0.07, abs=1e-15)
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    assert cat.core_chain.bending_stiffness == pytest.approx(cat.bending_stiffness, rel=1e-15)


def test_extended_path_is_built_once_per_access_length() -> None:
    line = Centerline([[0.0, 0.0], [0.0, 3.0], [4.0, 3.0]])
    first = line.with_access(2.0)
    assert line.with_access(2.0) is first
    assert line.with_access(2) is first  # the same length as an int
    other = line.with_access(1.0)
    assert other is not first
    assert first.points[0].tolist() == pytest.approx([0.0, -2.0])
    assert other.points[0].tolist() == pytest.approx([0.0, -1.0])
    assert first.length == pytest.approx(9.0, abs=1e-12)
    with pytest.raises(ValueError, match="access_length must be a positive finite number"):
        line.with_access(0.0)


def _straight_model(motion: str) -> tuple[StepModel, Catheter]:
    cat = Catheter(2.0, 0.4, 1e8, n_actuators=2)
    path = Centerline([[0.0, 0.0], [0.0, 5.0]]).with_access(2.0)
    return StepModel(cat, path, gamma=1.0, base_motion=motion), cat


@pytest.mark.parametrize("motion", ["rail", "straight"])
def test_step_model_pushes_the_base_along_a_straight_path(motion: str) -> None:
    model, _ = _straight_model(motion)
    # From the initial pose (base 2 cm before the start, heading +y), push by 0.3 cm.
    base, heading = model.base_after(np.zeros(2), 0.0, (0.0, -2.0), math.pi / 2, 0.3, 2.2)
    assert base.tolist() == pytest.approx([0.0, -1.7], abs=1e-12)
    assert heading == pytest.approx(math.pi / 2, abs=1e-12)


def test_step_model_measures_in_cm() -> None:
    model, _ = _straight_model("rail")
    # Straight catheter pushed by 0.2 cm: tip at (0, 0.2), on the path and on the target.
    actions = np.array([[0.0, 0.0, 0.2], [0.0, 0.0, 0.1]])
    samples = np.array([0.5, 1.0, 1.5])
    r = model.evaluate(np.zeros(2), 0.0, (0.0, -2.0), math.pi / 2, 2.2, samples, actions)
    assert set(r) >= {"objective", "d_tip", "d_body_mean", "d_body_max"}
    # Tip distances to the target at (0, 0.2): 0 and 0.1 cm.
    assert r["d_tip"].tolist() == pytest.approx([0.0, 0.1], abs=1e-12)
    assert r["d_body_max"].tolist() == pytest.approx([0.0, 0.0], abs=1e-12)
    assert actions[0, 2] == 0.2  # the caller's array is not changed


def test_step_model_rejects_a_bad_action_shape() -> None:
    model, _ = _straight_model("rail")
    with pytest.raises(ValueError, match=r"actions must have shape \(K, 3\), got \(1, 2\)"):
        model.evaluate(np.zeros(2), 0.0, (0.0, -2.0), math.pi / 2, 2.2, np.ones(3), [[0.0, 0.1]])
