"""Each scene's solve against its baseline, and the layer map in parallel: part of ``eulag bench``.

For every cell: ``eulag.solve`` (warm: one solve first in the process, and under a load the open
fold table built, as the plain cell's family is; each timed solve fresh, the layered candidates'
cache cleared, so no cell is answered from a cache; a cupola-least loaded cell is also timed once
in a process without its load's fold nodes) and the careful
solve_bvp user of :mod:`eulag.tools.baselines` for the kind of the cell's least band (the strongest
peer: it knows the kind, and of a cupola the layer of its apex), each the best of ``repeats``
runs, side by side; the errors against
the mpmath reference's own least band (:mod:`eulag.tools.reference`).  The targets are the scenes' speed targets set for 0.3.0.
"""
from __future__ import annotations

import concurrent.futures
import math
import time

import numpy as np

from eulag.methods import open_fold, reverse, solvers
from eulag.model import Cell
from eulag.scenes import branches
from eulag.tools import baselines, reference

#: Two-layer cells (H/R_s, h0/R_s, layers): the bench's layered stability map (interface at H/2,
#: contrasts 1/2 and 2), six refracted cells (two of them loaded) and a deflecting one.
TWO_LAYER = tuple((x, 0.0, ((x / 2, m),)) for m in (0.5, 2.0) for x in (0.3, 0.5, 0.7, 0.9)) + (
    (0.4, 0.0, ((0.13, 0.7),)), (0.6, 0.0, ((0.21, 0.8),)), (0.45, 0.3, ((0.2, 0.6),)),
    (0.3, 0.0, ((0.17, 1.4),)), (0.35, 0.5, ((0.1, 1.3),)), (0.43, 0.0, ((0.17, 2.3),)))
#: Three-layer cells, no heights or frictions in simple ratios, half of them loaded.
THREE_LAYER = ((0.57, 0.0, ((0.11, 1.6), (0.23, 0.55), (0.37, 1.3))),
               (0.61, 0.17, ((0.13, 0.7), (0.29, 1.9), (0.41, 0.8))),
               (0.307, 0.19, ((0.0426, 1.1238), (0.1564, 2.5551))),
               (0.83, 0.0, ((0.19, 0.62), (0.47, 1.45), (0.66, 0.9))),
               (0.45, 0.41, ((0.09, 1.7), (0.21, 0.8), (0.33, 1.25))),
               (1.1, 0.0, ((0.3, 1.3), (0.55, 0.7), (0.8, 1.9))),
               (0.38, 0.0, ((0.07, 0.75), (0.19, 1.35), (0.29, 2.2))),
               (0.72, 0.63, ((0.23, 1.15), (0.4, 0.6), (0.59, 1.4))))
#: Loaded cells (H/R_s, h0/R_s): least band open in the first three, a cupola in the rest.
LOADED = ((0.3, 0.5), (0.4, 2.0), (0.25, 0.05), (0.6, 1.0), (0.7, 0.2), (0.9, 3.0))

#: Couette cells (H/R_s, R_i/R_s, mu_w): plain ones (only the wall family scanned) and one with a layer.
COUETTE = ((0.3, 0.6, 0.5), (0.5, 0.6, 0.5), (0.8, 65 / 85, 0.6), (0.5, 0.4, 0.3), (1.0, 0.5, 0.8),
           (0.6, 0.7, 0.4))
#: Issue 33's targets (answers at the speed of a solve).
TARGET_TWO_RATIO_EVERY, TARGET_THREE_MEDIAN_33, TARGET_COUETTE_MEDIAN = 10.0, 6e-3, 2e-3
TARGET_LOADED_RATIO_EVERY, TARGET_MAP_SECONDS_33 = 15.0, 10.0

#: Issue 16's targets.
TARGET_TWO_MEDIAN, TARGET_TWO_MAX, TARGET_TWO_RATIO = 10e-3, 50e-3, 3.0
TARGET_THREE_MEDIAN, TARGET_LOADED_RATIO, TARGET_LOADED_ERROR = 25e-3, 10.0, 1e-10
TARGET_MAP_SECONDS = 120.0


def _best(call, repeats, before=None):
    best, out = math.inf, None
    for _ in range(repeats):
        if before:
            before()
        t0 = time.perf_counter()
        out = call()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _quantity(kind, deflected, band):
    if deflected:
        return band.segments[0].r_from            # a lid: where it leaves the piece below
    return band.R_c if kind == "open" else band.h_top


def layered_rows(cells, repeats, log=print):
    """(label, kind, eulag s, eulag error, baseline s or nan, baseline error, ratio) per cell."""
    rows = []
    solvers.solve(0.5, layers=((0.25, 0.5),))                # warm: imports, the cached family, the compiler
    for x, p, layers in cells:
        cell = Cell(x, surcharge=p, layers=layers)
        te, band = _best(lambda: solvers.solve(cell), repeats, reverse.layered_candidates.cache_clear)
        kind, deflected = band.kind, band.deflected
        label = f"H/Rs={x:g} h0/Rs={p:g} layers={layers}"
        if len(layers) == 1:
            ref_kind, R, h_top, D, ref_deflected = reference.layered_minimum(x, p, layers)
            if (ref_kind, ref_deflected) != (kind, deflected):
                raise SystemExit(f"{label}: eulag's least band ({kind}, deflected {deflected}) is not the "
                                 f"reference's ({ref_kind}, deflected {ref_deflected})")
            if deflected:                                      # a lid: where it leaves the piece below
                ref_q = float(min(reference.deflected(x, p, layers), key=lambda r: r[3])[4])
            else:
                ref_q = float(R if kind == "open" else h_top)
            baseline = baselines.LAYERED[(kind, deflected)]
            if (kind, deflected) == ("closed", False):          # the peer knows the apex's layer too
                apex = "top" if ref_q > layers[0][0] else "bottom"
                tb, got = _best(lambda: baseline(cell, apex_layer=apex), repeats)
            else:
                tb, got = _best(lambda: baseline(cell), repeats)
            err_e = max(abs(_quantity(kind, deflected, band) - ref_q), abs(band.dissipation - float(D)))
            if got is None:
                rows.append((label, kind + (" (deflected)" if deflected else ""), te, err_e, math.nan, math.nan,
                             math.nan))
                continue
            err_b = max(abs(got[0] - ref_q), abs(got[1] - float(D)))
            rows.append((label, kind + (" (deflected)" if deflected else ""), te, err_e, tb, err_b, tb / te))
        else:
            err_e = math.nan
            if not deflected:                                  # the reference's refracted bands
                found = [r for r in reference.layered_extremals(x, p, layers) if r[0] == kind]
                if found:
                    _, R, h_top, D = min(found, key=lambda r: r[3])
                    err_e = max(abs(_quantity(kind, False, band) - float(R if kind == "open" else h_top)),
                                abs(band.dissipation - float(D)))
            rows.append((label, kind + (" (deflected)" if deflected else ""), te, err_e, math.nan, math.nan,
                         math.nan))
        log(f"  {label}: eulag {te * 1e3:.2f} ms")
    return rows


def loaded_rows(cells, repeats, log=print):
    """(label, kind, eulag s, eulag error, baseline s, baseline error, ratio) per loaded cell, and the
    fold table's cost: (seconds, shots) of building all its nodes, and per cupola-least cell the
    seconds of its solve in a process that has none of its load's nodes yet."""
    rows, cold = [], []
    solvers.solve(0.3, surcharge=0.5)
    open_fold.forget()
    t0 = time.perf_counter()
    shots, _ = open_fold.build_all()                 # the warm process's table, as the plain cell's family
    table = (time.perf_counter() - t0, shots)
    for x, p in cells:
        cell = Cell(x, surcharge=p)
        kind, q_ref, D_ref = reference.loaded_minimum(x, p)
        if kind == "closed":
            open_fold.forget()
            cold.append(_best(lambda: solvers.solve(cell), 1)[0])
            open_fold.build_all()
        te, band = _best(lambda: solvers.solve(cell), repeats)
        if kind != band.kind:
            raise SystemExit(f"loaded cell {x, p}: eulag's least band is {band.kind}, the reference's {kind}")
        q = band.R_c if kind == "open" else band.h_top
        err_e = max(abs(q - float(q_ref)), abs(band.dissipation - float(D_ref)))
        baseline = baselines.LOADED[kind]
        tb, got = _best(lambda: baseline(cell), repeats)
        err_b = math.nan if got is None else max(abs(got[0] - float(q_ref)), abs(got[1] - float(D_ref)))
        rows.append((f"H/Rs={x:g} h0/Rs={p:g}", kind, te, err_e, tb, err_b, tb / te))
        log(f"  loaded {x, p}: eulag {te * 1e3:.2f} ms, baseline {tb * 1e3:.2f} ms")
    return rows, (table[0], table[1], cold)


def couette_seconds(cells=COUETTE, repeats=5):
    """The best of ``repeats`` fresh solves of each Couette cell (the layered candidates' cache cleared)."""
    solvers.solve(0.5, inner_radius=0.6, wall_friction=0.5)                # warm
    return [_best(lambda: solvers.solve(Cell(x, inner_radius=ri, wall_friction=mw)), repeats,
                  reverse.layered_candidates.cache_clear)[0] for x, ri, mw in cells]


def layer_map_seconds(n_mu, n_height, workers, H=0.5, continue_rows=True):
    """Seconds of an n_mu x n_height layer map (eulag layer-map) on ``workers`` processes, fresh
    (``continue_rows=False``: every cell searched cold), and a sample of its cells against
    independent serial solves: (seconds, cells, largest difference in R_c, h_top and D)."""
    contrasts, fractions = np.geomspace(0.25, 4.0, n_mu), np.linspace(0.1, 0.9, n_height)
    t0 = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        rows = branches.layer_map(H, contrasts, fractions, executor=pool, continue_rows=continue_rows)
    seconds = time.perf_counter() - t0
    worst = 0.0
    for m, f, _, band in rows[::max(1, len(rows) // 25)]:
        alone = solvers.solve(Cell(H, layers=((f * H, m),)))
        worst = max(worst, abs(band.R_c - alone.R_c), abs(band.h_top - alone.h_top),
                    abs(band.dissipation - alone.dissipation) / alone.dissipation)
    return seconds, len(rows), worst


def _verdict(ok):
    return "met" if ok else "NOT met"


def report(two, three, loaded, map_run, fold=None, couette=None, cold_map=None):
    """The summary's lines: the tables and each target with its verdict (``fold``: the fold table's
    cost from :func:`loaded_rows`; ``couette``: the Couette cells' seconds; ``cold_map``: the same
    layer map with every cell searched cold)."""
    lines = ["Scenes: eulag.solve (warm, fresh cells) against a careful solve_bvp user of the least band's kind",
             "(eulag.tools.baselines: segments per layer, interior conditions, S term, analytic Jacobians, several",
             "guesses, least D kept; tol 1e-9 layered, 1e-8 loaded), best of repeats; errors against mpmath.",
             f"  {'cell':54s} {'least band':20s} {'eulag ms':>9s} {'error':>8s} {'bvp ms':>9s} {'error':>8s} {'ratio':>7s}"]
    for rows in (two, three, loaded):
        for label, kind, te, ee, tb, eb, ratio in rows:
            lines.append(f"  {label:54s} {kind:20s} {te * 1e3:9.2f} {ee:8.1e} "
                         + ("" if math.isnan(tb) else f"{tb * 1e3:9.2f} {eb:8.1e} {ratio:6.1f}x"))
    t2 = np.array([r[2] for r in two])
    r2 = np.array([r[6] for r in two if not math.isnan(r[6])])
    t3 = np.array([r[2] for r in three])
    rl = np.array([r[6] for r in loaded])
    el = max(r[3] for r in loaded)
    lines += ["", "Targets (the scenes' speed, set for 0.3.0):",
              f"  two-layer solve: median {np.median(t2) * 1e3:.2f} ms (target <= {TARGET_TWO_MEDIAN * 1e3:g}), "
              f"largest {t2.max() * 1e3:.2f} ms (<= {TARGET_TWO_MAX * 1e3:g}): "
              f"{_verdict(np.median(t2) <= TARGET_TWO_MEDIAN and t2.max() <= TARGET_TWO_MAX)}",
              f"  two-layer against solve_bvp: median {np.median(r2):.1f}x, least {r2.min():.1f}x over {r2.size} cells "
              f"(target >= {TARGET_TWO_RATIO:g}x): {_verdict(np.median(r2) >= TARGET_TWO_RATIO)}",
              f"  three-layer solve: median {np.median(t3) * 1e3:.2f} ms, largest {t3.max() * 1e3:.2f} ms "
              f"(target median <= {TARGET_THREE_MEDIAN * 1e3:g}): {_verdict(np.median(t3) <= TARGET_THREE_MEDIAN)}",
              f"  loaded against the log-head (open) and rho-graph (cupola) solve_bvp: median {np.median(rl):.1f}x, "
              f"least {rl.min():.1f}x, eulag's largest error {el:.1e} (target >= {TARGET_LOADED_RATIO:g}x at "
              f"<= {TARGET_LOADED_ERROR:g}): {_verdict(rl.min() >= TARGET_LOADED_RATIO and el <= TARGET_LOADED_ERROR)}"]
    if fold is not None:
        seconds, shots, cold = fold
        lines.append(f"  (loaded: the open fold table's {open_fold.TABLE_LOADS.size} nodes built in the warm-up, "
                     f"{seconds:.2f} s, {shots} shots; a cupola-least cell at a load with no node yet, "
                     + (f"{min(cold) * 1e3:.1f}-{max(cold) * 1e3:.1f} ms" if cold else "none timed")
                     + f", {open_fold.STENCIL} nodes computed)")
    if map_run is not None:
        seconds, n, shape, workers, worst = map_run
        lines.append(f"  layer map {shape[0]} x {shape[1]} ({n} cells) on {workers} workers, each row's searches "
                     f"continuing: {seconds:.1f} s (target <= {TARGET_MAP_SECONDS:g} s for 100 x 100): "
                     + (_verdict(seconds <= TARGET_MAP_SECONDS) if shape == (100, 100) else
                        "not the target's size (a quick run)"))
        lines.append(f"    a sample of {len(range(0, n, max(1, n // 25)))} of its cells against independent serial "
                     f"solves: largest difference {worst:.1e} (R_c, h_top; D relative)")
    rl_ok = rl.min() >= TARGET_LOADED_RATIO_EVERY
    lines += ["", "Targets of issue 33 (answers at the speed of a solve):",
              f"  two-layer >= {TARGET_TWO_RATIO_EVERY:g}x the careful solve_bvp on every cell: least {r2.min():.1f}x: "
              f"{_verdict(r2.min() >= TARGET_TWO_RATIO_EVERY)}",
              f"  three-layer median <= {TARGET_THREE_MEDIAN_33 * 1e3:g} ms: {np.median(t3) * 1e3:.2f} ms: "
              f"{_verdict(np.median(t3) <= TARGET_THREE_MEDIAN_33)}",
              f"  loaded >= {TARGET_LOADED_RATIO_EVERY:g}x the log-head solve_bvp on every cell: least {rl.min():.1f}x: "
              f"{_verdict(rl_ok)}"]
    if couette is not None:
        lines.append(f"  Couette median <= {TARGET_COUETTE_MEDIAN * 1e3:g} ms over {len(couette)} cells: "
                     f"{np.median(couette) * 1e3:.2f} ms (largest {max(couette) * 1e3:.2f}): "
                     f"{_verdict(np.median(couette) <= TARGET_COUETTE_MEDIAN)}")
    if map_run is not None:
        seconds, n, shape, workers, _ = map_run
        line = (f"  the 100 x 100 layer map <= {TARGET_MAP_SECONDS_33:g} s on 2 workers: {seconds:.1f} s"
                + (f", {cold_map:.1f} s with every cell searched cold" if cold_map is not None else "") + ": "
                + (_verdict(seconds <= TARGET_MAP_SECONDS_33) if shape == (100, 100) else
                   "not the target's size (a quick run)"))
        lines.append(line)
    return lines


def run(quick=False, log=print):
    """The scene timings and the layer map: the summary's lines."""
    repeats = 2 if quick else 5
    two = TWO_LAYER[::3] if quick else TWO_LAYER
    three = THREE_LAYER[:2] if quick else THREE_LAYER
    loaded = LOADED[::2] if quick else LOADED
    log(f"two-layer cells ({len(two)})")
    two_rows = layered_rows(two, repeats, log)
    log(f"three-layer cells ({len(three)})")
    three_rows = layered_rows(three, repeats, log)
    log(f"loaded cells ({len(loaded)})")
    loaded_rows_, fold = loaded_rows(loaded, repeats, log)
    log(f"Couette cells ({len(COUETTE)})")
    couette = couette_seconds(COUETTE[::2] if quick else COUETTE, repeats)
    shape = (10, 10) if quick else (100, 100)
    log(f"layer map {shape[0]} x {shape[1]} on 2 workers")
    seconds, n, worst = layer_map_seconds(*shape, workers=2)
    cold = None
    if not quick:
        log("the same layer map, every cell searched cold")
        cold = layer_map_seconds(*shape, workers=2, continue_rows=False)[0]
    return report(two_rows, three_rows, loaded_rows_, (seconds, n, shape, 2, worst), fold, couette, cold)
