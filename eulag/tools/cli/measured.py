"""The commands that take measurements in: `compare` (a table against the model's bands) and `fit`
(a cell's unknown parameters fitted to a table)."""
from __future__ import annotations

import json
import math
import sys

import numpy as np

from eulag.tools.cli.common import (_distinct_outputs, _plot_path, _progress, _wall, _write_csv, janssen, output_file,
                                    progress_bar)

ROW_HEADER = ["H", "h", "r", "sigma", "model_r", "residual", "normalised", "kind"]


def _cell_kwargs(args):
    inner, mu_w = (args.inner_radius, args.wall_friction) if args.inner_radius else (0.0, None)
    return dict(Rs=args.Rs, surcharge=args.surcharge, layers=tuple(args.layer), inner_radius=inner,
                wall_friction=mu_w, janssen_length=janssen(args))


def _material_kwargs(args):
    """The material flags as the API's keywords (the API checks them against the table's torque rows)."""
    return dict(density=args.density, friction=args.friction, length_unit=args.length_unit, gravity=args.gravity)


def _torque_names(message):
    """The API's argument names as the CLI's flags, in an error message."""
    for api, flag in (("length_unit", "--length-unit"), ("density", "--density"), ("friction", "--friction")):
        message = message.replace(f"give {api}", f"give {flag}").replace(f", {api}", f", {flag}")
    return message


def _row_values(row):
    return [row.H, row.h, row.r, "" if row.sigma is None else row.sigma, row.model_r, row.residual,
            row.normalised, row.kind]


def _transition_marks(spec):
    """(label, H) of the plain, loaded or Couette cell's transition, for the surface panel."""
    if spec.layers:
        return []
    from eulag.scenes import branches
    try:
        tr = branches.transition(spec.Rs, spec.surcharge, inner_radius=spec.inner_radius,
                                 wall_friction=spec.wall_friction)
    except Exception:                                  # the marks are a guide, not the figure's content
        return []
    if spec.inner_radius:
        return [("H*", tr.H_star), ("$H_{touch}$" if tr.open_ends == "touch" else "$H_{open}$", tr.H_open)] + (
            [("$H_{fold}$", tr.H_fold)] if tr.H_fold else [])
    return [("H1", tr.H1), ("H*", tr.H_star), ("H2", tr.H2)]


def _surface_panel(table, spec, at=None):
    """The surface-bulk panel of a plain cell (the relation needs R_c/R_s to depend on H/R_s alone)
    with 3 or more surface points: at the height ``at`` (--surface-bulk-at), by default the filling
    height of the table's bulk rows (the most rows), else the middle surface height."""
    from eulag.data.surface_bulk import bulk_from_surface
    surface = table.surface
    chosen = at is not None
    if surface.sum() < 3 or spec.surcharge or spec.layers or spec.inner_radius:
        if chosen:
            raise ValueError("--surface-bulk-at: the surface-bulk relation needs a plain cell with 3 or more "
                             "surface points")
        return None
    heights = sorted(table.H[surface])
    if at is None:
        bulk = table.H[~surface]
        if bulk.size:
            values, counts = np.unique(bulk, return_counts=True)
            at = float(values[int(np.argmax(counts))])
        else:
            at = heights[len(heights) // 2]
    points = {"H": table.H[surface], "r": table.r[surface]}
    if table.sigma is not None:
        points["sigma"] = table.sigma[surface]
    try:
        return bulk_from_surface(points, at, spec.Rs)
    except ValueError as exc:
        if chosen:
            raise ValueError(f"--surface-bulk-at: {exc}") from None
        _progress(f"no surface-bulk panel: {exc}")
        return None


def _check_Rs_flag(args):
    """--Rs first: every other length is in its unit, so a bad --Rs must not be blamed on them."""
    from eulag.model import check_Rs
    try:
        check_Rs(args.Rs)
    except ValueError as exc:
        raise ValueError(f"--{exc}") from None


def _check_surface_bulk_at(args, table):
    """--surface-bulk-at, before any work: with --plot, inside the surface points' filling heights."""
    at = args.surface_bulk_at
    if at is None:
        return
    if not args.plot:
        raise ValueError("--surface-bulk-at sets the height of --plot's surface-bulk panel: give --plot too")
    surface = table.H[table.surface]
    if surface.size < 3 or not (surface.min() <= at <= surface.max()):
        raise ValueError(f"--surface-bulk-at {at:.12g}: the surface-bulk relation needs 3 or more surface points "
                         f"and a height inside their filling heights"
                         + (f" ({surface.min():.12g} .. {surface.max():.12g})" if surface.size else ""))


def run_compare(args):
    import eulag
    from eulag.data.measurements import read
    _check_Rs_flag(args)
    table = read(args.data)                              # the table's checks, first
    _check_surface_bulk_at(args, table)
    _distinct_outputs(csv=args.csv, plot=args.plot, inputs=[("the measurement table", args.data)])
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    _wall(args, args.Rs)
    heights = len(set(table.H.tolist()) | set(table.torques.H.tolist() if table.torques is not None else []))
    try:
        with progress_bar(f"compare ({heights} filling heights)", heights, "height") as bar:
            result = eulag.compare(table, branch=args.branch, **_cell_kwargs(args), **_material_kwargs(args),
                                   progress=bar)
    except ValueError as exc:
        raise ValueError(_torque_names(str(exc))) from None
    rows = [_row_values(r) for r in result.rows]
    if result.torque_rows:                 # one row a measurement, the columns of its kind filled
        empty = [""] * (len(TORQUE_HEADER) - 2)
        table_rows = [row + empty for row in rows] + [
            [r.H, "", "", "", "", "", r.normalised, r.kind, r.torque, "" if r.sigma_torque is None else r.sigma_torque,
             r.model_torque, r.torque_residual] for r in result.torque_rows]
        _write_csv(csv_path, ROW_HEADER + ["torque", "sigma_torque", "model_torque", "torque_residual"], table_rows)
    else:
        _write_csv(csv_path, ROW_HEADER, rows)
    if args.json:
        json.dump(result.as_dict(), sys.stdout, indent=2)
        print()
    else:
        print(f"{_count(len(rows), 'row')} against the {args.branch} band (lengths in the unit of --Rs = {args.Rs:.12g})")
        print("{:>12s} {:>12s} {:>14s} {:>10s} {:>14s} {:>12s} {:>10s} {:>6s}".format(*ROW_HEADER))
        for r in result.rows:
            print(f"{r.H:12.6g} {r.h:12.6g} {r.r:14.10g} {'' if r.sigma is None else f'{r.sigma:.4g}':>10s} "
                  f"{r.model_r:14.10g} {r.residual:12.4g} {r.normalised:10.4g} {r.kind:>6s}")
        _print_torque_rows(result.torque_rows)
        p = "" if result.p_value is None else f", p = {result.p_value:.4g}"
        print(f"chi2 = {result.chi2:.6g} for {result.dof} degrees of freedom{p}")
        if result.note:
            print(f"note: {result.note}")
    if plot_path:
        from eulag.tools.figures.measurements import plot_comparison
        plot_comparison(result, plot_path, _surface_panel(table, result.spec, args.surface_bulk_at),
                        _transition_marks(result.spec))
    return 0


TORQUE_HEADER = ["H", "torque", "sigma_torque", "model_torque", "torque_residual", "normalised", "kind"]


def _print_torque_rows(rows):
    if not rows:
        return
    print(f"{_count(len(rows), 'torque row')} (torques in N m):")
    print("{:>12s} {:>14s} {:>12s} {:>14s} {:>15s} {:>10s} {:>6s}".format(*TORQUE_HEADER))
    for r in rows:
        sigma = "" if r.sigma_torque is None else f"{r.sigma_torque:.4g}"
        print(f"{r.H:12.6g} {r.torque:14.8g} {sigma:>12s} {r.model_torque:14.8g} {r.torque_residual:15.4g} "
              f"{r.normalised:10.4g} {r.kind:>6s}")


def _count(n, what):
    return f"{n} {what}" + ("" if n == 1 else "s")


def _fitted_material(result):
    """The fit's material with its fitted friction, where it fitted one."""
    import dataclasses
    if result.material is None:
        return None
    if "friction" in result.params:
        return dataclasses.replace(result.material, friction=result.params["friction"])
    return result.material


def _bounds(texts):
    out = {}
    for text in texts:
        parts = text.split(":")
        if len(parts) != 3:
            raise ValueError(f"--bounds: expected NAME:LO:HI, not {text!r}")
        try:
            lo, hi = float(parts[1]), float(parts[2])
        except ValueError:
            raise ValueError(f"--bounds: LO and HI must be numbers in {text!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"--bounds: need finite LO < HI in {text!r}")
        name = parts[0].replace("-", "_")
        if name in out:
            raise ValueError(f"--bounds: {parts[0]} given twice")
        out[name] = (lo, hi)
    return out


def run_fit(args):
    import eulag
    from eulag.data.fit import check_free
    from eulag.data.measurements import read
    from eulag.data.predict import CellSpec
    _check_Rs_flag(args)
    table = read(args.data)
    _check_surface_bulk_at(args, table)
    free = [name.replace("-", "_") for name in args.free]
    kwargs = _cell_kwargs(args)
    if "wall_friction" in free and args.wall_friction is None and args.inner_radius:
        kwargs["wall_friction"] = 1.0                    # a placeholder: the fit sets it
    elif args.inner_radius:
        _wall(args, args.Rs)
    check_free(free, CellSpec(**kwargs))
    bounds = _bounds(args.bounds)
    _distinct_outputs(plot=args.plot, inputs=[("the measurement table", args.data)])
    plot_path = _plot_path(args.plot)
    stages = ["global stage", "local stage", "errors", "profile"]
    with progress_bar("fit", len(stages) + len(free) - 1, "stage", timed=False) as bar:
        done = [0]

        def progress(text):
            done[0] += 1
            bar(min(done[0], len(stages) + len(free) - 1), len(stages) + len(free) - 1)
        try:
            result = eulag.fit(table, free, branch=args.branch, bounds=bounds or None, progress=progress, **kwargs,
                               **_material_kwargs(args))
        except ValueError as exc:
            raise ValueError(_torque_names(str(exc))) from None
    if args.json:
        json.dump(result.as_dict(), sys.stdout, indent=2)
        print()
    else:
        print(f"fit of {', '.join(free)} to {_count(table.rows, 'row')} against the {args.branch} band "
              f"({result.evaluations} model evaluations, {result.followed_evaluations} of them the sensitivities' "
              f"following the bands, {result.seconds:.1f} s; lengths in the unit of --Rs)")
        for name, value in result.params.items():
            lo, hi = result.profiles[name]["interval"]
            side = result.at_bound.get(name)
            if side:
                far = hi if side == "lower" else lo
                reach = ("" if far is None else f"; Delta chi2 = 1 at {far:.8g}, one-sided, others fixed")
                print(f"  {name:16s} = {value:.10g}   at its {side} bound (the data would take it further out; "
                      f"no symmetric error{reach})")
                continue
            interval = "" if lo is None or hi is None else f"   (Delta chi2 = 1 at {lo:.8g} .. {hi:.8g}, others fixed)"
            print(f"  {name:16s} = {value:.10g} +- {result.errors[name]:.3g}{interval}")
        for item in result.unidentified:
            print(f"  {item['name']:16s}   not identified: {item['reason']}")
        names = list(result.correlation)
        if len(names) > 1:
            print("correlation:")
            print(f"  {'':16s} " + " ".join(f"{b[:14]:>14s}" for b in names))
            for a in names:
                print(f"  {a:16s} " + " ".join(f"{result.correlation[a][b]:14.4f}" for b in names))
        p = "" if result.p_value is None else f", p = {result.p_value:.4g}"
        print(f"chi2 = {result.chi2:.6g} for {result.dof} degrees of freedom{p}")
        if result.note:
            print(f"note: {result.note}")
    if plot_path:
        from eulag.data.compare import Comparison
        from eulag.data.predict import bands
        from eulag.data.fit import with_values
        from eulag.tools.figures.measurements import plot_comparison
        spec = with_values(CellSpec(**kwargs), list(result.params), list(result.params.values()))
        from eulag.data.fit import _all_heights
        found = bands(spec, _all_heights(table), args.branch)
        shown = Comparison(result.rows, result.chi2, result.dof, result.p_value, result.branch,
                           result.sigma_given, spec, found, result.torque_rows, _fitted_material(result))
        title = "fitted: " + ", ".join(f"{k} = {v:.5g} ± {result.errors[k]:.2g}" if k in result.errors else
                                       f"{k} = {v:.5g} (at its {result.at_bound.get(k, '')} bound)"
                                       for k, v in result.params.items())
        plot_comparison(shown, plot_path, _surface_panel(table, spec, args.surface_bulk_at), _transition_marks(spec),
                        fitted=title)
    return 0
