"""The ``eulag`` command line: solve, derive (and the transition commands)."""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time

from . import branches
from .model import RATIO_MAX, RATIO_MIN, SolveError


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _number(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")


def build_parser():
    parser = _Parser(prog="eulag", description=(
        "Shear bands in a split-bottom cell from least dissipation "
        "(Unger, Torok, Kertesz & Wolf). Lengths are in any unit; only H/Rs matters."))
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("solve", help="the band (and every extremal) of one cell", description=(
        "Find every extremal band of the cell (H, Rs) and report the one of least "
        f"dissipation first. Supported: {RATIO_MIN:g} <= H/Rs <= {RATIO_MAX:g}."))
    p.add_argument("--H", type=_number, required=True, help="filling height H")
    p.add_argument("--Rs", type=_number, default=1.0, help="radius of the resting disk (default 1)")
    p.add_argument("--method", default=None, choices=sorted(branches.METHODS), metavar="M",
                   help=f"solver: {', '.join(sorted(branches.METHODS))} (default {branches.DEFAULT_METHOD})")
    p.add_argument("--rtol", type=_number, default=None, help="integrator tolerance (default: the method's)")
    p.add_argument("--json", action="store_true", help="print JSON on stdout instead of a summary")
    p.add_argument("--csv", metavar="FILE", help="write the least-dissipation profile (h, r) as CSV")
    p.add_argument("--plot", metavar="FILE", help="draw the bands in the cell (.png, .pdf or .svg)")
    p.set_defaults(run=run_solve)

    p = sub.add_parser("derive", help="print the derived equations", description=(
        "Print the Euler-Lagrange equation, the transversality condition, the regularity "
        "condition that replaces it at the free ends, the arc-length form and the series, "
        "all derived by SymPy from the Lagrangian."))
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")
    p.set_defaults(run=run_derive)

    p = sub.add_parser("phase", help="the open-closed transition: H1, H2, H*", description=(
        "Locate the folds H1 < H2 that bound the coexistence of open and closed minima and "
        "the Maxwell point H* of equal dissipation, with R_c and h_top there."))
    p.add_argument("--Rs", type=_number, default=1.0, help="radius of the resting disk (default 1)")
    p.add_argument("--plot", metavar="FILE", help=(
        "draw the paper's Fig. 5 (branches near the transition) to FILE and Fig. 4 (profiles, "
        "upper radius, h_top with Rs^2/(6H)) to FILE with '-profiles' added to its name"))
    p.set_defaults(run=run_phase)

    p = sub.add_parser("sweep", help="every extremal over a range of H/Rs", description=(
        "Kind, R_c, h_top, dissipation and stability of every extremal at NUM values of H/Rs "
        "(Rs = 1), read off the traced family."))
    p.add_argument("--from", dest="start", type=_number, required=True, help="first H/Rs")
    p.add_argument("--to", dest="stop", type=_number, required=True, help="last H/Rs")
    p.add_argument("--num", type=int, default=50, help="number of values (default 50)")
    p.add_argument("--log", action="store_true", help="space the values logarithmically")
    p.add_argument("--csv", metavar="FILE", help="write the table as CSV")
    p.add_argument("--plot", metavar="FILE", help="draw R_c and h_top of every extremal (.png, .pdf, .svg)")
    p.set_defaults(run=run_sweep)

    p = sub.add_parser("bench", help="work-precision chart, stability map and sweep timing", description=(
        "Time every method against the mpmath reference on the same problems, map where each "
        "fails over 1e-3 <= H/Rs <= 100 and across the transition, and time a 1000-point sweep "
        "against a solve_bvp loop. Writes work_precision.png/.svg, stability_map.png/.svg, "
        "runs.csv, stability_map.csv and summary.txt."))
    p.add_argument("--quick", action="store_true", help="fewer settings and points (about a minute)")
    p.add_argument("--out", default="bench-out", metavar="DIR", help="output folder (default bench-out)")
    p.set_defaults(run=run_bench)

    p = sub.add_parser("figures", help="recompute the paper's figures", description=(
        "Recompute the paper's Figs. 2-5 and a figure of the analytic limits, each as PNG and "
        "PDF, with captions in index.md."))
    p.add_argument("--out", default="figures", metavar="DIR", help="output folder (default figures)")
    p.set_defaults(run=run_figures)
    return parser


def run_solve(args):
    if args.plot:
        from .figures import check_figure_path
        check_figure_path(args.plot)
    bands = branches.extremals(args.H, args.Rs, method=args.method, rtol=args.rtol)
    best = bands[0]
    if args.json:
        json.dump({"best": best.summary(), "extremals": [b.summary() for b in bands]},
                  sys.stdout, indent=2)
        print()
    else:
        print(f"H = {best.H:g}, Rs = {best.Rs:g} (H/Rs = {best.ratio:.10g}), method {best.stats.method}")
        print(f"least dissipation: {_line(best)}")
        if len(bands) > 1:
            print(f"all {len(bands)} extremals, by dissipation:")
            for b in bands:
                print(f"  {_line(b)}")
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            out = csv.writer(f)
            out.writerow(["h", "r"])
            out.writerows(zip(best.h.tolist(), best.r.tolist()))
    if args.plot:
        from .figures import plot_bands
        plot_bands(bands, args.plot)
    return 0


def _line(b):
    state = {True: "minimum", False: f"saddle (index {b.morse_index})", None: "unclassified"}[b.stable]
    return (f"{b.kind:6s} R_c = {b.R_c:.12f}  h_top = {b.h_top:.12f}  "
            f"D = {b.dissipation:.12g}  {state}")


def run_derive(args):
    from . import derivation as d
    import sympy as sp
    show = sp.latex if args.latex else sp.sstr
    r_ser, d_ser = d.open_series(4)
    u_ser, c_ser = d.closed_series(4)
    profile, R_c, _ = d.small_height_limit()
    height, top = d.large_height_limit()
    items = [
        ("Lagrangian L(h, r, r')", d.lagrangian()),
        ("Euler-Lagrange: r'' (p = r', w = H - h)", d.euler_lagrange_rhs()),
        ("momentum dL/dr'", d.momentum()),
        ("transversality dL/dr' at h = H (degenerate)", d.transversality_at_free_end()),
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


def run_phase(args):
    if args.plot:
        from .figures import check_figure_path
        check_figure_path(args.plot)
    tr = branches.transition(args.Rs)
    o, c = tr.bands_H_star
    print(f"Rs = {tr.Rs:g}")
    print(f"H1 = {tr.H1:.12f}  (closed fold: h_top = {tr.band_H1.h_top:.12f}, D = {tr.band_H1.dissipation:.12g})")
    print(f"H* = {tr.H_star:.12f}  (open R_c = {o.R_c:.12f}; closed h_top = {c.h_top:.12f}; "
          f"D = {o.dissipation:.12g})")
    print(f"H2 = {tr.H2:.12f}  (open fold: R_c = {tr.band_H2.R_c:.12f}, D = {tr.band_H2.dissipation:.12g})")
    if args.plot:
        import pathlib
        from .figures import plot_phase, plot_profiles_and_limits
        path = pathlib.Path(args.plot)
        plot_phase(tr, path)
        plot_profiles_and_limits(path.with_name(path.stem + "-profiles" + path.suffix))
    return 0


def run_sweep(args):
    import numpy as np
    if args.num < 1:
        raise ValueError(f"num must be at least 1, not {args.num}")
    for name, value in (("from", args.start), ("to", args.stop)):
        if not (math.isfinite(value) and RATIO_MIN <= value <= RATIO_MAX):
            raise ValueError(f"--{name} must lie in [{RATIO_MIN:g}, {RATIO_MAX:g}], not {value:g}")
    if args.plot:
        from .figures import check_figure_path
        check_figure_path(args.plot)
    space = np.geomspace if args.log else np.linspace
    ratios = space(args.start, args.stop, args.num)
    chunks = np.array_split(ratios, max(1, args.num // 2000))
    result, t0 = [], time.perf_counter()
    for i, chunk in enumerate(chunks):
        result += branches.sweep(chunk)
        if time.perf_counter() - t0 > 2 and i + 1 < len(chunks):
            print(f"eulag sweep: {len(result)}/{len(ratios)} values", file=sys.stderr)
    header = ["H_over_Rs", "kind", "R_c", "h_top", "dissipation", "stable", "morse_index"]
    rows = [[k, b.kind, b.R_c, b.h_top, b.dissipation, b.stable, b.morse_index]
            for k, bands in zip(ratios, result) for b in bands]
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            out = csv.writer(f)
            out.writerow(header)
            out.writerows(rows)
    else:
        print("{:>14s} {:>7s} {:>16s} {:>16s} {:>16s} {:>7s}".format(*header[:6]))
        for k, kind, R_c, h_top, D, stable, _ in rows:
            print(f"{k:14.10g} {kind:>7s} {R_c:16.12f} {h_top:16.12f} {D:16.12g} {str(stable):>7s}")
    if args.plot:
        from .figures import plot_sweep
        plot_sweep(ratios, result, args.plot)
    return 0


def run_bench(args):
    from . import bench
    bench.run(args.out, quick=args.quick)
    return 0


def run_figures(args):
    from .figures import write_all
    for path in write_all(args.out):
        print(path)
    return 0


def main(argv=None):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except UsageError as exc:
        print(f"eulag: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"eulag: error: {exc}", file=sys.stderr)
        return 2
    except SolveError as exc:
        print(f"eulag: solve failed: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
