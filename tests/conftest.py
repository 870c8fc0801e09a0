"""Shared test fixtures: small scenario files that track in seconds."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest


def small_tree_toml(
    *,
    phi1_deg: float = 75.0,
    body_threshold_cm: float = 0.2,
    base_motion: str = "rail",
    sample_scheme: str = "grid",
) -> str:
    """A scenario file for a 4-branch tree (n_br = 3) that tracks in seconds.

    With the sharp first fork (phi1 = 75 degrees), one actuator tracks only some
    branches and two track all of them; a tiny body threshold makes every design fail.
    """
    return f"""\
description = "test tree, 4 branches"
seed = 1
[catheter]
length_cm = 2.0
radius_cm = 0.4
youngs_modulus_pa = 1.0e8
actuator_count_min = 1
actuator_count_max = 2
[vessel.tree]
n_br = 3
lambda1 = 0.75
lambda2 = 0.8
phi1_deg = {phi1_deg}
phi2_deg = -30.0
root_length_cm = 1.0
[tracking]
tip_threshold_cm = 0.1
body_threshold_cm = {body_threshold_cm}
moment_step_max_Nm = 5.0
spacing_cm = 0.4
body_samples = 20
base_motion = "{base_motion}"
sample_scheme = "{sample_scheme}"
[optimizer]
name = "cobyla"
options = {{random_starts = 2}}
"""


SmallTreeFile = Callable[..., Path]


@pytest.fixture(scope="session")
def small_tree_file(tmp_path_factory: pytest.TempPathFactory) -> SmallTreeFile:
    """A factory: ``small_tree_file(name="tree", edit=None, **options)`` writes
    :func:`small_tree_toml` (``options`` as its keywords, then ``edit`` applied to the
    text, if given) to a new ``<name>.toml`` and returns its path."""

    def write(
        name: str = "tree", edit: Callable[[str], str] | None = None, **options: object
    ) -> Path:
        text = small_tree_toml(**options)  # type: ignore[arg-type]
        path = tmp_path_factory.mktemp("scenario") / f"{name}.toml"
        path.write_text(text if edit is None else edit(text), encoding="utf-8")
        return path

    return write
