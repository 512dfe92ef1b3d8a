"""Execute derivation.ipynb in place so that its committed outputs are current.

    python derivations/run_notebook.py

tests/test_notebook.py executes a copy and fails if any cell raises or if a
text output differs from the committed one.
"""
import pathlib
import sys

import nbformat
from nbclient import NotebookClient

HERE = pathlib.Path(__file__).parent
NOTEBOOK = HERE / "derivation.ipynb"


def execute(path=NOTEBOOK, timeout=600):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(HERE)}}).execute()
    return nb


def text_outputs(nb):
    """The text of every code cell's outputs (images and other rich data left out)."""
    out = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        parts = []
        for o in cell.get("outputs", []):
            if o.output_type == "stream":
                parts.append(o.text)
            elif o.output_type in ("execute_result", "display_data"):
                parts.append(o.get("data", {}).get("text/plain", ""))
            elif o.output_type == "error":
                parts.append(f"ERROR {o.ename}: {o.evalue}")
        out.append("".join(parts))
    return out


if __name__ == "__main__":
    nb = execute()
    nbformat.write(nb, NOTEBOOK)
    print(f"executed and wrote {NOTEBOOK}", file=sys.stderr)
