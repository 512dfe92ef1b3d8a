"""The loaded open branch's first fold H2(p), tabulated per process at the loads that cells ask for.

At a load p = h0/R_s the open bands form one branch, R_c running from R_s
inwards; H/R_s grows along it from 0 up to its first fold H2(p), and the band
is stable (Morse index 0) only before that fold, so a cell with
H/R_s > H2(p) has no stable open band.  Showing that for one cell means
walking the branch to its fold (about 50 loose shots, 1-2 ms).  H2 is a
smooth function of log p, so the fold is computed at fixed nodes
(:data:`TABLE_LOADS`), each by that same walk with its fold located on loose
shots, and interpolated between the :data:`STENCIL` nodes around p (a
polynomial in log p).  A node is computed the first time a cell needs it and
kept for the process: a map or a sweep pays for a few walks, not one per cell.

A cell is decided on the table only where it lies more than
:data:`TABLE_MARGIN` above the interpolated fold: the interpolation and the
loose shots are within 3e-8 of the accurate fold (checked at the midpoint of
every interval in the tests), over 1000 times less than the margin.  Nearer
the fold, below it, and outside the nodes' loads, the cell's own walk decides.
"""
from __future__ import annotations

import math

import numpy as np

from eulag.model import SURCHARGE_MAX, SolveError
from eulag.shots.loaded_branches import branch_shot, first_fold
from eulag.shots.refraction import TINY_LOAD

#: Loads at which the fold is computed, from above the series' load to the largest accepted:
#: 5 a decade up to 1e-3 (where H2 is nearly linear in p), 15 a decade above, where it bends.
TABLE_LOADS = np.concatenate([np.geomspace(10 * TINY_LOAD, 1e-3, 21)[:-1], np.geomspace(1e-3, SURCHARGE_MAX, 61)])
_LOG_LOADS = np.log(TABLE_LOADS)
#: A cell this far above the interpolated fold (in H/R_s) is past it; nearer, its own walk decides.
TABLE_MARGIN = 1e-4


def loose_fold(p, count=None):
    """(R_c, H/R_s) at the first fold of the open branch at load p, on loose shots (rtol 1e-7); None if
    the walk meets no fold.  ``count(shots, nfev)`` counts the shots."""
    c = first_fold(p, "open", 1e-7, loose=True, count=count)
    if c is None:
        return None
    shot = branch_shot(p, "open", c, 1e-7, loose=True)
    if count is not None:
        count(1, shot.nfev)
    return c, shot.foot_head - p


#: The nodes computed so far in this process: index -> (H2, shots, nfev spent on it).
_NODES: dict[int, tuple[float, int, int]] = {}


def _node(i):
    """(H2 at TABLE_LOADS[i], shots, nfev spent now): 0 shots when this process already has it."""
    if i in _NODES:
        return _NODES[i][0], 0, 0
    tally = [0, 0]

    def count(shots, nfev):
        tally[0] += shots
        tally[1] += nfev
    p = float(TABLE_LOADS[i])
    fold = loose_fold(p, count)
    if fold is None:
        raise SolveError(f"the open branch at h0/Rs = {p:g} shows no fold in its walk; the fold table needs one")
    _NODES[i] = (fold[1], tally[0], tally[1])
    return _NODES[i]


#: Nodes in an interpolating stencil (a polynomial of degree STENCIL - 1 in log p).
STENCIL = 6


def _stencil(p):
    """The indices of the STENCIL nodes around p, or None outside the table."""
    if not TABLE_LOADS[0] <= p <= TABLE_LOADS[-1]:
        return None
    half = STENCIL // 2
    lo = min(max(int(np.searchsorted(TABLE_LOADS, p)) - half, 0), TABLE_LOADS.size - STENCIL)
    return range(lo, lo + STENCIL)


def knows(p):
    """Whether the nodes that interpolate at load p are computed (reading them costs no shot)."""
    stencil = _stencil(p)
    return stencil is not None and all(i in _NODES for i in stencil)


def fold_height(p):
    """(H2(p) interpolated, shots, nfev spent on nodes computed for it now), or None outside the table."""
    stencil = _stencil(p)
    if stencil is None:
        return None
    nodes = [_node(i) for i in stencil]
    x, t = _LOG_LOADS[list(stencil)], math.log(p)
    value = 0.0
    for a in range(STENCIL):              # Lagrange's polynomial through the stencil's nodes
        weight = math.prod((t - x[b]) / (x[a] - x[b]) for b in range(STENCIL) if b != a)
        value += weight * nodes[a][0]
    return value, sum(n[1] for n in nodes), sum(n[2] for n in nodes)


def forget():
    """Drop this process's nodes (for timing a process that has none)."""
    _NODES.clear()


def build_all():
    """Compute every node (for a process that will map many loaded cells, or the bench's warm-up):
    the (shots, nfev) spent now."""
    spent = [_node(i)[1:] for i in range(TABLE_LOADS.size)]
    return sum(s for s, _ in spent), sum(n for _, n in spent)


def past_open_fold(cell):
    """(True if the unit cell lies clearly above its load's open fold, so it has no stable open band;
    H2 there; shots and nfev spent on nodes now).  False where the table cannot tell: near the fold,
    below it, or a load outside the table's."""
    found = fold_height(cell.surcharge)
    if found is None:
        return False, math.nan, 0, 0
    height, shots, nfev = found
    return cell.H > height + TABLE_MARGIN, height, shots, nfev
