"""The ``eulag`` command line: solve, derive, phase, phase-diagram, sweep, torque, compare, fit, bench,
figures, warm.

Each command imports only what it uses (no matplotlib without a plot, no
sympy outside ``derive``), checks every output path before it computes, and
reports bad input as one line on stderr with exit status 2.
"""
from __future__ import annotations

import sys
import warnings

from eulag import __version__
from eulag.model import RATIO_MAX, RATIO_MIN, SolveError
from eulag.tools.cli import common
from eulag.tools.cli.common import (
    METHOD_NAMES,
    UsageError,
    _add_layered_scan_flags,
    _add_wall_flags,
    add_janssen_flag,
    _add_workers_flag,
    _join_negative_numbers,
    _layer,
    _number,
    _Parser,
    _reject_repeated,
)
from eulag.tools.cli.many_cells import run_bench, run_figures, run_layer_map, run_phase_diagram, run_sweep, run_warm
from eulag.tools.cli.measured import run_compare, run_fit
from eulag.tools.cli.one_cell import run_derive, run_phase, run_solve
from eulag.tools.cli.torque import add_material_flags, run_torque


def build_parser():
    parser = _Parser(prog="eulag", description=(
        "Shear bands in a split-bottom cell from least dissipation "
        "(Unger, Torok, Kertesz & Wolf). Lengths are in any unit, that of --Rs (the plain cell's band "
        "depends on H/Rs alone; a load, layers and a cylinder add lengths of their own)."))
    parser.add_argument("--version", action="version", version=f"eulag {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("solve", help="the band (and every extremal) of one cell", description=(
        "Find every extremal band of the cell (H, Rs, surcharge) and report the one of least "
        f"dissipation first. Supported: {RATIO_MIN:g} <= H/Rs <= {RATIO_MAX:g}. Angles (at an "
        "interface, at the cylinder) are from the vertical, negative where the band leans inward as "
        "it rises, as in the API and the figures."))
    p.add_argument("--H", type=_number, required=True, help="filling height H")
    p.add_argument("--Rs", type=_number, default=1.0, help="radius of the resting disk (default 1)")
    p.add_argument("--surcharge", type=_number, default=0.0,
                   help="surcharge head h0 = P0/(rho g) on the surface (default 0)")
    p.add_argument("--layer", type=_layer, action="append", default=[], metavar="HEIGHT:MU",
                   help="from HEIGHT upward the friction is MU times the bottom layer's (repeatable; "
                        "heights increasing)")
    _add_wall_flags(p)
    add_janssen_flag(p)
    p.add_argument("--method", default=None, choices=METHOD_NAMES, metavar="M",
                   help=f"solver: {', '.join(METHOD_NAMES)} (default: family for the plain cell, "
                        "reverse under a load or with layers)")
    p.add_argument("--rtol", type=_number, default=None, help="integrator tolerance, in [1e-13, 1e-2] (default: the method's)")
    p.add_argument("--json", action="store_true", help="print JSON on stdout instead of a summary")
    p.add_argument("--csv", metavar="FILE", help="write the least-dissipation profile (h, r; the unit of --Rs) as "
                   "CSV, with its torque_Nm with the material flags")
    add_material_flags(p, required=False)
    p.add_argument("--plot", metavar="FILE", help="draw the bands in the cell (.png, .pdf or .svg)")
    p.set_defaults(run=run_solve)

    p = sub.add_parser("derive", help="print the derived equations", description=(
        "Print the Euler-Lagrange equation, the transversality condition, the regularity "
        "condition that replaces it at the free ends, the arc-length form and the series, "
        "all derived by SymPy from the Lagrangian."))
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")
    p.set_defaults(run=run_derive)

    p = sub.add_parser("phase", help="the open-closed transition: H1, H2, H*", description=(
        "Locate H1 < H2 that bound the coexistence of open and closed minima and "
        "the Maxwell point H* of equal dissipation, with R_c and h_top there."))
    p.add_argument("--Rs", type=_number, default=1.0, help="radius of the resting disk (default 1)")
    p.add_argument("--surcharge", type=_number, default=0.0, help="surcharge head h0 (default 0)")
    p.add_argument("--layer", type=_layer, action="append", default=[], metavar="HEIGHT:MU",
                   help="from HEIGHT upward the friction is MU (repeatable): the transition as the layered "
                        "cell is filled, the interfaces at their heights, H rising from just above the top "
                        "one to max(1.5 Rs, 2 x its height); every change of the least-dissipation band")
    _add_layered_scan_flags(p)
    _add_wall_flags(p)
    add_janssen_flag(p)
    p.add_argument("--json", action="store_true", help="print JSON on stdout instead of the summary")
    p.add_argument("--csv", metavar="FILE", help="write the special points as a one-row CSV table "
                                                 "(with --layer: one row per change of the band)")
    p.add_argument("--plot", metavar="FILE", help=(
        "draw the paper's Fig. 5 (every branch near the transition, H1, H*, H2) to FILE and, "
        "without a load, Fig. 4 (profiles, upper radius, h_top with Rs^2/(6H)) to FILE with "
        "'-profiles' added to its name; under a load FILE shows that load's branches"))
    p.set_defaults(run=run_phase)

    p = sub.add_parser("phase-diagram", help="H1, H*, H2 against the surcharge (or a Couette cell's wall)",
                       description=(
        "The open-closed transition in the plane (H/Rs, h0/Rs): H1, H* and H2 at NUM loads "
        "0 <= h0/Rs <= MAX (Rs = 1). With --vary wall-friction (and --inner-radius) or "
        "--vary inner-radius (and --wall-friction): the open-to-wall transition of a Couette "
        "cell, H_fold, H*, H_open and H_touch, each root-found at NUM values."))
    p.add_argument("--num", type=int, default=21, help="number of loads or values, 1 to 400 (default 21)")
    p.add_argument("--max-load", dest="max_load", type=_number, default=None,
                   help="with --vary load: the largest h0/Rs, 0 to 10 (default 2)")
    p.add_argument("--vary", choices=("load", "wall-friction", "inner-radius"), default="load",
                   help="what the diagram varies (default load): the load h0/Rs from 0 to --max-load, the wall "
                        "friction mu_w from 0.05 to 1 (clustered towards 1), or R_i/Rs from 0.05 to 0.95")
    p.add_argument("--layer", type=_layer, action="append", default=[], metavar="HEIGHT:MU",
                   help="from HEIGHT upward the friction is MU (repeatable): at each load, every change of the "
                        "least-dissipation band as the layered cell is filled (phase --layer), one row each")
    _add_layered_scan_flags(p)
    _add_wall_flags(p, unit="in units of Rs")
    _add_workers_flag(p)
    p.add_argument("--csv", metavar="FILE", help="write the table as CSV")
    p.add_argument("--json", action="store_true", help="print JSON on stdout instead of the table")
    p.add_argument("--plot", metavar="FILE", help="draw the phase diagram (.png, .pdf, .svg)")
    p.set_defaults(run=run_phase_diagram)

    p = sub.add_parser("sweep", help="every extremal over a range of H/Rs", description=(
        "Kind, R_c, h_top, dissipation and stability of every extremal at NUM values of H/Rs "
        "(Rs = 1), read off the traced family (plain cell) or solved cell by cell (under a load)."))
    p.add_argument("--surcharge", type=_number, default=0.0, help="surcharge head h0 (Rs = 1 here; default 0)")
    p.add_argument("--layer", type=_layer, action="append", default=[], metavar="HEIGHT:MU",
                   help="from HEIGHT upward the friction is MU (repeatable); the heights are absolute, so "
                        "every H must lie above the top interface")
    _add_wall_flags(p, unit="in units of Rs")
    p.add_argument("--from", dest="start", type=_number, required=True, help="first H/Rs, in [1e-3, 100]")
    p.add_argument("--to", dest="stop", type=_number, required=True, help="last H/Rs, in [1e-3, 100]")
    p.add_argument("--num", type=int, default=50, help="number of values, 1 to 100000 (default 50)")
    p.add_argument("--log", action="store_true", help="space the values logarithmically")
    _add_workers_flag(p)
    p.add_argument("--csv", metavar="FILE", help="write the table as CSV")
    p.add_argument("--json", action="store_true", help="print JSON on stdout instead of the table")
    p.add_argument("--plot", metavar="FILE", help="draw R_c and h_top of every extremal (.png, .pdf, .svg)")
    p.set_defaults(run=run_sweep)

    p = sub.add_parser("layer-map", help="what the band of a two-layer cell does, over contrast and height",
                       description=(
        "The least-dissipation band of the cell (H, Rs, surcharge) with a top layer of friction "
        "mu2 (relative to the bottom layer's 1) from h1 = f H up, for NUM-MU contrasts mu2 from 1/4 "
        "to 4 (log-spaced) and NUM-HEIGHT fractions f from 0.1 to 0.9: refracted, deflected, or "
        "closed in the bottom or the top layer. Writes the table (CSV) and the map (plot)."))
    p.add_argument("--H", type=_number, required=True, help="filling height H")
    p.add_argument("--Rs", type=_number, default=1.0, help="radius of the resting disk (default 1)")
    p.add_argument("--surcharge", type=_number, default=0.0, help="surcharge head h0 (default 0)")
    p.add_argument("--num-mu", dest="num_mu", type=int, default=13, help="number of contrasts mu2/mu1 from 0.25 to 4, 1 to 200 (default 13)")
    p.add_argument("--num-height", dest="num_height", type=int, default=9,
                   help="number of interface heights h1/H from 0.1 to 0.9, 1 to 200 (default 9)")
    _add_workers_flag(p)
    p.add_argument("--boundaries", action="store_true", help=(
        "root-find the boundaries between behaviours on every grid line between two of them (equal "
        "dissipation, or where one ceases to exist): printed, in the CSV/JSON (a 'row' column: cell or "
        "boundary) and drawn on the plot; seconds each"))
    p.add_argument("--csv", metavar="FILE", help="write the table as CSV")
    p.add_argument("--json", action="store_true", help="print JSON on stdout instead of the table")
    p.add_argument("--plot", metavar="FILE", help="draw the map (.png, .pdf, .svg)")
    p.set_defaults(run=run_layer_map)

    p = sub.add_parser("bench", help="work-precision chart, stability map and sweep timing", description=(
        "Time every method against the mpmath reference on the same problems (plain, loaded and "
        "two-layer cells), map where each fails over 1e-3 <= H/Rs <= 100 and across the transition, "
        "under a load and in two-layer cells, time warm eulag.solve against a tuned solve_bvp, "
        "time a 1000-point sweep against a solve_bvp loop, time each scene (two-layer, three-layer "
        "and loaded cells) against a careful solve_bvp user of its least band's kind and a 100 x 100 "
        "layer map on 2 workers, and judge the speed targets (each named by what it measures). Writes work_precision.png/.svg, "
        "stability_map.png/.svg, stability_map_loaded.png/.svg, stability_map_layered.png/.svg, "
        "runs.csv, stability_map.csv, stability_map_loaded.csv, stability_map_layered.csv and "
        "summary.txt."))
    p.add_argument("--quick", action="store_true", help="fewer settings and points")
    p.add_argument("--only", metavar="SECTIONS", default=None,
                   help="comma-separated sections to run, of work-precision, maps, sweep, scenes (each scene "
                        "against its careful solve_bvp baseline), reading (a band read at 100 heights, a compare "
                        "of 100,000 rows, the example fits) and cold (single calls in fresh processes "
                        "against a bare numpy + scipy.integrate import); default all")
    p.add_argument("--out", default="bench-out", metavar="DIR", help="output folder (default bench-out)")
    p.set_defaults(run=run_bench)

    cell_help = "the cell's split radius Rs, the unit of every length in the table (default 1)"
    for name, helptext, description in (
            ("compare", "measured band positions and torques against the model's bands",
             "Compare a table of measured band positions (CSV with a header: H, h, r and optionally sigma; "
             "h empty or equal to H for a surface point; lengths in the unit of --Rs) and torques (rows with "
             "H, torque in N m and optionally sigma_torque; they need --density, --friction and "
             "--length-unit) with the model's bands of the cell: each row's model value, residual and "
             "normalised residual, the kind of band, chi2, its degrees of freedom and p-value (without sigma "
             "the residuals are scaled by their rms and no p-value is given)."),
            ("fit", "fit a cell's unknown parameters to measured band positions",
             "Fit the free parameters (--free, repeatable: wall-friction, layer_mu_K, layer_height_K for "
             "interface K = 1, 2, ..., surcharge, split_radius, and friction, the bulk's mu_1, which torque rows "
             "fix) by weighted least squares: a grid over the "
             "bounds, then least squares with Richardson sensitivities; errors from the Jacobian, the "
             "correlation matrix, each parameter's chi2 profile, and the parameters the data cannot fix "
             "(reported, with the reason, and given no value).")):
        p = sub.add_parser(name, help=helptext, description=description)
        p.add_argument("data", metavar="DATA.csv", help="the table of measurements")
        p.add_argument("--Rs", type=_number, default=1.0, help=cell_help)
        p.add_argument("--surcharge", type=_number, default=0.0, help="surcharge head h0, in the unit of --Rs "
                       "(default 0)")
        p.add_argument("--layer", type=_layer, action="append", default=[], metavar="HEIGHT:MU",
                       help="from HEIGHT (unit of --Rs) upward the friction is MU (repeatable); at each measured "
                            "H the layers that start below it")
        _add_wall_flags(p)
        add_janssen_flag(p)
        p.add_argument("--branch", choices=("global", "open", "closed", "wall", "filling", "emptying"),
                       default="global", help="the band each row is matched to: global (least dissipation, the "
                       "default), the stable band of a kind, or the band followed as the cell is filled or "
                       "emptied slowly")
        p.add_argument("--plot", metavar="FILE", help="the data over the model's bands (.png, .pdf or .svg)")
        p.add_argument("--json", action="store_true", help="print JSON on stdout instead of the table")
        add_material_flags(p, required=False, torque_rows=True)
        p.add_argument("--surface-bulk-at", dest="surface_bulk_at", type=_number, default=None, metavar="H",
                       help="the filling height of --plot's surface-bulk panel, in the unit of --Rs (a plain cell "
                            "with 3 or more surface points; default: the bulk rows' filling height, else the "
                            "middle surface height)")
        if name == "compare":
            p.add_argument("--csv", metavar="FILE", help="write the rows (H, h, r, sigma, model_r, residual, "
                           "normalised, kind; lengths in the unit of --Rs) as CSV")
            p.set_defaults(run=run_compare)
        else:
            p.add_argument("--free", action="append", required=True, metavar="NAME",
                           help="a parameter to fit (repeatable)")
            p.add_argument("--bounds", action="append", default=[], metavar="NAME:LO:HI",
                           help="the range searched for a free parameter (repeatable; defaults: wall "
                                "friction 0.05-2, layer friction 0.1-10, a layer height between its "
                                "neighbours, surcharge 0-2 Rs, split radius from the largest r to 1.5 Rs)")
            p.set_defaults(run=run_fit)
        p.add_argument("--quiet", action="store_true", help="no progress bar and no compile notice on stderr")

    p = sub.add_parser("torque", help="the torque T(H) in N m that a rheometer driving the cell measures",
                       description=(
        "The torque in N m that the band transmits, T = 2 pi g rho mu_1 D (D the dissipation in the "
        "units of --Rs to the fourth power, converted by --length-unit), over a range of filling "
        "heights: the least band's and every stable band's (both branches in the hysteresis window), "
        "with the transition's heights and the jump of dT/dH at H* (T is continuous there)."))
    p.add_argument("--H", required=True, metavar="LO:HI:N", help="N filling heights from LO to HI, in the unit of --Rs")
    p.add_argument("--Rs", type=_number, default=1.0, help="radius of the resting disk, the unit of every length "
                   "(default 1)")
    p.add_argument("--surcharge", type=_number, default=0.0, help="surcharge head h0, in the unit of --Rs (default 0)")
    p.add_argument("--layer", type=_layer, action="append", default=[], metavar="HEIGHT:MU",
                   help="from HEIGHT (unit of --Rs) upward the friction is MU times the bottom layer's (repeatable)")
    _add_wall_flags(p)
    add_janssen_flag(p)
    add_material_flags(p, required=True)
    p.add_argument("--csv", metavar="FILE", help="write H (unit of --Rs), the least band's kind, torque_Nm and "
                   "each stable branch's torque (open_Nm, closed_Nm, wall_Nm) as CSV")
    p.add_argument("--json", action="store_true", help="print JSON on stdout instead of the table")
    p.add_argument("--plot", metavar="FILE", help="draw T(H) with its branches and H* (.png, .pdf or .svg)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=run_torque)

    p = sub.add_parser("warm", help="compile numba's kernels now (once per install; about 40 s)", description=(
        "Compile the numba kernels of layered, loaded and Couette cells into numba's on-disk cache, "
        "so that no later call pays the compilation (a first call that needs a kernel would "
        "otherwise compile it, saying so on stderr).  Prints the seconds it took."))
    p.set_defaults(run=run_warm)

    p = sub.add_parser("figures", help="recompute the paper's figures", description=(
        "Recompute the paper's Figs. 2-5 (fig2, fig3, fig4, fig5) and limits (the asymptotic "
        "series), phase_diagram and loaded_heights (a loaded surface), refraction, deflection, "
        "layer_map and layer_phase (two-layer cells, with the root-found boundaries also as CSV), "
        "couette (Fenistein's split-bottom Couette cell, with its diagrams' CSV), measurements (a "
        "table against the model), torque (T(H) in N m, branches and H* marked), janssen (how far Janssen's pressure moves the bands and the transition, with janssen_map.csv): 15 figures, each as PNG "
        "and PDF, with captions in index.md."))
    p.add_argument("--out", default="figures", metavar="DIR", help="output folder (default figures)")
    p.set_defaults(run=run_figures)
    for name in ("phase", "phase-diagram", "sweep", "layer-map", "bench", "figures"):
        sub.choices[name].add_argument("--quiet", action="store_true",
                                       help="no progress bar on stderr (there is none when stderr is not a terminal)")
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    common.write_through(f"eulag: warning: {message}")


def main(argv=None):
    parser = build_parser()
    common.OWN_PROCESS = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        argv = _join_negative_numbers(argv)
        _reject_repeated(argv)
        args = parser.parse_args(argv)
        common.QUIET = getattr(args, "quiet", False)
        from eulag.shots import compiled
        compiled.QUIET, compiled.say = common.QUIET, common.write_through
        with warnings.catch_warnings():            # a warning is one line in the CLI's words, no source line
            warnings.showwarning = _one_line_warning
            return args.run(args)
    except UsageError as exc:
        message = str(exc)
        if message.startswith("argument COMMAND") or message.endswith("required: COMMAND"):
            commands = ", ".join(parser._subparsers._group_actions[0].choices)
            if argv and argv[0].startswith("-"):
                what = f"{argv[0]} comes after a command; "
            else:
                what = f"unknown command {argv[0]!r}; " if argv and "invalid choice" in message else ""
            message = f"{what}give a command first, one of {commands} (e.g. `eulag solve --H 0.3`)"
        print(f"eulag: error: {message}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"eulag: error: {exc}", file=sys.stderr)
        return 2
    except SolveError as exc:
        print(f"eulag: solve failed: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:         # the reader closed the pipe (e.g. `| head`): stop quietly
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:          # e.g. a disk that fills up while writing: a bad output, like the others
        print(f"eulag: error: cannot write {exc.filename or 'output'}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("eulag: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
