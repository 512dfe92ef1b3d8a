"""The figures' common look: the output formats, the line styles, the metadata that keeps a
figure's bytes reproducible, the path check before any computing, and the cell outline."""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402, I001  (the Agg backend first: no display needed)

FORMATS = (".png", ".pdf", ".svg")
STYLE = {"font.size": 10, "axes.labelsize": 11, "legend.fontsize": 9, "savefig.dpi": 200,
         "savefig.bbox": "tight", "lines.linewidth": 1.6}


def check_figure_path(path):
    """ValueError naming ``plot`` unless the suffix is a supported vector/raster format."""
    path = pathlib.Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"plot must end in one of {', '.join(FORMATS)}, not {str(path)!r}")
    return path


def draw_cell(ax, H, Rs, width=None):
    """The split-bottom cell in the (r, h) half-plane: resting disk, rotating floor, surface."""
    width = width or 1.35 * Rs
    ax.fill_between([0, width], [H, H], [0, 0], color="0.93", zorder=0, lw=0)
    ax.plot([0, Rs], [0, 0], color="0.35", lw=5, solid_capstyle="butt", label="resting disk $R_s$")
    ax.plot([Rs, width], [0, 0], color="0.7", lw=5, solid_capstyle="butt", label="rotating floor")
    ax.axhline(H, color="tab:blue", lw=0.8, ls=":", label="free surface $H$")
    ax.axvline(0, color="k", lw=0.6)


#: Fixed metadata so that a re-run writes the same PDF (no creation date).
_METADATA = {".pdf": {"metadata": {"CreationDate": None, "ModDate": None, "Producer": "eulag"}},
             ".svg": {"metadata": {"Date": None}}}
