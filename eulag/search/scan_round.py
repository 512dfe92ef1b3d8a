"""A family's bookkeeping after each round of the scan, compiled by numba where it runs.

After a round of shots :func:`eulag.search.candidates._refine` merges each family's new points into
its scan (in order of the parameter), asks the slope bound which intervals it cannot clear
(:mod:`eulag.search.slope_bound`) and puts points towards the edges of the landed ranges: three
numpy steps a family and a round, each a few array operations.  :func:`family_round` does the three
in one compiled call, in the same operations and order (the same bits: the same scan, the same new
points), a warm search's too (its nearby cell's curvature bound, and no more points in an edge's
interval already as narrow as the cold search makes it).
"""
from __future__ import annotations

import numpy as np

from eulag.search import slope_bound
from eulag.shots import compiled


def _family_round(p_old, F_old, S_old, p_new, F_new, S_new, breaks, unclear_too, edges_too, edge_points,
                  fractions, near_q, near_dd, grid, narrow, out_p, out_F, out_S, pts):
    """Rows of ``out_p``/``out_F``/``out_S``: the family's scan with the new points merged in order of
    the parameter (a stable sort, as Family.add's); ``pts``: the midpoints of the intervals the slope
    bound cannot clear (``unclear_too``; a warm search's nearby scan (``near_q``, ``near_dd``) bounds
    the curvature too), then the points towards each edge of a landed range (``edges_too``:
    ``edge_points`` evenly inside each interval where a landed shot neighbours one astray, none in
    one already ``narrow`` times the spacing of the cold ``grid`` there, where a grid is given), as
    candidates._uncertain and candidates._edges make them.  Returns (how many points, how many of
    them the slope bound's)."""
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
        _unclear(out_p[:n], out_F[:n], out_S[:n], breaks, near_q, near_dd, fractions, flagged)
        for i in range(n - 1):
            if flagged[i]:
                pts[k] = 0.5 * (out_p[i] + out_p[i + 1])
                k += 1
    k_unclear = k
    if edges_too:
        for i in range(n - 1):
            if np.isfinite(out_F[i]) != np.isfinite(out_F[i + 1]):
                a, b = out_p[i], out_p[i + 1]
                if grid.size > 1:                     # candidates._Spacing(grid)(a)
                    g = min(max(np.searchsorted(grid, a) - 1, 0), grid.size - 2)
                    if b - a <= (grid[g + 1] - grid[g]) * narrow:
                        continue
                if b - a > 1e-13 * max(1.0, abs(a)):
                    for q in range(1, edge_points + 1):
                        pts[k] = a + (b - a) * float(q) / float(edge_points + 1)
                        k += 1
    return k, k_unclear


_unclear = None
_bound = None


def _kernel():
    global _bound, _unclear
    if _bound is None:
        import numba
        _unclear = slope_bound._kernel()
        _bound = numba.njit(cache=True, error_model="numpy")(_family_round)
    return _bound


def family_round(fam, params, value, slope, breaks, unclear_too, edges_too, edge_points, fractions, near=None,
                 grid=None, narrow=0.0):
    """(params, F, F') of the family ``fam`` (a candidates.Family) with the new points merged, the
    points it asks for next, as a list, and of them those the slope bound asks for; None where the
    compiled path does not run (the numpy steps then do).  A warm search's ``near`` (the nearby
    scan as candidates._near_curvature gives it, or None), ``grid`` (the cold grid whose spacing
    an edge's interval is measured by) and ``narrow`` (the fraction of it that needs no more
    points) as :func:`_family_round` takes them."""
    if not compiled.enabled():
        return None
    near_q, near_dd = (_NONE, _NONE) if near is None else near
    if fam.params is None:
        old = _NONE, _NONE, _NONE
    else:
        old = fam.params, fam.value, fam.slope
    n = old[0].size + params.size
    out_p, out_F, out_S = np.empty(n), np.empty(n), np.empty(n)
    pts = np.empty(max(n - 1, 0) * (1 + edge_points))
    k, k_unclear = _kernel()(*(np.ascontiguousarray(a, dtype=float) for a in old + (params, value, slope)),
                             np.asarray(breaks, dtype=float).reshape(-1), bool(unclear_too), bool(edges_too),
                             int(edge_points), fractions, np.ascontiguousarray(near_q, dtype=float),
                             np.ascontiguousarray(near_dd, dtype=float), _NONE if grid is None else grid, float(narrow),
                             out_p, out_F, out_S, pts)
    pts = pts[:k].tolist()
    return out_p, out_F, out_S, pts, pts[:k_unclear]


_NONE = np.zeros(0)
