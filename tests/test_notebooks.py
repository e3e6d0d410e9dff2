"""Execute every notebook in notebooks/ with shortened runs; a failing cell fails."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
SHORT_DURATION = "8"   # [s] of simulated time per run (the cases run 15 to 25 s)


def test_the_notebooks_are_all_here():
    assert {path.stem for path in NOTEBOOKS} >= {
        "case1_stabilization", "case2_s_tracking", "case3_hump", "tuning", "your_path"}


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[path.stem for path in NOTEBOOKS])
def test_notebook_executes_and_is_stored_without_outputs(path, monkeypatch):
    notebook = nbformat.read(path, as_version=4)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert all(not cell.outputs and cell.execution_count is None for cell in code), \
        f"{path.name} is stored with outputs; clear them before committing"
    monkeypatch.setenv("FWMR_NOTEBOOK_DURATION", SHORT_DURATION)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    NotebookClient(notebook, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    outputs = [output for cell in code for output in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    kinds = {kind for o in outputs for kind in o.get("data", {})}
    assert {"image/svg+xml", "text/html", "image/png"} <= kinds, \
        f"{path.name} shows no diagram, Meshcat scene or plot: {kinds}"
