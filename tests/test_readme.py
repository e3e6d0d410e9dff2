"""The README's and docs/usage.md's examples run and track the reference."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
USAGE = README.parent / "docs" / "usage.md"


def test_the_wiring_example_wires_the_blocks_and_tracks_the_s_curve(capsys):
    text = USAGE.read_text()
    match = re.search(r"<!-- wiring-example -->\n```python\n(.*?)```", text, re.S)
    assert match, "docs/usage.md lost its example"
    namespace: dict = {}
    exec(compile(match.group(1), str(USAGE), "exec"), namespace)
    reference = namespace["SCurveReference"]().evaluate(15.0)[0]
    assert np.abs(namespace["final_pose"] - reference).max() < 1e-3
    assert "final pose" in capsys.readouterr().out


def test_readme_own_controller_runs_case2_through_the_harness():
    match = re.search(r"<!-- own-controller-example -->\n```python\n(.*?)```",
                      README.read_text(), re.S)
    assert match, "the README lost its own-controller example"
    namespace: dict = {}
    exec(compile(match.group(1), str(README), "exec"), namespace)
    result = namespace["result"]
    assert result.config.controller.name == "function"
    assert np.abs(result.e[-1]).max() < 1e-3          # the PD law tracks the S-curve
    assert np.isfinite(result.tau_bar).all()


def test_readme_opens_the_notebooks_with_an_extra_that_installs_jupyterlab():
    tomllib = pytest.importorskip("tomllib")
    command = re.search(r'pip install -e "\.\[(\w+)\]" && jupyter lab notebooks/',
                        README.read_text())
    assert command, "the README lost the command that opens the notebooks"
    extras = tomllib.loads((README.parent / "pyproject.toml").read_text())[
        "project"]["optional-dependencies"]
    assert any(requirement.startswith("jupyterlab") for requirement in extras[command.group(1)])
