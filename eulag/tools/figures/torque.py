"""T(H), the torque a rheometer measures: the least band's torque over the filling height, each
stable branch through the hysteresis window, H1, H* and H2 marked, and the jump of the slope at H*
drawn as the kink it is (the least curve is drawn up to H* on one branch and on from H* on the
other, through the computed point at H*, never smoothed across it)."""
from __future__ import annotations

import pathlib

import numpy as np

from eulag.tools.figures.style import _METADATA, STYLE, check_figure_path, plt

_COLOURS = {"open": "tab:blue", "closed": "tab:red", "wall": "tab:green"}


def plot_torque(curves, path, titles=None):
    """Draw :class:`eulag.scenes.torque.TorqueCurve` s, one panel each, into ``path``."""
    check_figure_path(path)
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, len(curves), figsize=(4.6 * len(curves), 3.8), constrained_layout=True,
                                 squeeze=False)
        for i, curve in enumerate(curves):
            _panel(axes[0, i], curve, None if titles is None else titles[i])
        fig.savefig(path, **_METADATA.get(pathlib.Path(path).suffix.lower(), {}))
        plt.close(fig)
    return path


def _panel(ax, curve, title):
    H = np.array([r.H for r in curve.rows])
    least = np.array([r.torque for r in curve.rows])
    for kind in ("open", "closed", "wall"):
        values = np.array([next((t for k, _, t in r.minima if k == kind), np.nan) for r in curve.rows])
        if np.any(np.isfinite(values)):
            ax.plot(H, values, color=_COLOURS[kind], lw=0.9, ls="--", label=f"stable {kind} branch")
    star = curve.marks.get("H_star")
    if star is not None and curve.torque_at_H_star is not None:
        below, above = H < star, H > star
        ax.plot(np.append(H[below], star), np.append(least[below], curve.torque_at_H_star), color="k", lw=1.8,
                label="least dissipation")
        ax.plot(np.insert(H[above], 0, star), np.insert(least[above], 0, curve.torque_at_H_star), color="k", lw=1.8)
        ax.plot([star], [curve.torque_at_H_star], "o", color="k", ms=4)
        ax.text(0.03, 0.66, f"at $H^*$ d$T$/d$H$ jumps by {curve.slope_jump:.3g} N m/m", transform=ax.transAxes,
                fontsize=8)
    else:
        ax.plot(H, least, color="k", lw=1.8, label="least dissipation")
    labels = {"H_star": "$H^*$", "H1": "$H_1$", "H2": "$H_2$", "H_fold": "$H_{fold}$", "H_open": "$H_{touch}$"}
    for name, value in curve.marks.items():
        if H[0] <= value <= H[-1]:
            ax.axvline(value, color="0.5", lw=0.7, ls=":")
    _window_inset(ax, curve, H, least, labels)
    unit = {1.0: "m", 1e-2: "cm", 1e-3: "mm"}.get(curve.length_unit, f"{curve.length_unit:g} m")
    ax.set_xlabel(f"filling height $H$ ({unit})")
    ax.set_ylabel("torque $T$ (N m)")
    ax.set_title(title or f"$R_s$ = {curve.Rs:g} {unit}, $\\rho$ = {curve.density:g} kg/m$^3$, "
                 f"$\\mu$ = {curve.friction:g}", fontsize=9, pad=14)
    ax.legend(loc="upper left", fontsize=7.5)


def _window_inset(ax, curve, H, least, labels):
    """Around the transition, T minus the straight line through T(H*) with the mean of the two
    slopes: the kink at H* becomes a V and each stable branch shows where it goes on."""
    star = curve.marks.get("H_star")
    if star is None or curve.slope_jump is None:
        return
    marks = sorted(curve.marks.values())
    lo, hi = marks[0], marks[-1]
    pad = 0.6 * (hi - lo)
    inside = (H >= lo - pad) & (H <= hi + pad)
    if np.count_nonzero(inside) < 4:
        return
    unit_m = curve.length_unit
    mean = 0.5 * (curve.slope_below + curve.slope_above) * unit_m     # N m per unit of H
    line = lambda x: curve.torque_at_H_star + mean * (np.asarray(x) - star)
    inset = ax.inset_axes([0.56, 0.1, 0.4, 0.36])
    for kind in ("open", "closed", "wall"):
        values = np.array([next((t for k, _, t in r.minima if k == kind), np.nan) for r in curve.rows])
        if np.any(np.isfinite(values[inside])):
            inset.plot(H[inside], 1e3 * (values[inside] - line(H[inside])), color=_COLOURS[kind], lw=1.0, ls="--")
    below, above = inside & (H < star), inside & (H > star)
    inset.plot(np.append(H[below], star), 1e3 * np.append(least[below] - line(H[below]), 0.0), color="k", lw=1.5)
    inset.plot(np.insert(H[above], 0, star), 1e3 * np.insert(least[above] - line(H[above]), 0, 0.0), color="k", lw=1.5)
    for i, (name, value) in enumerate(sorted(curve.marks.items(), key=lambda item: item[1])):
        inset.axvline(value, color="0.5", lw=0.6, ls=":")
        # neighbouring labels one above the other: H_fold and H* can lie close
        inset.text(value, 1.0 + 0.13 * (i % 2), labels.get(name, name), transform=inset.get_xaxis_transform(),
                   ha="center", va="bottom", fontsize=6.5)
    inset.set_ylabel("$T$ - line (mN m)", fontsize=6.5)
    inset.yaxis.set_label_position("right")
    inset.tick_params(labelsize=6)
