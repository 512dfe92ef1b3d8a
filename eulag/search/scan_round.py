"""A family's bookkeeping after each round of the scan, compiled by numba where it runs.

After a round of shots :func:`eulag.search.candidates._refine` merges each family's new points into
its scan (in order of the parameter), asks the slope bound which intervals it cannot clear
(:mod:`eulag.search.slope_bound`) and puts points towards the edges of the landed ranges: three
numpy steps a family and a round, each a few array operations.  :func:`family_round` does the three
in one compiled call, in the same operations and order (the same bits: the same scan, the same new
points), for a cold search (a warm one, which borrows a nearby cell's curvature, keeps the numpy
steps).
"""
from __future__ import annotations

import numpy as np

from eulag.search import slope_bound
from eulag.shots import compiled


def _family_round(p_old, F_old, S_old, p_new, F_new, S_new, breaks, unclear_too, edges_too, edge_points,
                  fractions, none, out_p, out_F, out_S, pts):
    """Rows of ``out_p``/``out_F``/``out_S``: the family's scan with the new points merged in order of
    the parameter (a stable sort, as Family.add's); ``pts``: the midpoints of the intervals the slope
    bound cannot clear (``unclear_too``), then the points towards each edge of a landed range
    (``edges_too``: ``edge_points`` evenly inside each interval where a landed shot neighbours one
    astray), as candidates._uncertain and candidates._edges make them.  Returns how many points."""
    n_old, n_new = p_old.size, p_new.size
    n = n_old + n_new
    p_all, F_all, S_all = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n_old):
        p_all[i], F_all[i], S_all[i] = p_old[i], F_old[i], S_old[i]
    for i in range(n_new):
        p_all[n_old + i], F_all[n_old + i], S_all[n_old + i] = p_new[i], F_new[i], S_new[i]
    order = np.argsort(p_all, kind="mergesort")
    for i in range(n):
        out_p[i], out_F[i], out_S[i] = p_all[order[i]], F_all[order[i]], S_all[order[i]]
    k = 0
    if unclear_too and n >= 2:
        flagged = np.empty(n - 1, dtype=np.bool_)
        _unclear(out_p[:n], out_F[:n], out_S[:n], breaks, none, none, fractions, flagged)
        for i in range(n - 1):
            if flagged[i]:
                pts[k] = 0.5 * (out_p[i] + out_p[i + 1])
                k += 1
    if edges_too:
        for i in range(n - 1):
            if np.isfinite(out_F[i]) != np.isfinite(out_F[i + 1]):
                a, b = out_p[i], out_p[i + 1]
                if b - a > 1e-13 * max(1.0, abs(a)):
                    for q in range(1, edge_points + 1):
                        pts[k] = a + (b - a) * float(q) / float(edge_points + 1)
                        k += 1
    return k


_unclear = None
_bound = None


def _kernel():
    global _bound, _unclear
    if _bound is None:
        import numba
        _unclear = slope_bound._kernel()
        _bound = numba.njit(cache=True, error_model="numpy")(_family_round)
    return _bound


def family_round(fam, params, value, slope, breaks, unclear_too, edges_too, edge_points, fractions):
    """(params, F, F') of the family ``fam`` (a candidates.Family) with the new points merged, and the
    points it asks for next, as a list; None where the compiled path does not run (the numpy
    steps then do)."""
    if not compiled.enabled():
        return None
    if fam.params is None:
        old = _NONE, _NONE, _NONE
    else:
        old = fam.params, fam.value, fam.slope
    n = old[0].size + params.size
    out_p, out_F, out_S = np.empty(n), np.empty(n), np.empty(n)
    pts = np.empty(max(n - 1, 0) * (1 + edge_points))
    k = _kernel()(*(np.ascontiguousarray(a, dtype=float) for a in old + (params, value, slope)),
                  np.asarray(breaks, dtype=float).reshape(-1), bool(unclear_too), bool(edges_too), int(edge_points),
                  fractions, _NONE, out_p, out_F, out_S, pts)
    return out_p, out_F, out_S, pts[:k].tolist()


_NONE = np.zeros(0)
