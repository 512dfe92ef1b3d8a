"""The derivation notebook runs top to bottom and its committed outputs are current."""
import contextlib
import importlib.util
import io
import pathlib

import nbformat
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("run_notebook", ROOT / "derivations" / "run_notebook.py")
run_notebook = importlib.util.module_from_spec(spec)
spec.loader.exec_module(run_notebook)


#: The derivation's sections come before this heading; the numbers after it run in the kernel test.
NUMBERS_FROM = "## 10."
#: Sections whose SymPy working takes most of the in-process run's time (the second variation, the
#: perturbation series): the quick run leaves them to the kernel test below, on the slow suite.
LEFT_TO_THE_KERNEL = ("## 7.", "## 8.")


def _derivation_cells(nb, skip=()):
    skipping = False
    for cell in nb.cells:
        if cell.cell_type == "markdown" and cell.source.startswith(NUMBERS_FROM):
            return
        if cell.cell_type == "markdown" and cell.source.startswith("## "):
            skipping = cell.source.startswith(skip)
        if cell.cell_type == "code" and not skipping:
            yield cell


def test_notebook_derivation_cells_run_and_agree_with_the_library():
    """Quick version of the kernel run below: the derivation's code cells (sections 1-6 and 9, each
    of which asserts that eulag.equations.derivation gives the notebook's own working) executed in this
    process, in order, in one namespace; what each prints must be the committed stream output of
    that cell.  Sections 7 and 8 run in the kernel test only."""
    committed = nbformat.read(run_notebook.NOTEBOOK, as_version=4)
    namespace = {"__name__": "__notebook__"}
    import matplotlib
    matplotlib.use("Agg")
    cells = list(_derivation_cells(committed, skip=LEFT_TO_THE_KERNEL))
    assert len(cells) == len(list(_derivation_cells(committed))) - 3
    assert sum("same(" in c.source or "assert" in c.source for c in cells) >= 6    # sections 1-6 check
    for i, cell in enumerate(cells):
        source = "\n".join(line for line in cell.source.splitlines() if not line.lstrip().startswith("%"))
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            exec(compile(source, f"<notebook cell {i}>", "exec"), namespace)
        if "display" in namespace:                # rendered maths and figures: nothing to print here
            namespace["display"] = lambda *args, **kwargs: None
        stream = "".join(o.text for o in cell.get("outputs", []) if o.output_type == "stream" and o.name == "stdout")
        assert printed.getvalue() == stream, f"code cell {i} prints other text: run python derivations/run_notebook.py"
    import matplotlib.pyplot as plt
    plt.close("all")


@pytest.mark.slow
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
