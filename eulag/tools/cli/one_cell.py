"""The commands on one cell: `solve` (the band and every extremal), `derive` (the equations) and
`phase` (the transition of a plain, loaded, layered or Couette cell)."""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import warnings

from eulag.model import Cell, IncompleteSearchWarning
from eulag.tools.cli import common
from eulag.tools.cli.common import (
    _dissipation,
    _distinct_outputs,
    _exact,
    _layered_scan,
    _plot_path,
    _positive_Rs,
    janssen,
    _profiles_path,
    _progress,
    _reject_layered_scan_flags,
    _wall,
    _write_csv,
    output_file,
    progress_bar,
)


def run_solve(args):
    _distinct_outputs(csv=args.csv, plot=args.plot)
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    # the cell checks its input before the solvers (and scipy) are imported
    cell = Cell(args.H, args.Rs, args.surcharge, tuple(args.layer), *_wall(args, _positive_Rs(args.Rs)),
                janssen(args))
    from eulag.tools.cli.torque import material
    mat = material(args)                        # checked before any work
    torque = (lambda b: b.torque(mat[0], mat[1], mat[2], mat[3])) if mat else None
    _single_call_path(cell)
    from eulag.methods import solvers
    if args.method and args.method.startswith(("forward", "direct")):
        _progress(f"{args.method} " + ("integrates implicitly, step by step in Python: about a minute "
                                       "(41 s for H = 0.3 on a 2-core machine)"
                                       if args.method == "forward-Radau" else
                                       "scans or descends: seconds"))
    with warnings.catch_warnings():             # said once below, in the CLI's own words
        warnings.simplefilter("ignore", IncompleteSearchWarning)
        bands = solvers.extremals(cell, method=args.method, rtol=args.rtol)
    best = bands[0]
    missed = best.stats.not_searched if best.stats is not None else ""
    if missed:
        print(f"eulag: warning: method {args.method} did not search {missed}; the band below is the least "
              "of those it found, not necessarily the least-dissipation band (the default method searches "
              "every kind)", file=sys.stderr)
    if args.json:
        out = {"best": _details(best, torque), "extremals": [_details(b, torque) for b in bands]}
        if mat:
            out["material"] = {"density_kg_m3": mat[0], "friction": mat[1], "length_unit_m": mat[2],
                               "gravity_m_s2": mat[3]}
        json.dump(out, sys.stdout, indent=2)
        print()
    else:
        load = f", surcharge h0 = {best.surcharge:.12g}" if best.surcharge else ""
        layers = "".join(f", mu = {_exact(m)} from h = {_exact(h)}" for h, m in best.cell.layers) if best.cell else ""
        if best.cell is not None and best.cell.has_wall:
            layers += f", inner cylinder R_i = {best.cell.inner_radius:.12g} with mu_w = {best.cell.wall_friction:.12g}"
        if best.cell is not None and best.cell.has_janssen:
            layers += f", Janssen length lambda = {best.cell.janssen_length:.12g}"
        print(f"H = {best.H:.12g}, Rs = {best.Rs:.12g}{load}{layers} (H/Rs = {best.ratio:.12g}), "
              f"method {best.stats.method}")
        print(f"{'least of the bands found' if missed else 'least dissipation'}: {_line(best)}")
        if torque:
            print(f"    torque T = {torque(best):.10g} N m (rho = {mat[0]:.6g} kg/m^3, mu_1 = {mat[1]:.6g}, "
                  f"{mat[2]:g} m per unit, g = {mat[3]:.6g} m/s^2)")
        for line in _interface_lines(best):
            print(f"    {line}")
        if len(bands) > 1:
            what = "bands (extremals and deflected)" if any(b.deflected for b in bands) else "extremals"
            print(f"all {len(bands)} {what}, by dissipation:")
            for b in bands:
                print(f"  {_line(b)}")
    if torque:
        value = torque(best)
        _write_csv(csv_path, ["h", "r", "torque_Nm"], ((h, r, value) for h, r in zip(best.h.tolist(), best.r.tolist())))
    else:
        _write_csv(csv_path, ["h", "r"], zip(best.h.tolist(), best.r.tolist()))
    if plot_path:
        from eulag.tools.figures import plot_bands
        plot_bands(bands, plot_path)
    return 0


def _single_call_path(cell):
    """One cell in a fresh process: the numpy path, since loading numba would not repay itself.

    Measured side by side in fresh processes with numba's cache warm (benchmarks/cold_calls.py):
    loading numba and its cached kernels costs about 0.5 s, more than a single plain, loaded,
    two-layer or Couette solve spends in its shots on the numpy path (0.1-0.2 s).  The API, a
    program calling main(), and the commands over many cells keep the compiled kernels;
    ``EULAG_COMPILED`` set explicitly (0 or 1) overrides the choice.
    """
    import os

    from eulag.shots import compiled
    if common.OWN_PROCESS and "EULAG_COMPILED" not in os.environ:
        compiled.ENABLED = False


def _details(b, torque=None):
    out = b.summary()
    if torque is not None:
        out["torque_Nm"] = torque(b)
    # angles in radians, said in their keys (the screen prints degrees)
    out["crossings"] = [{(f"{k}_rad" if k.startswith("angle") else k): v for k, v in dataclasses.asdict(c).items()}
                        for c in b.crossings]
    out["segments"] = [dataclasses.asdict(g) for g in b.segments]
    return out


def _interface_lines(b):
    for c in b.crossings:
        yield (f"crosses h = {c.height:.12g} at r = {c.radius:.12g}: angle from the vertical "
               f"{math.degrees(c.angle_below):.6f} deg below, {math.degrees(c.angle_above):.6f} deg above "
               f"(Snell residual {c.snell_residual:.1e})")
    for g in b.segments:
        yield (f"runs along h = {g.height:.12g} from r = {g.r_from:.12g} to r = {g.r_to:.12g} "
               f"on the side with mu = {g.mu:.12g}")


def _line(b):
    if b.deflected:
        along = "an interface" if len(b.segments) == 1 else f"{len(b.segments)} interfaces"
        state = (f"deflected along {along}: " +
                 ("a constrained minimum" if b.stable else f"a constrained saddle (index {b.morse_index})"))
    elif b.kind == "wall" and b.morse_index is None:
        state = "pinned where an interface meets the cylinder (constrained)"
    else:
        state = {True: "minimum", False: f"saddle (index {b.morse_index})", None: "unclassified"}[b.stable]
    contact = (f"  contact angle {math.degrees(b.contact_angle):.6f} deg" if b.contact_angle is not None else "")
    return (f"{b.kind:6s} R_c = {b.R_c:.12g}  h_top = {b.h_top:.12g}  "
            f"D = {b.dissipation:.12g}{contact}  {state}")


def run_derive(args):
    _progress("deriving with SymPy")
    import sympy as sp

    from eulag.equations import derivation as d
    show = sp.latex if args.latex else sp.sstr
    r_ser, d_ser = d.open_series(4)
    u_ser, c_ser = d.closed_series(4)
    profile, R_c, _ = d.small_height_limit()
    height, top = d.large_height_limit()
    items = [
        ("Lagrangian L(h, r, r')", d.lagrangian()),
        ("Euler-Lagrange: r'' (p = r', w = H - h)", d.euler_lagrange_rhs()),
        ("momentum dL/dr'", d.momentum()),
        ("transversality dL/dr' at h = H (zero for h0 = 0; else the end condition)", d.transversality_at_free_end()),
        ("free-end condition under a load (h0 > 0)", d.free_end_condition()),
        ("corner condition at an interface (Weierstrass-Erdmann)", d.corner_condition()),
        ("Snell's law (a = angle from the vertical)", d.snell_law()),
        ("critical angle sin a_c (no refraction from layer 1 beyond it)", d.critical_angle()),
        ("deflected band: sin a arriving from mu_1, leaving into mu_2, along a stretch of friction mu_s",
         d.deflection_conditions()[:2]),
        ("Jacobi equation: eta'' (eta_h = eta')", d.jacobi_equation()[2]),
        ("indicial polynomial at the surface (roots 0, 0: r'(H) = 0 is regular)", d.indicial_polynomial("open")),
        ("indicial polynomial at the apex (roots 0, -1: h'(0) = 0 is regular)", d.indicial_polynomial("closed")),
        ("arc-length form d(phi)/ds", d.arc_length_curvature()),
        ("open band near the surface r(w)", r_ser),
        ("closed band near the apex u(rho) = H - h", u_ser),
        ("small H: r(h)", profile),
        ("small H: R_c", R_c),
        ("large H: h(rho)", height),
        ("large H: h_top", top),
    ]
    for title, expr in items:
        print(f"{title}:\n    {show(expr)}")
    return 0


def _transition_record(tr):
    """The scalar numbers of a transition (plain, loaded or Couette), for JSON and CSV."""
    if hasattr(tr, "H_touch"):
        keys = ("Rs", "surcharge", "inner_radius", "wall_friction", "order", "H_fold", "fold_kind", "H_star",
                "H_open", "open_ends", "H_touch")
    else:
        keys = ("Rs", "surcharge", "janssen_length", "H1", "H1_kind", "H_star", "H2")
    return {k: getattr(tr, k) for k in keys}


def _write_record(args, tr):
    """--csv and --json of a transition; True when JSON replaced the summary."""
    record = _transition_record(tr)
    _write_csv(args.csv, list(record), [list(record.values())])
    if args.json:
        json.dump(record, sys.stdout, indent=2)
        print()
    return args.json


def run_phase(args):
    from eulag.model import check_Rs, check_surcharge
    from eulag.scenes import branches
    check_surcharge(args.surcharge, check_Rs(args.Rs))
    inner, mu_w = _wall(args, args.Rs)
    lam = janssen(args)
    if lam is not None:
        if args.layer or inner:
            raise ValueError("--janssen-length: the transition under Janssen's pressure is computed for plain and "
                             "loaded cells (solve a layered or Couette cell under it with `eulag solve`)")
        if args.plot is not None:
            raise ValueError("--plot draws the hydrostatic cell's Figs. 4 and 5; under Janssen's pressure "
                             "`eulag figures` draws the janssen figure")
    profiles = (_profiles_path(args.plot) if args.plot and str(args.plot).strip() and not args.surcharge
                and not inner and not args.layer else None)
    _distinct_outputs(csv=args.csv, plot=args.plot, derived=[("--plot's -profiles figure", profiles)])
    output_file(args.csv, "csv")
    if args.layer:
        return _layered_phase(args, inner)
    _reject_layered_scan_flags(args)
    if inner:
        if args.plot is not None:
            raise ValueError("--plot draws the plain cell's Figs. 4 and 5; the Couette cell's bands are "
                             "drawn by `eulag figures` (couette)")
        tr = branches.transition(args.Rs, surcharge=args.surcharge, inner_radius=inner, wall_friction=mu_w)
        return 0 if _write_record(args, tr) else _print_wall_transition(tr)
    plot_path = _plot_path(args.plot)
    if plot_path and not args.surcharge:
        output_file(_profiles_path(plot_path), "plot")
    if lam is not None:
        _progress("locating the folds on the cells under Janssen's pressure (seconds)")
    elif args.surcharge:
        _progress("tracing the branches under the load")
    elif plot_path:
        _progress("drawing Figs. 4 and 5")
    tr = branches.transition(args.Rs, surcharge=args.surcharge, janssen_length=lam)
    if _write_record(args, tr):
        return _phase_plots(tr, plot_path)
    said = f", Janssen length lambda = {lam:.12g}" if lam is not None else ""
    print(f"Rs = {tr.Rs:.12g}, surcharge h0 = {tr.surcharge:.12g}{said}")
    what = "closed fold" if tr.H1_kind == "fold" else "junction: the stable cupola's apex reaches the surface"
    print(f"H1 = {tr.H1:.12g}  ({what}: h_top = {tr.band_H1.h_top:.12g}, D = {tr.band_H1.dissipation:.12g})")
    if tr.bands_H_star:
        o, c = tr.bands_H_star
        print(f"H* = {tr.H_star:.12g}  (open R_c = {o.R_c:.12g}; closed h_top = {c.h_top:.12g}; "
              f"D = {o.dissipation:.12g})")
    else:
        print("H* : none (no coexistence of the two minima)")
    print(f"H2 = {tr.H2:.12g}  (open fold: R_c = {tr.band_H2.R_c:.12g}, D = {tr.band_H2.dissipation:.12g})")
    return _phase_plots(tr, plot_path)


def _layered_phase(args, inner):
    from eulag.scenes import branches
    if inner:
        raise ValueError("--layer: the layered transition is for cells without an inner cylinder")
    if args.plot is not None:
        raise ValueError("--plot draws the plain or loaded cell's branches; with --layer use --csv or --json")
    Cell(max(h for h, _ in args.layer) * 1.001, args.Rs, args.surcharge, tuple(args.layer))   # checks, first
    num, H_range = _layered_scan(args)
    with progress_bar("layered transition", num, "cell") as progress:
        tr = branches.transition(args.Rs, args.surcharge, layers=tuple(args.layer), num=num, H_range=H_range,
                                 progress=progress)
    header = ["H", "what", "band_before", "band_after", "D_before", "D_after"]
    rows = [[e.H, e.what, e.type_before, e.type_after, _dissipation(e.before), _dissipation(e.after)]
            for e in tr.events]
    _write_csv(args.csv, header, rows)
    if args.json:
        json.dump({"Rs": tr.Rs, "surcharge": tr.surcharge, "layers": [list(x) for x in tr.layers],
                   "H_range": list(tr.H_range), "events": [dict(zip(header, r)) for r in rows],
                   "ranges": [dataclasses.asdict(r) for r in tr.ranges],
                   "windows": [{"bands": [a, b], "from": lo, "to": hi} for a, b, lo, hi in tr.windows],
                   "unresolved": list(tr.unresolved)},
                  sys.stdout, indent=2)
        print()
        return 0
    layers = ", ".join(f"mu = {_exact(m)} from h = {_exact(h)}" for h, m in tr.layers)
    print(f"Rs = {tr.Rs:.12g}, surcharge h0 = {tr.surcharge:.12g}, {layers}; "
          f"H from {tr.H_range[0]:.12g} to {tr.H_range[1]:.12g}")
    print("the least-dissipation band changes:" if rows else "the least-dissipation band keeps its kind")
    for H, what, before, after, d0, d1 in rows:
        print(f"  H = {H:.12g}  {what}: {before} -> {after}")
    print("minima:")
    for r in tr.ranges:
        print(f"  {r.type}: {r.start:.12g} ({r.start_is}) to {r.end:.12g} ({r.end_is})")
    print("two minima coexist:" if tr.windows else "no two minima coexist")
    for a, b, lo, hi in tr.windows:
        print(f"  {a} and {b}: {lo:.12g} to {hi:.12g}")
    if tr.unresolved:
        print(f"the search found no band at H = {', '.join(f'{H:.12g}' for H in tr.unresolved)}: the ends "
              f"next to them are located only to that gap")
    return 0


def _phase_plots(tr, plot_path):
    if plot_path:
        from eulag.tools.figures import plot_phase, plot_profiles_and_limits
        plot_phase(tr, plot_path)
        if not tr.surcharge:        # Fig. 4 is the plain cell's; under a load FILE alone shows its branches
            plot_profiles_and_limits(_profiles_path(plot_path))
            _progress(f"wrote {plot_path} (Fig. 5) and {_profiles_path(plot_path)} (Fig. 4: profiles, upper "
                      "radius, cupola height)")
    return 0


def _print_wall_transition(tr):
    print(f"Rs = {tr.Rs:.12g}, surcharge h0 = {tr.surcharge:.12g}, inner cylinder R_i = {tr.inner_radius:.12g}, "
          f"wall friction mu_w = {tr.wall_friction:.12g}")
    if tr.open_ends == "touch":
        print(f"H_touch = {tr.H_touch:.12g}  (the open minimum reaches the cylinder: R_c = R_i, "
              f"D = {tr.band_open_end.dissipation:.12g})")
    else:
        print(f"H_open  = {tr.H_open:.12g}  (fold of the open branch, R_c = {tr.band_open_end.R_c:.12g}: the open "
              f"minimum ends before it reaches the cylinder, whose band on the open branch would need "
              f"H = {tr.H_touch:.12g})")
    if tr.order == "first":
        o, w = tr.bands_H_star
        what = ("fold of the wall branch" if tr.fold_kind == "fold" else
                "junction: the stable wall band's contact reaches the surface")
        print(f"H_fold  = {tr.H_fold:.12g}  ({what}: contact h_w = {tr.band_fold.h_top:.12g})")
        print(f"H*      = {tr.H_star:.12g}  (equal dissipation D = {o.dissipation:.12g}: open R_c = {o.R_c:.12g}, "
              f"wall contact h_w = {w.h_top:.12g})")
        print(f"first order: open and wall minima coexist for {tr.H_fold:.12g} <= H <= {tr.H_open:.12g}")
    else:
        print("continuous: the open band turns into the wall band at H_touch (no fold, no hysteresis)")
    return 0
