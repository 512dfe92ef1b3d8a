"""The scenes' figures: the phase diagram under a load, the band height under loads, refraction
and deflected bands, the layer maps and the layered phase diagram, the Couette cell."""
from __future__ import annotations

import functools

import matplotlib
import matplotlib.lines
import matplotlib.patches
import matplotlib.ticker

from eulag.tools.figures.style import _METADATA, STYLE, check_figure_path, draw_cell, plt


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


def _open_end_junction(vary, lo, hi, inner_radius, surcharge):
    """(v, H_2) where the open minimum's fold reaches the cylinder, R_c(H_2) = R_i, for v between the
    rows lo and hi: R_i itself (the fold does not depend on it), or the load, root-found."""
    from eulag.scenes import branches
    from eulag.shots.common import brentq
    if vary == "inner-radius":
        t = branches.transition(surcharge=surcharge)
        return t.band_H2.R_c, t.H2
    gap = lambda p: branches.transition(surcharge=p).band_H2.R_c - inner_radius
    p = brentq(gap, lo, hi, xtol=1e-12, rtol=1e-12)
    return p, branches.transition(surcharge=p).H2


def plot_wall_diagram(vary, rows, path, ax=None, title=None, inner_radius=None, surcharge=0.0):
    """The Couette cell's transition against mu_w, R_i/R_s or the load: H_fold, H* and H_touch
    (root-found curves); ``title`` says what is held fixed.  Where the open minimum's end changes
    from a fold to the cylinder between two rows, its two lines are joined where they meet (found
    anew: at R_i = R_c(H_2), for the load h0/R_s = ``surcharge``, or the load where R_c(H_2) equals
    ``inner_radius``)."""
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
            fig, ax = plt.subplots(figsize=(4.8, 3.8))
        ax.fill_between(v, fold, H_open, where=np.isfinite(fold), color="0.88", lw=0,
                        label="open and wall minima coexist")
        x, y_touch, y_fold = list(v), list(np.where(touches, H_open, np.nan)), list(np.where(touches, np.nan, H_open))
        for i in reversed([i for i in range(len(v) - 1) if touches[i] != touches[i + 1]]):
            vj, Hj = _open_end_junction(vary, v[i], v[i + 1], inner_radius, surcharge)
            x.insert(i + 1, vj)
            y_touch.insert(i + 1, Hj)
            y_fold.insert(i + 1, Hj)
        ax.plot(x, y_touch, color="tab:blue", label="$H_{touch}$: the open minimum reaches the cylinder")
        if not touches.all():
            ax.plot(x, y_fold, color="tab:purple", label="$H_2$: the open minimum folds first")
        ax.plot(v, star, color="k", ls="-.", label="$H^*$: equal dissipation")
        ax.plot(v, fold, color="tab:red", label="$H_{fold}$: the stable wall bands start (a fold, or a junction)")
        ax.set_xlabel({"wall-friction": "wall friction $\\mu_w$", "inner-radius": "$R_i/R_s$",
                       "load": "load $h_0/R_s$"}[vary])
        if title:
            ax.set_title(title, fontsize=9)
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


def plot_with_jump(ax, x, y, jump_at=None, ends=None, **style):
    """y(x) with a first-order jump at ``jump_at`` drawn as a jump: the curve up to it and the curve
    from it on, each ending at its side's value there (``ends`` = (below, above)), joined by a thin
    dotted vertical line, never by a sloped line across it.  Without a jump, one curve."""
    import numpy as np
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if jump_at is None or ends is None:
        return ax.plot(x, y, **style)
    below, above = x < jump_at, x > jump_at
    lines = ax.plot(np.append(x[below], jump_at), np.append(y[below], ends[0]), **style)
    style = {k: v for k, v in style.items() if k != "label"}
    lines += ax.plot(np.insert(x[above], 0, jump_at), np.insert(y[above], 0, ends[1]), **style)
    lines += ax.plot([jump_at, jump_at], list(ends), color=style.get("color"), lw=0.6, ls=":",
                     alpha=style.get("alpha", 1.0))
    return lines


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
        # one distinct colour a height (a sequential map made two greens of the two fullest cells)
        colors = ("tab:purple", "tab:blue", "tab:green", "tab:orange", "tab:red")
        for H, color in zip(COUETTE_HEIGHTS, colors):
            band = solvers.solve(H, inner_radius=COUETTE_RATIO, wall_friction=mu_w)
            ax.plot(band.r, band.h, color=color, lw=1.8, zorder=3,
                    label=f"$H/R_s$ = {H:g}: {band.kind}" + (f", $h_w$ = {band.h_top:.3f}" if band.kind == "wall" else ""))
            # the surface (dotted) over the resting ring only: the legend keeps the rotating side
            ax.plot([COUETTE_RATIO, 1.0], [H, H], color=color, lw=0.7, ls=":", zorder=2)
            if band.kind == "wall":      # the grains above the contact slip along the cylinder
                ax.plot([COUETTE_RATIO] * 2, [band.h_top, H], color=color, lw=4, alpha=0.6, zorder=2,
                        solid_capstyle="butt")
        ax.set_xlim(0.6, 1.3)
        ax.set_ylim(-0.03, 1.12 * top)
        ax.set_xlabel("$r/R_s$")
        ax.set_ylabel("$h/R_s$")
        ax.set_title(f"(a) least-dissipation bands, $\\mu_w$ = {mu_w:g} (thick: slip on the cylinder)", fontsize=9)
        ax.legend(frameon=False, fontsize=6.5, loc="upper right", bbox_to_anchor=(1.0, 0.93), handlelength=1.4,
                  title="dotted: the surface", title_fontsize=6.5)
        ax = axes[0, 1]
        ks = np.linspace(0.05, 0.9, 35)
        table = np.array(experiment.couette_comparison(ks, COUETTE_RATIO, COUETTE_FRICTIONS))
        ax.plot(ks, table[:, 1], "k--", lw=1, label="fit $1 - (H/R_s)^{2.5}$ (Fenistein et al.)")
        # a first-order transition is drawn as a jump: each curve up to H* and from H* on, joined by a
        # thin vertical line at H* (the two minima's radii there), never by a sloped line across it
        from eulag.scenes import branches, couette
        jumps = [branches.transition().H_star] + [
            couette.wall_transition(inner_radius=COUETTE_RATIO, wall_friction=m) for m in COUETTE_FRICTIONS]
        jumps = [jumps[0]] + [t.H_star if t.order == "first" else None for t in jumps[1:]]
        styles = [dict(color="0.5", lw=2.5, alpha=0.6, label="disk geometry ($R_i$ = 0)")] + [
            dict(color=c, lw=1.2, label=f"Couette cell, $\\mu_w$ = {m:g}")
            for m, c in zip(COUETTE_FRICTIONS, ("tab:red", "tab:orange", "tab:blue"))]
        # the surface radius of column j's cell at H (the disk geometry's R_c, 0 once it is a cupola)
        surface = [lambda H: (lambda b: b.R_c if b.kind == "open" else 0.0)(solvers.solve(H))] + [
            lambda H, m=m: solvers.solve(H, inner_radius=COUETTE_RATIO, wall_friction=m).R_c
            for m in COUETTE_FRICTIONS]
        for j, (H_star, style) in enumerate(zip(jumps, styles)):
            ends = None
            if H_star is not None and ks[0] < H_star < ks[-1]:
                ends = [surface[j](H_star * (1 - 1e-9)), surface[j](H_star * (1 + 1e-9))]
            plot_with_jump(ax, ks, table[:, 2 + j], H_star, ends, **style)
        ax.axhline(COUETTE_RATIO, color="0.6", lw=0.6, ls=":")
        ax.text(0.06, COUETTE_RATIO + 0.01, "$R_i$", fontsize=8)
        ax.set_xlabel("$H/R_s$")
        ax.set_ylabel("surface radius of the band $/R_s$")
        ax.set_title("(b) the surface position (least dissipation)", fontsize=9)
        ax.legend(frameon=False, fontsize=7, loc="lower left")
        plot_wall_diagram("wall-friction", rows["wall-friction"], None, ax=axes[1, 0], inner_radius=COUETTE_RATIO)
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
    # distinct colours (a sequential map made 0.25 and 0.5 nearly one), black for no contrast
    palette = ("tab:blue", "tab:green", "tab:orange", "tab:red", "tab:purple", "tab:brown", "tab:pink")
    others = iter(palette)
    colours = ["k" if m == 1.0 else next(others) for m in contrasts]
    color = lambda i: colours[i]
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
        # two legends left of the bands, clear of the interface: the bands above it, the cell below it
        handles, labels = a.get_legend_handles_labels()
        cell_parts = [i for i, t in enumerate(labels) if "mu_2" not in t]
        bands_part = [i for i, t in enumerate(labels) if "mu_2" in t]
        upper = a.legend([handles[i] for i in bands_part], [labels[i] for i in bands_part], frameon=False,
                         fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 0.88))
        a.add_artist(upper)
        a.legend([handles[i] for i in cell_parts], [labels[i] for i in cell_parts], frameon=False, fontsize=7,
                 loc="lower left", bbox_to_anchor=(0.0, 0.06))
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
    # each grid cell's block reaches halfway to its neighbours, and no further than the range scanned
    # (a map of 3 heights from 0.1 to 0.9 is drawn over [0.1, 0.9], not over [-0.1, 1.1])
    def edges(v):
        if v.size == 1:
            return v[0] + np.array([-0.5, 0.5])
        return np.concatenate([[v[0]], (v[1:] + v[:-1]) / 2, [v[-1]]])
    ex, ey = fx[1](edges(fx[0](xs))), fy[1](edges(fy[0](ys)))
    for e, v in ((ex, xs), (ey, ys)):
        if v.size > 1:
            e[0], e[-1] = v[0], v[-1]                      # exactly, not exp(log(v))
    if xs.size == 1 and log_x:
        ex = xs[0] * np.array([0.8, 1.25])
    if ys.size == 1 and log_y:
        ey = ys[0] * np.array([0.8, 1.25])
    ax.pcolormesh(ex, ey, grid, cmap=ListedColormap(colours), vmin=-0.5, vmax=3.5, shading="flat")
    if points:
        # where a root-found boundary splits a grid line, the blocks on that line meet at it
        row_split, col_split = {}, {}
        for q in points:
            if q.y in ys and not q.x in xs:
                j, i = int(np.searchsorted(ys, q.y)), int(np.searchsorted(xs, q.x)) - 1
                row_split.setdefault((j, i), q.x)
            elif q.x in xs and not q.y in ys:
                i, j = int(np.searchsorted(xs, q.x)), int(np.searchsorted(ys, q.y)) - 1
                col_split.setdefault((i, j), q.y)
        for j in range(ys.size):
            for i in range(xs.size):
                if np.isnan(grid[j, i]):
                    continue
                x0, x1 = row_split.get((j, i - 1), ex[i]), row_split.get((j, i), ex[i + 1])
                y0, y1 = col_split.get((i, j - 1), ey[j]), col_split.get((i, j), ey[j + 1])
                if (x0, x1, y0, y1) != (ex[i], ex[i + 1], ey[j], ey[j + 1]):
                    ax.add_patch(matplotlib.patches.Rectangle((x0, y0), x1 - x0, y1 - y0, lw=0, zorder=1,
                                                              color=colours[int(grid[j, i])]))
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
