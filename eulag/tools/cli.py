"""The ``eulag`` command line: solve, derive, phase, phase-diagram, sweep, bench, figures.

Each command imports only what it uses (no matplotlib without a plot, no
sympy outside ``derive``), checks every output path before it computes, and
reports bad input as one line on stderr with exit status 2.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import json
import math
import pathlib
import sys
import time
import warnings

from eulag import __version__
from eulag.model import RATIO_MAX, RATIO_MIN, Cell, IncompleteSearchWarning, SolveError
from eulag.scenes import parallel

METHOD_NAMES = ("family", "reverse", "forward", "forward-RK45", "forward-LSODA", "forward-Radau", "bvp",
                "direct-gradient", "direct-random")
#: Options that take a number, which may be negative (argparse would read "-1e-8" as an option).
NUMERIC_OPTIONS = ("--H", "--Rs", "--rtol", "--surcharge", "--from", "--to", "--num", "--max-load", "--layer",
                   "--inner-radius", "--wall-friction", "--workers", "--num-mu", "--num-height", "--scan")
SWEEP_MAX = 100000


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)        # `--h` is not `--H`
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(message)


#: Options that may be given more than once.
REPEATABLE = ("--layer",)


def _reject_repeated(argv):
    """A flag given twice is an error (argparse would keep the last one silently)."""
    seen = set()
    for token in argv:
        if not token.startswith("--"):
            continue
        flag = token.split("=", 1)[0]
        if flag in seen and flag not in REPEATABLE:
            raise UsageError(f"{flag} given more than once")
        seen.add(flag)


def _distinct_outputs(derived=(), **paths):
    """No two outputs may go to the same file (the second would overwrite the first), counting the
    files a command derives from a flag's: ``derived`` holds (what, path) pairs, e.g.
    ("--plot's -profiles figure", path)."""
    seen = {}
    named = [(f"--{name}", path) for name, path in paths.items()] + list(derived)
    for what, path in named:
        if path is None:
            continue
        key = pathlib.Path(path).resolve()
        if key in seen:
            raise ValueError(f"{seen[key]} and {what} name the same file {path}")
        seen[key] = what


def _profiles_path(plot):
    """The second figure `phase --plot FILE` writes (Fig. 4): FILE with '-profiles' added to its stem."""
    p = pathlib.Path(plot)
    return p.with_name(p.stem + "-profiles" + p.suffix)


def _number(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")


def _layer(text):
    """'height:mu' -> (height, mu); the Cell checks the values."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"layers: malformed layer {text!r}, expected height:mu "
                                         "(e.g. 0.3:0.5)") from None


def _progress(message):
    print(f"eulag: {message}", file=sys.stderr, flush=True)


#: Set by --quiet: no progress bars.
QUIET = False


@contextlib.contextmanager
def progress_bar(what, total, unit):
    """A tqdm bar on stderr (rate and time left), updated by the callback ``progress(i, n)`` it
    yields; silent when stderr is not a terminal or with --quiet."""
    from tqdm import tqdm
    bar = tqdm(total=total, desc=f"eulag: {what}", unit=unit, file=sys.stderr, leave=False,
               disable=True if QUIET else None, dynamic_ncols=True)

    def progress(i, n):
        bar.total = n
        bar.update(i - bar.n)
    try:
        yield progress
    finally:
        bar.close()


def output_file(path, name):
    """Check before computing that ``path`` can be written as a file; ValueError naming ``name``."""
    if path is None:
        return None
    if not str(path).strip():
        raise ValueError(f"--{name} needs a file name, not an empty string")
    p = pathlib.Path(path)
    if p.is_dir():
        raise ValueError(f"--{name} {path}: is a directory, not a file")
    parent = p.parent if str(p.parent) else pathlib.Path(".")
    if not parent.exists():
        raise ValueError(f"--{name} {path}: the directory {parent} does not exist")
    if not parent.is_dir():
        raise ValueError(f"--{name} {path}: {parent} is not a directory")
    existed = p.exists()
    try:
        with open(p, "a"):
            pass
    except OSError as exc:
        raise ValueError(f"--{name} {path}: cannot be written ({exc.strerror or exc})") from None
    if not existed:
        try:
            p.unlink()
        except OSError:
            pass
    return p


def output_dir(path, name):
    """Check (and create) an output folder before computing; ValueError naming ``name``."""
    if not str(path).strip():
        raise ValueError(f"--{name} needs a folder name, not an empty string")
    p = pathlib.Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"--{name} {path}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / ".eulag-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--{name} {path}: cannot write there ({exc.strerror or exc})") from None
    return p


def _plot_path(path):
    if path is None:
        return None
    if not str(path).strip():
        raise ValueError("--plot needs a file name, not an empty string")
    from eulag.tools.figures import check_figure_path
    check_figure_path(path)
    return output_file(path, "plot")


def _add_wall_flags(p, unit="in the units of --Rs"):
    p.add_argument("--inner-radius", dest="inner_radius", type=_number, default=0.0, metavar="R",
                   help=f"radius R_i < Rs of a still inner cylinder, {unit} (a split-bottom Couette "
                        "cell; default 0: none)")
    p.add_argument("--wall-friction", dest="wall_friction", type=_number, default=None, metavar="MU",
                   help="friction mu_w of the grains on the cylinder, relative to the bottom layer's 1 "
                        "(required with --inner-radius)")


def _workers(text):
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= 256:
        raise argparse.ArgumentTypeError(f"must be a whole number in [1, 256], not {text!r}")
    return n


def _add_workers_flag(p):
    p.add_argument("--workers", type=_workers, default=1, metavar="N",
                   help="solve the cells in N processes (default 1: serial); the results are the same, in "
                        "the same order")


@contextlib.contextmanager
def _pool(args):
    """A process pool for --workers N > 1, shut down on leaving; None for a serial run."""
    from eulag.scenes.parallel import workers_executor
    executor = workers_executor(args.workers)
    try:
        yield executor
    finally:
        if executor is not None:
            executor.shutdown()


def _write_csv(path, header, rows):
    """A table as CSV (None is written as an empty field)."""
    if path:
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)


def _print_json(header, rows):
    json.dump([dict(zip(header, row)) for row in rows], sys.stdout, indent=2)
    print()


def _wall(args, Rs=1.0):
    """(R_i, mu_w) from the wall flags, checked (ValueError naming the flag)."""
    from eulag.model import check_wall
    try:
        return check_wall(args.inner_radius, args.wall_friction, Rs)
    except ValueError as exc:
        raise ValueError(str(exc).replace("inner_radius", "--inner-radius")
                         .replace("wall_friction", "--wall-friction")) from None


def build_parser():
    parser = _Parser(prog="eulag", description=(
        "Shear bands in a split-bottom cell from least dissipation "
        "(Unger, Torok, Kertesz & Wolf). Lengths are in any unit; only H/Rs matters."))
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
    p.add_argument("--method", default=None, choices=METHOD_NAMES, metavar="M",
                   help=f"solver: {', '.join(METHOD_NAMES)} (default: family for the plain cell, "
                        "reverse under a load or with layers)")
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
    p.add_argument("--num", type=int, default=21, help="number of loads or values (default 21)")
    p.add_argument("--max-load", dest="max_load", type=_number, default=2.0, help="largest h0/Rs (default 2)")
    p.add_argument("--vary", choices=("load", "wall-friction", "inner-radius"), default="load",
                   help="what the diagram varies (default load)")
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
    p.add_argument("--from", dest="start", type=_number, required=True, help="first H/Rs")
    p.add_argument("--to", dest="stop", type=_number, required=True, help="last H/Rs")
    p.add_argument("--num", type=int, default=50, help="number of values (default 50)")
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
    p.add_argument("--num-mu", dest="num_mu", type=int, default=13, help="number of contrasts (default 13)")
    p.add_argument("--num-height", dest="num_height", type=int, default=9,
                   help="number of interface heights (default 9)")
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
        "layer map on 2 workers, and judge issue 16's targets. Writes work_precision.png/.svg, "
        "stability_map.png/.svg, stability_map_loaded.png/.svg, stability_map_layered.png/.svg, "
        "runs.csv, stability_map.csv, stability_map_loaded.csv, stability_map_layered.csv and "
        "summary.txt."))
    p.add_argument("--quick", action="store_true", help="fewer settings and points")
    p.add_argument("--only", metavar="SECTIONS", default=None,
                   help="comma-separated sections to run, of work-precision, maps, sweep, scenes (each scene "
                        "against its careful solve_bvp baseline) and cold (single calls in fresh processes "
                        "against a bare numpy + scipy.integrate import); default all")
    p.add_argument("--out", default="bench-out", metavar="DIR", help="output folder (default bench-out)")
    p.set_defaults(run=run_bench)

    p = sub.add_parser("warm", help="compile numba's kernels now (once per install; about 8 s)", description=(
        "Compile the numba kernels of layered, loaded and Couette cells into numba's on-disk cache, "
        "so that no later call pays the compilation (a first call that needs a kernel would "
        "otherwise compile it, saying so on stderr).  Prints the seconds it took."))
    p.set_defaults(run=run_warm)

    p = sub.add_parser("figures", help="recompute the paper's figures", description=(
        "Recompute the paper's Figs. 2-5 (fig2, fig3, fig4, fig5) and limits (the asymptotic "
        "series), phase_diagram and loaded_heights (a loaded surface), refraction, deflection, "
        "layer_map and layer_phase (two-layer cells, with the root-found boundaries also as CSV), "
        "couette (Fenistein's split-bottom Couette cell, with its diagrams' CSV): 12 figures, each as "
        "PNG and PDF, with captions in index.md."))
    p.add_argument("--out", default="figures", metavar="DIR", help="output folder (default figures)")
    p.set_defaults(run=run_figures)
    for name in ("phase", "phase-diagram", "sweep", "layer-map", "bench", "figures"):
        sub.choices[name].add_argument("--quiet", action="store_true",
                                       help="no progress bar on stderr (there is none when stderr is not a terminal)")
    return parser


def run_solve(args):
    _distinct_outputs(csv=args.csv, plot=args.plot)
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    # the cell checks its input before the solvers (and scipy) are imported
    cell = Cell(args.H, args.Rs, args.surcharge, tuple(args.layer), *_wall(args, _positive_Rs(args.Rs)))
    _single_call_path(cell)
    from eulag.methods import solvers
    if args.method and args.method.startswith(("forward", "direct")):
        _progress(f"{args.method} " + ("integrates implicitly, step by step in Python: a minute or more"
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
        json.dump({"best": _details(best), "extremals": [_details(b) for b in bands]},
                  sys.stdout, indent=2)
        print()
    else:
        load = f", surcharge h0 = {best.surcharge:.12g}" if best.surcharge else ""
        layers = "".join(f", mu = {_exact(m)} from h = {_exact(h)}" for h, m in best.cell.layers) if best.cell else ""
        if best.cell is not None and best.cell.has_wall:
            layers += f", inner cylinder R_i = {best.cell.inner_radius:.12g} with mu_w = {best.cell.wall_friction:.12g}"
        print(f"H = {best.H:.12g}, Rs = {best.Rs:.12g}{load}{layers} (H/Rs = {best.ratio:.12g}), "
              f"method {best.stats.method}")
        print(f"{'least of the bands found' if missed else 'least dissipation'}: {_line(best)}")
        for line in _interface_lines(best):
            print(f"    {line}")
        if len(bands) > 1:
            what = "bands (extremals and deflected)" if any(b.deflected for b in bands) else "extremals"
            print(f"all {len(bands)} {what}, by dissipation:")
            for b in bands:
                print(f"  {_line(b)}")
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
    if OWN_PROCESS and "EULAG_COMPILED" not in os.environ:
        compiled.ENABLED = False


def _details(b):
    out = b.summary()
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


def _positive_Rs(Rs):
    from eulag.model import check_Rs
    return check_Rs(Rs)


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
        keys = ("Rs", "surcharge", "H1", "H1_kind", "H_star", "H2")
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
    if args.surcharge:
        _progress("tracing the branches under the load")
    elif plot_path:
        _progress("drawing Figs. 4 and 5")
    tr = branches.transition(args.Rs, surcharge=args.surcharge)
    if _write_record(args, tr):
        return _phase_plots(tr, plot_path)
    print(f"Rs = {tr.Rs:.12g}, surcharge h0 = {tr.surcharge:.12g}")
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


def _add_layered_scan_flags(p):
    p.add_argument("--scan", type=int, default=None, metavar="N",
                   help="with --layer: the number of cells scanned before the changes are located (default 40)")
    p.add_argument("--from", dest="start", type=_number, default=None, help="with --layer: the lowest H scanned")
    p.add_argument("--to", dest="stop", type=_number, default=None, help="with --layer: the highest H scanned")


def _layered_scan(args):
    """(num, H_range) of a layered transition from --scan, --from and --to (checked)."""
    num = 40 if args.scan is None else args.scan
    if not 3 <= num <= 2000:
        raise ValueError(f"--scan must lie in [3, 2000], not {num}")
    H_range = None
    if args.start is not None or args.stop is not None:
        top = max(h for h, _ in args.layer)
        H_range = (top * (1 + 1e-3) if args.start is None else args.start,
                   max(1.5 * args.Rs, 2 * top) if args.stop is None else args.stop)
        if not top < H_range[0] < H_range[1]:
            raise ValueError(f"--from and --to must satisfy top interface {top:.12g} < from < to, "
                             f"not {H_range[0]:.12g}, {H_range[1]:.12g}")
    return num, H_range


def _reject_layered_scan_flags(args):
    for flag, value in (("--scan", args.scan), ("--from", args.start), ("--to", args.stop)):
        if value is not None:
            raise ValueError(f"{flag} is the scan of a layered cell: give --layer too")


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


def _exact(x):
    """x with 12 significant digits, or all of them where 12 would print another number."""
    text = f"{x:.12g}"
    return text if float(text) == x else repr(float(x))


def _dissipation(band):
    return "" if band is None else band.dissipation


def _phase_plots(tr, plot_path):
    if plot_path:
        from eulag.tools.figures import plot_phase, plot_profiles_and_limits
        plot_phase(tr, plot_path)
        if not tr.surcharge:        # Fig. 4 is the plain cell's; under a load FILE alone shows its branches
            plot_profiles_and_limits(_profiles_path(plot_path))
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


def run_phase_diagram(args):
    import numpy as np

    from eulag.model import SURCHARGE_MAX
    from eulag.scenes import branches
    if not 1 <= args.num <= 400:
        raise ValueError(f"--num must lie in [1, 400], not {args.num}")
    if not (math.isfinite(args.max_load) and 0 <= args.max_load <= SURCHARGE_MAX):
        raise ValueError(f"--max-load must lie in [0, {SURCHARGE_MAX:.12g}], not {args.max_load:.12g}")
    if args.layer:
        if args.vary != "load" or args.inner_radius or args.wall_friction is not None:
            raise ValueError("--layer: the layered phase diagram varies the load, without an inner cylinder")
        return _layered_diagram(args)
    _reject_layered_scan_flags(args)
    if args.vary != "load" or args.inner_radius or args.wall_friction is not None:
        return _wall_diagram(args)
    _distinct_outputs(csv=args.csv, plot=args.plot)
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    loads = np.linspace(0.0, args.max_load, args.num)
    with _pool(args) as executor, progress_bar("phase diagram", args.num, "load") as progress:
        rows = [(t.surcharge, t.H1, t.H1_kind, t.H_star, t.H2)
                for t in branches.phase_diagram(loads, progress=progress, executor=executor)]
    header = ["h0_over_Rs", "H1", "H1_kind", "H_star", "H2"]
    _write_csv(csv_path, header, rows)
    if args.json:
        _print_json(header, rows)
    else:
        print("{:>10s} {:>16s} {:>9s} {:>16s} {:>16s}".format(*header))
        for p, H1, kind, Hs, H2 in rows:
            print(f"{p:10.6g} {H1:16.12g} {kind:>9s} {Hs:16.12g} {H2:16.12g}")
    if plot_path:
        from eulag.tools.figures import plot_phase_diagram
        junction = branches.junction_load()
        plot_phase_diagram(rows, plot_path, junction if junction[0] <= args.max_load else None)
    return 0


def _layered_diagram(args):
    import numpy as np

    from eulag.scenes import branches
    if args.plot is not None:
        raise ValueError("--plot draws the plain cell's phase diagram; with --layer use --csv or --json")
    top = max(h for h, _ in args.layer)
    for p in np.linspace(0.0, args.max_load, args.num):
        Cell(top * 1.001, 1.0, float(p), tuple(args.layer))       # bad layers fail here, before any work
    csv_path = output_file(args.csv, "csv")
    args.Rs = 1.0
    num, H_range = _layered_scan(args)
    loads = np.linspace(0.0, args.max_load, args.num)
    with _pool(args) as executor, progress_bar("layered transitions", args.num, "load") as progress:
        per_load = branches.layered_phase_diagram(loads, tuple(args.layer), H_range=H_range, num=num,
                                                  executor=executor, progress=progress)
    rows = [list(r) for changes in per_load for r in changes]
    header = ["h0_over_Rs", "H", "what", "band_before", "band_after", "D_before", "D_after"]
    _write_csv(csv_path, header, rows)
    if args.json:
        _print_json(header, rows)
    else:
        print("{:>10s} {:>16s}  {:18s} {}".format("h0_over_Rs", "H", "what", "band before -> after"))
        for p, H, what, before, after, _, _ in rows:
            print(f"{p:10.6g} {H:16.12g}  {what:18s} {before} -> {after}")
    return 0


def _wall_diagram(args):
    import numpy as np

    from eulag.scenes import couette
    needs = {"wall-friction": ("inner_radius",), "inner-radius": ("wall_friction",),
             "load": ("inner_radius", "wall_friction")}[args.vary]
    for need in needs:
        if getattr(args, need) in (None, 0.0):
            raise ValueError(f"--vary {args.vary} with a cylinder needs --{need.replace('_', '-')}")
    if args.vary == "load":
        _wall(args)
    elif args.vary == "wall-friction":
        if args.wall_friction is not None:
            raise ValueError("--vary wall-friction sweeps mu_w: do not give --wall-friction")
        _wall(argparse.Namespace(inner_radius=args.inner_radius, wall_friction=1.0))
    else:
        if args.inner_radius:
            raise ValueError("--vary inner-radius sweeps R_i/Rs: do not give --inner-radius")
        _wall(argparse.Namespace(inner_radius=0.5, wall_friction=args.wall_friction))
    _distinct_outputs(csv=args.csv, plot=args.plot)
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    values = (np.linspace(0.0, args.max_load, args.num) if args.vary == "load"
              else couette.diagram_values(args.vary, args.num))
    with _pool(args) as executor, progress_bar("Couette diagram", args.num, "cell") as progress:
        diagram = couette.wall_diagram(args.vary, values, inner_radius=args.inner_radius,
                                       wall_friction=args.wall_friction, executor=executor, progress=progress)
    name = {"load": "h0_over_Rs"}.get(args.vary, args.vary.replace("-", "_"))
    header = [name] + list(couette.DIAGRAM_COLUMNS)
    rows = [(float(v),) + couette.diagram_row(t) for v, t in zip(values, diagram)]
    _write_csv(csv_path, header, rows)
    if args.json:
        _print_json(header, rows)
    else:
        print("{:>14s} {:>16s} {:>16s} {:>16s} {:>16s} {:>9s} {:>11s} {:>9s}".format(*header))
        for v, fold, star, H_open, touch, ends, order, fold_kind in rows:
            print(f"{v:14.6g} {'-' if fold is None else format(fold, '.12g'):>16s} {star:16.12g} {H_open:16.12g} "
                  f"{touch:16.12g} {ends:>9s} {order:>11s} {fold_kind or '-':>9s}")
    if plot_path:
        from eulag.tools.figures import plot_wall_diagram
        plot_wall_diagram(args.vary, rows, plot_path)
    return 0


def run_sweep(args):
    import numpy as np

    from eulag.model import check_surcharge
    from eulag.scenes import branches
    if not 1 <= args.num <= SWEEP_MAX:
        raise ValueError(f"--num must lie in [1, {SWEEP_MAX}], not {args.num}")
    for name, value in (("from", args.start), ("to", args.stop)):
        if not (math.isfinite(value) and RATIO_MIN <= value <= RATIO_MAX):
            raise ValueError(f"--{name} must lie in [{RATIO_MIN:.12g}, {RATIO_MAX:.12g}], not {value:.12g}")
    load = check_surcharge(args.surcharge)
    inner, mu_w = _wall(args)
    layers = tuple(args.layer)
    if layers:                     # every cell of the sweep must hold the layers (checked before any work)
        for k in (args.start, args.stop):
            Cell(k, 1.0, load, layers)
    _distinct_outputs(csv=args.csv, plot=args.plot)
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    space = np.geomspace if args.log else np.linspace
    ratios = space(args.start, args.stop, args.num)
    result = []
    if load or inner or layers:
        import functools
        what = "Couette" if inner else "layered" if layers else "loaded"
        with _pool(args) as executor, progress_bar(f"sweep of {what} cells", args.num, "cell") as progress:
            work = functools.partial(branches.extremals_at, surcharge=load, inner_radius=inner, wall_friction=mu_w,
                                     layers=layers, portable=executor is not None)
            result = parallel.map_in_order(work, [float(k) for k in ratios], executor, progress)
    else:
        chunks = np.array_split(ratios, max(1, args.num // 2000))
        with _pool(args) as executor, progress_bar("sweep", len(ratios), "cell") as progress:
            for chunk in chunks:
                result += branches.sweep(chunk, executor=executor)
                progress(len(result), len(ratios))
    header = ["H_over_Rs", "kind", "R_c", "h_top", "dissipation", "stable", "morse_index"]
    rows = [[k, b.kind, b.R_c, b.h_top, b.dissipation, b.stable, b.morse_index]
            for k, bands in zip(ratios, result) for b in bands]
    _write_csv(csv_path, header, rows)
    if args.json:
        _print_json(header, rows)
    else:                          # the screen table is printed with --csv too, as by every command
        print("{:>14s} {:>7s} {:>16s} {:>16s} {:>16s} {:>7s} {:>11s}".format(*header))
        for k, kind, R_c, h_top, D, stable, index in rows:
            index = "-" if index is None else index
            print(f"{k:14.10g} {kind:>7s} {R_c:16.12g} {h_top:16.12g} {D:16.12g} {str(stable):>7s} {index:>11}")
    if plot_path:
        from eulag.tools.figures import plot_sweep
        plot_sweep(ratios, result, plot_path)
    return 0


def run_layer_map(args):
    import numpy as np

    from eulag.scenes import branches
    for name, n in (("num-mu", args.num_mu), ("num-height", args.num_height)):
        if not 1 <= n <= 200:
            raise ValueError(f"--{name} must lie in [1, 200], not {n}")
    Cell(args.H, args.Rs, args.surcharge)          # the cell's own checks, before any work
    _distinct_outputs(csv=args.csv, plot=args.plot)
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    contrasts = np.geomspace(0.25, 4.0, args.num_mu)
    fractions = np.linspace(0.1, 0.9, args.num_height)
    n = contrasts.size * fractions.size
    with _pool(args) as executor, progress_bar("layer map", n, "cell") as progress:
        rows = branches.layer_map(args.H, contrasts, fractions, args.Rs, progress=progress, executor=executor,
                                  surcharge=args.surcharge)
    header = ["mu_ratio", "height_fraction", "behaviour", "kind", "R_c", "h_top", "dissipation"]
    table = [[m, f, what, b.kind, b.R_c, b.h_top, b.dissipation] for m, f, what, b in rows]
    points = None
    if args.boundaries:
        _progress("root-finding the boundaries on every grid line between two behaviours (seconds each)")
        points = branches.layer_map_boundaries(args.H, rows, args.Rs, args.surcharge)
        header = ["row"] + header + ["boundary_is", "D_gap"]
        table = ([["cell"] + r + ["", ""] for r in table] +
                 [["boundary", q.x, q.y, f"{q.between[0]} | {q.between[1]}", "", "", "", "", q.what, q.D_gap]
                  for q in points])
    _write_csv(csv_path, header, table)
    if args.json:
        _print_json(header, table)
    else:
        cells = [r[1:8] for r in table if r[0] == "cell"] if points is not None else table
        print("{:>10s} {:>15s} {:>27s} {:>6s} {:>16s} {:>16s} {:>16s}".format(
            *header[1:8] if points is not None else header))
        for m, f, what, kind, R_c, h_top, D in cells:
            print(f"{m:10.6g} {f:15.6g} {what:>27s} {kind:>6s} {R_c:16.12g} {h_top:16.12g} {D:16.12g}")
        for q in points or ():
            print(f"boundary at mu_ratio = {q.x:.12g}, height_fraction = {q.y:.12g}: {q.between[0]} | "
                  f"{q.between[1]} ({q.what}; the two bands differ in D by {q.D_gap:.2g})")
    if plot_path:
        from eulag.tools.figures import plot_layer_map
        plot_layer_map(rows, plot_path, args.H / args.Rs, points)
    return 0


def run_bench(args):
    out = output_dir(args.out, "out")
    from eulag.tools import bench
    only = bench.SECTIONS if args.only is None else tuple(x.strip() for x in args.only.split(",") if x.strip())
    unknown = sorted(set(only) - set(bench.SECTIONS))
    if unknown or not only:
        raise ValueError(f"--only: unknown sections {', '.join(unknown) or '(none given)'} (choose from "
                         f"{', '.join(bench.SECTIONS)})")
    _progress(f"bench{' --quick' if args.quick else ''} ({', '.join(only)}): minutes, progress below")
    bench.run(out, quick=args.quick, only=only)
    return 0


def run_warm(args):
    from eulag.shots import compiled
    if not compiled.AVAILABLE:
        raise ValueError("numba is not installed here: the numpy path runs, and there is nothing to compile")
    t0 = time.perf_counter()
    compiled.ENABLED = True
    compiled.load()
    import eulag
    eulag.solve(0.5, layers=((0.25, 2.0),))          # the scan and accurate shots
    eulag.solve(0.5, surcharge=0.1)                  # the graph shots of a loaded cell
    print(f"numba kernels ready in {time.perf_counter() - t0:.1f} s (cached in {compiled.cache_folder()})")
    return 0


def run_figures(args):
    out = output_dir(args.out, "out")
    from eulag.tools.figures import write_all
    with progress_bar("figures", 12, "figure") as progress:
        paths = write_all(out, progress=progress)
    for path in paths:
        print(path)
    return 0


def _join_negative_numbers(argv):
    """'--rtol -1e-8' -> '--rtol=-1e-8', so that argparse reads a negative number as the value."""
    out, it = [], iter(argv)
    for token in it:
        if token in NUMERIC_OPTIONS:
            value = next(it, None)
            if value is not None and value.startswith("-") and not value.startswith("--"):
                out.append(f"{token}={value}")
                continue
            out.append(token)
            if value is not None:
                out.append(value)
            continue
        out.append(token)
    return out


#: The command runs as its own process (the console script or `python -m eulag`, not a call of
#: main() with arguments from a program): a single-cell solve may then pick the numpy path.
OWN_PROCESS = False


def main(argv=None):
    global OWN_PROCESS
    parser = build_parser()
    OWN_PROCESS = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        argv = _join_negative_numbers(argv)
        _reject_repeated(argv)
        args = parser.parse_args(argv)
        global QUIET
        QUIET = getattr(args, "quiet", False)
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
