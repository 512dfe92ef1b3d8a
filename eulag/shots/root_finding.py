"""Root finding beside the shots: scipy's brentq, and the brackets of a sampled function refined
until no root can hide between two samples.

:func:`bracketed_roots` brackets every sign change of a function sampled on a grid
(:func:`_param_grid` clusters a free-end parameter's grid towards its ends) and refines the
brackets near the edges and where the samples say a close pair of roots may hide
(:func:`_refine`).  The scan of a free-end family built on it is
:class:`eulag.shots.free_ends._RootFinder`.
"""
from __future__ import annotations

import functools
import math

import numpy as np


def _param_grid(kind, cell, n, uniform=0):
    """Scan values of the free-end parameter, clustered (logistically) towards both ends of its
    range, with ``uniform`` more evenly spaced over the middle."""
    frac = _fractions(n, uniform)
    return frac if kind == "open" else cell.H * frac       # R_c in (0, 1); h_top in (0, H)


@functools.lru_cache(maxsize=16)
def _fractions(n, uniform):
    """The fractions of :func:`_param_grid`'s range (read-only, shared)."""
    z = np.linspace(-18.0, 18.0, n)
    frac = 1.0 / (1.0 + np.exp(-z))
    if uniform:
        frac = np.union1d(frac, np.linspace(0.0, 1.0, uniform + 2)[1:-1])
    frac.flags.writeable = False
    return frac


def bracketed_roots(shoot, grid, landed="foot", edges=0):
    """Every root of a shot's residual that a scan brackets: sign changes between consecutive
    shots that ended ``landed``, each refined by Newton with the shot's slope.

    ``shoot(param, loose)`` returns a shot with ``param``, ``ended``, ``residual``, ``slope``;
    loose shots are for the scan.  ``edges`` > 0: where a landed shot neighbours one that went
    astray (in a layered cell, past a critical angle), bisect ``edges`` times towards the edge of
    the landed range, so that a root between the last landed grid point and that edge is
    bracketed too."""
    shots = [shoot(p, True) for p in grid]
    more = []
    for left, right in zip(shots, shots[1:]) if edges else ():
        if (left.ended == landed) == (right.ended == landed):
            continue
        good, astray = (left, right) if left.ended == landed else (right, left)
        for _ in range(edges):
            mid = shoot(0.5 * (good.param + astray.param), True)
            if mid.ended == landed:
                more.append(mid)
                good = mid
            else:
                astray = mid
    if more:
        shots = sorted(shots + more, key=lambda shot: shot.param)
    roots = []
    for left, right in zip(shots, shots[1:]):
        if left.ended != landed or right.ended != landed:
            continue
        if left.residual == 0.0:
            roots.append(left)
        elif left.residual * right.residual < 0:
            roots.append(_refine(shoot, landed, left.param, right.param, left.residual, right.residual))
    return [r for r in roots if r is not None]


def _refine(shoot, landed, a, b, fa, fb):
    """Newton with the shot's slope, safeguarded by the bracket [a, b]; the converged shot."""
    t = a - fa * (b - a) / (fb - fa)
    shot = None
    for _ in range(60):
        shot = shoot(t, False)
        if shot.ended != landed:
            return None                       # a gap inside the bracket: no band here
        f = shot.residual
        if (f > 0) == (fa > 0):
            a, fa = t, f
        else:
            b, fb = t, f
        new = t - f / shot.slope if shot.slope else math.nan
        if not min(a, b) < new < max(a, b):
            new = 0.5 * (a + b)
        if f == 0.0 or abs(new - t) <= 1e-14 * max(1.0, abs(t)):
            return shot
        t = new
    return shot
