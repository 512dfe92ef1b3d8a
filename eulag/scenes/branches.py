"""Branches: every extremal of many cells, the open-closed transition, the phase diagram.

For the plain cell the open and the closed branch are each one curve (see
:class:`eulag.shots.scale_free.ScaleFreeShot`); the extremals of the cell
H/R_s = k are the points where that curve meets the ray w = k r through the
corner (0, H).  Both curves spiral into the corner cone r = sqrt(2) (H - h)
(H/R_s = 1/sqrt(2)), which is why several extremals coexist near
H/R_s ~ 0.7, with a fold of H/R_s at each turn.  Sweeps, the transition and
the effective exponent read the cached shots.

Under a load the transition moves with p = h0/R_s: see :func:`transition`.
In a two-layer cell :func:`layer_map` tells what the least-dissipation band
does over the friction contrast and the interface height.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Callable, Optional, Sequence, Tuple

import numpy as np

from eulag.equations import _rhs
from eulag.methods import reverse
from eulag.methods.family import FamilyMethod
from eulag.model import Band, Cell, SolveError, SolverStats, check_cell, check_Rs, check_rtol, check_surcharge
from eulag.scenes import parallel
from eulag.scenes.boundaries import band_behaviour
from eulag.shots import common, free_ends, loaded_branches, scale_free
from eulag.shots.common import brentq
from eulag.shots.scale_free import scale_free_shot

# ----------------------------------------------------------------- the transition

@dataclasses.dataclass(frozen=True)
class Transition:
    """The open-closed transition of the cell with slip radius Rs.

    ``H1`` is the lowest H with a stable cupola: the fold of the closed
    branch, or under a large enough load the junction, where the stable
    cupola's apex reaches the surface and the family goes on as open saddles
    (``H1_kind`` says which).  ``H2`` is the fold of the open branch (above it
    no open minimum), and ``H_star`` the Maxwell point where the two minima
    dissipate equally.  ``band_H1`` (closed) and ``band_H2`` (open) are the
    marginal bands there, ``bands_H_star`` the open and closed minima at
    H_star.  All lengths in the units of Rs; ``surcharge`` is h0.
    """
    Rs: float
    H1: float
    H2: float
    H_star: float
    band_H1: Band
    band_H2: Band
    bands_H_star: tuple
    surcharge: float = 0.0
    H1_kind: str = "fold"
    janssen_length: Optional[float] = None      # Janssen's lambda (None: the hydrostatic cell)


def _fold_band(kind, rtol):
    shot = scale_free_shot(kind, rtol)
    s = shot.folds[0]
    r_u, w_u = shot.sol(s)[:2]
    k = float(w_u / r_u)
    stats = SolverStats("family", 0, 0, 0.0, cached=True)
    band = scale_free.band_on_shot(kind, shot, Cell(k), s=s, stats=stats)
    # Exactly at the fold the Jacobi field vanishes at the bottom: marginal, not a saddle.
    return dataclasses.replace(band, morse_index=0, stable=True)


def transition(Rs: float = 1.0, surcharge: float = 0.0, rtol: Optional[float] = None, *, inner_radius: float = 0.0,
               wall_friction: Optional[float] = None, layers: Sequence[Tuple[float, float]] = (),
               H_range: Optional[Tuple[float, float]] = None, num: int = 40,
               progress: Optional[Callable[[int, int], None]] = None,
               janssen_length: Optional[float] = None) -> Any:
    """H1 < H_star < H2 of the first-order open-closed transition (scaled to Rs).

    The folds are the first stationary points of H/R_s = w/r along the
    scale-free shots (solve_ivp events on r**2 d(w/r)/ds); H_star is the root
    of D_open - D_closed on [H1, H2] (brentq).  With an inner cylinder
    (``inner_radius`` > 0, ``wall_friction``) the transition is from open bands
    to bands on the cylinder: a :class:`eulag.scenes.couette.WallTransition`.  With ``layers`` the
    interfaces stay at their heights as H rises over ``H_range`` (``num`` scan cells): a
    :class:`eulag.scenes.filling.LayeredTransition` with every change of the least-dissipation band.
    With a finite ``janssen_length`` (Janssen's pressure) the folds are found on the cells
    themselves (:func:`eulag.scenes.janssen.janssen_transition`); plain and loaded cells only.
    """
    if janssen_length is not None and janssen_length != math.inf:
        if layers or inner_radius or wall_friction is not None:
            raise ValueError("janssen_length: the transition under Janssen's pressure is computed for plain and "
                             "loaded cells (a layered or Couette cell under it is solved cell by cell: eulag.solve)")
        from eulag.scenes import janssen
        return janssen.janssen_transition(Rs, janssen_length, surcharge)
    if layers:
        if inner_radius or wall_friction is not None:
            raise ValueError("layers: the layered transition is for cells without an inner cylinder")
        from eulag.scenes import filling
        return filling.layered_transition(Rs, layers, surcharge, H_range=H_range, num=num, progress=progress)
    if inner_radius or wall_friction is not None:
        from eulag.scenes import couette
        return couette.wall_transition(Rs, inner_radius, wall_friction, surcharge, rtol)
    Rs = check_Rs(Rs)
    h0 = check_surcharge(surcharge, Rs)
    rtol = check_rtol(rtol, common.DEFAULT_RTOL)
    if h0 > 0:
        return _loaded_transition(Rs, h0 / Rs, max(rtol, LOADED_RTOL))
    b1, b2 = _fold_band("closed", rtol), _fold_band("open", rtol)
    H1, H2 = b1.H, b2.H
    family = FamilyMethod()
    # Stay strictly inside [H1, H2]: at the folds the marginal branch is degenerate.
    def gap(k):
        cell = Cell(k)
        return (family.minimum(cell, "open", rtol).bands[0].dissipation
                - family.minimum(cell, "closed", rtol).bands[0].dissipation)
    lo, hi = H1 + 1e-9, H2 - 1e-9
    k_star = brentq(gap, lo, hi, xtol=1e-15, rtol=1e-15)
    star = tuple(family.minimum(Cell(k_star), kind, rtol).bands[0] for kind in ("open", "closed"))
    return Transition(Rs=Rs, H1=H1 * Rs, H2=H2 * Rs, H_star=k_star * Rs, band_H1=b1.scaled(Rs),
                      band_H2=b2.scaled(Rs), bands_H_star=tuple(b.scaled(Rs) for b in star), surcharge=0.0)


# ----------------------------------------------------------------- branches under a load

#: Tolerance of the loaded cell's shots (regular ends: 1e-12 gives about 1e-12 in the folds).
LOADED_RTOL = 1e-12
branch_shot = loaded_branches.branch_shot


def _band_of_branch(p, kind, param, rtol, index=None):
    """The Band at a point of the branch (in its own cell, H/R_s = foot head - p)."""
    shot = branch_shot(p, kind, param, rtol)
    x = shot.foot_head - p
    cell = Cell(x, surcharge=p)
    if kind == "closed":
        param = x - param      # the apex depth below the surface -> its height h_top
    on_cell = free_ends.FreeEndShot(cell, kind, param, rtol)
    stats = SolverStats("reverse", 2, shot.nfev + on_cell.nfev, 0.0)
    band = on_cell.band(stats)
    if index is not None:
        band = dataclasses.replace(band, morse_index=index, stable=index == 0)
    return band


def _loaded_transition(Rs, p, rtol):
    c2 = loaded_branches.first_fold(p, "open", rtol)
    if c2 is None:
        raise SolveError(f"no fold of the open branch found at h0/Rs = {p:g}")
    band2 = _band_of_branch(p, "open", c2, rtol, index=0)
    d1 = loaded_branches.first_fold(p, "closed", rtol)
    H1_kind = "fold"
    if d1 is None:            # the stable cupolas reach the surface: the junction
        d1, H1_kind = 0.0, "junction"
    band1 = _band_of_branch(p, "closed", d1, rtol, index=0)
    H1, H2 = band1.H, band2.H
    star = None
    if H1 < H2:
        method = reverse.ReverseShooting()

        def minimum(x, kind):
            result = method.minimum(Cell(x, surcharge=p), kind, rtol)
            if not result.success:
                raise SolveError(f"no stable {kind} band at H/Rs = {x:.12g}, h0/Rs = {p:g}: {result.message}")
            return result.bands[0]
        gap = lambda x: minimum(x, "open").dissipation - minimum(x, "closed").dissipation
        span = H2 - H1
        x_star = brentq(gap, H1 + 1e-7 * span, H2 - 1e-7 * span, xtol=1e-14, rtol=1e-15)
        star = (x_star, (minimum(x_star, "open"), minimum(x_star, "closed")))
    H_star, bands_star = (star[0], star[1]) if star else (math.nan, ())
    return Transition(Rs=Rs, H1=H1 * Rs, H2=H2 * Rs, H_star=H_star * Rs, band_H1=band1.scaled(Rs),
                      band_H2=band2.scaled(Rs), bands_H_star=tuple(b.scaled(Rs) for b in bands_star),
                      surcharge=p * Rs, H1_kind=H1_kind)


def loaded_branch(p, kind, num=120, rtol=1e-8):
    """Samples of one branch at the load p = h0/R_s for plotting: H/R_s, R_c/R_s, h_top/R_s and the
    Morse index of each band, from the minimum's end inwards (R_c from 1 down; the apex depth from
    deep down to the junction).  One shot per sample (:func:`eulag.shots.loaded_branches.branch_shot`), only
    those that land on the disk's edge."""
    p = check_surcharge(p, 1.0)
    if kind not in ("open", "closed"):
        raise ValueError(f"kind must be 'open' or 'closed', not {kind!r}")
    return tuple(a.copy() for a in _loaded_branch(p, kind, int(num), float(rtol)))


@functools.lru_cache(maxsize=16)
def _loaded_branch(p, kind, num, rtol):
    grid = loaded_branches.branch_grid(kind, num)
    # the geometric grids are coarse near the folds: add even ones (R_c, and the apex depth)
    even = np.linspace(0.01, 0.99, num) if kind == "open" else np.linspace(0.005, 1.5, num)
    grid = np.unique(np.concatenate([grid, even]))[::-1]     # from the minimum's end inwards
    rows = []
    for param in grid:
        shot = branch_shot(p, kind, param, rtol)
        if shot.ended == "foot":
            H = shot.foot_head - p
            rows.append((H, param if kind == "open" else 0.0, H if kind == "open" else H - param,
                         shot.morse_index))
    H, R_c, h_top, index = (np.array(c) for c in zip(*rows))
    return H, R_c, h_top, index.astype(int)


def junction_load(rtol=LOADED_RTOL):
    """The load p_J = h0/R_s above which H1 is a junction, not a fold, and H1/R_s there.

    At p_J the closed branch's fold reaches the surface: the cupola whose apex
    touches the surface (apex depth 0) is marginal, d(H/R_s)/d(depth) = 0.
    That slope is one shot per load (:func:`eulag.shots.loaded_branches.branch_shot`), so p_J
    is its root by brentq (negative below p_J, where the fold lies deeper).  The bracket starts at
    p = 0.05: below about 0.02 the slope at depth 0 turns positive again, where a later fold of the
    spiralling branch (saddles only) reaches the surface."""
    slope = lambda p: branch_shot(p, "closed", 0.0, rtol).slope
    p_J = brentq(slope, 0.05, 1.0, xtol=1e-13, rtol=1e-14)
    return p_J, branch_shot(p_J, "closed", 0.0, rtol).foot_head - p_J


def phase_diagram(loads, rtol=None, progress=None, executor=None):
    """H1, H_star and H2 (R_s = 1) at each load p = h0/R_s in ``loads``: a list of Transition, in the
    order of ``loads``; on ``executor`` (any concurrent.futures.Executor) if given, with the same
    numbers (:mod:`eulag.scenes.parallel`)."""
    loads = [float(p) for p in loads]
    if executor is None:
        return parallel.map_in_order(lambda p: transition(1.0, p, rtol), loads, None, progress)
    return parallel.map_in_order(functools.partial(_portable_transition, rtol=rtol), loads, executor, progress)


def layered_phase_diagram(loads, layers, H_range=None, num=40, progress=None, executor=None):
    """The layered transition (:func:`eulag.scenes.filling.layered_transition`, R_s = 1) at each load p in
    ``loads``: per load, the rows (p, H, what, type before, type after, D before, D after) of every
    change of the least-dissipation band, in the order of ``loads`` (on ``executor`` if given)."""
    loads = [float(p) for p in loads]
    work = functools.partial(_layered_changes, layers=tuple(layers), H_range=H_range, num=num)
    return parallel.map_in_order(work, loads, executor, progress)


def _layered_changes(p, layers, H_range, num):
    from eulag.scenes import filling
    tr = filling.layered_transition(1.0, layers, p, H_range=H_range, num=num)
    dis = lambda b: math.nan if b is None else b.dissipation
    return [(p, e.H, e.what, e.type_before, e.type_after, dis(e.before), dis(e.after)) for e in tr.events]


def _portable_transition(p, rtol):
    return parallel.portable_fields(transition(1.0, p, rtol))


def effective_exponent(H, Rs=1.0, rtol=None):
    """alpha_eff = d ln(1 - R_c/R_s) / d ln(H/R_s) on the stable open branch, from derivatives.

    Along the scale-free open shot, deficit = 1 - 1/r and H/R_s = w/r, so
    alpha = [r_s / (r (r - 1))] / [w_s / w - r_s / r] with (r_s, w_s) the
    tangent (cos phi, -sin phi); in the series segment the same with x = w.
    """
    H, Rs, k = check_cell(H, Rs)
    rtol = check_rtol(rtol, common.DEFAULT_RTOL)
    _stable_or_raise("open", k, rtol)
    shot = scale_free_shot("open", rtol)
    x = shot.series_crossing("open", k)
    if x is not None:
        delta, slope, _ = _rhs.open_series(x)
        r = 1.0 + delta
        return (slope / (r * delta)) / (1.0 / x - slope / r)
    s = shot.crossings(k)[0]
    r, w, phi, _ = shot.sol(s)
    rs, ws = math.cos(phi), -math.sin(phi)
    return float((rs / (r * (r - 1.0))) / (ws / w - rs / r))


def _stable_or_raise(kind, k, rtol):
    result = FamilyMethod().minimum(Cell(k), kind, rtol)
    if not result.success:
        raise ValueError(f"H/Rs = {k:g} has no stable {kind} band (open minima exist up to H2)")
    return result.bands[0]


def sweep(ratios, rtol=None, executor=None):
    """Every extremal at each H/R_s in ``ratios`` (R_s = 1), traced on the cached family.

    All crossings of both scale-free shots are located together (one
    vectorised Newton iteration), not by a root search per ratio.  Returns a
    list (one entry per ratio) of bands sorted by dissipation.  On ``executor``
    the ratios go out in chunks, one or more per worker, and come back in
    order with the same numbers.
    """
    ks = np.array([check_cell(k, 1.0)[2] for k in ratios])
    if executor is not None:
        parallel.check_executor(executor)
        chunks = np.array_split(ks, max(1, min(ks.size, SWEEP_CHUNKS)))
        done = parallel.map_in_order(functools.partial(_portable_sweep, rtol=rtol), chunks, executor)
        return [bands for chunk in done for bands in chunk]
    rtol = check_rtol(rtol, common.DEFAULT_RTOL)
    out = [[] for _ in ks]
    cells = [Cell(k) for k in ks]
    for kind in ("open", "closed"):
        shot = scale_free_shot(kind, rtol)
        stats = SolverStats("family-sweep", 0, 0, 0.0, cached=True)
        for i, k in enumerate(ks):
            x = shot.series_crossing(kind, k)
            if x is not None:
                out[i].append(scale_free.band_on_shot(kind, shot, cells[i], x=x, stats=stats))
        for i, s in zip(*shot.crossings_many(ks)):
            out[i].append(scale_free.band_on_shot(kind, shot, cells[i], s=s, stats=stats))
    for bands in out:
        bands.sort(key=lambda b: b.dissipation)
    return out


#: Chunks of a parallel sweep (each a vectorised sweep of its own on the worker's cached family).
SWEEP_CHUNKS = 16


def extremals_at(k, surcharge=0.0, inner_radius=0.0, wall_friction=None, layers=(), portable=False):
    """Every band of the unit cell H/R_s = k (a loaded, layered or Couette sweep solves cell by cell)."""
    from eulag.methods import solvers
    bands = solvers.extremals(k, surcharge=surcharge, layers=layers, inner_radius=inner_radius,
                              wall_friction=wall_friction)
    return [parallel.portable(b) for b in bands] if portable else bands


def _portable_sweep(ks, rtol):
    return [[parallel.portable(b) for b in bands] for bands in sweep(ks, rtol)]


# ----------------------------------------------------------------- layered cells

def exact_contrasts(n):
    """n contrasts mu_2/mu_1 from 1/4 to 4, log-spaced, as powers of two (so 2 is 2.0, not exp(log 2))."""
    return [float(m) for m in np.exp2(np.linspace(-2.0, 2.0, n))]


def exact_linspace(a, b, n):
    """np.linspace(a, b, n) rounded to 12 significant digits (0.3, not 0.30000000000000004)."""
    return [float(f"{x:.12g}") for x in np.linspace(a, b, n)]


def layer_map(H, contrasts, fractions, Rs=1.0, progress=None, executor=None, surcharge=0.0, continue_rows=True):
    """The least-dissipation band of the two-layer cell (H, Rs, surcharge, layers=((f H, m),)) for
    every contrast m = mu_2/mu_1 and interface height fraction f = h_1/H.

    Returns rows (m, f, behaviour, band), contrast-major; on ``executor`` (any
    concurrent.futures.Executor) if given, in the same order with the same numbers.
    ``progress(done, total)`` counts cells.  Each contrast's row of cells is one run
    (:class:`eulag.Continuation`): a cell's search starts from its neighbour's in the row, where its
    certificate holds (the answers are independent solves', to the solve's tolerance);
    ``continue_rows=False`` searches every cell cold (what the bench compares with)."""
    fractions = [float(f) for f in fractions]
    rows = [float(m) for m in contrasts]
    Cell(H, Rs, surcharge)                                  # bad input fails here, before any work
    work = functools.partial(_layer_row, fractions=fractions, H=H, Rs=Rs, surcharge=surcharge,
                             portable=executor is not None, warm=bool(continue_rows))
    n = len(fractions)
    count = (lambda done, total: progress(done * n, total * n)) if progress else None
    return [cell for row in parallel.map_in_order(work, rows, executor, count) for cell in row]


def _layer_row(m, fractions, H, Rs, surcharge, portable, warm=True):
    """One contrast's cells of a layer map, each search continuing from the one before (``warm``)."""
    from eulag.methods import solvers
    from eulag.methods.continuation import Continuation
    run = Continuation() if warm else None
    out = []
    for f in fractions:
        band = solvers.solve(Cell(H, Rs, surcharge, layers=((f * H, m),)), continuation=run)
        out.append((m, f, band_behaviour(band), parallel.portable(band) if portable else band))
    return out


def layer_map_boundaries(H, rows, Rs=1.0, surcharge=0.0, progress=None):
    """The boundaries of a :func:`layer_map` (its ``rows``), root-found along the grid lines between
    cells of different behaviours (:mod:`eulag.scenes.boundaries`): a list of BoundaryPoint with x the
    contrast mu_2/mu_1 and y the interface height fraction h_1/H."""
    from eulag.scenes import boundaries
    xs = sorted({r[0] for r in rows})
    ys = sorted({r[1] for r in rows})
    labels = [[None] * len(ys) for _ in xs]
    for m, f, behaviour, _ in rows:
        labels[xs.index(m)][ys.index(f)] = behaviour
    cell_of = lambda m, f: Cell(H, Rs, surcharge, layers=((f * H, m),))
    return boundaries.map_boundaries(xs, ys, labels, cell_of, log_x=True, progress=progress)
