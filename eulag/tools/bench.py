"""Benchmarks: work-precision of every method, where each fails, and sweep speed.

Every method is driven through the same protocol call, ``minimum(kind, k,
rtol)`` (the local minimum of one kind at H/R_s = k), on the same three
problems, and judged by the same error against the mpmath reference
(:mod:`eulag.tools.reference`, 20 digits):

* R_c/R_s of the open band at H/R_s = 0.3 and 0.6,
* h_top/R_s of the closed band at H/R_s = 1.2,
* and D/R_s**4 of each.

A run's error is the largest of those six; its time the sum of the three
solves, each the minimum over repeats after a warm-up.
"""
from __future__ import annotations

import csv
import dataclasses
import math
import pathlib
import platform
import sys
import time

import numpy as np

from eulag.methods import reverse, solvers
from eulag.model import Cell, SolveError
from eulag.shots import scale_free
from eulag.tools import reference, scene_bench

PROBLEMS = (("open", 0.3), ("open", 0.6), ("closed", 1.2))
#: The loaded cell's problems: (kind, H/R_s, h0/R_s).
LOADED_PROBLEMS = (("open", 0.3, 0.5), ("open", 0.4, 2.0))

#: The two-layer cell's problems: (kind, H/R_s, h0/R_s, layers): an open band refracted into a
#: slippery top layer, and a cupola closing in it (the least-dissipation cupola of three).
LAYERED_PROBLEMS = (("open", 0.5, 0.0, ((0.25, 0.5),)), ("closed", 1.0, 0.0, ((0.3, 0.5),)))
#: The layered stability map: H/R_s values at interface h_1 = H/2 for two contrasts mu_2/mu_1.
LAYERED_MAP_CONTRASTS = (0.5, 2.0)
LAYERED_MAP_METHODS = {"reverse": (None, 1e-8), "forward": (1e-10, 1e-6), "bvp": (1e-8, 1e-6),
                       "direct-gradient": (1e-4, 1e-3)}

#: method name in METHODS -> accuracy knobs (rtol, or solve_bvp tol; resolution for direct).
SETTINGS = {
    "reverse": [1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 1e-13],
    "family": [1e-6, 1e-8, 1e-10, 1e-13],
    "forward": [1e-6, 1e-9, 1e-12],
    "forward-RK45": [1e-5, 1e-8, 1e-11],
    "forward-LSODA": [1e-6, 1e-9, 1e-12],
    "forward-Radau": [1e-4, 1e-6],
    "bvp": [1e-3, 1e-4, 1e-6, 1e-8, 1e-10],
    "direct-gradient": [1e-2, 2.5e-3, 6e-4, 1.5e-4, 4e-5],
    "direct-random": [1e-2, 2.5e-3],
}
QUICK_SETTINGS = {
    "reverse": [1e-6, 1e-10, 1e-13], "family": [1e-13], "forward": [1e-12],
    "bvp": [1e-4, 1e-8, 1e-10],
    "direct-gradient": [1e-2, 6e-4], "direct-random": [1e-2],
}
LABELS = {"reverse": "reverse shooting (no cache)", "family": "eulag default: family (cached shots)",
          "forward": "forward DOP853", "reverse (loaded)": "eulag default (loaded): reverse shooting",
          "reverse (layered)": "eulag default (layered): reverse shooting"}
#: The loaded cell's stability map: h0/R_s and the methods that handle a load.
LOADED_MAP_LOAD = 0.5
LOADED_MAP_METHODS = {"reverse": (None, 1e-8), "forward": (1e-10, 1e-6), "bvp": (1e-8, 1e-6),
                      "direct-gradient": (1e-4, 1e-3)}
#: map setting and the tolerance a result must meet to count as converged
MAP_SETTINGS = {
    "reverse": (None, 1e-8), "family": (None, 1e-8), "forward": (1e-10, 1e-6),
    "forward-RK45": (1e-9, 1e-6), "forward-LSODA": (1e-10, 1e-6), "forward-Radau": (1e-7, 1e-5),
    # the direct methods raise when their error estimate exceeds 10 x rtol: that is their promise
    "bvp": (1e-8, 1e-6), "direct-gradient": (1e-4, 1e-3), "direct-random": (2.5e-3, 2.5e-2),
}
OUTCOMES = ("converged", "wrong extremal", "reported failure", "wrong, unreported")
TARGETS = (1e-6, 1e-8, 1e-10)
#: Issue 33's target for the plain cell's warm solve against the tuned solve_bvp.
TARGET_PLAIN_RATIO = 50.0


@dataclasses.dataclass
class Run:
    method: str
    setting: float
    error: float
    seconds: float
    nfev: int
    failed: str = ""


def _log(msg):
    print(f"eulag bench: {msg}", file=sys.stderr, flush=True)


def reference_values():
    """(quantity, D) of each problem from the mpmath reference's own roots."""
    out = []
    for kind, k in PROBLEMS:
        R_c, h_top, D = reference.extremals(kind, k)[0]
        out.append((float(R_c if kind == "open" else h_top), float(D)))
    return out


def loaded_reference_values(problems=LOADED_PROBLEMS):
    out = []
    for kind, x, p in problems:
        (R_c, D), *_ = reference.loaded_open(x, p)
        out.append((float(R_c), float(D)))
    return out


def layered_reference_values(problems=LAYERED_PROBLEMS):
    """(quantity, D) of each layered problem: the reference's least-dissipation band of its kind."""
    out = []
    for kind, x, p, layers in problems:
        rows = [row for row in reference.layered_extremals(x, p, layers) if row[0] == kind]
        _, R_c, h_top, D = min(rows, key=lambda row: row[3])
        out.append((float(R_c if kind == "open" else h_top), float(D)))
    return out


def _minimum(solver, cell, kind, setting):
    result = solver.minimum(cell, kind, setting)
    if not result.success:
        raise SolveError(result.describe())
    return result.bands[0]


def _time_one(solver, kind, cell, setting, repeats, cold):
    """Minimum wall time over ``repeats`` calls after a warm-up call (one repeat if slower than 0.2 s)."""
    best, band, i = math.inf, None, 0
    while i <= repeats:                   # call 0 is the warm-up
        if cold:
            scale_free.scale_free_shot.cache_clear()
        reverse.layered_candidates.cache_clear()     # a layered solve's own cache: never timed warm
        t0 = time.perf_counter()
        band = _minimum(solver, cell, kind, setting)
        dt = time.perf_counter() - t0
        if i:
            best = min(best, dt)
        elif dt > 0.2:
            repeats = 1                   # timing noise is negligible at this scale
        i += 1
    return band, best


def work_precision(settings, repeats, refs, problems=PROBLEMS, label=""):
    runs = []
    for name, knobs in settings.items():
        for setting in knobs:
            solver = solvers.get_method(name)
            if hasattr(solver, "self_check"):
                solver.self_check = False     # chart the bare minimiser; the map keeps the check
            error, seconds, nfev, failed = 0.0, 0.0, 0, ""
            for problem, (q_ref, d_ref) in zip(problems, refs):
                kind, k = problem[0], problem[1]
                cell = Cell(k, surcharge=problem[2] if len(problem) > 2 else 0.0,
                            layers=problem[3] if len(problem) > 3 else ())
                try:
                    band, dt = _time_one(solver, kind, cell, setting, repeats, cold=False)
                except SolveError as exc:
                    band, dt, failed = None, math.nan, str(exc)
                if band is None or band.kind != kind:
                    failed = failed or f"no {kind} minimum at H/Rs = {k}"
                    break
                q = band.R_c if kind == "open" else band.h_top
                error = max(error, abs(q - q_ref), abs(band.dissipation - d_ref))
                seconds += dt
                nfev += band.stats.nfev
            runs.append(Run(name + label, setting, error if not failed else math.nan,
                            seconds if not failed else math.nan, nfev, failed))
            _log(f"{name + label:16s} setting {setting:8.1e}: error {runs[-1].error:9.2e}, "
                 f"{runs[-1].seconds * 1e3:9.2f} ms{'  FAILED: ' + failed[:60] if failed else ''}")
    return runs


def time_to_reach(runs, method, target):
    ok = [r.seconds for r in runs if r.method == method and not r.failed and r.error <= target]
    return min(ok) if ok else math.nan


def outcome(right_kind, error, tol, wrong_extremal):
    """How one solve of a stability map ended: 'converged' only with the reference's kind *and*
    every error within tol; else 'wrong extremal' if it returned another extremal (``wrong_extremal``),
    else 'wrong, unreported' (a solve that raised SolveError, or a method that refused the cell
    with a ValueError, is a 'reported failure')."""
    if right_kind and error <= tol:
        return "converged"
    return "wrong extremal" if wrong_extremal else "wrong, unreported"


def stability_map(ratios, methods, log=_log):
    """Outcome of eulag.solve with each method at each H/R_s, judged against the reference."""
    grid = []
    for k in ratios:
        truth = solvers.extremals(k, method="family")
        kind, R_c, h_top, D = reference.minimum(k)
        grid.append((k, kind, float(R_c), float(h_top), float(D), truth))
    outcomes = {}
    for name in methods:
        setting, tol = MAP_SETTINGS[name]
        row = []
        for k, kind, R_c, h_top, D, truth in grid:
            try:
                band = solvers.solve(k, method=name, rtol=setting)
            except SolveError:
                row.append("reported failure")
                continue
            err = lambda b, Rc, ht, d: max(abs(b.R_c - Rc), abs(b.h_top - ht), abs(b.dissipation - d))
            row.append(outcome(band.kind == kind, err(band, R_c, h_top, D), tol,
                               any(err(band, t.R_c, t.h_top, t.dissipation) <= tol and t is not truth[0]
                                   for t in truth)))
        outcomes[name] = row
        log(f"map {name:16s}: " + ", ".join(f"{o}: {row.count(o)}" for o in OUTCOMES if row.count(o)))
    return outcomes


def loaded_stability_map(xs, p=LOADED_MAP_LOAD, methods=LOADED_MAP_METHODS, log=_log):
    """The same judgement on loaded cells (h0/R_s = p), against the reference's own least-dissipation band."""
    truth = [reference.loaded_minimum(x, p) for x in xs]
    outcomes = {}
    for name, (setting, tol) in methods.items():
        row = []
        for x, (kind, q, D) in zip(xs, truth):
            try:
                band = solvers.solve(x, surcharge=p, method=name, rtol=setting)
            except SolveError:
                row.append("reported failure")
                continue
            value = band.R_c if kind == "open" else band.h_top
            row.append(outcome(band.kind == kind, max(abs(value - float(q)), abs(band.dissipation - float(D))),
                               tol, band.kind != kind))
        outcomes[f"{name} (h0/Rs={p:g})"] = row
        log(f"loaded map {name:16s}: " + ", ".join(f"{o}: {row.count(o)}" for o in OUTCOMES if row.count(o)))
    return outcomes


def layered_stability_map(xs, contrasts=LAYERED_MAP_CONTRASTS, methods=LAYERED_MAP_METHODS, log=_log):
    """The same judgement on two-layer cells (interface at H/2, contrast m), against the reference's
    own least-dissipation band (refracted, or for m > 1 deflected bands as well)."""
    outcomes = {}
    cells = [(m, x, ((x / 2, m),)) for m in contrasts for x in xs]
    truth = [reference.layered_minimum(x, 0.0, layers, grid=16) for _, x, layers in cells]
    for name, (setting, tol) in methods.items():
        row = []
        for (m, x, layers), (kind, R_c, h_top, D, deflected) in zip(cells, truth):
            try:
                band = solvers.solve(x, layers=layers, method=name, rtol=setting)
            except (SolveError, ValueError):      # ValueError: the method refuses a cell it cannot see
                row.append("reported failure")    # through (forward with a stronger layer above): said
                continue
            err = max(abs(band.R_c - float(R_c)), abs(band.h_top - float(h_top)), abs(band.dissipation - float(D)))
            row.append(outcome(band.kind == kind, err, tol, band.kind != kind or band.deflected != deflected))
        outcomes[f"{name} (layered)"] = row
        log(f"layered map {name:16s}: " + ", ".join(f"{o}: {row.count(o)}" for o in OUTCOMES if row.count(o)))
    labels = [f"{x:g} (mu2={m:g})" for m, x, _ in cells]
    return labels, outcomes, truth


def sweep_benchmark(n):
    """Seconds for an n-point sweep 0.01..5 (every extremal, stability) against a solve_bvp loop."""
    from eulag.scenes import branches
    ks = np.geomspace(0.01, 5.0, n)
    scale_free.scale_free_shot.cache_clear()
    t0 = time.perf_counter()
    bands = branches.sweep(ks)
    family = time.perf_counter() - t0
    solver = solvers.get_method("bvp")
    t0 = time.perf_counter()
    loop_failures = 0
    for k in ks:
        if not solver.extremals(Cell(k), 1e-8).success:
            loop_failures += 1
    bvp = time.perf_counter() - t0
    return family, bvp, sum(len(b) for b in bands), loop_failures


def warm_solve_ratio(repeats=20):
    """The plain cell's eulag.solve (default path, after one warm-up solve in the process) against a
    tuned solve_bvp (the other scenes: :mod:`eulag.tools.scene_bench`).

    solve_bvp is tuned on the same problems: graph form in depth with its singular term,
    40 initial nodes, tol 1e-8 (the loosest tol that reaches 1e-10 here; the error is
    reported).  Returns rows (problem, eulag s, eulag error, bvp s, bvp error, ratio).
    """
    rows = []
    cases = [(f"plain H/Rs={k:g} ({kind})", Cell(k), kind) for kind, k in PROBLEMS]
    refs = reference_values()
    bvp = solvers.get_method("bvp")
    for (label, cell, kind), (q_ref, d_ref) in zip(cases, refs):
        solvers.solve(cell)                                   # warm-up (and cache) in this process
        timings = {}
        for name, call in (("eulag", lambda: solvers.solve(cell)),
                           ("bvp", lambda: _minimum(bvp, cell, kind, 1e-8))):
            best = math.inf
            for _ in range(repeats):
                t0 = time.perf_counter()
                band = call()
                best = min(best, time.perf_counter() - t0)
            q = band.R_c if kind == "open" else band.h_top
            timings[name] = (best, max(abs(q - q_ref), abs(band.dissipation - d_ref)))
        rows.append((label, *timings["eulag"], *timings["bvp"], timings["bvp"][0] / timings["eulag"][0]))
    return rows


def plot_work_precision(runs, path_stem):
    """Error against time and against RHS evaluations; colour = method, line and marker = scene
    (plain: solid circles, loaded: dashed squares, two-layer: dotted triangles)."""
    from eulag.tools.figures import STYLE, plt
    scenes = {"": ("-", "o"), " (loaded)": ("--", "s"), " (layered)": (":", "^")}
    bases = list(dict.fromkeys(r.method.split(" (")[0] for r in runs))
    colours = {b: plt.get_cmap("tab10")(i % 10) for i, b in enumerate(bases)}
    with plt.rc_context(STYLE):
        fig, (a, b) = plt.subplots(1, 2, figsize=(9.6, 5.4), sharey=True)
        for name in dict.fromkeys(r.method for r in runs):
            pts = sorted((r.seconds, r.nfev, r.error) for r in runs
                         if r.method == name and not r.failed and r.error > 0)
            if not pts:
                continue
            base = name.split(" (")[0]
            scene = name[len(base):]
            ls, marker = scenes.get(scene, ("-", "o"))
            t, f, e = zip(*pts)
            e = np.minimum(np.maximum(e, 1e-16), 1.0)
            style = dict(marker=marker, ms=4, ls=ls, color=colours[base],
                         lw=2.2 if base in ("reverse", "family") else 1.2, label=LABELS.get(name, name))
            a.loglog(t, e, **style)
            b.loglog(f, e, **style)
        for ax in (a, b):
            ax.axhline(1e-10, color="0.5", lw=0.7, ls=":")
            ax.set_ylim(1e-16, 2.0)
        a.set_xlabel("wall time for the scene's problems [s]")
        b.set_xlabel("right-hand-side evaluations")
        a.set_ylabel("max error in $R_c/R_s$, $h_\\mathrm{top}/R_s$, $D/R_s^4$ (capped at 1)")
        fig.suptitle("Work-precision: plain cell (open at $H/R_s$ = 0.3, 0.6; closed at 1.2; solid), "
                     "loaded (dashed) and two-layer cells (dotted)", fontsize=10)
        handles, labels = a.get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=7.5, frameon=False, loc="lower center", ncol=3,
                   bbox_to_anchor=(0.5, 0.0))
        fig.tight_layout(rect=(0, 0.2, 1, 1))
        for ext in (".png", ".svg"):
            fig.savefig(str(path_stem) + ext)
        plt.close(fig)


def plot_stability_map(ratios, outcomes, path_stem,
                       xlabel="$H/R_s$ (log grid 1e-3 to 100, then dense across 0.69 to 0.75)", ticklabels=None):
    from matplotlib.colors import ListedColormap

    from eulag.tools.figures import STYLE, plt
    colors = ["tab:green", "tab:orange", "tab:blue", "tab:red"]
    names = list(outcomes)
    data = np.array([[OUTCOMES.index(o) for o in outcomes[n]] for n in names])
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(10, 0.45 * len(names) + 1.6))
        ax.imshow(data, cmap=ListedColormap(colors), vmin=-0.5, vmax=3.5, aspect="auto",
                  interpolation="nearest")
        ax.set_yticks(range(len(names)), [LABELS.get(n, n) for n in names])
        step = max(1, len(ratios) // 16)
        ticks = ticklabels if ticklabels is not None else [f"{k:.3g}" for k in ratios]
        ax.set_xticks(range(0, len(ratios), step), ticks[::step], rotation=60)
        ax.set_xlabel(xlabel)
        from matplotlib.patches import Patch
        ax.legend(handles=[Patch(color=c, label=o) for c, o in zip(colors, OUTCOMES)], ncol=4,
                  loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False, fontsize=8)
        fig.tight_layout()
        for ext in (".png", ".svg"):
            fig.savefig(str(path_stem) + ext)
        plt.close(fig)


def write_map(path, xs, outcomes):
    """A stability map as CSV: one row per method, one column per H/R_s."""
    with open(path, "w", newline="") as f:
        f.write(f"# GENERATED by `eulag bench` on {machine()}\n")
        w = csv.writer(f)
        w.writerow(["method", *[x if isinstance(x, str) else f"{x:.6g}" for x in xs]])
        for name, row in outcomes.items():
            w.writerow([name, *row])


def machine():
    import os
    return (f"{platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, numpy {np.__version__}, "
            f"scipy {__import__('scipy').__version__}").replace("  ", " ")


def _work_precision_section(out, quick):
    """Every method against the mpmath reference (plain, loaded, two-layer cells), charted, and the warm
    plain solve against tuned solve_bvp: the summary's lines."""
    _log("mpmath reference values")
    refs = reference_values()
    settings = QUICK_SETTINGS if quick else SETTINGS
    runs = work_precision(settings, 1 if quick else 3, refs)
    _log("loaded cell (h0 > 0)")
    loaded_settings = {"reverse": [1e-6, 1e-9, 1e-12], "forward": [1e-9, 1e-12], "bvp": [1e-6, 1e-8, 1e-10]}
    if quick:
        loaded_settings = {"reverse": [1e-12], "bvp": [1e-8]}
    runs += work_precision(loaded_settings, 1 if quick else 3, loaded_reference_values(),
                           LOADED_PROBLEMS, label=" (loaded)")
    _log("two-layer cell (Snell's law at the interface)")
    layered_settings = {"reverse": [1e-6, 1e-9, 1e-12], "forward": [1e-9, 1e-12], "bvp": [1e-8],
                        "direct-gradient": [1e-3, 1e-4]}
    if quick:
        layered_settings = {"reverse": [1e-12], "bvp": [1e-8]}
    layered_refs = layered_reference_values()
    runs += work_precision(layered_settings, 1, layered_refs, LAYERED_PROBLEMS, label=" (layered)")
    _log("warm eulag.solve against tuned solve_bvp")
    ratios_rows = warm_solve_ratio(5 if quick else 20)
    with open(out / "runs.csv", "w", newline="") as f:
        f.write(f"# GENERATED by `eulag bench` on {machine()}\n")
        w = csv.writer(f)
        w.writerow(["method", "setting", "error", "seconds", "nfev", "failed"])
        w.writerows([dataclasses.astuple(r) for r in runs])
    plot_work_precision(runs, out / "work_precision")

    lines = [f"{len(runs)} work-precision runs, {3 if not quick else 1} repeats each (minimum), after a warm-up.",
             "", "Time to reach a given error (three problems together), and ratio to solve_bvp:",
             f"{'method':42s}" + "".join(f"{'<= %.0e' % t:>22s}" for t in TARGETS)]
    base = {t: time_to_reach(runs, "bvp", t) for t in TARGETS}
    base_loaded = {t: time_to_reach(runs, "bvp (loaded)", t) for t in TARGETS}
    for name in list(settings) + [n + " (loaded)" for n in loaded_settings] + \
            [n + " (layered)" for n in layered_settings]:
        cells = []
        for t in TARGETS:
            s = time_to_reach(runs, name, t)
            ref = base_loaded[t] if name.endswith("(loaded)") else math.nan if name.endswith("(layered)") \
                else base[t]
            cells.append("not reached" if math.isnan(s) else
                         f"{s * 1e3:9.2f} ms" + ("" if math.isnan(ref) else f" ({ref / s:6.1f}x)"))
        lines.append(f"{LABELS.get(name, name):42s}" + "".join(f"{c:>22s}" for c in cells))
    lines += ["", "(Nx) = solve_bvp's time / this method's time (loaded rows: against solve_bvp on the loaded",
              "cell); above 1 is faster than solve_bvp.", "",
              "The plain cell's eulag.solve (default path, warm: one solve first in the process) against",
              "solve_bvp tuned (graph form in depth, singular term, 40 initial nodes, tol 1e-8), best of repeats:"]
    for label, te, ee, tb, eb, ratio in ratios_rows:
        if math.isnan(tb):
            lines.append(f"  {label:34s} eulag {te * 1e3:8.3f} ms (error {ee:.1e})   solve_bvp: cannot carry "
                         "the corner (one mesh), no ratio")
            continue
        lines.append(f"  {label:34s} eulag {te * 1e3:8.3f} ms (error {ee:.1e})   solve_bvp {tb * 1e3:8.3f} ms "
                     f"(error {eb:.1e})   ratio {ratio:6.1f}x")
    plain = [r[5] for r in ratios_rows if r[0].startswith("plain") and not math.isnan(r[5])]
    if plain:
        lines.append(f"  issue 33's target, plain >= {TARGET_PLAIN_RATIO:g}x the tuned solve_bvp on every cell: least "
                     f"{min(plain):.1f}x: {'met' if min(plain) >= TARGET_PLAIN_RATIO else 'NOT met'}")
    lines += ["", "Direct methods are charted without their self-check (the map keeps it)."]
    return lines


def _maps_section(out, quick):
    """Where each method fails: the plain, loaded and layered stability maps: the summary's lines."""
    if quick:
        ratios = np.concatenate([np.geomspace(1e-2, 100, 3), np.linspace(0.69, 0.75, 2)])
        methods = [m for m in MAP_SETTINGS if m not in ("forward-Radau", "forward-RK45", "forward-LSODA")]
    else:
        ratios = np.concatenate([np.geomspace(1e-3, 100, 13), np.linspace(0.69, 0.75, 9)])
        methods = list(MAP_SETTINGS)
    outcomes = stability_map(ratios, methods)
    write_map(out / "stability_map.csv", ratios, outcomes)
    plot_stability_map(ratios, outcomes, out / "stability_map")
    xs = [0.1, 0.3, 0.45] if quick else [0.05, 0.15, 0.25, 0.3, 0.4, 0.45, 0.5, 0.6, 1.0]
    _log(f"loaded stability map over {len(xs)} values of H/Rs at h0/Rs = {LOADED_MAP_LOAD:g}")
    loaded_outcomes = loaded_stability_map(xs)
    write_map(out / "stability_map_loaded.csv", xs, loaded_outcomes)
    plot_stability_map(np.array(xs), loaded_outcomes, out / "stability_map_loaded",
                       xlabel=f"$H/R_s$ at $h_0/R_s$ = {LOADED_MAP_LOAD:g}")

    xs_layered = [0.5, 0.8] if quick else [0.3, 0.5, 0.7, 0.9]
    contrasts = (2.0,) if quick else LAYERED_MAP_CONTRASTS
    _log(f"layered stability map: {len(xs_layered) * len(contrasts)} two-layer cells")
    labels, layered_outcomes, layered_truth = layered_stability_map(xs_layered, contrasts)
    write_map(out / "stability_map_layered.csv", labels, layered_outcomes)
    plot_stability_map(np.arange(len(labels)), layered_outcomes, out / "stability_map_layered",
                       xlabel="two-layer cells: $H/R_s$ (interface at $H/2$, contrast $\\mu_2/\\mu_1$)",
                       ticklabels=labels)

    lines = ["", "Stability map (outcomes per method over " + f"{len(ratios)} values of H/Rs):"]
    for name, row in outcomes.items():
        lines.append(f"  {LABELS.get(name, name):42s}" + ", ".join(
            f"{o} {row.count(o)}" for o in OUTCOMES if row.count(o)))
    lines.append(f"Loaded stability map (h0/Rs = {LOADED_MAP_LOAD:g}, {len(xs)} values of H/Rs "
                 f"{', '.join(f'{x:g}' for x in xs)}):")
    for name, row in loaded_outcomes.items():
        lines.append(f"  {name:42s}" + ", ".join(f"{o} {row.count(o)}" for o in OUTCOMES if row.count(o)))
    lines.append(f"Layered stability map (interface at H/2; cells {', '.join(labels)}; reference minimum "
                 + ", ".join(f"{'deflected ' if t[4] else ''}{t[0]}" for t in layered_truth) + "):")
    for name, row in layered_outcomes.items():
        lines.append(f"  {name:42s}" + ", ".join(f"{o} {row.count(o)}" for o in OUTCOMES if row.count(o)))
    return lines


def _sweep_section(quick):
    """A sweep of many plain cells against a solve_bvp loop: the summary's lines."""
    n_sweep = 20 if quick else 1000
    _log(f"{n_sweep}-point sweep against a solve_bvp loop")
    fam, bvp, count, loop_failures = sweep_benchmark(n_sweep)
    return ["", f"Sweep of {n_sweep} values 0.01 <= H/Rs <= 5 ({count} extremals with stability), cold cache: "
            f"{fam:.3f} s; solve_bvp loop (tol 1e-8, open and closed guesses, minima only, "
            f"{loop_failures} values with no convergence): {bvp:.3f} s; ratio {bvp / fam:.1f}x."]


#: The bench's sections, in the order run; `eulag bench --only` picks some.
SECTIONS = ("work-precision", "maps", "sweep", "scenes", "reading", "cold")


def run(out="bench-out", quick=False, only=SECTIONS, quiet=False):
    """Run the ``only`` sections (default every one) and write their charts, maps, CSVs and
    summary.txt into ``out``."""
    unknown = sorted(set(only) - set(SECTIONS))
    if unknown:
        raise ValueError(f"--only: unknown sections {', '.join(unknown)} (choose from {', '.join(SECTIONS)})")
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    chosen = "" if tuple(only) == SECTIONS else " --only " + ",".join(only)
    lines = [f"# GENERATED by `eulag bench{' --quick' if quick else ''}{chosen} --out {out}` -- a measurement, "
             "not a test fixture.",
             f"eulag bench{' --quick' if quick else ''}{chosen} on {machine()}, {time.strftime('%Y-%m-%d')}"]
    from tqdm import tqdm
    # a bar over the sections on a terminal (rate and time left), none off one or with --quiet
    bar = tqdm(total=len(only), desc="eulag bench", unit="section", file=sys.stderr, leave=False,
               disable=True if quiet else None)
    if "work-precision" in only:
        lines += _work_precision_section(out, quick)
        bar.update()
    if "maps" in only:
        lines += _maps_section(out, quick)
        bar.update()
    if "sweep" in only:
        lines += _sweep_section(quick)
        bar.update()
    if "scenes" in only:
        _log("scenes against their solve_bvp baselines, and the layer map on 2 workers")
        lines += [""] + scene_bench.run(quick, log=_log)
        bar.update()
    if "reading" in only:
        _log("reading bands, a large compare and the example fits")
        from eulag.tools import reading_bench
        lines += [""] + reading_bench.run(quick, log=_log)
        bar.update()
    if "cold" in only:
        _log("cold single calls in fresh processes against a bare numpy + scipy.integrate import")
        from eulag.tools import cold_calls
        repeat = 3 if quick else 7
        lines += ["", f"Cold single calls (fresh processes, numba's cache warm, best of {repeat}, interleaved):"]
        lines += cold_calls.table(cold_calls.measure(repeat))
        bar.update()
    bar.close()
    lines.append(f"\nTotal bench time {time.perf_counter() - t_start:.1f} s.")
    (out / "summary.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return out
