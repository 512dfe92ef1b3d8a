"""Figures: publication-quality plots of bands and branches (matplotlib, Agg)."""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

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


def plot_bands(bands, path):
    """Every extremal of one cell, with the cell drawn; least dissipation in bold."""
    path = check_figure_path(path)
    H, Rs = bands[0].H, bands[0].Rs
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(4.6, 3.6))
        draw_cell(ax, H / Rs, 1.0)
        for i, b in enumerate(bands):
            state = "minimum" if b.stable else "saddle" if b.stable is not None else "unclassified"
            label = (f"{b.kind}, $D/R_s^4$={b.dissipation / Rs**4:.6f} ({state})")
            ax.plot(b.r / Rs, b.h / Rs, lw=2.4 if i == 0 else 1.2, ls="-" if b.stable else "--",
                    label=label, zorder=3)
        ax.set_xlim(0, 1.35)
        ax.set_ylim(-0.05 * H / Rs, 1.12 * H / Rs)
        ax.set_xlabel("$r/R_s$")
        ax.set_ylabel("$h/R_s$")
        ax.set_title(f"Extremal shear bands, $H/R_s$ = {H / Rs:.4g}")
        ax.legend(loc="upper right", frameon=False)
        fig.savefig(path)
        plt.close(fig)
    return path
