"""Measurements against the model: the bulk panel (data with error bars over the model's bands, one
colour a filling height), the surface panel (R_c against H, the transition heights marked) and,
where the table has three or more surface points, the bulk inferred from them by the surface-bulk
relation beside the model's band."""
from __future__ import annotations

import pathlib

import numpy as np

from eulag.tools.figures.style import _METADATA, STYLE, check_figure_path, plt


def plot_comparison(comparison, path, surface_bulk=None, transition_heights=(), fitted=None):
    """Draw a :class:`eulag.data.compare.Comparison` (or a fit's rows with its cell) into ``path``.

    ``surface_bulk``: a :class:`eulag.data.surface_bulk.BulkProfile` for the third panel;
    ``transition_heights``: [(label, H)] marked on the surface panel; ``fitted``: a title line."""
    check_figure_path(path)
    with plt.rc_context(STYLE):
        return _plot_comparison(comparison, path, surface_bulk, transition_heights, fitted)


def _plot_comparison(comparison, path, surface_bulk, transition_heights, fitted):
    from eulag.data import predict
    rows = comparison.rows
    spec = comparison.spec
    Rs = spec.Rs
    panels = (3 if surface_bulk is not None else 2) + (1 if comparison.torque_rows else 0)
    fig, axes = plt.subplots(1, panels, figsize=(4.2 * panels, 4.0), constrained_layout=True)
    heights = sorted({row.H for row in rows})
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, max(len(heights), 1)))
    ax = axes[0]
    for colour, H in zip(colours, heights):
        band = comparison.bands[H]
        ax.plot(band.r, band.h, color=colour, lw=1.2, label=f"H = {H:.4g}")
        mine = [row for row in rows if row.H == H and row.h < row.H]
        if mine:
            ax.errorbar([row.r for row in mine], [row.h for row in mine],
                        xerr=[row.sigma or 0.0 for row in mine], fmt="o", ms=3.5, color=colour, capsize=2)
    ax.set_xlabel("r (in the unit of $R_s$)")
    ax.set_ylabel("h")
    bulk_points = any(row.h < row.H for row in rows)
    ax.set_title("bulk: measured points on the model's bands" if bulk_points else
                 "bulk: the model's bands (no bulk point in the table)", fontsize=9)
    ax.legend(fontsize=7, frameon=False, loc="lower left")
    ax = axes[1]
    grid = np.linspace(0.02 * Rs, max(heights) * 1.1, 80)
    model, kinds = [], []
    for H in grid:
        try:
            found = predict.bands(spec, [H], comparison.branch if comparison.branch in ("global", "open", "wall")
                                  else "global")[float(H)]
            model.append(predict.radius_on(found, H))
            kinds.append(found.kind)
        except Exception:                         # no band of that kind at this height: a gap
            model.append(np.nan)
            kinds.append(None)
    # a change of kind is a jump: the curve is broken there, not joined by a slope
    xs, ys = [grid[0]], [model[0]]
    for i in range(1, grid.size):
        if kinds[i] != kinds[i - 1]:
            xs.append(np.nan)
            ys.append(np.nan)
        xs.append(grid[i])
        ys.append(model[i])
    ax.plot(xs, ys, color="k", lw=1.3, label="model $R_c(H)$")
    surface = [row for row in rows if row.h == row.H]
    if surface:
        ax.errorbar([row.H for row in surface], [row.r for row in surface],
                    yerr=[row.sigma or 0.0 for row in surface], fmt="s", ms=4, color="tab:red", capsize=2,
                    label="measured")
    top = ax.get_ylim()[1]
    span = top - ax.get_ylim()[0]
    left, right = ax.get_xlim()
    for i, (label, H) in enumerate(sorted(transition_heights, key=lambda x: x[1])):
        ax.axvline(H, color="0.6", ls=":", lw=1)
        # a label next to the right edge goes on the line's left, inside the frame
        inside = H < left + 0.85 * (right - left)
        ax.text(H, top - 0.06 * span * i, f" {label}" if inside else f"{label} ", fontsize=7, va="top",
                ha="left" if inside else "right", color="0.4")
    ax.set_xlabel("H")
    ax.set_ylabel("$R_c$")
    ax.set_title("surface: $R_c$ against the filling height", fontsize=9)
    ax.legend(fontsize=7, frameon=False)
    if surface_bulk is not None:
        ax = axes[2]
        prof = surface_bulk
        ax.fill_betweenx(prof.h, prof.r - prof.r_err, prof.r + prof.r_err, color="tab:orange", alpha=0.3,
                         label="from the surface points (±1σ)")
        ax.plot(prof.r, prof.h, color="tab:orange", lw=1.2)
        band = predict.bands(spec, [prof.H])[float(prof.H)]
        ax.plot(band.r, band.h, color="k", lw=1.0, ls="--", label="model band")
        ax.set_xlabel("r")
        ax.set_ylabel("h")
        ax.set_title(f"surface-bulk relation at H = {prof.H:.4g}", fontsize=9)
        ax.legend(fontsize=7, frameon=False, loc="lower left")
    if comparison.torque_rows:
        _torque_panel(axes[-1], comparison, transition_heights)
    if fitted:
        fig.suptitle(fitted, fontsize=9)
    fig.savefig(path, **_METADATA.get(pathlib.Path(path).suffix.lower(), {}))
    plt.close(fig)
    return path


def _torque_panel(ax, comparison, transition_heights):
    """The torque rows with their error bars over the model's T(H): the least band's, and each stable
    branch's (dashed) where there are several."""
    from eulag.scenes.torque import torque_curve
    rows, spec, mat = comparison.torque_rows, comparison.spec, comparison.material
    heights = [r.H for r in rows]
    grid = np.linspace(0.5 * min(heights), 1.1 * max(heights), 60)
    curve = torque_curve(grid, spec.Rs, surcharge=spec.surcharge, layers=spec.layers, inner_radius=spec.inner_radius,
                         wall_friction=spec.wall_friction, density=mat.density, friction=mat.friction,
                         length_unit=mat.length_unit, gravity=mat.gravity)
    least = np.array([r.torque for r in curve.rows])
    kinds = [r.kind for r in curve.rows]
    for kind, colour in (("open", "tab:blue"), ("closed", "tab:red"), ("wall", "tab:green")):
        values = np.array([next((t for k, _, t in r.minima if k == kind), np.nan) for r in curve.rows])
        several = np.array([len(r.minima) > 1 for r in curve.rows])
        if np.any(several & np.isfinite(values)):
            ax.plot(grid, np.where(several, values, np.nan), color=colour, lw=0.9, ls="--",
                    label=f"stable {kind} branch")
    xs, ys = [grid[0]], [least[0]]
    for i in range(1, grid.size):           # the least band changes kind at H*: a kink, not smoothed
        if kinds[i] != kinds[i - 1] and curve.torque_at_H_star is not None:
            xs.append(curve.marks["H_star"])
            ys.append(curve.torque_at_H_star)
        xs.append(grid[i])
        ys.append(least[i])
    ax.plot(xs, ys, color="k", lw=1.3, label="model T(H)")
    ax.errorbar(heights, [r.torque for r in rows], yerr=[r.sigma_torque or 0.0 for r in rows], fmt="o", ms=3.5,
                color="tab:purple", capsize=2, label="measured")
    for label, H in transition_heights:
        if grid[0] <= H <= grid[-1]:
            ax.axvline(H, color="0.6", ls=":", lw=1)
    ax.set_xlabel("H")
    ax.set_ylabel("torque T (N m)")
    ax.set_title(f"torque: rho = {mat.density:.4g} kg/m$^3$, $\\mu_1$ = {mat.friction:.4g}", fontsize=9)
    ax.legend(fontsize=7, frameon=False, loc="upper left")


def plot_profiles(result, path):
    """Each free parameter's conditional chi2 profile over its bounds, the fitted value and the
    Delta chi2 = 1 interval marked."""
    check_figure_path(path)
    names = list(result.profiles)
    fig, axes = plt.subplots(1, max(len(names), 1), figsize=(3.6 * max(len(names), 1), 3.2),
                             constrained_layout=True, squeeze=False)
    for ax, name in zip(axes[0], names):
        prof = result.profiles[name]
        ax.plot(prof["values"], prof["chi2"], "o-", ms=3, lw=1)
        ax.axvline(result.params[name], color="k", lw=0.8)
        lo, hi = prof["interval"]
        for x in (lo, hi):
            if x is not None:
                ax.axvline(x, color="tab:red", ls=":", lw=1)
        ax.set_xlabel(name)
        ax.set_ylabel(r"$\chi^2$ (others at the optimum)")
        ax.set_yscale("log")
    fig.savefig(path, **_METADATA.get(pathlib.Path(path).suffix.lower(), {}))
    plt.close(fig)
    return path
