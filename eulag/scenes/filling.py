"""The transition as a layered cell is filled: the interfaces stay at their heights, H rises.

``layered_transition(Rs, layers, surcharge)`` follows every local minimum of the
layered cell (extremals of Morse index 0 and deflected bands of index 0, see
:mod:`eulag.search.deflection`) from just above the top interface upward.  Each
minimum has a *type* (:func:`band_type`: open or closed, deflected or not, how
many interfaces it crosses); the cell's least-dissipation band changes type at

* an **equal-dissipation point**, where two types both exist and dissipate
  equally (brentq on the difference);
* a **fold**, where the type of the global minimum ends as its minimum meets a
  saddle of its kind (the band jumps);
* a **junction**, where a type ends by turning continuously into another (a
  cupola's apex crossing an interface, a lid whose stretch shrinks to nothing).

Each type's range of existence is located from a scan (``num`` cells) by
bisection on its existence; the end of an open or closed free-end type that a
saddle of its kind meets is then refined on the family itself: H(c) from
F(c, H) = 0 (the landing residual of the free-end shot with parameter c, R_c or
h_top) is stationary at the fold, so the fold is the extremum of H(c) between
the minimum's and the saddle's c (``minimize_scalar``; no search near the fold,
where a scan may miss a pair of extremals closer than ~1e-3 in c).  A window
where two minima coexist is the overlap of two types' ranges.

Limits: a type that lives only between two scan cells is seen only if the
scan is fine enough (``num``); ends that are not folds of a free-end family are
located by bisection to ``XTOL``.  Within about 1e-5 of the junction where a
lid's stretch shrinks to the axis as a cupola's apex reaches the interface,
the layered search finds no band at all; such cells are listed in
``unresolved`` and the junction is located only to that gap.
"""
from __future__ import annotations

import dataclasses
import math

from eulag.model import Cell, SolveError, check_Rs, check_surcharge
from eulag.scenes.boundaries import least_minima

#: Bisection tolerance (units of R_s) of a range end that is not refined on its family.
XTOL = 1e-9
#: Steps (in units of 1e-7 H) back from a range end to where the search still sees its minimum:
#: it may lose a minimum up to ~1e-4 before a fold.
BACK_OFF = (1.0, 1e2, 1e3, 1e4)


@dataclasses.dataclass(frozen=True)
class Event:
    """A change of the least-dissipation band's type at H: ``what`` is 'equal dissipation', 'fold'
    or 'junction'; ``before`` and ``after`` the least-dissipation bands on either side."""
    H: float
    what: str
    type_before: str
    type_after: str
    before: object
    after: object


@dataclasses.dataclass(frozen=True)
class Range:
    """Where minima of one type exist: [start, end], each end 'fold', 'junction' or 'scan' (the
    end of the range scanned)."""
    type: str
    start: float
    end: float
    start_is: str
    end_is: str


@dataclasses.dataclass(frozen=True)
class LayeredTransition:
    """Every change of the least-dissipation band's type as the cell is filled (``events``), each
    type's range (``ranges``) and the windows where two minima coexist (``windows``: (type_a,
    type_b, start, end)).  ``H_range`` is the span scanned; lengths in the units of Rs.
    ``unresolved`` lists the cells where the search found no band (see there)."""
    Rs: float
    layers: tuple
    surcharge: float
    H_range: tuple
    events: tuple
    ranges: tuple
    windows: tuple
    #: Cells where the search found no band at all (so far only within ~1e-5 of a junction where a
    #: lid's stretch shrinks to the axis as a cupola's apex reaches the interface): the ends next
    #: to them are located only to that gap.
    unresolved: tuple = ()

    def window(self, type_a, type_b):
        """The coexistence window of two types, (start, end), or None."""
        for a, b, lo, hi in self.windows:
            if {a, b} == {type_a, type_b}:
                return lo, hi
        return None


def band_type(band):
    """What a minimum is, as a short label: 'open' or 'closed', 'deflected' for a band along an
    interface ('lid' when it runs to the axis), and how many interfaces it crosses."""
    crossed = sum(1 for c in band.crossings if not band.deflected or c.angle_below != -math.pi / 2)
    if band.deflected:
        along = " and ".join(f"h={g.height:.6g}" for g in band.segments)
        return ("deflected open" if band.kind == "open" else "lid") + f" on {along}"
    return f"{band.kind}, crossing {crossed}"


def layered_transition(Rs=1.0, layers=(), surcharge=0.0, H_range=None, num=40, progress=None):
    """The transition of the layered cell (Rs, layers, surcharge) as H rises (interfaces fixed).

    ``H_range`` = (lo, hi) in the units of Rs (default from just above the top interface to
    max(1.5 Rs, 2 x its height)); ``num`` scan cells; ``progress(done, total)`` counts them.
    """
    from eulag.methods import solvers
    Rs = check_Rs(Rs)
    h0 = check_surcharge(surcharge, Rs)
    if not layers:
        raise ValueError("layers must be given (the plain and loaded cells: eulag.transition)")
    top = max(float(h) for h, _ in layers)
    Cell(top * 1.001 + 1e-12 * Rs, Rs, h0, layers)               # bad layers fail here, before any work
    lo, hi = H_range if H_range is not None else (top * (1 + 1e-3), max(1.5 * Rs, 2 * top))
    if not (math.isfinite(lo) and math.isfinite(hi) and top < lo < hi):
        raise ValueError(f"H_range must be (lo, hi) with the top interface {top:.12g} < lo < hi, "
                         f"not {H_range!r}")
    if isinstance(num, bool) or not isinstance(num, int) or num < 3:
        raise ValueError(f"num must be an integer >= 3, not {num!r}")
    cache, unresolved = {}, []

    def minima(H):
        if H not in cache:
            try:
                bands = solvers.extremals(H, Rs, surcharge=h0, layers=layers)
            except SolveError:          # said in the result: a gap of the search, not of the physics
                unresolved.append(H)
                bands = ()
            cache[H] = (least_minima(bands, band_type), bands)
        return cache[H]

    grid = [lo + (hi - lo) * i / (num - 1) for i in range(num)]
    for i, H in enumerate(grid):
        minima(H)
        if progress is not None:
            progress(i + 1, num)
    ranges = _ranges(grid, minima, Rs, h0, layers)
    events = _events(grid, minima, ranges)
    windows = []
    for i, a in enumerate(ranges):
        for b in ranges[i + 1:]:
            start, end = max(a.start, b.start), min(a.end, b.end)
            if start < end:
                windows.append((a.type, b.type, start, end))
    return LayeredTransition(Rs=Rs, layers=tuple(layers), surcharge=h0, H_range=(lo, hi), events=tuple(events),
                             ranges=tuple(ranges), windows=tuple(windows), unresolved=tuple(sorted(unresolved)))


def _bisect(pred, a, b, xtol):
    """(a, b) narrowed to xtol around the boundary between pred(a) and its negation at b."""
    pa = pred(a)
    while abs(b - a) > xtol * max(1.0, abs(a)):
        m = 0.5 * (a + b)
        if pred(m) == pa:
            a = m
        else:
            b = m
    return a, b


#: Coarse bisection of a range end before it is tried as a fold of its family.
COARSE = 1e-6


def _ranges(grid, minima, Rs, h0, layers):
    """Each type's ranges of existence, their ends located and classified."""
    types = sorted({t for H in grid for t in minima(H)[0]})
    out = []
    for t in types:
        present = [t in minima(H)[0] for H in grid]
        exists = lambda H, t=t: t in minima(H)[0]
        i = 0
        while i < len(grid):
            if not present[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(grid) and present[j + 1]:
                j += 1
            start, start_is = ((grid[0], "scan") if i == 0 else
                               _end(t, grid[i], grid[i - 1], exists, minima, Rs, h0, layers))
            end, end_is = ((grid[-1], "scan") if j == len(grid) - 1 else
                           _end(t, grid[j], grid[j + 1], exists, minima, Rs, h0, layers))
            out.append(Range(t, start, end, start_is, end_is))
            i = j + 1
    return out


def _end(t, inside, outside, exists, minima, Rs, h0, layers):
    """Where type t stops existing between the scan cells ``inside`` and ``outside``: a fold of its
    free-end family when a saddle of its kind is there to meet it, else a junction (bisection)."""
    a, b = _bisect(exists, inside, outside, COARSE)
    fold = _fold_on_family(t, inside, a, b, minima, Rs, h0, layers)
    if fold is not None:
        return fold, "fold"
    a, b = _bisect(exists, a, b, XTOL)
    return 0.5 * (a + b), "junction"


def _fold_on_family(t, inside, a, b, minima, Rs, h0, layers):
    """The fold where type t's minimum meets a saddle of its family, as the extremum of H(c) on
    the free-end family (module docstring), or None if no such saddle is found inside."""
    from scipy.optimize import minimize_scalar

    from eulag.shots.common import brentq
    step = b - inside
    for frac in (1e-3, 1e-2, 0.1, 0.5):
        H_in = a - frac * step
        best, bands = minima(H_in)
        if t not in best or best[t].deflected:
            return None
        m = best[t]
        param = (lambda x: x.R_c) if m.kind == "open" else (lambda x: x.h_top)
        saddles = [x for x in bands if x.kind == m.kind and x.morse_index == 1 and not x.deflected
                   and len(x.crossings) == len(m.crossings) and abs(param(x) - param(m)) < 0.1 * Rs]
        if saddles:
            break
    else:
        return None
    s = min(saddles, key=lambda x: abs(param(x) - param(m)))
    c_a, c_b = sorted((param(m) / Rs, param(s) / Rs))
    # past the fold, where no band of the family lands near c; the search may lose a close pair
    # of extremals up to ~1e-4 before the fold, so reach well beyond where it lost them
    direction = math.copysign(1.0, b - H_in)
    outs = [b + direction * max(3 * abs(b - H_in), d * Rs) for d in (2e-4, 2e-3)]

    def H_of(c):
        F = lambda H: _landing(m.kind, c, H / Rs, h0 / Rs, layers, Rs)
        fa = F(H_in)
        for H_out in outs:
            fb = F(H_out)
            if math.isfinite(fa) and math.isfinite(fb) and fa * fb < 0:
                return brentq(F, min(H_in, H_out), max(H_in, H_out), xtol=1e-15, rtol=1e-15)
        raise _NoBracket
    sign = 1.0 if b > inside else -1.0                   # the end of a range above: a maximum of H(c)
    pad = 1e-3 * (c_b - c_a)                             # off the two roots, where F(c, H_in) = 0
    try:
        found = minimize_scalar(lambda c: -sign * H_of(c), bounds=(c_a + pad, c_b - pad), method="bounded",
                                options={"xatol": 1e-12})
    except _NoBracket:
        return None
    return -sign * found.fun if found.success else None


class _NoBracket(Exception):
    pass


def _landing(kind, c, x, p, layers, Rs):
    """r_foot - R_s of the free-end shot with parameter c in the unit cell (x, p) with the layers
    scaled to R_s = 1 (NaN if it does not reach the floor)."""
    from eulag.shots.free_ends import FreeEndShot
    cell = Cell(x, surcharge=p, layers=tuple((h / Rs, mu) for h, mu in layers))
    shot = FreeEndShot(cell, kind, c, 1e-12, dense=False)
    return shot.residual if shot.ended == "foot" else math.nan


def _events(grid, minima, ranges):
    """Every change of the least-dissipation band's type between two scan cells, located."""
    from eulag.shots.common import brentq

    def least(H):
        best = minima(H)[0]
        t = min(best, key=lambda k: best[k].dissipation)
        return t, best[t]
    out = []
    for a, b in zip(grid[:-1], grid[1:]):
        (ta, _), (tb, _) = least(a), least(b)
        if ta == tb:
            continue
        end_a = min((r.end for r in ranges if r.type == ta and a <= r.end <= b), default=None)
        start_b = max((r.start for r in ranges if r.type == tb and a <= r.start <= b), default=None)
        side = 1e-7 * max(1.0, abs(b))
        lo = a if start_b is None else start_b + side
        hi = b if end_a is None else end_a - side
        gap = lambda H: minima(H)[0][ta].dissipation - minima(H)[0][tb].dissipation
        both = lambda H: ta in minima(H)[0] and tb in minima(H)[0]
        # the search may lose a minimum up to ~1e-4 before its fold: step in until both are seen
        for back in BACK_OFF:
            if end_a is None or lo >= hi or both(hi):
                break
            hi = end_a - back * side
        for back in BACK_OFF:
            if start_b is None or lo >= hi or both(lo):
                break
            lo = start_b + back * side
        if lo < hi and both(lo) and both(hi) and gap(lo) < 0 < gap(hi):
            H, what = brentq(gap, lo, hi, xtol=1e-14, rtol=1e-15), "equal dissipation"
        elif end_a is not None:
            H, what = end_a, [r.end_is for r in ranges if r.type == ta and r.end == end_a][0]
        elif start_b is not None:
            H, what = start_b, "junction"
        else:
            raise SolveError(f"the least-dissipation band changes from {ta} to {tb} between "
                             f"H = {a:.12g} and {b:.12g} without a located end")
        if what == "equal dissipation":        # both bands at the point itself
            before, after = minima(H)[0].get(ta), minima(H)[0].get(tb)
        else:                                  # the nearest bands the search sees on either side
            before, after = _nearest(minima, ta, H, -side), _nearest(minima, tb, H, side)
        out.append(Event(H=H, what=what, type_before=ta, type_after=tb, before=before, after=after))
    return out


def _nearest(minima, t, H, side):
    """The minimum of type t seen nearest to H on the side of ``side`` (the search may lose one
    up to ~1e-4 before a fold), or None."""
    for back in BACK_OFF:
        band = minima(H + back * side)[0].get(t)
        if band is not None:
            return band
    return None
