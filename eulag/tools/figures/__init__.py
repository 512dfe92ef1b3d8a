"""Figures: publication-quality plots of bands and branches (matplotlib, Agg).
"""
from __future__ import annotations

import csv
import functools

import numpy as np

from eulag.tools.figures.plain import (  # noqa: F401  (the public face)
    _draw_branch,
    _mark_critical_departures,
    branch_curves,
    plot_bands,
    plot_fig2,
    plot_fig3,
    plot_limits,
    plot_phase,
    plot_profiles_and_limits,
    plot_sweep,
)
from eulag.tools.figures.scenes import (  # noqa: F401  (the public face)
    COUETTE_FRICTIONS,
    COUETTE_HEIGHTS,
    COUETTE_RATIO,
    PHASE_DIAGRAM_LOADS,
    _draw_behaviour_map,
    _least_dissipation_under_load,
    couette_rows,
    layer_map_grid,
    phase_diagram_loads,
    plot_couette,
    plot_layer_map,
    plot_layer_maps,
    plot_layer_phase,
    plot_loaded_heights,
    plot_phase_diagram,
    plot_refraction,
    plot_wall_diagram,
)
from eulag.tools.figures.style import _METADATA, FORMATS, STYLE, check_figure_path, draw_cell, plt  # noqa: F401  (the public face)

CAPTIONS = {
    "janssen": "Janssen's pressure p = rho g lambda (1 - exp(-(H - h)/lambda)) against the paper's hydrostatic "
               "rho g (H - h). (a) The least band's R_c (open, solid) or h_top (closed, dashed) against H for "
               "Janssen lengths lambda = 4, 1, 0.5, 0.25 R_s and the hydrostatic cell (black). (b) H1, H* and "
               "H2 against R_s/lambda (0: hydrostatic), each found on the cells (folds by bisection on the "
               "certified search, H* by brentq). (c) log10 of how far the least band moves (|Delta R_c| for "
               "open bands, |Delta h_top| for cupolas, in R_s) over (H/R_s, lambda/R_s); cyan, the contour "
               "where it moves by 1e-3 R_s; grey, where the least band's kind differs; blue dashed, the "
               "root-found lambda below which H* moves by more than 1 %. The grid's numbers are written to "
               "janssen_map.csv.",
    "torque": "The torque a rheometer driving the cell measures, T = 2 pi g rho mu D, against the filling "
              "height (rho = 1500 kg/m^3, mu = 0.6): (a) the paper's Fig. 2 cell (R_s = 95 mm), (b) a split-bottom "
              "Couette cell (R_s = 85 mm, R_i = 65 mm, mu_w = 0.6). Black: the least band; dashed: each stable "
              "branch where it exists. T is continuous at H* (the two minima dissipate equally) and its slope "
              "jumps: the least curve is drawn as two branches meeting at the computed point at H*. Insets: T "
              "minus the straight line through T(H*) with the mean of the two slopes, which turns the kink "
              "into a V; H1, H* and H2 (Couette: H_fold, H*, H_touch) dotted.",
    "measurements": "A table against the model (eulag compare): the surface positions of the cell of the paper's "
                    "Fig. 2 (R_s = 95 mm), evaluated from the published fit R_c = R_s (1 - (H/R_s)^2.5) at "
                    "H = 5 ... 65 mm (examples/fenistein_fig2_surface.csv; not measurements), with an assumed "
                    "sigma of 0.5 mm. (a) The model's bulk bands at those heights; (b) R_c(H), the fit's points "
                    "over the model's curve, the transition heights H1, H*, H2 marked; (c) the bulk band at "
                    "H = 37 mm inferred from the points alone by the surface-bulk relation (PCHIP of R_c/R_s in "
                    "H/R_s, +-1 sigma shaded) beside the model's band (dashed), as in the paper's Fig. 2.",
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
              "exp(sqrt(2) pi) = 85.0 per fold from the cone's exponents -2 +- i sqrt(2). In (a) and (b) "
              "the predicted power laws are drawn 10 times above the errors, so as not to hide them, and "
              "errors below 50 ulps of the computed value (the solve's rounding) are left out.",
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
    from eulag.scenes import branches
    nm, nf = LAYER_MAP_GRID
    return tuple(branches.layer_map(H, branches.exact_contrasts(nm), branches.exact_linspace(0.1, 0.9, nf)))


@functools.lru_cache(maxsize=4)
def layer_boundaries(H=LAYER_MAP_H):
    """A layer map's root-found boundaries, once per process."""
    from eulag.scenes import branches
    return tuple(branches.layer_map_boundaries(H, layer_rows(H)))


@functools.lru_cache(maxsize=1)
def layer_phase_data():
    """The layered cell's phase diagram (rows, boundary points), once per process."""
    from eulag.scenes import boundaries, branches
    nx, nm = LAYER_PHASE_GRID
    rows = tuple(boundaries.phase_map(LAYER_PHASE_H1, branches.exact_linspace(0.35, 1.5, nx),
                                      branches.exact_contrasts(nm)))
    return rows, tuple(boundaries.phase_map_boundaries(LAYER_PHASE_H1, rows))


def write_boundaries_csv(path, coordinates, points):
    """Boundary points as CSV: the two coordinates' names, then the behaviours below and above the
    point along its grid line, what the point is and D_gap (in the units of D: R_s^4)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(coordinates) + ["below", "above", "what", "D_gap"])
        w.writerows([[p.x, p.y, p.between[0], p.between[1], p.what, p.D_gap] for p in points])
    return path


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
              "couette": plot_couette, "measurements": plot_measurements, "torque": plot_torque_figure,
              "janssen": plot_janssen_figure}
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
        lines += [(f"CSV of panel {'(c)' if vary == 'wall-friction' else '(d)'} of the Couette figure: "
                   f"[{path.name}]({path.name})"), ""]
    path = write_janssen_csv(out / "janssen_map.csv")
    written.append(path)
    lines += [f"CSV of panel (c) of the Janssen figure: [{path.name}]({path.name})", ""]
    # the maps' root-found boundaries, as CSV
    tables = [(f"layer_map_boundaries_H{H:g}".replace(".", "p"), ["mu_ratio", "height_fraction"], layer_boundaries(H))
              for H in LAYER_MAP_HS]
    tables.append(("layer_phase_boundaries", ["H_over_Rs", "mu_ratio"], layer_phase_data()[1]))
    for name, cols, points in tables:
        path = write_boundaries_csv(out / f"{name}.csv", cols, points)
        written.append(path)
        lines += [f"CSV of the root-found boundaries: [{path.name}]({path.name})", ""]
    (out / "index.md").write_text("\n".join(lines))
    return written + [out / "index.md"]


@functools.lru_cache(maxsize=1)
def torque_curves():
    """The torque figure's two curves (the paper's Fig. 2 cell and Fenistein's Couette cell, in mm,
    rho = 1500 kg/m^3, mu = 0.6), each with extra heights around its transition."""
    from eulag.scenes import torque
    plain = np.union1d(np.linspace(2.0, 90.0, 45), np.linspace(63.0, 74.0, 45))
    wall = np.union1d(np.linspace(2.0, 110.0, 55), np.linspace(33.0, 56.0, 47))
    return (torque.torque_curve(plain, 95.0, density=1500.0, friction=0.6, length_unit="mm"),
            torque.torque_curve(wall, 85.0, inner_radius=65.0, wall_friction=0.6, density=1500.0, friction=0.6,
                                length_unit="mm"))


@functools.lru_cache(maxsize=1)
def janssen_figure_data():
    """The Janssen figure's numbers, computed once for its PNG, its PDF and its CSV."""
    from eulag.tools.figures.janssen import janssen_data
    return janssen_data()


def plot_janssen_figure(path):
    """The Janssen figure (its numbers: :func:`write_janssen_csv`)."""
    from eulag.tools.figures.janssen import plot_janssen
    return plot_janssen(path, janssen_figure_data())


def write_janssen_csv(path):
    """Panel (c)'s grid of the Janssen figure (lengths in R_s; deviation empty where the kinds
    differ) and, last, the length below which H* moves by more than 1 %."""
    data = janssen_figure_data()
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["H_over_Rs", "janssen_length_over_Rs", "kind", "hydrostatic_kind", "deviation_over_Rs"])
        w.writerows([[d.H, d.janssen_length, d.kind, d.hydrostatic_kind, "" if d.deviation is None else d.deviation]
                     for d in data[2]])
        w.writerow(["H_star_moves_1_percent_below", data[3], "", "", ""])
    return path


def plot_torque_figure(path):
    """T(H) of the plain cell and of a Couette cell, branches and H* marked."""
    from eulag.tools.figures.torque import plot_torque
    return plot_torque(list(torque_curves()), path, ["(a) plain cell, $R_s$ = 95 mm",
                                                     "(b) Couette cell, $R_s$ = 85 mm, $R_i$ = 65 mm, $\\mu_w$ = 0.6"])


def plot_measurements(path):
    """The comparison figure of `eulag compare` on examples/fenistein_fig2_surface.csv."""
    import pathlib

    from eulag.data.compare import compare
    from eulag.data.surface_bulk import bulk_from_surface
    from eulag.scenes import branches
    from eulag.tools.figures.measurements import plot_comparison
    table = pathlib.Path(__file__).resolve().parents[3] / "examples" / "fenistein_fig2_surface.csv"
    if not table.exists():             # an installed package has no examples/: the same table, made here
        from eulag.data.measurements import read
        heights = np.arange(5.0, 66.0, 5.0)
        table = read({"H": heights, "r": 95.0 * (1 - (heights / 95.0) ** 2.5), "sigma": np.full(heights.size, 0.5)})
    result = compare(table, Rs=95.0)
    tr = branches.transition(95.0)
    return plot_comparison(result, path, bulk_from_surface(table, 37.0, 95.0),
                           [("H1", tr.H1), ("H*", tr.H_star), ("H2", tr.H2)])
