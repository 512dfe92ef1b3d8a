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

import functools
import time

from . import shooting
from .model import SolveError, SolverStats, check_cell, check_rtol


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


METHODS = {
    "family": FamilyMethod,
    "reverse": shooting.ReverseShooting,
    "forward": shooting.ForwardShooting,
}
DEFAULT_METHOD = "family"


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
    method : {'family', 'reverse', 'forward'}, optional
        ``family`` (default) reuses the cached scale-free shots; ``reverse``
        integrates them afresh for this cell; ``forward`` shoots from (Rs, 0).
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
    """The band of least dissipation in the cell (H, Rs): ``extremals(...)[0]``.

    Examples
    --------
    >>> import eulag
    >>> band = eulag.solve(0.3)
    >>> band.kind, round(band.R_c, 6)
    ('open', 0.952783)
    """
    return extremals(H, Rs, method=method, rtol=rtol)[0]
