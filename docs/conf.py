"""Sphinx configuration of eulag's documentation site (built offline: `python -m sphinx -W -b html docs
docs/_build/html`; every page's mathematics is rendered by a MathJax copy shipped in the build)."""
import pathlib
import shutil
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import eulag  # noqa: E402

project = "eulag"
author = "the eulag developers"
copyright = "2026, the eulag developers"
release = version = eulag.__version__

extensions = [
    "myst_nb",                      # Markdown pages and the derivation notebook (stored outputs)
    "sphinx.ext.autodoc",           # the API reference from the docstrings
    "sphinx.ext.napoleon",          # numpydoc sections
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",       # MathJax copied into the build: no network at read time
    "sphinxarg.ext",                # the CLI reference from the argparse parser
]
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3            # links to a page's section (measurements.md#torques)
nb_execution_mode = "off"           # the notebook's outputs are committed (derivations/run_notebook.py)
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
napoleon_numpy_docstring = True
napoleon_google_docstring = False
html_theme = "furo"
html_title = f"eulag {release}"
exclude_patterns = ["_build"]
suppress_warnings = ["myst.header"]
# no "smart" typography: the CLI reference's "--Rs" must stay two hyphens, to be copied and run
smartquotes = False

# The notebook lives in derivations/ (where its tests run it); the site renders a copy.
_nb = ROOT / "derivations" / "derivation.ipynb"
shutil.copyfile(_nb, pathlib.Path(__file__).parent / "theory" / "derivation.ipynb")
