"""The derivation notebook runs top to bottom and its committed outputs are current."""
import importlib.util
import pathlib

import nbformat

ROOT = pathlib.Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("run_notebook", ROOT / "derivations" / "run_notebook.py")
run_notebook = importlib.util.module_from_spec(spec)
spec.loader.exec_module(run_notebook)


def test_notebook_executes_and_committed_outputs_are_current():
    committed = nbformat.read(run_notebook.NOTEBOOK, as_version=4)
    executed = run_notebook.execute()          # raises CellExecutionError if any cell raises
    fresh, stored = run_notebook.text_outputs(executed), run_notebook.text_outputs(committed)
    assert len(fresh) == len(stored)
    for i, (a, b) in enumerate(zip(fresh, stored)):
        assert a == b, f"code cell {i} output is stale: run python derivations/run_notebook.py"
    # the committed copy carries its outputs (figures included) so that it reads on a code host
    assert any(o.output_type == "display_data" and "image/png" in o.get("data", {})
               for c in committed.cells if c.cell_type == "code" for o in c.outputs)
