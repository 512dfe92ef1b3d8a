"""Bands followed into a nearby cell against a search of that cell (``benchmarks/following.py``).

For each cell of :data:`CELLS` a search gives the record; each nearby cell (every parameter moved
by a fit sensitivity's step, :func:`nudged`) is searched cold and, alternately in the same
process, its least bands followed from that record with no search
(``eulag.methods.reverse._candidates(..., follow=record)``, what a fit's sensitivities use).
"""
from __future__ import annotations

import time

from eulag.methods import reverse, solvers
from eulag.model import Cell

#: Cells of every scene that follows (none of them symmetric in what moves): least bands open,
#: cupolas, lids and wall bands among them.
CELLS = {
    "two layers, refracted open": dict(H=0.5, layers=((0.25, 0.6),)),
    "two layers, a lid and an open band": dict(H=0.43, layers=((0.17, 2.3),)),
    "two layers, a cupola": dict(H=0.9, layers=((0.45, 0.5),)),
    "three layers under a load": dict(H=0.61, surcharge=0.17, layers=((0.13, 0.7), (0.29, 1.9), (0.41, 0.8))),
    "Couette, a wall band": dict(H=0.8, inner_radius=65 / 85, wall_friction=0.6),
    "Couette with a layer": dict(H=0.5, layers=((0.25, 1.5),), inner_radius=0.5, wall_friction=0.7),
    "Janssen (lambda = 0.8 R_s) with a layer": dict(H=0.6, janssen_length=0.8, layers=((0.2, 1.3),)),
}
#: The steps of a fit's sensitivities: h and -h/2 of a parameter's scale.
STEPS = (1e-3, -5e-4)


def nudged(args, eps):
    """The cell ``args`` with every parameter moved by about ``eps`` of its scale, each differently."""
    out = dict(args, H=args["H"] * (1 + eps))
    out["layers"] = tuple((h + 0.5 * eps * args["H"], mu * (1 - 0.7 * eps)) for h, mu in args.get("layers", ()))
    for name, factor in (("wall_friction", 0.6), ("surcharge", -0.4), ("janssen_length", 0.9)):
        if name in args:
            out[name] = args[name] * (1 + factor * eps)
    return out


def least_of_each_kind(bands, indices=(0, None)):
    """{kind: the least band a minimum may return} (``indices``: of those Morse indices)."""
    out = {}
    for b in bands:
        if b.morse_index in indices:
            out.setdefault(b.kind, b)
    return out


def _best(call, repeats):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = call()
        best = min(best, time.perf_counter() - t0)
    return best, out


def rows(repeats=5):
    """(label, search s, followed s, search shots, followed shots, largest difference) per nearby
    cell: the least of ``repeats`` calls each; the difference of each kind's least band between the
    two (R_c and h_top in the unit of R_s, D relative)."""
    solvers.solve(0.5, layers=((0.25, 0.5),))              # warm: imports and the compiler
    out = []
    for label, cell_args in CELLS.items():
        record = reverse._candidates(Cell(**cell_args), 1e-12).search
        for eps in STEPS:
            cell = Cell(**nudged(cell_args, eps))
            ts, searched = _best(lambda: reverse._candidates(cell, 1e-12), repeats)
            tf, followed = _best(lambda: reverse._candidates(cell, 1e-12, follow=record), repeats)
            if not followed.stats.method.endswith("(followed)"):
                raise RuntimeError(f"{label}: the bands were not followed")
            want, got = least_of_each_kind(searched.bands), least_of_each_kind(followed.bands)
            if set(want) != set(got):
                raise RuntimeError(f"{label}: followed kinds {sorted(got)}, searched {sorted(want)}")
            diff = max(max(abs(got[k].R_c - want[k].R_c), abs(got[k].h_top - want[k].h_top),
                           abs(got[k].dissipation - want[k].dissipation) / want[k].dissipation) for k in want)
            out.append((f"{label} ({eps:+g})", ts, tf, searched.stats.shots, followed.stats.shots, diff))
    return out
