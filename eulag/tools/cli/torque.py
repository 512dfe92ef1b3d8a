"""The `torque` command: T(H) in N m over a range of filling heights, the stable branches, H* and
the jump of dT/dH there; and the material flags that `solve` shares with it."""
from __future__ import annotations

import json
import sys

from eulag.tools.cli.common import _distinct_outputs, _number, _plot_path, _wall, _write_csv, janssen, output_file, progress_bar

HEADER = ["H", "kind", "torque_Nm", "open_Nm", "closed_Nm", "wall_Nm"]


def add_material_flags(p, required, torque_rows=False):
    """--density, --friction, --length-unit, --gravity (each with its unit)."""
    need = "" if required else " (with --friction and --length-unit: the torque in N m)"
    if torque_rows:
        need = " (needed, with --friction and --length-unit, by a table's torque rows)"
    p.add_argument("--density", type=_number, default=None, required=required, metavar="RHO",
                   help=f"bulk density of the grains, kg/m^3{need}")
    p.add_argument("--friction", type=_number, default=None, required=required, metavar="MU",
                   help="the bottom layer's friction coefficient mu_1 (the layers' MU are relative to it)")
    p.add_argument("--length-unit", dest="length_unit", default=None, required=required, metavar="UNIT",
                   help="the unit of --Rs and every length: mm, cm, m, um, in, or metres per unit")
    p.add_argument("--gravity", type=_number, default=9.80665, metavar="G", help="g in m/s^2 (default 9.80665)")


def material(args):
    """(density, friction, metres per unit, gravity) from the flags, or None where none is given;
    all three of --density, --friction, --length-unit or none (an error naming the missing ones)."""
    from eulag.model.results import length_unit
    given = {"--density": args.density, "--friction": args.friction, "--length-unit": args.length_unit}
    missing = [k for k, v in given.items() if v is None]
    if len(missing) == 3:
        return None
    if missing:
        raise ValueError(f"the torque needs {', '.join(missing)} as well (given: "
                         f"{', '.join(k for k in given if k not in missing)})")
    from eulag.model.results import _positive
    return (_positive("--density", args.density), _positive("--friction", args.friction),
            length_unit(args.length_unit), _positive("--gravity", args.gravity))


def _heights(text):
    """'LO:HI:N' -> N filling heights from LO to HI."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"--H: expected LO:HI:N (e.g. 10:90:41), not {text!r}") from None
    if not (0 < lo < hi) or not 2 <= n <= 2000:
        raise ValueError(f"--H: need 0 < LO < HI and 2 <= N <= 2000, not {text!r}")
    import numpy as np
    return np.linspace(lo, hi, n)


def run_torque(args):
    from eulag.scenes import torque
    heights = _heights(args.H)
    rho, mu, unit, g = material(args)
    inner, mu_w = (_wall(args, args.Rs) if args.inner_radius else (0.0, None))
    from eulag.model import Cell
    for H in (heights[0], heights[-1]):                  # the cell's checks, before any work
        Cell(float(H), args.Rs, args.surcharge, tuple(x for x in args.layer if x[0] < H), inner, mu_w, janssen(args))
    _distinct_outputs(csv=args.csv, plot=args.plot)
    csv_path = output_file(args.csv, "csv")
    plot_path = _plot_path(args.plot)
    with progress_bar("torque", len(heights), "cell") as progress:
        curve = torque.torque_curve(heights, args.Rs, surcharge=args.surcharge, layers=tuple(args.layer),
                                    inner_radius=inner, wall_friction=mu_w, density=rho, friction=mu,
                                    length_unit=unit, gravity=g, progress=progress, janssen_length=janssen(args))
    rows = []
    for r in curve.rows:
        by_kind = {}
        for kind, deflected, value in r.minima:
            by_kind.setdefault(kind, value)
        rows.append([r.H, r.kind, r.torque] + [by_kind.get(k) for k in ("open", "closed", "wall")])
    _write_csv(csv_path, HEADER, rows)
    if args.json:
        json.dump(curve.as_dict(), sys.stdout, indent=2)
        print()
    else:
        pressure = (f", Janssen length lambda = {curve.janssen_length:.12g}" if curve.janssen_length is not None
                    else "")
        print(f"torque T(H) in N m of the cell Rs = {args.Rs:.12g}{pressure} ({unit:g} m per unit), rho = {rho:.6g} kg/m^3, "
              f"mu_1 = {mu:.6g}, g = {g:.6g} m/s^2; H in the unit of --Rs")
        print("{:>12s} {:>7s} {:>14s} {:>14s} {:>14s} {:>14s}".format(*HEADER))
        for row in rows:
            cells = ["" if v is None else f"{v:14.8g}" for v in row[3:]]
            print(f"{row[0]:12.6g} {row[1]:>7s} {row[2]:14.8g} " + " ".join(f"{c:>14s}" for c in cells))
        for name, value in curve.marks.items():
            print(f"{name:8s} = {value:.10g}")
        if curve.slope_jump is not None:
            below, above = curve.kinds_at_H_star
            print(f"at H*: dT/dH = {curve.slope_below:.8g} N m/m on the {below} branch, {curve.slope_above:.8g} "
                  f"on the {above} branch: a jump of {curve.slope_jump:.8g} N m/m (T itself is continuous)")
    if plot_path:
        from eulag.tools.figures.torque import plot_torque
        plot_torque([curve], plot_path)
    return 0
