"""Figures: publication-quality plots of bands and branches (matplotlib, Agg)."""
from __future__ import annotations

import csv
import functools
import pathlib

import matplotlib
import matplotlib.lines
import matplotlib.patches
import matplotlib.ticker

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
        cell = bands[0].cell
        for height, mu in (cell.layers if cell is not None else ()):
            ax.axhline(height / Rs, color="k", lw=0.7, ls="--")
            ax.text(1.33, height / Rs, f"$\\mu$ = {mu:g} above", ha="right", va="bottom", fontsize=7)
        for i, b in enumerate(bands):
            state = "minimum" if b.stable else "saddle" if b.stable is not None else "unclassified"
            state = f"along an interface, {state}" if b.deflected else state
            label = (f"{b.kind}, $D/R_s^4$={b.dissipation / Rs**4:.6f} ({state})")
            # the least-dissipation band thick and beneath, so that bands sharing its path show inside it
            ax.plot(b.r / Rs, b.h / Rs, lw=4.0 if i == 0 else 1.2, ls="-" if b.stable or b.stable is None else "--",
                    label=label, zorder=3 if i == 0 else 4, alpha=0.75 if i == 0 else 1.0)
            _mark_critical_departures(ax, b, Rs)
        ax.set_xlim(0, 1.35)
        ax.set_ylim(-0.05 * H / Rs, 1.12 * H / Rs)
        ax.set_xlabel("$r/R_s$")
        ax.set_ylabel("$h/R_s$")
        constrained = any(b.deflected or (b.kind == "wall" and b.morse_index is None) for b in bands)
        ax.set_title(("Shear bands: extremals and bands along an interface" if constrained else
                      "Extremal shear bands") + f", $H/R_s$ = {H / Rs:.4g}")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def _mark_critical_departures(ax, band, Rs):
    """Annotate where a band leaves a stretch along an interface: at the critical angle
    sin a = mu_below/mu_above from the vertical, drawn against a vertical guide."""
    import math
    ends = {round(g.r_to, 12) for g in band.segments}
    for c in band.crossings:
        if round(c.radius, 12) in ends and abs(abs(c.angle_below) - math.pi / 2) < 1e-9:
            x, y = c.radius / Rs, c.height / Rs
            ax.plot([x, x], [y, y + 0.12 * band.H / Rs], color="0.3", lw=0.7, ls=":", zorder=5)
            ax.annotate(f"leaves at the critical angle\n$|a|$ = {math.degrees(abs(c.angle_above)):.4g}°"
                        f" ($\\sin a = \\mu_1/\\mu_2$ = {c.mu_below / c.mu_above:.4g})",
                        xy=(x, y), xytext=(x - 0.45, y + 0.3 * band.H / Rs), fontsize=7,
                        arrowprops=dict(arrowstyle="->", lw=0.7, color="0.3"), zorder=6)


def branch_curves(kind, rtol=None):
    """Dense samples of one branch for plotting: H/R_s, R_c/R_s, h_top/R_s and Morse index.

    Sampled along the cached scale-free shot (log-spaced in arc length, as
    its structure is geometric) plus its series segment; only what is drawn.
    """
    import numpy as np

    from eulag.scenes import branches
    from eulag.shots import free_ends
    shot = branches.scale_free_shot(kind, *(() if rtol is None else (rtol,)))
    x = np.linspace(1e-3, free_ends.SERIES_HANDOVER[kind], 60)
    r_s, w_s = free_ends.series_point(kind, x)
    s = np.unique(np.concatenate([np.geomspace(1e-4, shot.s[-1], 4000), shot.folds]))
    r, w = shot.sol(s)[:2]
    r, w = np.concatenate([r_s, r]), np.concatenate([w_s, w])
    index = np.concatenate([np.zeros(x.size, int), np.searchsorted(shot.folds, s, side="left")])
    k = w / r
    R_c = 1 / r if kind == "open" else np.zeros_like(r)
    h_top = k if kind == "open" else (w - 1) / r
    return k, R_c, h_top, index


def _draw_branch(ax, k, y, index, color, label):
    import numpy as np
    for i in range(int(index.max()) + 1):
        m = index == i
        if not np.any(m):
            continue
        # include the fold point itself in both neighbouring segments
        j = np.nonzero(m)[0]
        j = np.unique(np.clip(np.concatenate([j, [j[-1] + 1]]), 0, k.size - 1))
        ax.plot(k[j], y[j], color=color, ls="-" if i == 0 else "--", lw=1.6 if i == 0 else 1.0,
                label=label if i == 0 else (label.replace("minimum", "saddle") if i == 1 else None))


def plot_phase(transition, path, window=None):
    """The paper's Fig. 5: upper radius and h_top against H/R_s, all branches, H1, H2, H*.

    Under a load (``transition.surcharge`` > 0) the branches are those of the
    loaded family (:func:`eulag.scenes.branches.loaded_branch`) and the window is
    fitted around H1 and H2 unless given."""
    import math

    from eulag.scenes import branches
    path = check_figure_path(path)
    Rs, p = transition.Rs, transition.surcharge / transition.Rs
    marks = [(transition.H1 / Rs, "$H_1$", ":"), (transition.H2 / Rs, "$H_2$", ":")]
    if math.isfinite(transition.H_star):
        marks.append((transition.H_star / Rs, "$H^*$", "-."))
    if window is None:
        lo, hi = sorted(m[0] for m in marks[:2])
        pad = max(0.25 * (hi - lo), 0.02)
        window = (0.6, 0.8) if p == 0 else (max(0.0, lo - pad), hi + pad)
    with plt.rc_context(STYLE):
        fig, (a, b) = plt.subplots(1, 2, figsize=(8.0, 3.4))
        for kind, color in (("open", "tab:blue"), ("closed", "tab:red")):
            k, R_c, h_top, index = branch_curves(kind) if p == 0 else branches.loaded_branch(p, kind)
            _draw_branch(a, k, R_c, index, color, f"{kind}, minimum")
            _draw_branch(b, k, h_top, index, color, f"{kind}, minimum")
        for ax in (a, b):
            for H, name, ls in marks:
                ax.axvline(H, color="0.4", ls=ls, lw=0.9)
                ax.text(H, 1.01, name, transform=ax.get_xaxis_transform(), ha="center", va="bottom")
            ax.set_xlim(*window)
            ax.set_xlabel("$H/R_s$")
        a.set_ylim(-0.02, 0.8 if p == 0 else 1.02)
        b.set_ylim(0, 0.85 if p == 0 else 1.1 * window[1])
        a.set_ylabel("upper radius $R_c/R_s$")
        b.set_ylabel("band height $h_\\mathrm{top}/R_s$")
        a.set_title("(a)", loc="left")
        b.set_title("(b)", loc="left")
        if p:
            a.text(0.97, 0.96, f"$h_0/R_s$ = {p:.4g}", transform=a.transAxes, ha="right", va="top")
        a.legend(frameon=False, loc="lower left" if p == 0 else "center left")
        fig.tight_layout()
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_profiles_and_limits(path, ratios=(0.2, 0.4, 0.6, 0.7, 0.8, 1.0, 1.5, 3.0), focus=1.2):
    """The paper's Fig. 4: (a) upper radius, (b) bulk profiles, (c) h_top, (d) h_top with R_s**2/(6H).

    (a) and (c) show 0 < H/R_s < ``focus``, where the band jumps at H*; an inset
    in each gives the whole range up to H/R_s = 7.  The profiles in (b) are
    labelled at their upper ends (open) or apexes (closed)."""
    import numpy as np

    from eulag.scenes import branches
    path = check_figure_path(path)
    grid = np.concatenate([np.geomspace(1e-3, 0.6, 60), np.linspace(0.6, 0.9, 200), np.geomspace(0.9, 7, 60)])
    best = [bands[0] for bands in branches.sweep(grid)]
    H_star = branches.transition().H_star
    is_open = np.array([x.kind == "open" for x in best])
    R_c = np.array([x.R_c for x in best])
    htop = np.array([x.h_top for x in best])
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(2, 2, figsize=(8.0, 6.6))
        a, b, c, d = ax.ravel()

        def draw(axis, y, lw=1.6):
            # open and closed parts drawn apart: the jump at H* is a first-order transition, not a curve
            axis.plot(grid[is_open], y[is_open], color="tab:blue", lw=lw, label="open")
            axis.plot(grid[~is_open], y[~is_open], color="tab:red", lw=lw, label="closed (cupola)")
            axis.axvline(H_star, color="0.4", ls="-.", lw=0.9)

        for axis, y in ((a, R_c), (c, htop)):
            draw(axis, y)
            axis.set_xlim(0, focus)
            axis.set_xlabel("$H/R_s$")
            axis.text(H_star, 1.01, f"$H^* = {H_star:.4f}\\,R_s$", transform=axis.get_xaxis_transform(),
                      ha="center", va="bottom", fontsize=8)
            inset = axis.inset_axes([0.62, 0.5, 0.35, 0.4])
            draw(inset, y, lw=1.0)
            inset.set_xlim(0, 7)
            inset.tick_params(labelsize=7)
            inset.set_title("whole range", fontsize=7)
        a.set_ylabel("upper radius $R_c/R_s$")
        a.legend(frameon=False, loc="lower left")
        c.set_ylabel("$h_\\mathrm{top}/R_s$ (= $H$ for open bands)")
        colors = plt.get_cmap("tab10").colors
        for i, bands in enumerate(branches.sweep(ratios)):
            x = bands[0]
            color = colors[i % len(colors)]
            b.plot(x.r, x.h, color=color)
            if x.kind == "open":
                b.text(x.R_c, x.H + 0.01, f"{x.ratio:g}", color=color, ha="center", va="bottom", fontsize=7)
            else:
                b.text(0.015, x.h_top + 0.004, f"{x.ratio:g}", color=color, ha="left", va="bottom", fontsize=7)
        b.text(0.98, 0.97, "labels: $H/R_s$", transform=b.transAxes, ha="right", va="top", fontsize=8)
        b.set_xlabel("$r/R_s$")
        b.set_ylabel("$h/R_s$")
        b.set_xlim(0, 1.05)
        b.set_ylim(0, 0.8)
        closed = grid > 1.0
        d.loglog(grid[closed], htop[closed], color="tab:red", label="computed")
        d.loglog(grid[closed], 1 / (6 * grid[closed]), color="k", ls="--", lw=1, label="$R_s^2/(6H)$")
        d.set_xlabel("$H/R_s$")
        d.set_ylabel("$h_\\mathrm{top}/R_s$")
        d.set_xticks([1, 2, 3, 5, 7])
        d.set_yticks([0.02, 0.05, 0.1, 0.2])
        for axis in (d.xaxis, d.yaxis):
            axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        d.legend(frameon=False)
        for label, axis in zip("abcd", (a, b, c, d)):
            axis.set_title(f"({label})", loc="left")
        fig.tight_layout()
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_sweep(ratios, sweep, path):
    """Every extremal of a sweep: upper radius and h_top against H/R_s, stable solid markers."""
    path = check_figure_path(path)
    with plt.rc_context(STYLE):
        fig, (a, b) = plt.subplots(1, 2, figsize=(8.0, 3.4))
        for stable, marker in ((True, "o"), (False, "x")):
            for kind, color in (("open", "tab:blue"), ("closed", "tab:red")):
                pts = [(k, x) for k, bands in zip(ratios, sweep) for x in bands
                       if x.kind == kind and x.stable == stable]
                if not pts:
                    continue
                ks = [p[0] for p in pts]
                lab = f"{kind}, {'minimum' if stable else 'saddle'}"
                a.plot(ks, [p[1].R_c for p in pts], marker, ms=2.5, color=color, label=lab)
                b.plot(ks, [p[1].h_top for p in pts], marker, ms=2.5, color=color, label=lab)
        a.set_ylabel("upper radius $R_c/R_s$")
        b.set_ylabel("band height $h_\\mathrm{top}/R_s$")
        for ax in (a, b):
            ax.set_xlabel("$H/R_s$")
        a.legend(frameon=False, fontsize=8)
        fig.tight_layout()
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_fig2(path):
    """Paper's Fig. 2: bulk profiles implied by the experimental fit (eq. 4) beside the model's."""
    import numpy as np

    from eulag.methods import solvers
    from eulag.scenes import experiment
    path = check_figure_path(path)
    Rs = experiment.FIG2_RS
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(4.8, 3.8))
        H = np.linspace(0.0, 60.0, 200)
        ax.plot(experiment.fit_top_radius(H, Rs), H, color="k", lw=1.2,
                label="fit $R_c = R_s(1-(H/R_s)^{2.5})$")
        for H0, color in zip(experiment.FIG2_HEIGHTS, ("tab:blue", "tab:orange", "tab:green")):
            r, h = experiment.fit_bulk_profile(H0, Rs)
            ax.plot(r, h, ls="--", color=color, label=f"eq. (4), H = {H0:g} mm")
            band = solvers.solve(H0, Rs)
            ax.plot(band.r, band.h, color=color, lw=1.0, label=f"model, H = {H0:g} mm")
        ax.set_xlabel("$r$ [mm]")
        ax.set_ylabel("$h$ [mm]")
        ax.set_xlim(60, 97)
        ax.set_ylim(0, 55)
        ax.legend(fontsize=7, frameon=False, loc="upper left")
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_fig3(path, ratios=(0.15, 0.25, 0.35, 0.45, 0.55)):
    """Paper's Fig. 3: model bulk profiles and surface positions, model against the fit."""
    import numpy as np

    from eulag.scenes import branches, experiment
    path = check_figure_path(path)
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(4.6, 3.8))
        for bands in branches.sweep(ratios):
            b = bands[0]
            ax.plot(b.r, b.h, color="tab:blue", lw=1.2)
            # H/R_s left of the band below its top, clear of the R_c(H) curves through the top ends
            h_label = 0.8 * b.H
            ax.text(float(b.radius(h_label)) - 0.003, h_label, f"{b.ratio:g}", ha="right", va="center", fontsize=6.5)
        grid = np.linspace(1e-3, 0.6, 120)
        model = [bands[0].R_c for bands in branches.sweep(grid)]
        ax.plot(model, grid, color="tab:red", ls="--", label="model $R_c(H)$")
        ax.plot(experiment.fit_top_radius(grid), grid, color="k", label="fit $1-(H/R_s)^{2.5}$")
        ax.set_xlabel("$r/R_s$")
        ax.set_ylabel("$h/R_s$")
        ax.set_xlim(0.6, 1.02)
        ax.set_ylim(0, 0.62)
        ax.legend(frameon=False, loc="lower left", fontsize=8)
        ax.set_title("bulk profiles, $H/R_s$ = 0.15 ... 0.55 (labels)", fontsize=9)
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_limits(path, small_orders=5, large_orders=3):
    r"""The asymptotics against the solver: (a) small H, (b) large H, (c) the spiral into the corner cone.

    \(a) ``|1 - R_c/R_s - partial sum through x**(2n)|`` against x = H/R_s with the predicted ``x**(2n + 2)``;
    (b) the same for h_top/R_s and its series in 1/x (predicted ``x**-(2n + 1)``); (c) ``|H_k - H_c|`` of
    the folds of both branches against k, with the geometric rate exp(-sqrt(2) pi) of the cone.
    """
    import numpy as np
    import sympy as sp

    from eulag.equations import derivation
    from eulag.scenes import branches
    from eulag.shots import scale_free
    path = check_figure_path(path)
    x = sp.Symbol("x", positive=True)
    small = np.geomspace(0.02, 0.6, 40)
    deficit = np.array([[b for b in bands if b.kind == "open" and b.stable][0].deficit
                        for bands in branches.sweep(small)])
    series = derivation.small_height_series(small_orders)
    large = np.geomspace(1.5, 60, 40)
    h_top = np.array([[b for b in bands if b.kind == "closed" and b.stable][0].h_top
                      for bands in branches.sweep(large)])
    top, _ = derivation.large_height_series(large_orders)
    cone = derivation.corner_cone()
    cmap = plt.get_cmap("viridis")
    with plt.rc_context(STYLE):
        fig, (a, b, c) = plt.subplots(1, 3, figsize=(11.5, 3.6))
        for n in range(1, small_orders + 1):
            color = cmap((n - 1) / max(1, small_orders - 1))
            coeffs = [float(series.coeff(x, 2 * m)) for m in range(1, n + 1)]
            partial = sum(cf * small ** (2 * m) for m, cf in enumerate(coeffs, start=1))
            err = np.abs(deficit - partial)
            a.loglog(small, np.where(err > 0, err, np.nan), color=color, label=f"through $x^{{{2 * n}}}$")
            a.loglog(small, 10 * err[len(small) // 2] * (small / small[len(small) // 2]) ** (2 * n + 2),
                     color=color, ls=":", lw=0.9)
        a.set_xlabel("$x = H/R_s$")
        a.set_ylabel("$|1 - R_c/R_s - $ partial sum$|$")
        a.legend(frameon=False, fontsize=7, title="dotted: $x^{2n+2}$ (x10)", title_fontsize=7)
        for n in range(1, large_orders + 1):
            color = cmap((n - 1) / max(1, large_orders - 1))
            coeffs = [float(top.coeff(x, -(2 * m + 1))) for m in range(n)]
            partial = sum(cf * large ** -(2 * m + 1) for m, cf in enumerate(coeffs))
            err = np.abs(h_top - partial)
            b.loglog(large, np.where(err > 1e-15, err, np.nan), color=color, label=f"{n} term{'s' * (n > 1)}")
            b.loglog(large, 10 * err[len(large) // 2] * (large / large[len(large) // 2]) ** -(2 * n + 1),
                     color=color, ls=":", lw=0.9)
        b.set_xlabel("$x = H/R_s$")
        b.set_ylabel("$|h_\\mathrm{top}/R_s - $ partial sum$|$")
        b.legend(frameon=False, fontsize=7, title="dotted: $x^{-(2n+1)}$ (x10)", title_fontsize=7)
        for ax, ticks in ((a, [0.02, 0.05, 0.1, 0.2, 0.5]), (b, [2, 5, 10, 20, 50])):
            ax.set_xticks(ticks)
            ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        H_c, rate = float(cone.ratio), abs(float(cone.fold_ratio))
        for kind, color in (("open", "tab:blue"), ("closed", "tab:red")):
            shot = scale_free.scale_free_shot(kind)
            y = shot.sol(shot.folds)
            dist = np.abs(y[1] / y[0] - H_c)
            k = np.arange(1, dist.size + 1)
            keep = dist > 1e-10          # below this the shots' error in H/R_s (4e-11) dominates
            c.semilogy(k[keep], dist[keep], "o-", color=color, ms=4, label=f"{kind} folds (eulag)")
            c.semilogy(k, dist[1] * rate ** -(k - 2.0), color=color, ls=":", lw=0.9)
        c.set_xlabel("fold number $k$")
        c.set_ylabel("$|H_k - H_c|/R_s$,  $H_c = R_s/\\sqrt{2}$")
        c.legend(frameon=False, fontsize=7, title="dotted: ratio $e^{\\sqrt{2}\\pi}$ per fold", title_fontsize=7)
        for label, ax in zip("abc", (a, b, c)):
            ax.set_title(f"({label})", loc="left")
        fig.tight_layout()
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_phase_diagram(rows, path, junction=None):
    """H1, H* and H2 against the load p = h0/R_s: the phase diagram of the open-closed transition.

    ``rows`` are (p, H1, H1_kind, H*, H2); ``junction`` = (p_J, H1 there), from
    :func:`eulag.scenes.branches.junction_load`, marks where the closed fold H1 gives way
    to the junction."""
    import numpy as np
    path = check_figure_path(path)
    p, H1, kinds, Hs, H2 = (np.array(c) for c in zip(*rows))
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(4.8, 4.0))
        ax.fill_betweenx(p, H1, H2, color="0.88", lw=0, label="both minima coexist")
        fold = kinds == "fold"
        # both parts of H1 end at the junction point itself, where they meet
        join = ([junction[1]], [junction[0]]) if junction is not None else ([], [])
        ax.plot(np.append(H1[fold], join[0]), np.append(p[fold], join[1]), color="tab:red", lw=1.6,
                label="$H_1$: fold of the closed branch")
        ax.plot(np.append(join[0], H1[~fold]), np.append(join[1], p[~fold]), color="tab:red", lw=1.6, ls="--",
                label="$H_1$: junction (stable cupola's apex at the surface)")
        ax.plot(H2, p, color="tab:blue", lw=1.6, label="$H_2$: fold of the open branch")
        ax.plot(Hs, p, color="k", ls="-.", label="$H^*$ (equal dissipation)")
        if junction is not None:
            p_J, H_J = junction
            ax.axhline(p_J, color="0.5", lw=0.7, ls=":")
            ax.plot([H_J], [p_J], "o", color="tab:red", ms=4, zorder=5)
            ax.annotate(f"$p_J$ = {p_J:.4f}", xy=(H_J, p_J), xytext=(H_J - 0.33, p_J + 0.18), fontsize=8,
                        arrowprops=dict(arrowstyle="->", lw=0.7, color="0.3"))
        ax.set_xlabel("$H/R_s$")
        ax.set_ylabel("surcharge $p = h_0/R_s = P_0/(\\rho g R_s)$")
        ax.text(0.04, 0.94, "open", transform=ax.transAxes)
        ax.text(0.83, 0.94, "closed", transform=ax.transAxes)
        ax.legend(frameon=False, fontsize=7, loc="upper center", bbox_to_anchor=(0.45, -0.14), ncol=2)
        ax.set_xlim(0, max(0.8, float(np.nanmax(H2)) * 1.05))
        ax.set_ylim(0, float(p.max()))
        fig.savefig(path, bbox_inches="tight", **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


#: Loads of the committed phase diagram: dense where the curves bend (p < 0.6), coarser above.
PHASE_DIAGRAM_LOADS = (0.0, 0.6, 41, 2.0, 15)


def phase_diagram_loads():
    import numpy as np
    a, b, n, c, m = PHASE_DIAGRAM_LOADS
    return np.unique(np.concatenate([np.linspace(a, b, n), np.linspace(b, c, m)]))


def plot_wall_diagram(vary, rows, path, ax=None):
    """The Couette cell's transition against mu_w or R_i/R_s: H_fold, H* and H_touch (root-found curves)."""
    import numpy as np
    own = ax is None
    if own:
        path = check_figure_path(path)
    v = np.array([r[0] for r in rows], dtype=float)
    fold = np.array([np.nan if r[1] is None else r[1] for r in rows], dtype=float)
    star, H_open, touch = (np.array([r[i] for r in rows], dtype=float) for i in (2, 3, 4))
    touches = np.array([r[5] == "touch" for r in rows])
    with plt.rc_context(STYLE):
        if own:
            fig, ax = plt.subplots(figsize=(4.8, 3.6))
        ax.fill_between(v, fold, H_open, where=np.isfinite(fold), color="0.88", lw=0,
                        label="open and wall minima coexist")
        ax.plot(v, np.where(touches, H_open, np.nan), color="tab:blue",
                label="$H_{touch}$: the open minimum reaches the cylinder")
        if not touches.all():
            ax.plot(v, np.where(touches, np.nan, H_open), color="tab:purple",
                    label="$H_2$: the open minimum folds first")
        ax.plot(v, star, color="k", ls="-.", label="$H^*$: equal dissipation")
        ax.plot(v, fold, color="tab:red", label="$H_{fold}$: the stable wall bands start (a fold, or a junction)")
        ax.set_xlabel("wall friction $\\mu_w$" if vary == "wall-friction" else "$R_i/R_s$")
        ax.set_ylabel("$H/R_s$")
        ax.set_ylim(0.9 * np.nanmin(fold) if np.isfinite(fold).any() else 0.0, 1.12 * np.nanmax(H_open))
        ax.text(0.04, 0.06, "open band", transform=ax.transAxes, fontsize=8)
        ax.text(0.97, 0.95, "band on the cylinder", transform=ax.transAxes, fontsize=8, ha="right", va="top")
        ax.legend(frameon=False, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18))
        if own:
            fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
            plt.close(fig)
    return path


#: Fenistein's Couette cell for the figure, its heights and the wall frictions of its diagram.
COUETTE_RATIO = 65 / 85
COUETTE_HEIGHTS = (0.3, 0.45, 0.6, 0.8, 1.1)
COUETTE_FRICTIONS = (0.3, 0.6, 1.0)


@functools.lru_cache(maxsize=1)
def couette_rows(num=25):
    """Both Couette diagrams' rows (mu_w at R_i/R_s = 65/85; R_i/R_s at mu_w = 0.6), once per process."""
    from eulag.scenes import couette
    out = {}
    for vary, kwargs in (("wall-friction", dict(inner_radius=COUETTE_RATIO)), ("inner-radius", dict(wall_friction=0.6))):
        values = couette.diagram_values(vary, num)
        out[vary] = tuple((float(v),) + couette.diagram_row(t)
                          for v, t in zip(values, couette.wall_diagram(vary, values, **kwargs)))
    return out


def plot_couette(path, mu_w=0.6):
    """Fenistein's split-bottom Couette cell (R_i/R_s = 65/85): (a) the least-dissipation band for rising H
    with the cylinder drawn and the slip along it; (b) the surface radius against the disk geometry and
    the experimental fit; (c), (d) the transition against mu_w and against R_i/R_s."""
    import numpy as np

    from eulag.methods import solvers
    from eulag.scenes import experiment
    path = check_figure_path(path)
    rows = couette_rows()
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(2, 2, figsize=(9.2, 7.6))
        ax = axes[0, 0]
        top = max(COUETTE_HEIGHTS)
        ax.add_patch(matplotlib.patches.Rectangle((0, 0), COUETTE_RATIO, 1.08 * top, color="0.75", zorder=1,
                                                  label="still inner cylinder"))
        ax.plot([COUETTE_RATIO, 1.0], [0, 0], color="0.35", lw=5, solid_capstyle="butt", label="resting ring")
        ax.plot([1.0, 1.3], [0, 0], color="0.6", lw=5, solid_capstyle="butt", label="rotating floor")
        colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(COUETTE_HEIGHTS)))
        for H, color in zip(COUETTE_HEIGHTS, colors):
            band = solvers.solve(H, inner_radius=COUETTE_RATIO, wall_friction=mu_w)
            ax.plot(band.r, band.h, color=color, lw=1.8, zorder=3,
                    label=f"$H/R_s$ = {H:g}: {band.kind}" + (f", $h_w$ = {band.h_top:.3f}" if band.kind == "wall" else ""))
            ax.plot([COUETTE_RATIO, 1.3], [H, H], color=color, lw=0.7, ls=":", zorder=2)
            if band.kind == "wall":      # the grains above the contact slip along the cylinder
                ax.plot([COUETTE_RATIO] * 2, [band.h_top, H], color=color, lw=4, alpha=0.6, zorder=2,
                        solid_capstyle="butt")
        ax.set_xlim(0.6, 1.3)
        ax.set_ylim(-0.03, 1.12 * top)
        ax.set_xlabel("$r/R_s$")
        ax.set_ylabel("$h/R_s$")
        ax.set_title(f"(a) least-dissipation bands, $\\mu_w$ = {mu_w:g} (thick: slip on the cylinder)", fontsize=9)
        ax.legend(frameon=False, fontsize=6.5, loc="upper right")
        ax = axes[0, 1]
        ks = np.linspace(0.05, 0.9, 35)
        table = np.array(experiment.couette_comparison(ks, COUETTE_RATIO, COUETTE_FRICTIONS))
        ax.plot(ks, table[:, 1], "k--", lw=1, label="fit $1 - (H/R_s)^{2.5}$ (Fenistein et al.)")
        ax.plot(ks, table[:, 2], color="0.5", lw=2.5, alpha=0.6, label="disk geometry ($R_i$ = 0)")
        for j, (m, color) in enumerate(zip(COUETTE_FRICTIONS, ("tab:red", "tab:orange", "tab:blue"))):
            ax.plot(ks, table[:, 3 + j], color=color, lw=1.2, label=f"Couette cell, $\\mu_w$ = {m:g}")
        ax.axhline(COUETTE_RATIO, color="0.6", lw=0.6, ls=":")
        ax.text(0.06, COUETTE_RATIO + 0.01, "$R_i$", fontsize=8)
        ax.set_xlabel("$H/R_s$")
        ax.set_ylabel("surface radius of the band $/R_s$")
        ax.set_title("(b) the surface position (least dissipation)", fontsize=9)
        ax.legend(frameon=False, fontsize=7, loc="lower left")
        plot_wall_diagram("wall-friction", rows["wall-friction"], None, ax=axes[1, 0])
        axes[1, 0].set_title("(c) against the wall friction, $R_i/R_s$ = 65/85", fontsize=9)
        plot_wall_diagram("inner-radius", rows["inner-radius"], None, ax=axes[1, 1])
        axes[1, 1].set_title("(d) against the inner radius, $\\mu_w$ = 0.6", fontsize=9)
        fig.tight_layout()
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


@functools.lru_cache(maxsize=16)
def _least_dissipation_under_load(p, grid):
    """Kind, R_c and h_top of the least-dissipation band at each H/R_s of ``grid`` under the load p,
    and H*(p); once per process (the PNG and the PDF share them)."""
    import numpy as np

    from eulag.methods import solvers
    from eulag.scenes import branches
    best = ([bands[0] for bands in branches.sweep(grid)] if p == 0 else
            [solvers.solve(k, surcharge=p) for k in grid])
    return (np.array([x.kind == "open" for x in best]), np.array([x.R_c for x in best]),
            np.array([x.h_top for x in best]), branches.transition(surcharge=p).H_star)


def plot_loaded_heights(path, loads=(0.0, 0.1, 0.5, 1.0, 2.0)):
    """Like the paper's Fig. 4 under a load, one panel per load h0/R_s: the least-dissipation band's
    R_c/R_s while it is open and h_top/R_s once it is a cupola, with the jump at H*(h0) marked."""
    import numpy as np
    path = check_figure_path(path)
    grid = np.linspace(0.02, 1.6, 80)
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, len(loads), figsize=(1.9 * len(loads) + 0.6, 3.0), sharey=True)
        for ax, p in zip(np.atleast_1d(axes), loads):
            is_open, R_c, h_top, H_star = _least_dissipation_under_load(p, tuple(grid))
            ax.plot(grid[is_open], R_c[is_open], color="tab:blue", label="$R_c/R_s$ (open band)")
            ax.plot(grid[~is_open], h_top[~is_open], color="tab:red", label="$h_\\mathrm{top}/R_s$ (cupola)")
            ax.axvline(H_star, color="0.4", ls="-.", lw=0.9)
            ax.text(H_star + 0.04, 0.97, f"$H^*$ = {H_star:.3f}", fontsize=7, ha="left", va="top",
                    transform=ax.get_xaxis_transform())
            ax.set_title(f"$h_0/R_s$ = {p:g}", fontsize=9)
            ax.set_xlabel("$H/R_s$")
            ax.set_xlim(0, grid[-1])
        axes[0].set_ylabel("$R_c/R_s$ or $h_\\mathrm{top}/R_s$")
        axes[0].set_ylim(0, 1.05)
        axes[-1].legend(frameon=False, fontsize=7, loc="center right")
        fig.tight_layout()
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_refraction(path, H=0.5, fraction=0.5, contrasts=(0.25, 0.5, 1.0, 1.5, 2.0, 3.0), heights=9):
    """(a) Refracted bands of the two-layer cell (H, layers=((fraction H, m),)) for several
    contrasts m = mu_2/mu_1, the interface drawn; (b) the angle from the vertical below (incidence)
    against above (refraction) at the crossings of bands over a range of interface heights, with
    Snell's law sin a_2 = sin a_1 / m.  Angles are signed as in the API (``Crossing``): negative where
    the band leans inward as it rises, which every band here does."""
    import numpy as np

    from eulag.methods import solvers
    path = check_figure_path(path)
    cmap = plt.get_cmap("plasma")
    color = lambda i: cmap(0.85 * i / max(1, len(contrasts) - 1))
    with plt.rc_context(STYLE):
        fig, (a, b) = plt.subplots(1, 2, figsize=(10.2, 3.6))
        draw_cell(a, H, 1.0)
        h1 = fraction * H
        a.axhline(h1, color="k", lw=0.8, ls="--")
        a.text(1.33, h1 + 0.01 * H, "interface", ha="right", va="bottom", fontsize=8)
        for i, m in enumerate(contrasts):
            bands = solvers.extremals(H, layers=((h1, m),))
            refracted = [x for x in bands if not x.deflected and x.stable]
            if not refracted:
                continue
            band = refracted[0]
            best = bands[0] is band
            a.plot(band.r, band.h, color=color(i), lw=2.0 if best else 1.2, ls="-" if best else "--",
                   label=f"$\\mu_2/\\mu_1$ = {m:g}" + ("" if best else " (not the least D)"))
        a.set_xlim(0, 1.35)
        a.set_ylim(-0.05 * H, 1.12 * H)
        a.set_xlabel("$r/R_s$")
        a.set_ylabel("$h/R_s$")
        a.legend(frameon=False, fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 0.93))   # left of the bands
        a.set_title(f"(a) refracted bands, $H/R_s$ = {H:g}", loc="left", fontsize=10)
        s1 = np.linspace(0.0, 1.0, 200)
        worst = 0.0
        for i, m in enumerate(contrasts):
            if m == 1.0:
                continue
            pts = []
            for f in np.linspace(0.1, 0.9, heights):
                for band in solvers.extremals(H, layers=((f * H, m),)):
                    for c in band.crossings:
                        if c.angle_below != -np.pi / 2:        # not where a deflected band leaves
                            pts.append((c.angle_below, c.angle_above))
                            worst = max(worst, abs(c.snell_residual))
            if pts:
                p1, p2 = np.degrees(np.array(pts)).T
                b.plot(p1, p2, "o", ms=3.5, color=color(i), mfc="none")
            ok = s1 / m <= 1
            b.plot(-np.degrees(np.arcsin(s1[ok])), -np.degrees(np.arcsin(s1[ok] / m)), color=color(i), lw=1,
                   label=f"Snell, $\\mu_2/\\mu_1$ = {m:g}" + (
                       f" (critical {-np.degrees(np.arcsin(m)):.0f}°)" if m < 1 else ""))
        b.plot([0, -90], [0, -90], color="0.6", ls=":", lw=0.8)
        b.set_xlim(-90, 0)
        b.set_ylim(-90, 0)
        b.set_xlabel("incidence: angle below the interface (deg, < 0: leaning inward)")
        b.set_ylabel("refraction: angle above (deg)")
        b.legend(frameon=False, fontsize=6.5, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        b.set_title(f"(b) crossings (circles), max |Snell residual| {worst:.0e}", loc="left", fontsize=10)
        fig.tight_layout()
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def layer_map_grid(rows):
    """The layer map's rows as the drawn image: (contrasts, fractions, grid) with
    grid[i, j] the index in BEHAVIOURS of the band at fractions[i] (row) and contrasts[j] (column)."""
    import numpy as np

    from eulag.scenes.boundaries import BEHAVIOURS
    contrasts = np.unique([r[0] for r in rows])
    fractions = np.unique([r[1] for r in rows])
    code = {name: i for i, name in enumerate(BEHAVIOURS)}
    grid = np.full((fractions.size, contrasts.size), np.nan)
    for m, f, behaviour, _ in rows:
        grid[np.searchsorted(fractions, f), np.searchsorted(contrasts, m)] = code[behaviour]
    return contrasts, fractions, grid


def _draw_behaviour_map(ax, rows, points, log_x, log_y):
    """One map of behaviours (rows (x, y, behaviour, band)) with its boundary curves; the legend handles."""
    import numpy as np
    from matplotlib.colors import ListedColormap

    from eulag.scenes.boundaries import BEHAVIOURS
    xs, ys, grid = layer_map_grid(rows)
    code = {name: i for i, name in enumerate(BEHAVIOURS)}
    colours = ["#4c9be8", "#f2a541", "#7cc47c", "#c97cc4"]
    fx = (np.log, np.exp) if log_x else (lambda v: v, lambda v: v)
    fy = (np.log, np.exp) if log_y else (lambda v: v, lambda v: v)
    edges = lambda v: np.concatenate([[1.5 * v[0] - 0.5 * v[1]], (v[1:] + v[:-1]) / 2, [1.5 * v[-1] - 0.5 * v[-2]]])
    ax.pcolormesh(fx[1](edges(fx[0](xs))), fy[1](edges(fy[0](ys))), grid, cmap=ListedColormap(colours),
                  vmin=-0.5, vmax=3.5, shading="flat")
    for log, axis, setter in ((log_x, ax.xaxis, ax.set_xscale), (log_y, ax.yaxis, ax.set_yscale)):
        if log:
            setter("log")
            axis.set_major_locator(matplotlib.ticker.FixedLocator([0.25, 0.5, 1, 2, 4]))
            axis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    handles = [matplotlib.patches.Patch(color=c, label=n) for c, n in zip(colours, BEHAVIOURS) if code[n] in grid]
    if points:
        from eulag.scenes.boundaries import curves
        step = lambda v, f: float(np.diff(f(v)).max()) if v.size > 1 else 1.0
        for chains in curves(points, (step(xs, fx[0]), step(ys, fy[0])), log_x=log_x, log_y=log_y).values():
            for chain in chains:
                cx, cy = zip(*chain)
                ax.plot(cx, cy, "-o", color="k", lw=1.1, ms=2.5, zorder=4)
        handles.append(matplotlib.lines.Line2D([], [], color="k", lw=1.1, marker="o", ms=2.5,
                                               label="boundary, root-found on each grid line"))
    return handles


def plot_layer_map(rows, path, H, boundary_points=None):
    """What the least-dissipation band of a two-layer cell does over (mu_2/mu_1, h_1/H); with
    ``boundary_points`` (:func:`eulag.scenes.branches.layer_map_boundaries`) the root-found boundaries
    drawn as curves over the grid's cells."""
    return plot_layer_maps([(rows, H, boundary_points)], path)


def plot_layer_maps(maps, path):
    """Panels of :func:`plot_layer_map`, one per (rows, H, boundary points) in ``maps``."""
    path = check_figure_path(path)
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, len(maps), figsize=(4.4 * len(maps) + 0.8, 4.0), squeeze=False)
        handles = {}
        for ax, (rows, H, points), label in zip(axes[0], maps, "abcd"):
            for h in _draw_behaviour_map(ax, rows, points, log_x=True, log_y=False):
                handles[h.get_label()] = h
            ax.set_xlabel("friction contrast $\\mu_2/\\mu_1$ (top over bottom)")
            ax.set_ylabel("interface height $h_1/H$")
            ax.set_title((f"({label}) " if len(maps) > 1 else "") + f"two-layer cell, $H/R_s$ = {H:g}", fontsize=10)
        fig.legend(handles=list(handles.values()), frameon=False, fontsize=7, loc="lower center", ncol=3)
        fig.tight_layout(rect=(0, 0.12, 1, 1))
        fig.savefig(path, **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


def plot_layer_phase(rows, path, h1, boundary_points=None):
    """The phase diagram of a layered cell: the least-dissipation band's behaviour over H/R_s and
    mu_2/mu_1 with the interface at h1 (:func:`eulag.scenes.boundaries.phase_map`), boundaries drawn."""
    path = check_figure_path(path)
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(5.2, 4.2))
        handles = _draw_behaviour_map(ax, rows, boundary_points, log_x=False, log_y=True)
        ax.set_xlabel("filling height $H/R_s$")
        ax.set_ylabel("friction contrast $\\mu_2/\\mu_1$ (top over bottom)")
        ax.set_title(f"Least-dissipation band, interface at $h_1/R_s$ = {h1:g}", fontsize=10)
        ax.legend(handles=handles, frameon=False, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
        fig.savefig(path, bbox_inches="tight", **_METADATA.get(path.suffix.lower(), {}))
        plt.close(fig)
    return path


#: Fixed metadata so that a re-run writes the same PDF (no creation date).
_METADATA = {".pdf": {"metadata": {"CreationDate": None, "ModDate": None, "Producer": "eulag"}},
             ".svg": {"metadata": {"Date": None}}}


CAPTIONS = {
    "couette": "The split-bottom Couette cell of Fenistein & van Hecke (inner cylinder R_i/R_s = 65/85). "
               "(a) The least-dissipation band as the cell is filled (mu_w = 0.6): open while H/R_s < H*, "
               "then ending on the cylinder at its contact height h_w, the grains above slipping along it "
               "(thick). (b) The band's surface radius: the disk geometry's R_c, the experimental fit, and "
               "the Couette cell's for mu_w = 0.3, 0.6, 1 (R_c = R_i once the band ends on the cylinder). "
               "(c), (d) The transition: H_touch (the open band reaches the cylinder), H_fold (the wall "
               "branch's fold) and the equal-dissipation H*, each root-found at 25 values; shaded, both "
               "minima coexist (first order). At mu_w >= 1 the fold meets H_touch: continuous.",
    "fig2": "Fig. 2. Bulk profiles in the cell of Fenistein et al. (R_s = 95 mm, H = 25, 37 and 49 mm): "
            "dashed, implied by the experimental surface fit R_c = R_s(1 - (H/R_s)^2.5) through the "
            "surface-bulk relation, eq. (4); solid thin, the model's least-dissipation bands for the same "
            "cells; solid black, the fit's surface positions. (The paper's experimental points are not "
            "reproduced: the data are not public.)",
    "fig3": "Fig. 3. The model's bulk profiles for H/R_s = 0.15, 0.25, 0.35, 0.45 and 0.55 (labels at their "
            "tops) and the surface position against the filling height: model (dashed) and experimental "
            "fit (solid).",
    "fig4": "Fig. 4. (a) Upper radius of the least-dissipation band near the transition, where it jumps at "
            "H* (inset: up to H/R_s = 7); (b) bulk profiles for 0.2 <= H/R_s <= 3, open and closed, each "
            "labelled with its H/R_s; (c) band height h_top (= H for open bands; inset: up to 7); (d) h_top "
            "of the cupolas against the analytic large-H limit R_s^2/(6H).",
    "fig5": "Fig. 5. Hysteresis: (a) upper radius and (b) band height of every extremal near the transition; "
            "solid, local minima; dashed, saddles; H1 and H2 are the folds, H* the Maxwell point of equal "
            "dissipation (global-minimum transition).",
    "phase_diagram": "Phase diagram under a surcharge h0 = P0/(rho g): H1 (lowest H with a stable cupola), "
                     "H* (equal dissipation) and H2 (the open branch's fold) against p = h0/R_s, at 55 loads. "
                     "Below the junction load p_J (dot, root-found) H1 is the closed branch's fold (solid): "
                     "the cupola does not feel the load's origin, so H1 + h0 is constant there. Above p_J it "
                     "is the junction (dashed), where the stable cupola's apex reaches the surface and the "
                     "family continues as open saddles. The coexistence region (grey) widens with the load.",
    "loaded_heights": "The least-dissipation band against H/R_s under a surcharge h0/R_s = 0, 0.1, 0.5, 1, 2 "
                      "(one panel each): its upper radius R_c/R_s while it is open (blue), its apex height "
                      "h_top/R_s once it is a cupola (red). The band jumps from open to closed at the Maxwell "
                      "point H*(h0) (dash-dotted, root-found), which falls with the load, and the cupola "
                      "that takes over is flatter.",
    "refraction": "Shear-band refraction in a two-layer cell (friction mu_1 = 1 below h_1, mu_2 above). "
                  "(a) The stable refracted band for several contrasts mu_2/mu_1 at H/R_s = 0.5, h_1 = H/2 "
                  "(bold: the least-dissipation band; dashed: a refracted minimum beaten by a band deflected "
                  "along the interface). (b) The angles from the vertical at the crossings of every "
                  "refracted band for h_1/H = 0.1 ... 0.9 (circles) on Snell's law sin a_2 = (mu_1/mu_2) "
                  "sin a_1 (lines); for mu_2 < mu_1 no band crosses beyond the critical angle.",
    "deflection": "Every band of the two-layer cell H/R_s = 0.5 with friction 2 above h = 0.25: the refracted "
                  "open minimum; a band that rises tangentially to the interface, runs along it on the weak "
                  "side and leaves into the strong layer at the critical angle (sin a = -1/2, 30 degrees, "
                  "annotated); and the lid (thick, beneath the band that shares its path), which runs along "
                  "the interface to the axis and dissipates least.",
    "layer_phase": "The phase diagram of a layered cell: what the least-dissipation band does over the filling "
                   "height H/R_s and the contrast mu_2/mu_1, the interface fixed at h_1 = 0.3 R_s (12 x 9 cells); "
                   "black, the boundaries, root-found on every grid line between two behaviours.",
    "layer_map": "What the least-dissipation band of a two-layer cell does over the contrast mu_2/mu_1 and "
                 "the interface height h_1/H at (a) H/R_s = 0.5 and (b) 0.8: it refracts and reaches the surface, runs along "
                 "the interface on the weak side (deflected, a constrained minimiser), or closes as a cupola "
                 "below or above the interface. Black: the boundaries, root-found on every grid line between "
                 "two behaviours (equal dissipation of the two minima, or where one ceases to exist).",
    "limits": "Asymptotics derived by SymPy against the solver. (a) Error of the small-H series of "
              "1 - R_c/R_s through x^2n (x = H/R_s), with the predicted x^(2n+2) dotted; (b) error of the "
              "large-H series of h_top/R_s with n terms, predicted x^-(2n+1); (c) distance of the folds of "
              "both branches from the corner cone's H_c = R_s/sqrt(2), with the predicted ratio "
              "exp(sqrt(2) pi) = 85.0 per fold from the cone's exponents -2 +- i sqrt(2).",
}


#: The layer maps' cells and grid (contrast mu_2/mu_1 log-spaced, interface height fraction).
LAYER_MAP_HS = (0.5, 0.8)
LAYER_MAP_H = 0.8
LAYER_MAP_GRID = (13, 9)
#: The layered cell's phase diagram: interface height, H/R_s and contrast grid.
LAYER_PHASE_H1 = 0.3
LAYER_PHASE_GRID = (12, 9)


@functools.lru_cache(maxsize=4)
def layer_rows(H=LAYER_MAP_H):
    """A layer map's rows, computed once per process (PNG and PDF share them)."""
    import numpy as np

    from eulag.scenes import branches
    nm, nf = LAYER_MAP_GRID
    return tuple(branches.layer_map(H, np.geomspace(0.25, 4.0, nm), np.linspace(0.1, 0.9, nf)))


@functools.lru_cache(maxsize=4)
def layer_boundaries(H=LAYER_MAP_H):
    """A layer map's root-found boundaries, once per process."""
    from eulag.scenes import branches
    return tuple(branches.layer_map_boundaries(H, layer_rows(H)))


@functools.lru_cache(maxsize=1)
def layer_phase_data():
    """The layered cell's phase diagram (rows, boundary points), once per process."""
    import numpy as np

    from eulag.scenes import boundaries
    nx, nm = LAYER_PHASE_GRID
    rows = tuple(boundaries.phase_map(LAYER_PHASE_H1, np.linspace(0.35, 1.5, nx), np.geomspace(0.25, 4.0, nm)))
    return rows, tuple(boundaries.phase_map_boundaries(LAYER_PHASE_H1, rows))


def _rows_of_points(points):
    return [[p.x, p.y, p.between[0], p.between[1], p.what, p.D_gap] for p in points]


def write_all(out, progress=None):
    """Every figure as PNG and PDF in ``out`` with an index.md of captions; returns the paths.
    ``progress(i, n)`` is called after each of the n figures."""
    import pathlib

    from eulag.methods import solvers
    from eulag.scenes import branches
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tr = branches.transition()
    rows = [(t.surcharge, t.H1, t.H1_kind, t.H_star, t.H2)
            for t in branches.phase_diagram(phase_diagram_loads())]
    junction = branches.junction_load()
    makers = {"fig2": plot_fig2, "fig3": plot_fig3, "fig4": plot_profiles_and_limits,
              "fig5": lambda p: plot_phase(tr, p), "limits": plot_limits,
              "phase_diagram": lambda p: plot_phase_diagram(rows, p, junction), "loaded_heights": plot_loaded_heights,
              "refraction": plot_refraction,
              "deflection": lambda p: plot_bands(solvers.extremals(0.5, layers=((0.25, 2.0),)), p),
              "layer_map": lambda p: plot_layer_maps([(layer_rows(H), H, layer_boundaries(H)) for H in LAYER_MAP_HS], p),
              "layer_phase": lambda p: plot_layer_phase(layer_phase_data()[0], p, LAYER_PHASE_H1, layer_phase_data()[1]),
              "couette": plot_couette}
    lines = ["<!-- GENERATED by `eulag figures` -- do not edit. -->", "# eulag figures", ""]
    written = []
    for i, (name, make) in enumerate(makers.items(), 1):
        for ext in (".png", ".pdf"):
            written.append(make(out / f"{name}{ext}"))
        if progress is not None:
            progress(i, len(makers))
        lines += [f"## {name}", "", f"![{name}]({name}.png) ([PDF]({name}.pdf))", "", CAPTIONS[name], ""]
    # the Couette diagrams' root-found curves, as CSV
    from eulag.scenes import couette
    for vary, rows_ in couette_rows().items():
        path = out / f"couette_{vary.replace('-', '_')}.csv"
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([vary.replace("-", "_")] + list(couette.DIAGRAM_COLUMNS))
            w.writerows([["" if x is None else x for x in row] for row in rows_])
        written.append(path)
        lines += [f"CSV of panel {'(c)' if vary == 'wall-friction' else '(d)'} of the Couette figure: "
                  f"[{path.name}]({path.name})", ""]
    # the maps' root-found boundaries, as CSV
    tables = [(f"layer_map_boundaries_H{H:g}".replace(".", "p"), ["mu_ratio", "height_fraction"], layer_boundaries(H))
              for H in LAYER_MAP_HS]
    tables.append(("layer_phase_boundaries", ["H_over_Rs", "mu_ratio"], layer_phase_data()[1]))
    for name, cols, points in tables:
        path = out / f"{name}.csv"
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols + ["below", "above", "what", "D_gap"])
            w.writerows(_rows_of_points(points))
        written.append(path)
        lines += [f"CSV of the root-found boundaries: [{path.name}]({path.name})", ""]
    (out / "index.md").write_text("\n".join(lines))
    return written + [out / "index.md"]
