"""The plain cell's figures: bands, the transition (the paper's Figs. 2-5), sweeps and the
asymptotics."""
from __future__ import annotations

import matplotlib
import matplotlib.lines
import matplotlib.patches
import matplotlib.ticker

from eulag.tools.figures.style import _METADATA, STYLE, check_figure_path, draw_cell, plt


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

        # the insets keep clear of the main curves' ends at H* (their tick labels on the far side), so
        # that no inset label reads as a value of the main curve; (c) is given headroom for its inset
        for axis, y, place in ((a, R_c, [0.71, 0.42, 0.25, 0.4]), (c, htop, [0.71, 0.58, 0.25, 0.33])):
            draw(axis, y)
            axis.set_xlim(0, focus)
            axis.set_xlabel("$H/R_s$")
            axis.text(H_star, 1.01, f"$H^* = {H_star:.4f}\\,R_s$", transform=axis.get_xaxis_transform(),
                      ha="center", va="bottom", fontsize=8)
            inset = axis.inset_axes(place)
            draw(inset, y, lw=1.0)
            inset.set_xlim(0, 7)
            inset.yaxis.tick_right()
            inset.tick_params(labelsize=7)
            inset.set_title("whole range", fontsize=7)
        c.set_ylim(-0.04, 1.1)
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
        ax.legend(fontsize=7, frameon=False, loc="lower left")     # the fit curve crosses the upper left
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
            # below 50 ulps of the deficit the difference is the solve's rounding, not the series' error
            a.loglog(small, np.where(err > 50 * np.finfo(float).eps * deficit, err, np.nan), color=color,
                     label=f"through $x^{{{2 * n}}}$")
            a.loglog(small, 10 * err[len(small) // 2] * (small / small[len(small) // 2]) ** (2 * n + 2),
                     color=color, ls=":", lw=0.9)
        a.set_xlabel("$x = H/R_s$")
        a.set_ylabel("$|1 - R_c/R_s - $ partial sum$|$")
        a.legend(frameon=False, fontsize=7, title="dotted: the predicted $\\propto x^{2n+2}$,\ndrawn 10 times above",
                 title_fontsize=7)
        for n in range(1, large_orders + 1):
            color = cmap((n - 1) / max(1, large_orders - 1))
            coeffs = [float(top.coeff(x, -(2 * m + 1))) for m in range(n)]
            partial = sum(cf * large ** -(2 * m + 1) for m, cf in enumerate(coeffs))
            err = np.abs(h_top - partial)
            b.loglog(large, np.where(err > 50 * np.finfo(float).eps * h_top, err, np.nan), color=color,
                     label=f"{n} term{'s' * (n > 1)}")
            b.loglog(large, 10 * err[len(large) // 2] * (large / large[len(large) // 2]) ** -(2 * n + 1),
                     color=color, ls=":", lw=0.9)
        b.set_xlabel("$x = H/R_s$")
        b.set_ylabel("$|h_\\mathrm{top}/R_s - $ partial sum$|$")
        b.legend(frameon=False, fontsize=7, title="dotted: the predicted $\\propto x^{-(2n+1)}$,\ndrawn 10 times above",
                 title_fontsize=7)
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
