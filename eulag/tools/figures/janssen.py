"""How far Janssen's pressure moves the bands and the transition from the paper's hydrostatic
ones: the least band against H for a few Janssen lengths, H1, H* and H2 against R_s/lambda, and
the map over (H/R_s, lambda/R_s) of where the band moves by more than 1e-3 R_s, with the length
below which H* moves by more than 1 %."""
from __future__ import annotations

import math
import pathlib

import numpy as np

from eulag.tools.figures.style import _METADATA, STYLE, check_figure_path, plt

#: Panel (a)'s Janssen lengths (units of R_s; inf: hydrostatic) and heights.
PROFILE_LENGTHS = (math.inf, 4.0, 1.0, 0.5, 0.25)
PROFILE_HEIGHTS = np.linspace(0.05, 1.5, 40)
#: Panel (b)'s Janssen lengths.
TRANSITION_LENGTHS = (8.0, 4.0, 2.0, 1.0, 0.7, 0.5, 0.35, 0.25)
#: Panel (c)'s grid and the threshold it draws.
MAP_HEIGHTS = np.linspace(0.05, 1.5, 30)
MAP_LENGTHS = np.geomspace(0.25, 100.0, 16)
THRESHOLD = 1e-3


def janssen_data(progress=None):
    """What the figure draws: (panel a rows, panel b transitions, panel c deviations, the length
    below which H* moves by 1 %)."""
    from eulag.methods import solvers
    from eulag.scenes import branches, janssen
    profiles = {lam: [solvers.solve(H, janssen_length=lam) for H in PROFILE_HEIGHTS] for lam in PROFILE_LENGTHS}
    transitions = [(math.inf, branches.transition())] + [(lam, janssen.janssen_transition(1.0, lam))
                                                        for lam in TRANSITION_LENGTHS]
    deviations = janssen.deviation_map(MAP_HEIGHTS, MAP_LENGTHS)
    return profiles, transitions, deviations, janssen.star_shift_length(0.01)


def plot_janssen(path, data=None):
    check_figure_path(path)
    profiles, transitions, deviations, star_length = data if data is not None else janssen_data()
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.0), constrained_layout=True)
        ax = axes[0]
        for i, (lam, bands) in enumerate(profiles.items()):
            colour = "k" if math.isinf(lam) else plt.cm.viridis(i / len(profiles))
            label = "hydrostatic" if math.isinf(lam) else f"$\\lambda$ = {lam:g} $R_s$"
            H = np.array([b.H for b in bands])
            value = np.array([b.R_c if b.kind == "open" else b.h_top for b in bands])
            is_open = np.array([b.kind == "open" for b in bands])
            ax.plot(H[is_open], value[is_open], color=colour, lw=1.4, label=label)
            ax.plot(H[~is_open], value[~is_open], color=colour, lw=1.4, ls="--")
        ax.set_xlabel("$H/R_s$")
        ax.set_ylabel("$R_c/R_s$ (open, solid), $h_{top}/R_s$ (closed, dashed)")
        ax.set_title("(a) the least band", fontsize=9)
        ax.legend(fontsize=7.5)
        ax = axes[1]
        x = np.array([0.0 if math.isinf(lam) else 1.0 / lam for lam, _ in transitions])
        for name, style in (("H1", ":"), ("H_star", "-"), ("H2", "--")):
            ax.plot(x, [getattr(t, name) for _, t in transitions], "o", ls=style, color="k", ms=3,
                    label={"H1": "$H_1$", "H_star": "$H^*$", "H2": "$H_2$"}[name])
        ax.set_xlabel("$R_s/\\lambda$")
        ax.set_ylabel("$H/R_s$")
        ax.set_title("(b) the transition", fontsize=9)
        ax.legend(fontsize=7.5)
        ax = axes[2]
        grid = np.full((MAP_LENGTHS.size, MAP_HEIGHTS.size), np.nan)
        differ = np.zeros_like(grid, dtype=bool)
        for d in deviations:
            i = int(np.argmin(abs(MAP_LENGTHS - d.janssen_length)))
            j = int(np.argmin(abs(MAP_HEIGHTS - d.H)))
            if d.deviation is None:
                differ[i, j] = True
            else:
                grid[i, j] = math.log10(max(d.deviation, 1e-16))
        mesh = ax.pcolormesh(MAP_HEIGHTS, MAP_LENGTHS, grid, shading="nearest", cmap="magma_r", vmin=-8, vmax=0)
        if differ.any():
            ax.pcolormesh(MAP_HEIGHTS, MAP_LENGTHS, np.where(differ, 1.0, np.nan), shading="nearest", cmap="Greys",
                          vmin=0, vmax=2)
        ax.contour(MAP_HEIGHTS, MAP_LENGTHS, np.where(differ, 0.0, grid), levels=[math.log10(THRESHOLD)],
                   colors="tab:cyan", linewidths=1.5, linestyles="solid")
        ax.axhline(star_length, color="tab:blue", ls="--", lw=1.2)
        ax.text(0.98 * MAP_HEIGHTS[-1], star_length * 1.12, f"$H^*$ moves by 1 % below $\\lambda$ = {star_length:.3g} $R_s$",
                color="tab:blue", fontsize=7.5, ha="right", bbox=dict(facecolor="white", edgecolor="none", pad=1))
        ax.set_yscale("log")
        ax.set_xlabel("$H/R_s$")
        ax.set_ylabel("$\\lambda/R_s$")
        ax.set_title(f"(c) log$_{{10}}$ of the band's move ($R_s$); cyan: {THRESHOLD:g} $R_s$; grey: kind differs",
                     fontsize=9)
        fig.colorbar(mesh, ax=ax, shrink=0.85)
        fig.savefig(path, **_METADATA.get(pathlib.Path(path).suffix.lower(), {}))
        plt.close(fig)
    return path
