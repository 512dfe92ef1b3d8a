"""The boundaries of a layer map, root-found: where the least-dissipation band changes behaviour.

A map (:func:`eulag.scenes.branches.layer_map`, or :func:`phase_map` over H and the
contrast at a fixed interface) labels each grid cell by what its
least-dissipation band does (:func:`eulag.scenes.branches.band_behaviour`).  The grid
only seeds the boundaries: on every grid line between two neighbouring cells
of different behaviours A and B the boundary point is found by root finding
along that line,

* an **equal-dissipation** point when minima of both behaviours exist on both
  sides: brentq on D_A - D_B (D of the least-dissipation minimum of each
  behaviour);
* otherwise an **existence limit** (a fold, a critical angle, an apex reaching
  an interface): bisection on the behaviour of the least-dissipation band.

Where the layered search finds no band at all (within about 1e-5 of the junction where a lid's
stretch shrinks to the axis as a cupola's apex reaches the interface), the bisection reads the
nearest cell with a band instead and ``D_gap`` is taken from the nearest cells with one: the point
is then located only to that gap, and ``D_gap`` says so.

Each point carries ``D_gap``, how far the two candidate bands there differ in D:
1e-14 or so on an equal-dissipation line; on an existence limit the difference
of the least D on the two sides of the bisected bracket (the least D is
continuous, so a behaviour that ceases to exist while it dissipates least turns
into the other one there).  The points of one
pair of behaviours, chained by nearest neighbours, are the boundary curves.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from eulag.model import Cell, SolveError

#: Bisection tolerance on a grid line (a fraction of it) for an existence limit.
XTOL = 1e-7


#: What the least-dissipation band of a two-layer cell does (see :func:`band_behaviour`).
BEHAVIOURS = ("refracted", "deflected", "closed in the bottom layer", "closed in the top layer")


def band_behaviour(band):
    """'refracted' (an open band that crosses the interface), 'deflected' (runs along it), or
    'closed in the bottom/top layer' (a cupola whose apex lies below/above every interface it meets)."""
    if band.deflected:
        return "deflected"
    if band.kind == "open":
        return "refracted"
    # by where the apex lies, not by the crossings recorded: a contrast of exactly 1 records none
    interfaces = [h for h, _ in band.cell.layers] if band.cell is not None else []
    return "closed in the top layer" if interfaces and band.h_top > min(interfaces) else "closed in the bottom layer"


@dataclasses.dataclass(frozen=True)
class BoundaryPoint:
    """A point (x, y) of the map's boundary between behaviours ``between`` (below, above along the
    grid line): ``what`` is 'equal dissipation' or 'existence limit', ``D_gap`` the difference in D of
    the two candidate bands there."""
    x: float
    y: float
    between: tuple
    what: str
    D_gap: float


def least_minima(bands, label):
    """{label(b): the least-dissipation band of index 0 with that label} over ``bands``."""
    best = {}
    for b in bands:
        if b.morse_index == 0:
            what = label(b)
            if what not in best or b.dissipation < best[what].dissipation:
                best[what] = b
    return best


def _behaviours(cell):
    """{behaviour: least-dissipation minimum of that behaviour}, the behaviour of the least band, that band."""
    from eulag.methods import solvers
    bands = solvers.extremals(cell)
    return least_minima(bands, band_behaviour), band_behaviour(bands[0]), bands[0]


def locate(cell_at, A, B, xtol=XTOL):
    """The boundary on the grid line t in [0, 1] (cell_at(t) a Cell) between behaviour A at t = 0 and
    B at t = 1: (t, what, D_gap, the behaviour met beyond it).  The last is B unless a third
    behaviour lies between the grid cells (a grid too coarse for the map): the boundary found is then
    A's with it."""
    from eulag.shots.common import brentq
    memo = {}

    def at(t):
        if t not in memo:
            try:
                memo[t] = _behaviours(cell_at(t))
            except SolveError:        # the search found no band here (next to a junction): neither side
                memo[t] = ({}, None, None)
        return memo[t]
    (b0, _, _), (b1, _, _) = at(0.0), at(1.0)
    if all(k in b for k in (A, B) for b in (b0, b1)):
        gap = lambda t: at(t)[0][A].dissipation - at(t)[0][B].dissipation
        g0, g1 = gap(0.0), gap(1.0)
        if g0 < 0 < g1:
            try:
                t = brentq(gap, 0.0, 1.0, xtol=1e-15, rtol=1e-15)
                return t, "equal dissipation", abs(gap(t)), B
            except (KeyError, ValueError):        # a minimum vanished inside: an existence limit after all
                pass
    def label(t):
        """The least band's behaviour at t, or at the nearest cell where the search finds a band."""
        for d in (0.0, 1e-6, -1e-6, 1e-5, -1e-5, 1e-4, -1e-4, 1e-3, -1e-3):
            if 0.0 <= t + d <= 1.0 and at(t + d)[1] is not None:
                return at(t + d)[1]
        raise SolveError(f"no band found near t = {t:.12g} on the grid line")
    lo, hi = 0.0, 1.0
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        if label(mid) == A:
            lo = mid
        else:
            hi = mid
        if at(hi)[1] is None or at(lo)[1] is None:     # next to a cell without any band: bisection only
            continue
        # once minima of both behaviours exist on both sides, the boundary is where they dissipate equally
        C = at(hi)[1]
        if hi - lo < 0.05 and all(k in at(t)[0] for k in (A, C) for t in (lo, hi)):
            gap = lambda t: at(t)[0][A].dissipation - at(t)[0][C].dissipation
            if gap(lo) < 0 < gap(hi):
                try:
                    t = brentq(gap, lo, hi, xtol=1e-15, rtol=1e-15)
                    return t, "equal dissipation", abs(gap(t)), C
                except (KeyError, ValueError):
                    pass
    # the least band's D is continuous across the boundary: what is left of its jump is the accuracy
    # (from the nearest cells with a band found, where the search fails next to a junction); what lies
    # beyond is what the bisection found there, not what a cell further out has
    beyond, t = label(hi), 0.5 * (lo + hi)
    step = hi - lo
    while at(hi)[2] is None and hi < 1.0:
        step *= 4
        hi = min(1.0, hi + step)
    step = hi - lo
    while at(lo)[2] is None and lo > 0.0:
        step *= 4
        lo = max(0.0, lo - step)
    (_, _, least_lo), (_, _, least_hi) = at(lo), at(hi)
    if least_hi is None or least_lo is None:
        raise SolveError(f"no band found on the grid line beyond t = {lo:.12g}")
    return t, "existence limit", abs(least_hi.dissipation - least_lo.dissipation), beyond


def map_boundaries(xs, ys, labels, cell_of, log_x=False, log_y=False, progress=None):
    """Every boundary point of a map whose cell (x, y) is cell_of(x, y) and whose label at grid
    point (i, j) is labels[i][j] (x = xs[i], y = ys[j]); each grid line between two labels is
    root-found (``log_x``, ``log_y``: along log x, log y)."""
    points = []
    lines = []
    for i in range(len(xs)):
        for j in range(len(ys)):
            if i + 1 < len(xs) and labels[i][j] != labels[i + 1][j]:
                lines.append(((xs[i], ys[j]), (xs[i + 1], ys[j]), labels[i][j], labels[i + 1][j]))
            if j + 1 < len(ys) and labels[i][j] != labels[i][j + 1]:
                lines.append(((xs[i], ys[j]), (xs[i], ys[j + 1]), labels[i][j], labels[i][j + 1]))
    for n, ((x0, y0), (x1, y1), A, B) in enumerate(lines):
        # a grid line of fixed x (or y) keeps it exactly: no round trip through the logarithm
        mix = lambda a, b, t, log: a if a == b else (
            math.exp((1 - t) * math.log(a) + t * math.log(b)) if log else (1 - t) * a + t * b)
        along = lambda t: (mix(x0, x1, t, log_x), mix(y0, y1, t, log_y))
        t, what, gap, beyond = locate(lambda t: cell_of(*along(t)), A, B)
        x, y = along(t)
        points.append(BoundaryPoint(x=x, y=y, between=(A, beyond), what=what, D_gap=gap))
        if progress is not None:
            progress(n + 1, len(lines))
    return points


def curves(points, steps, log_x=False, log_y=False):
    """The boundary points of each pair of behaviours chained into polylines by nearest neighbours,
    a new curve where the next point is more than about two grid steps away (``steps`` = (dx, dy),
    in log x or log y with ``log_x``, ``log_y``): {frozenset pair: [[(x, y), ...], ...]}."""
    dx, dy = steps
    scale = lambda q: np.array([(math.log(q[0]) if log_x else q[0]) / dx, (math.log(q[1]) if log_y else q[1]) / dy])
    out = {}
    # pairs in a fixed order (a set of frozensets iterates by string hashes, which differ from one
    # process to the next: the curves were drawn in another order, and the PDFs differed)
    for pair in sorted({frozenset(p.between) for p in points}, key=sorted):
        todo = sorted(((p.x, p.y) for p in points if frozenset(p.between) == pair), key=lambda q: tuple(scale(q)))
        chains = []
        while todo:
            chain = [todo.pop(0)]
            while todo:
                d = [float(np.hypot(*(scale(q) - scale(chain[-1])))) for q in todo]
                k = int(np.argmin(d))
                if d[k] > 2.2:
                    break
                chain.append(todo.pop(k))
            chains.append(chain)
        out[pair] = chains
    return out


def phase_map(h1, ratios, contrasts, surcharge=0.0, progress=None, executor=None):
    """The phase diagram of a layered cell: the least-dissipation band's behaviour over H/R_s
    (``ratios``) and the contrast mu_2/mu_1 (``contrasts``) with the interface fixed at h1 (R_s = 1).
    Rows (ratio, contrast, behaviour, band), ratio-major."""
    from eulag.scenes import parallel
    cells = [(float(x), float(m)) for x in ratios for m in contrasts]
    for x, _ in cells:
        if not x > h1:
            raise ValueError(f"ratios must all lie above the interface h1 = {h1:.12g}, not {x:.12g}")
    Cell(max(r for r, _ in cells), 1.0, surcharge, ((h1, 2.0),))      # bad input fails before any work
    import functools
    work = functools.partial(_phase_cell, h1=h1, surcharge=surcharge, portable=executor is not None)
    return parallel.map_in_order(work, cells, executor, progress)


def _phase_cell(cell, h1, surcharge, portable):
    from eulag.methods import solvers
    from eulag.scenes import parallel
    x, m = cell
    band = solvers.solve(Cell(x, 1.0, surcharge, ((h1, m),)))
    return (x, m, band_behaviour(band), parallel.portable(band) if portable else band)


def phase_map_boundaries(h1, rows, surcharge=0.0, progress=None):
    """The boundaries of a :func:`phase_map` (its ``rows``): BoundaryPoint with x = H/R_s and
    y = mu_2/mu_1, root-found along the grid lines (the contrast in log)."""
    xs = sorted({r[0] for r in rows})
    ys = sorted({r[1] for r in rows})
    labels = [[None] * len(ys) for _ in xs]
    for x, m, behaviour, _ in rows:
        labels[xs.index(x)][ys.index(m)] = behaviour
    return map_boundaries(xs, ys, labels, lambda x, m: Cell(x, 1.0, surcharge, ((h1, m),)), log_y=True,
                          progress=progress)
