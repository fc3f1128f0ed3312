"""Issue 23: the tour notebook (examples/notebooks/tour.ipynb) executes without a cell error, in a
temporary working directory, with this checkout's package; it is committed without outputs,
shows the HTML summaries and draws its figures. nbclient, nbformat and ipykernel are the
`notebook` extra (a dependency of `test`)."""
import os
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "examples" / "notebooks" / "tour.ipynb"
BUDGET_S = 60.0  # issue 23: the tour runs in under a minute (measured ~20 s on a loaded 2-core machine)
SUMMARIES = ("<b>Problem</b>", "<b>SolveResult</b>", "<b>SweepResult</b>", "<b>AtlasResult</b>", "<b>DesignResult</b>")


def _outputs(nb, kind: str) -> list:
    return [o["data"][kind] for c in nb.cells if c.cell_type == "code" for o in c.outputs
            if kind in o.get("data", {})]


def test_the_notebook_is_committed_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


def test_the_tour_runs_without_error_in_a_fresh_directory(tmp_path, monkeypatch):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend: figures as PNG outputs
    before = sorted(p.name for p in NOTEBOOK.parent.iterdir())
    client = NotebookClient(nb, timeout=120, kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(tmp_path)}})
    t0 = time.perf_counter()
    client.execute()  # raises CellExecutionError, naming the cell, on any error
    wall = time.perf_counter() - t0
    assert wall < BUDGET_S, f"the tour took {wall:.1f} s"
    html = "".join(_outputs(nb, "text/html"))
    for kind in SUMMARIES:
        assert kind in html, kind
    assert len(_outputs(nb, "image/png")) == 5  # one figure per section
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bimetal.yaml"]  # it writes in its working directory
    assert sorted(p.name for p in NOTEBOOK.parent.iterdir()) == before  # and nothing next to itself
