"""The commands over many cells: `phase-diagram`, `sweep`, `layer-map`, `figures`, `bench` and
`warm` (numba's kernels compiled ahead)."""
from __future__ import annotations

import argparse
import math
import time

from eulag.model import RATIO_MAX, RATIO_MIN, Cell
from eulag.scenes import parallel
from eulag.tools.cli.common import (
    SWEEP_MAX,
    _distinct_outputs,
    _exact,
    _layered_scan,
    _plot_path,
    _pool,
    _print_json,
    _progress,
    _reject_layered_scan_flags,
    _wall,
    _write_csv,
    output_dir,
    output_file,
    progress_bar,
)


def run_phase_diagram(args):
    import numpy as np

    from eulag.model import SURCHARGE_MAX
    from eulag.scenes import branches
    if not 1 <= args.num <= 400:
        raise ValueError(f"--num must lie in [1, 400], not {args.num}")
    if args.max_load is not None and args.vary != "load":      # an ignored flag is an error
        raise ValueError(f"--max-load sets the loads of --vary load; --vary {args.vary} varies "
                         f"{'mu_w' if args.vary == 'wall-friction' else 'R_i/Rs'} without a load")
    args.max_load = 2.0 if args.max_load is None else args.max_load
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
        print("{:>16s} {:>16s} {:>9s} {:>16s} {:>16s}".format(*header))
        for p, H1, kind, Hs, H2 in rows:
            print(f"{p:16.12g} {H1:16.12g} {kind:>9s} {Hs:16.12g} {H2:16.12g}")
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
        print("{:>16s} {:>16s}  {:18s} {}".format("h0_over_Rs", "H", "what", "band before -> after"))
        for p, H, what, before, after, _, _ in rows:
            print(f"{p:16.12g} {H:16.12g}  {what:18s} {before} -> {after}")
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
        print("{:>16s} {:>16s} {:>16s} {:>16s} {:>16s} {:>9s} {:>11s} {:>9s}".format(*header))
        for v, fold, star, H_open, touch, ends, order, fold_kind in rows:
            print(f"{v:16.12g} {'-' if fold is None else format(fold, '.12g'):>16s} {star:16.12g} {H_open:16.12g} "
                  f"{touch:16.12g} {ends:>9s} {order:>11s} {fold_kind or '-':>9s}")
    if plot_path:
        from eulag.tools.figures import plot_wall_diagram
        held = {"wall-friction": ("inner_radius",), "inner-radius": ("wall_friction",),
                "load": ("inner_radius", "wall_friction")}[args.vary]
        symbol = {"inner_radius": "$R_i/R_s$", "wall_friction": "$\\mu_w$"}
        fixed = ", ".join(f"{symbol[name]} = {_exact(getattr(args, name))}" for name in held)
        plot_wall_diagram(args.vary, rows, plot_path, title=f"Couette cell, {fixed}", inner_radius=args.inner_radius)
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
        print("{:>16s} {:>7s} {:>16s} {:>16s} {:>16s} {:>7s} {:>11s}".format(*header))
        for k, kind, R_c, h_top, D, stable, index in rows:
            index = "-" if index is None else index
            print(f"{k:16.12g} {kind:>7s} {R_c:16.12g} {h_top:16.12g} {D:16.12g} {str(stable):>7s} {index:>11}")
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
    # grid values made exactly (2.0, not exp(log 2); 0.3, not 0.30000000000000004)
    contrasts = np.array(branches.exact_contrasts(args.num_mu))
    fractions = np.array(branches.exact_linspace(0.1, 0.9, args.num_height))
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
        print("{:>16s} {:>16s} {:>27s} {:>6s} {:>16s} {:>16s} {:>16s}".format(
            *header[1:8] if points is not None else header))
        for m, f, what, kind, R_c, h_top, D in cells:
            print(f"{m:16.12g} {f:16.12g} {what:>27s} {kind:>6s} {R_c:16.12g} {h_top:16.12g} {D:16.12g}")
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
    bench.run(out, quick=args.quick, only=only, quiet=args.quiet)
    return 0


def run_warm(args):
    from eulag.shots import compiled
    if not compiled.AVAILABLE:
        raise ValueError("numba is not installed here: the numpy path runs, and there is nothing to compile")
    t0 = time.perf_counter()
    compiled.ENABLED = True
    compiled.load()
    compiled.compile_every_kernel()                  # (done already where load compiled them)
    print(f"numba kernels ready in {time.perf_counter() - t0:.1f} s (cached in {compiled.cache_folder()})")
    return 0


def run_figures(args):
    out = output_dir(args.out, "out")
    from eulag.tools.figures import CAPTIONS, write_all
    with progress_bar("figures", len(CAPTIONS), "figure") as progress:
        paths = write_all(out, progress=progress)
    for path in paths:
        print(path)
    return 0
