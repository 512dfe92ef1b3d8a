"""Branches: every extremal of every cell, from the two scale-free shots.

The open and the closed branch are each one curve (see
:class:`eulag.shooting.ScaleFreeShot`); the extremals of the cell
H/R_s = k are the points where that curve meets the ray w = k r through the
corner (0, H).  Both curves spiral into the corner cone r = sqrt(2) (H - h)
(H/R_s = 1/sqrt(2)), which is why several extremals coexist near
H/R_s ~ 0.7, with a fold of H/R_s at each turn.

The default method, ``family``, computes the two shots once per process
(and per rtol) and finds crossings on their dense output.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np
from scipy.optimize import brentq

from . import collocation, direct, shooting
from .model import Band, SolveError, SolverStats, check_cell, check_positive, check_rtol


@functools.lru_cache(maxsize=8)
def scale_free_shot(kind, rtol=shooting.DEFAULT_RTOL):
    """The cached scale-free regular band of ``kind`` ('open' or 'closed')."""
    t0 = time.perf_counter()
    shot = shooting.ScaleFreeShot(kind, rtol)
    shot.seconds = time.perf_counter() - t0
    return shot


class FamilyMethod:
    """Crossings of the cached scale-free shots with w = k r (the default)."""
    name = "family"
    default_rtol = shooting.DEFAULT_RTOL

    def extremals(self, k, rtol):
        bands = []
        for kind in ("open", "closed"):
            t0 = time.perf_counter()
            cached = scale_free_shot.cache_info().currsize
            shot = scale_free_shot(kind, rtol)
            fresh = scale_free_shot.cache_info().currsize > cached
            x = shot.series_crossing(k)
            crossings = shot.crossings(k)
            stats = SolverStats(self.name, int(fresh), shot.nfev if fresh else 0,
                                time.perf_counter() - t0, cached=not fresh)
            if x is not None:
                bands.append(shooting.band_on_shot(shot, k, x=x, stats=stats))
            bands += [shooting.band_on_shot(shot, k, s=s, stats=stats) for s in crossings]
        return bands


    def minimum(self, kind, k, rtol):
        bands = [b for b in self.extremals(k, rtol) if b.kind == kind and b.stable]
        return bands[0] if bands else None


def _forward(ivp_method):
    return lambda: shooting.ForwardShooting(ivp_method)


METHODS = {
    "family": FamilyMethod,
    "reverse": shooting.ReverseShooting,
    "forward": shooting.ForwardShooting,
    "forward-RK45": _forward("RK45"),
    "forward-LSODA": _forward("LSODA"),
    "forward-Radau": _forward("Radau"),
    "bvp": collocation.Collocation,
    "direct-gradient": direct.DirectGradient,
    "direct-random": direct.DirectRandom,
}
DEFAULT_METHOD = "reverse"


def get_method(method):
    """The method object for a name (None = default); ValueError naming ``method`` otherwise."""
    if method is None:
        method = DEFAULT_METHOD
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, not {method!r}")
    return METHODS[method]()


def extremals(H, Rs=1.0, method=None, rtol=None):
    """Every extremal band of the cell (H, Rs), sorted by dissipation.

    Parameters
    ----------
    H, Rs : float
        Filling height and slip radius; 1e-3 <= H/Rs <= 100.
    method : str, optional
        One of :data:`METHODS`.  ``reverse`` (default) integrates the
        scale-free shots from the singular ends for this cell; ``family``
        reuses shots cached for the process; ``forward`` (DOP853) and
        ``forward-RK45/LSODA/Radau`` shoot from (Rs, 0); ``bvp`` is
        scipy's solve_bvp; ``direct-gradient`` and ``direct-random``
        minimise the discretised D (one minimum, resolution from rtol).
    rtol : float, optional
        Relative tolerance of the integrator (default: the method's).

    Returns
    -------
    list of Band
        Open and closed extremals, least dissipation first.  Near
        H/Rs = 1/sqrt(2) there are infinitely many; those with top radius or
        apex depth above 1e-9 Rs are returned.

    Raises
    ------
    ValueError
        For bad input, naming the argument.
    SolveError
        When the method finds no extremal.
    """
    H, Rs, k = check_cell(H, Rs)
    solver = get_method(method)
    rtol = check_rtol(rtol, solver.default_rtol)
    bands = solver.extremals(k, rtol)
    if not bands:
        raise SolveError(f"{solver.name}: no extremal found at H/Rs = {k:g} (rtol={rtol:g})")
    bands.sort(key=lambda b: b.dissipation)
    return [b.scaled(Rs) for b in bands] if Rs != 1.0 else bands


def solve(H, Rs=1.0, method=None, rtol=None):
    """The band of least dissipation in the cell (H, Rs).

    It is a local minimum, so only the minimum of each kind is computed
    (``method.minimum``; for the default this stops each shot at its first
    crossing) and the one with the smaller D is returned.  Parameters and
    errors as for :func:`extremals`.

    Examples
    --------
    >>> import eulag
    >>> band = eulag.solve(0.3)
    >>> band.kind, round(band.R_c, 6)
    ('open', 0.952783)
    """
    H, Rs, k = check_cell(H, Rs)
    solver = get_method(method)
    rtol = check_rtol(rtol, solver.default_rtol)
    minima = [b for b in (solver.minimum(kind, k, rtol) for kind in ("open", "closed")) if b is not None]
    if not minima:
        raise SolveError(f"{solver.name}: no minimum of either kind found at H/Rs = {k:g} (rtol={rtol:g})")
    best = min(minima, key=lambda b: b.dissipation)
    return best.scaled(Rs) if Rs != 1.0 else best


# ----------------------------------------------------------------- the transition

@dataclasses.dataclass(frozen=True)
class Transition:
    """The open-closed transition of the cell with slip radius Rs.

    ``H1`` is the fold of the closed branch (below it no closed minimum),
    ``H2`` the fold of the open branch (above it no open minimum), and
    ``H_star`` the Maxwell point where the two minima dissipate equally.
    ``band_H1`` (closed) and ``band_H2`` (open) are the marginal bands at the
    folds, ``bands_H_star`` the open and closed minima at H_star.
    """
    Rs: float
    H1: float
    H2: float
    H_star: float
    band_H1: Band
    band_H2: Band
    bands_H_star: tuple


def _fold_band(kind, rtol):
    shot = scale_free_shot(kind, rtol)
    s = shot.folds[0]
    r_u, w_u = shot.sol(s)[:2]
    k = float(w_u / r_u)
    stats = SolverStats("family", 0, 0, 0.0, cached=True)
    band = shooting.band_on_shot(shot, k, s=s, stats=stats)
    # Exactly at the fold the Jacobi field vanishes at the bottom: marginal, not a saddle.
    return dataclasses.replace(band, morse_index=0, stable=True)


def transition(Rs=1.0, rtol=None):
    """H1 < H_star < H2 of the first-order open-closed transition (scaled to Rs).

    The folds are the first stationary points of H/R_s = w/r along the
    scale-free shots (solve_ivp events on r**2 d(w/r)/ds); H_star is the root
    of D_open - D_closed on [H1, H2] (brentq).
    """
    Rs = check_positive("Rs", Rs)
    rtol = check_rtol(rtol, shooting.DEFAULT_RTOL)
    b1, b2 = _fold_band("closed", rtol), _fold_band("open", rtol)
    H1, H2 = b1.H, b2.H
    # Stay strictly inside [H1, H2]: at the folds the marginal branch is degenerate.
    def gap(k):
        bands = FamilyMethod().extremals(k, rtol)
        minimum = lambda kind: next(b for b in bands if b.kind == kind and b.stable)
        return minimum("open").dissipation - minimum("closed").dissipation
    lo, hi = H1 + 1e-9, H2 - 1e-9
    k_star = brentq(gap, lo, hi, xtol=1e-15, rtol=1e-15)
    star = tuple(FamilyMethod().minimum(kind, k_star, rtol) for kind in ("open", "closed"))
    return Transition(Rs=Rs, H1=H1 * Rs, H2=H2 * Rs, H_star=k_star * Rs, band_H1=b1.scaled(Rs),
                      band_H2=b2.scaled(Rs), bands_H_star=tuple(b.scaled(Rs) for b in star))


def effective_exponent(H, Rs=1.0, rtol=None):
    """alpha_eff = d ln(1 - R_c/R_s) / d ln(H/R_s) on the stable open branch, from derivatives.

    Along the scale-free open shot, deficit = 1 - 1/r and H/R_s = w/r, so
    alpha = [r_s / (r (r - 1))] / [w_s / w - r_s / r] with (r_s, w_s) the
    tangent (cos phi, -sin phi); in the series segment the same with x = w.
    """
    H, Rs, k = check_cell(H, Rs)
    rtol = check_rtol(rtol, shooting.DEFAULT_RTOL)
    _stable_or_raise("open", k, rtol)
    shot = scale_free_shot("open", rtol)
    x = shot.series_crossing(k)
    if x is not None:
        delta, slope, _ = shooting._rhs.open_series(x)
        r = 1.0 + delta
        return (slope / (r * delta)) / (1.0 / x - slope / r)
    s = shot.crossings(k)[0]
    r, w, phi, _ = shot.sol(s)
    rs, ws = math.cos(phi), -math.sin(phi)
    return float((rs / (r * (r - 1.0))) / (ws / w - rs / r))


def _stable_or_raise(kind, k, rtol):
    band = FamilyMethod().minimum(kind, k, rtol)
    if band is None:
        raise ValueError(f"H/Rs = {k:g} has no stable {kind} band (open minima exist up to H2)")
    return band


def sweep(ratios, rtol=None):
    """Every extremal at each H/R_s in ``ratios`` (R_s = 1), traced on the cached family.

    All crossings of both scale-free shots are located together (one
    vectorised Newton iteration), not by a root search per ratio.  Returns a
    list (one entry per ratio) of bands sorted by dissipation.
    """
    ks = np.array([check_cell(k, 1.0)[2] for k in ratios])
    rtol = check_rtol(rtol, shooting.DEFAULT_RTOL)
    out = [[] for _ in ks]
    for kind in ("open", "closed"):
        shot = scale_free_shot(kind, rtol)
        stats = SolverStats("family-sweep", 0, 0, 0.0, cached=True)
        for i, k in enumerate(ks):
            x = shot.series_crossing(k)
            if x is not None:
                out[i].append(shooting.band_on_shot(shot, k, x=x, stats=stats))
        for i, s in zip(*shot.crossings_many(ks)):
            out[i].append(shooting.band_on_shot(shot, ks[i], s=s, stats=stats))
    for bands in out:
        bands.sort(key=lambda b: b.dissipation)
    return out
