"""The scan's slope bound on every interval of a family at once, compiled by numba where it runs.

:func:`eulag.search.candidates._uncertain` asks, for each interval between two landed scan points
of one sign, whether F can reach zero inside it when ``|F''|`` is at most the curvature bound K:
the lower bounds of ``sign F`` from either end, F + F' x - K x**2 / 2, are read at 17 points of the
interval.  Its numpy form builds a (17, intervals) array for each of them on every call, a few
hundred calls a solve; :func:`unclear` runs the same operations interval by interval in
compiled code, in the same order (the same bits: the same intervals are flagged), a nearby cell's
curvature bound included (a warm search's).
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


def _curvature_floor(q, dd, p, out):
    """out[i]: a nearby cell's curvature bound on the interval (p[i], p[i+1]), as
    :func:`eulag.search.candidates._curvature_floor` makes it from that cell's params ``q`` and
    divided differences ``dd`` (np.fmax.reduceat over the near intervals from the one holding each
    node to the one holding the next, the last to the end of ``dd``, as reduceat does)."""
    n, m = p.size, dd.size
    start = np.empty(n, dtype=np.int64)
    for i in range(n):
        start[i] = min(max(np.searchsorted(q, p[i], side="right") - 1, 0), m - 1)
    span = np.empty(n - 1)
    for i in range(n - 1):
        a, b = start[i], (start[i + 1] if i < n - 2 else m)
        v = dd[a]
        for j in range(a + 1, b):
            v = _fmax(v, dd[j])
        span[i] = _fmax(v, dd[start[i + 1]])
    for i in range(n - 1):
        left = span[i - 1] if i > 0 else np.nan
        right = span[i + 1] if i < n - 2 else np.nan
        out[i] = 2.0 * _fmax(_fmax(left, span[i]), right)


def _unclear(p, F, d, breaks, q, near_dd, fractions, out):
    """out[i]: whether the interval (p[i], p[i+1]) is one the bound cannot clear (see the module);
    (q, near_dd): a nearby cell's scan of the family whose curvature counts too (none if q.size < 2)."""
    n = p.size - 1
    K_floor = np.empty(n if q.size >= 2 else 0)
    if q.size >= 2:
        _curvature_floor(q, near_dd, p, K_floor)
    dd = np.empty(n + 2)
    dd[0] = dd[n + 1] = np.nan
    for i in range(n):
        width = p[i + 1] - p[i]
        dd[i + 1] = abs(d[i + 1] - d[i]) / width
        for b in breaks:                   # the jump of F' across a kink is no curvature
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
    global _bound, _fmax, _curvature_floor
    if _bound is None:
        import numba
        jit = numba.njit(cache=True, error_model="numpy")     # IEEE division, as numpy
        _fmax = jit(_fmax)
        _curvature_floor = jit(_curvature_floor)
        _bound = jit(_unclear)
    return _bound


def unclear(p, F, d, breaks, near, fractions):
    """The intervals of the scan (p, F, F') that the slope bound cannot clear, as a boolean array;
    ``breaks``: the kinks, where no interval is cleared and the curvature is not read; ``near``: a
    nearby cell's (params, divided differences of F') whose curvature bound counts too
    (:func:`eulag.search.candidates._near_curvature`), or None.  None where the compiled path does
    not run (the caller's numpy form then does)."""
    if not compiled.enabled():
        return None
    q, near_dd = (_NONE, _NONE) if near is None else near
    out = np.empty(p.size - 1, dtype=np.bool_)
    _kernel()(np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(F, dtype=float),
              np.ascontiguousarray(d, dtype=float), np.asarray(breaks, dtype=float).reshape(-1),
              np.ascontiguousarray(q, dtype=float),
              np.ascontiguousarray(near_dd, dtype=float), fractions, out)
    return out


_NONE = np.zeros(0)
