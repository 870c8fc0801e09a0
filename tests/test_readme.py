"""The README's Python example runs as written and prints what it claims."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_opens_with_install_and_test_commands() -> None:
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks[0].strip() == "pip install . && catsim select --tree tree_a"
    assert blocks[1].strip() == "bash scripts/run-tests.sh"


@pytest.mark.slow
def test_readme_python_example_runs(capsys: pytest.CaptureFixture[str]) -> None:
    text = README.read_text(encoding="utf-8")
    (code,) = re.findall(r"## Python API\n\n```python\n(.*?)```", text, re.S)
    exec(compile(code, str(README), "exec"), {})
    first, second = capsys.readouterr().out.splitlines()
    # scenario_2 with 2 actuators completes (its table row in the README tour says so).
    assert first.startswith("True ")
    # tree_a: success rates of 1..3 actuators as percentages of 32 branches.
    selected, rates = second.split(" ", 1)
    assert selected in {"1", "2", "3", "None"}
    assert all(
        float(r) * 32 / 100 == round(float(r) * 32 / 100) for r in rates.strip("[]").split(", ")
    )
