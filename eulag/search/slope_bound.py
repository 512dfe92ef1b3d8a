"""The scan's slope bound on every interval of a family at once, compiled by numba where it runs.

:func:`eulag.search.candidates._uncertain` asks, for each interval between two landed scan points
of one sign, whether F can reach zero inside it when ``|F''|`` is at most the curvature bound K:
the lower bounds of ``sign F`` from either end, F + F' x - K x**2 / 2, are read at 17 points of the
interval.  Its numpy form builds a (17, intervals) array for each of them on every call, a few
hundred calls a solve; :func:`unclear` runs the same operations interval by interval in
compiled code, in the same order (the same bits: the same intervals are flagged).
"""
from __future__ import annotations

import numpy as np

from eulag.shots import compiled


def _fmax(a, b):
    """np.fmax: the larger, NaN only where both are."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a >= b else b


def _unclear(p, F, d, breaks, kinked_curvature, K_floor, fractions, out):
    """out[i]: whether the interval (p[i], p[i+1]) is one the bound cannot clear (see the module)."""
    n = p.size - 1
    dd = np.empty(n + 2)
    dd[0] = dd[n + 1] = np.nan
    for i in range(n):
        width = p[i + 1] - p[i]
        dd[i + 1] = abs(d[i + 1] - d[i]) / width
        if kinked_curvature:
            # a warm scan's coarser grid: the jump of F' across a kink is no curvature
            for b in breaks:
                if p[i] < b < p[i + 1]:
                    dd[i + 1] = np.nan
    for i in range(n):
        out[i] = False
        if not (np.isfinite(F[i]) and np.isfinite(F[i + 1]) and F[i] * F[i + 1] > 0):
            continue
        width = p[i + 1] - p[i]
        if not width > 1e-12 * max(1.0, abs(p[i])):
            continue
        across = False
        for b in breaks:                   # F has a kink there: no slope bound across it
            if p[i] < b < p[i + 1]:
                across = True
        if across:
            continue
        K = 2.0 * _fmax(_fmax(dd[i], dd[i + 1]), dd[i + 2])
        if K_floor.size:
            K = _fmax(K, K_floor[i])
        sign = 1.0 if F[i] > 0 else -1.0
        cleared = True
        for f in fractions:
            x = f * width
            rest = width - x
            lower_a = sign * F[i] + sign * d[i] * x - 0.5 * K * x * x
            lower_b = sign * F[i + 1] - sign * d[i + 1] * rest - 0.5 * K * (rest * rest)
            # np.maximum and np.min propagate NaN: a NaN bound clears nothing
            if lower_a != lower_a or lower_b != lower_b or not (lower_a > 0 or lower_b > 0):
                cleared = False
                break
        out[i] = not cleared


_bound = None


def _kernel():
    global _bound, _fmax
    if _bound is None:
        import numba
        jit = numba.njit(cache=True, error_model="numpy")     # IEEE division, as numpy
        _fmax = jit(_fmax)
        _bound = jit(_unclear)
    return _bound


def unclear(p, F, d, breaks, kinked_curvature, K_floor, fractions):
    """The intervals of the scan (p, F, F') that the slope bound cannot clear, as a boolean array;
    ``breaks``: the kinks no interval is cleared across, and, where ``kinked_curvature``, where the
    curvature is not read; ``K_floor``: a nearby cell's curvature bound on each interval (or none);
    None where the compiled path does not run (the caller's numpy form then does)."""
    if not compiled.enabled():
        return None
    out = np.empty(p.size - 1, dtype=np.bool_)
    _kernel()(np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(F, dtype=float),
              np.ascontiguousarray(d, dtype=float), np.asarray(breaks, dtype=float).reshape(-1),
              bool(kinked_curvature), np.ascontiguousarray(K_floor, dtype=float), fractions, out)
    return out
