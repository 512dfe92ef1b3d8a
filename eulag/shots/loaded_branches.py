"""A loaded cell's branches at a fixed load: the walk along a branch to its first fold.

Under a surcharge h0 = p R_s the bands of one kind form a branch parametrised by the free end;
shots in an auxiliary tall cell (:data:`BRANCH_H`) stop at r = R_s and give H/R_s along the
branch (:func:`branch_shot`).  :func:`branch_walk` follows it on loose shots, :func:`first_fold`
locates its fold, and :func:`stable_branch_root` finds the stable band of a cell on it.
"""
from __future__ import annotations

import collections
import functools
import math

import numpy as np

from eulag.shots import compiled, refraction
from eulag.shots.common import brentq
from eulag.shots.free_ends import FreeEndShot, surface_start
from eulag.shots.refraction import TINY_LOAD, foot_slope

#: H of the auxiliary cell in which shots are stopped at r = R_s (branches at a fixed load).
BRANCH_H = 100.0


def branch_grid(kind, n=60):
    """Free-end parameters from the minimum's end of a branch inwards: R_c from 1 down, or the
    apex depth below the surface from deep down to the junction (0)."""
    if kind == "open":
        return 1.0 / (1.0 + np.exp(-np.linspace(16.0, -12.0, n)))
    return np.append(np.geomspace(60.0, 1e-9, n - 1), 0.0)


def branch_shot(p, kind, param, rtol, loose=False, count=None):
    """The band of the family at load p = h0/R_s with free-end parameter ``param``, stopped at r = R_s.

    ``param`` is R_c (open) or the apex depth below the surface (closed; 0 at
    the junction, where the apex touches the surface).  The cell it belongs to
    has H/R_s = ``shot.foot_head - p``; ``shot.slope`` is d(H/R_s)/d(param)
    (0 at a fold), ``shot.morse_index`` its stability; ``count(shot)``, if given, counts it.
    No dense output: a band's profile is shot again, densely, when first drawn.
    """
    aux = _aux_cell(p)
    value = param if kind == "open" else BRANCH_H - param
    shot = FreeEndShot(aux, kind, float(value), 1e-7 if loose else rtol, to_radius=True, dense=False)
    if count is not None:
        count(shot)
    if kind == "closed":
        shot.slope = -shot.slope if math.isfinite(shot.slope) else shot.slope   # d/d(depth) = -d/d(h_top)
    shot.branch_param = float(param)
    return shot


def _plain_cell(k):
    """The plain cell of height k for the scale-free family, whose shots reach any k (the plain
    cell of height H + h0 may lie past the range accepted as input)."""
    from eulag.model import Cell
    return Cell(k) if k <= 100.0 else Cell._beyond_range(k)


@functools.lru_cache(maxsize=64)
def _aux_cell(p):
    from eulag.model import Cell
    return Cell(BRANCH_H, surcharge=p)


def fold_on_branch(p, kind, a, b, rtol, count=None, loose=False):
    """The free-end parameter in [a, b] where H/R_s is stationary along the branch at load p (a fold);
    with ``loose``, on loose shots to 1e-10: H/R_s is stationary there, so the loose fold's H/R_s is
    as good as its shots.  ``count(shot)``, if given, counts each shot."""
    xtol = 1e-10 if loose else 1e-15
    return brentq(lambda q: branch_shot(p, kind, q, rtol, loose=loose, count=count).slope, a, b, xtol=xtol,
                  rtol=xtol)


def first_fold(p, kind, rtol, loose=False, count=None):
    """Parameter of the first fold met from the minimum's end of the branch at load p, or None; located
    as :func:`fold_on_branch` does (``loose`` too); ``count(shots, nfev)``, if given, counts every shot."""
    each = None if count is None else (lambda shot: count(1, shot.nfev))
    prev = None
    for shot in branch_walk(p, kind, count):
        param = shot.branch_param
        if not shot.landed:
            prev = None
            continue
        if prev is not None and prev.slope * shot.slope < 0:
            return fold_on_branch(p, kind, prev.branch_param, param, rtol, each, loose)
        prev = shot
    return None


#: A loose shot of a branch walk: its parameter, whether it reached r = R_s, the head there, d(H/R_s)/d(param).
BranchSample = collections.namedtuple("BranchSample", "branch_param landed foot_head slope")


def branch_walk(p, kind, count=None, chunk=15):
    """The loose shots of :func:`branch_grid` at load p, as BranchSamples in the grid's order (a
    generator: a walk that stops early shoots no more).

    Where compiled (numba installed) the open branch under a load, whose shots all start at the
    regular surface (R_c, h0) with r' = 0, is shot ``chunk`` at a time in one call each, every
    shot what it would be alone; ``count(shots, nfev)`` counts them."""
    grid = branch_grid(kind)
    if compiled.enabled() and kind == "open" and p > TINY_LOAD:
        aux = _aux_cell(p)
        for i in range(0, grid.size, chunk):
            part = grid[i:i + chunk]
            y0 = np.array([surface_start(q, p) for q in part]).T
            found = compiled.shots(refraction.interfaces(aux), aux.H + p, refraction.surface_head(aux),
                                   refraction.wall_radius(aux), y0, 1.0, 1e-7, to_radius=True)
            if count is not None:
                count(len(found), sum(f.nfev for f in found))
            yield from (BranchSample(float(q), f.ended == "foot", float(f.y[1]), float(foot_slope(f.y, True)))
                        for q, f in zip(part, found))
        return
    for q in grid:
        shot = branch_shot(p, kind, q, 1e-7, loose=True)
        if count is not None:
            count(1, shot.nfev)
        yield BranchSample(float(q), shot.ended == "foot", shot.foot_head, shot.slope)


#: Within this of a fold's H/R_s (loose shots reach about 1e-6) the fold is located on accurate shots.
FOLD_MARGIN = 1e-4


def stable_branch_root(cell, kind, finder):
    """The stable band of ``kind``: walk the branch at this load from the minimum's end, where
    H/R_s grows monotonically up to the first fold, to the cell's H/R_s; None past the fold."""
    p, x = cell.surcharge, cell.H
    rtol = finder.rtol
    target = lambda shot: shot.foot_head - p - x
    prev = None
    for shot in branch_walk(p, kind, finder.count_many):
        param = shot.branch_param
        if not shot.landed:
            continue
        if prev is not None:
            if target(prev) * target(shot) <= 0 and prev.slope * shot.slope > 0:
                a, b = prev.branch_param, param
                break
            if prev.slope * shot.slope <= 0:        # a fold inside: is the cell below it?
                # located on loose shots first; it decides unless the cell lies within FOLD_MARGIN of it
                fold = fold_on_branch(p, kind, prev.branch_param, param, rtol, finder.count, loose=True)
                at_fold = branch_shot(p, kind, fold, rtol, loose=True, count=finder.count)
                if abs(target(at_fold)) <= FOLD_MARGIN:
                    fold = fold_on_branch(p, kind, prev.branch_param, param, rtol, finder.count)
                    at_fold = branch_shot(p, kind, fold, rtol, count=finder.count)
                if target(prev) * target(at_fold) > 0:
                    return None
                a, b = prev.branch_param, fold
                break
        prev = shot
    else:
        return None
    root = brentq(lambda q: target(branch_shot(p, kind, q, rtol, count=finder.count)), a, b, xtol=1e-15, rtol=1e-15)
    param = root if kind == "open" else cell.H - root               # the apex depth -> h_top
    return finder.shoot(param)
