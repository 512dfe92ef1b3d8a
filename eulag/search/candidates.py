"""A layered cell's candidates, assembled from pieces.

A band is a chain of pieces joined at junctions.  In a layered cell the
pieces and their junction conditions are:

* the **free-end piece**, which holds the band's free end (the surface at
  R_c, or an apex on the axis at h_top) and solves the Euler-Lagrange
  equation inside one layer;
* **bulk pieces**, one in each layer below, joined by **Snell's law**
  mu_below sin a_below = mu_above sin a_above at every interface crossed;
* a **stretch** along an interface h_k on its weaker side (only a weak layer
  under a stronger one holds one), joined to the piece below by tangential
  arrival and to the piece above by departure at the critical angle, or
  running on to the axis (a lid).

Every chain is fixed by one parameter and one landing condition:

=====================  ==========================  ================================
family                 parameter                   condition
=====================  ==========================  ================================
refracted open band    R_c                         lands on (R_s, 0)
refracted cupola       h_top                       lands on (R_s, 0)
stretch, piece below   r_a (horizontal at h_k)     lands on (R_s, 0)
stretch, piece above   R_c or h_top                meets h_k at mu_a cos(phi) = mu_b
middle piece (k -> j)  r_a (horizontal at h_k)     meets h_j at mu_a cos(phi) = mu_b of j
=====================  ==========================  ================================

A middle piece joins a stretch along interface j to one along a higher
interface k: it arrives tangentially at (r_a, h_k) from below and leaves h_j at
j's critical angle, so it is the piece below stretch k stopped at j (its
scan shots are the lower family's, which record their state at every
interface they pass).  A chain is a lower piece, any number of middle pieces
up through interfaces that can hold a stretch, and an upper piece or a lid;
each stretch must be left inside where it was reached (r_b <= r_a).

so a cell's candidates are the roots of four kinds of one-dimensional
residual, and the last kind needs no shots of its own: a free-end shot
records its state at every interface it crosses.  All of a cell's scan
shots are integrated together (:func:`eulag.shots.batch.descend_many`), the roots
bracketed and polished by Newton with accurate single shots
(:func:`eulag.shots.quickshot.land`), and each band shot once more by the shots
that make its profile (:class:`eulag.shots.free_ends.FreeEndShot` and the lower
piece of :mod:`eulag.search.deflection`).

**Why the scan misses no root.**  Each residual F is smooth wherever its
shots land, and the scan knows F and its derivative F' (the Jacobi field at
the landing) at every point.  An interval between two scan points with no
sign change of F is accepted only if F cannot reach zero inside it when
``|F''|`` is at most twice the largest divided difference of F' over the
interval and its neighbours; otherwise it is bisected, up to
:data:`CERTIFY_ROUNDS` times.  Near a fold of a family two roots can lie closer than any scan
spacing, with no sign change of F at the scan points; but between two roots of F lies a root of
F' (Rolle), so where F' changes sign towards zero inside an interval of one sign
(:func:`_may_turn_through_zero`), the turning point is located on accurate shots and, if F has
the other sign there, both roots are found strictly inside their halves (:func:`_close_pair`).
A root Newton finds beyond its bracket is kept only where accurate values at the bracket's ends
do not change sign (else it jumped to the close neighbour).  A scan value within the scan's own
error of zero (:data:`eulag.shots.batch.SCAN_ACCURACY`) is shot again accurately before the signs
are read: the middle point of a close pair once read +1.5e-7 where F was -1e-7, and the pair was
lost (where a dense run of such points lies on a stretch of F that cannot turn, only the two at its
sign change are, :func:`~eulag.search.polish.accurate_near_zero`: the same brackets).  Where a
range of landed shots ends (a critical angle, a shot that turns back), the last interval is cut
into :data:`EDGE_POINTS` + 1 parts :data:`EDGE_ROUNDS` times towards the edge, so that a root
between the last landed scan point and the edge is bracketed.  At a critical angle F runs as F_e +
a sqrt(distance to the edge), so a root can lie closer to the edge than that (1.4e-6 in a loaded
two-layer cell): where the last landed point's F and F', extrapolated to the edge linearly or as a
square root, change sign, the edge is located by bisection on accurate shots and F read there
(:func:`_root_at_edge`).
A new kind of boundary is a new family here: its pieces, its start and its
landing condition.  The inner cylinder of a Couette cell is one:

=====================  ==========================  ================================
wall band              h_w (contact on r = R_i)    lands on (R_s, 0)
=====================  ==========================  ================================

it starts on the cylinder at the junction angle (the tangent's vertical
component mu_wall/mu, :func:`eulag.equations.derivation.wall_contact_condition`),
its Jacobi field the contact moving up the wall.  Where an interface meets
the cylinder the slip cost has a kink, and a band may be pinned there
(``('corner', k)``: parameter the angle at the corner, within the range that
makes the kink a minimum in the contact height, :func:`~eulag.shots.free_ends.corner_angles`;
condition: lands on (R_s, 0)).  The wall family replaces the cupola
(there is no axis to close on), its residual is smooth while the contact
stays in one layer, and with a stretch the lid runs to the cylinder instead
of the axis and the upper piece may be a wall band.  Why a band never leaves
the cylinder again above its contact: a piece from (R_i, h) to the surface
costs at least integral mu R_i**2 w dh (r >= R_i, ds >= dh), no less than
the slip it replaces.
"""
from __future__ import annotations

import collections
import dataclasses
import functools
import math
import time
from typing import Optional

import numpy as np

from eulag.equations import _rhs
from eulag.model import MethodResult, SolverStats, Status
from eulag.search import scan_round, slope_bound
from eulag.search.deflection import LowerShot, assemble
from eulag.search.polish import LOOSE_RTOL, _close_pair, _converged, _may_turn_through_zero, _polish, accurate_near_zero
from eulag.shots import batch, compiled, quickshot, refraction
from eulag.shots.common import cell_kinds
from eulag.shots.free_ends import (CUPOLA_HANDOVER, SERIES_HANDOVER, FreeEndShot, corner_angles, cupola_on_series,
                                   cupolas_on_series, start_states)
from eulag.shots.root_finding import _param_grid
from eulag.shots.scale_free import scale_free_shot

#: A scan point answered without integration (a cupola all series to the floor, or one below every
#: interface read off the cached family at the floor), as a FreeEndShot reads.
_SeriesEnd = collections.namedtuple("_SeriesEnd", "param ended residual slope")
#: The scan's tolerance: it needs signs and slopes (the roots are polished at the solve's rtol).
SCAN_RTOL = 1e-6
#: Rounds of points towards each edge of a landed range, and points in each round.
EDGE_ROUNDS, EDGE_POINTS = 3, 9
#: The cold search's grid: this fraction of :func:`_cold_grid`'s full construction (a third: the
#: slope bound refines where it must, and 300 random cells' bands are those of a ten times denser
#: grid, the slow suite), and its rounds of bisection of the intervals that the bound cannot clear
#: (five: there the last spacing is 3/32 of the full grid's, finer than its three rounds' 1/8).
COLD_FRACTION, CERTIFY_ROUNDS = 1 / 3, 5


def _union(*arrays):
    """np.union1d of the arrays (their values once each, ascending), in one sort: np.unique's own
    steps without its checks, which cost more than the sort on a scan's few hundred points."""
    out = np.concatenate(arrays)
    out.sort()
    if out.size > 1:
        keep = np.empty(out.size, dtype=bool)
        keep[0] = True
        np.not_equal(out[1:], out[:-1], out=keep[1:])
        out = out[keep]
    return out


@functools.lru_cache(maxsize=8)
def _open_fractions(n, uniform, ends):
    """The open bands' cold grid in (0, 1) (read-only, shared): the free-end grid and the points
    clustered to both ends."""
    out = _union(_param_grid("open", None, n, uniform), _grid_fractions(ends))
    out.flags.writeable = False
    return out


def _grid_ends(lo, hi, n=44):
    """Clustered (logistically) to both ends of (lo, hi), with as many more evenly spaced."""
    return lo + (hi - lo) * _grid_fractions(n)


@functools.lru_cache(maxsize=16)
def _grid_fractions(n):
    """The fractions of :func:`_grid_ends` (read-only, shared)."""
    z = np.linspace(-12.0, 12.0, n // 2)
    frac = np.union1d(1.0 / (1.0 + np.exp(-z)), np.linspace(0.0, 1.0, n - n // 2 + 2)[1:-1])
    frac.flags.writeable = False
    return frac


@dataclasses.dataclass
class Family:
    """One family of chains: its name, its parameter range, and its scan points so far."""
    name: str                  # 'open', 'closed', 'lower' (a stretch's piece below) or 'upper-open'/'upper-closed'
    interface: int = -1        # index of the interface (w increasing) for 'lower' and 'upper-*'
    params: Optional[np.ndarray] = None
    value: Optional[np.ndarray] = None   # the residual F (NaN where the shot did not land)
    slope: Optional[np.ndarray] = None   # dF/dparam

    def add(self, params, value, slope):
        if self.params is None:
            self.params, self.value, self.slope = params, value, slope
        else:
            self.params = np.concatenate([self.params, params])
            self.value = np.concatenate([self.value, value])
            self.slope = np.concatenate([self.slope, slope])
        order = np.argsort(self.params, kind="stable")
        self.params, self.value, self.slope = self.params[order], self.value[order], self.slope[order]

    @property
    def landed(self):
        return np.isfinite(self.value)

    @property
    def kinked(self):
        """Whether F has a kink at each interface: the parameter is a height (an apex, a contact)."""
        return self.name in ("closed", "upper-closed", "wall", "upper-wall")


class _Scan:
    """The cell's scan: every family's shots, batched, and what they cost."""

    def __init__(self, cell):
        self.cell = cell
        self.corners = refraction.interfaces(cell)
        self.deflecting = [k for k, (_, _, mu_b, mu_a) in enumerate(self.corners) if mu_a > mu_b]
        self.kinds = cell_kinds(cell)
        # the interfaces where a wall band can be pinned: their range of angles at the cylinder
        self.pinning = {}
        if cell.has_wall:
            for k, (_, h_k, mu_b, mu_a) in enumerate(self.corners):
                angles = corner_angles(cell, h_k, mu_b, mu_a)
                if angles is not None:
                    self.pinning[k] = angles
        self.shots = self.nfev = 0
        self._w_ifaces = np.array([c[0] for c in self.corners])
        self._mu_above = np.array([c[3] for c in self.corners])
        # Cell.mu as arrays: the friction from each interface's height up (heights increasing)
        self._layer_heights = np.array([height for height, _ in cell.layers], dtype=float)
        self._layer_mus = np.array([1.0] + [friction for _, friction in cell.layers], dtype=float)
        # the cell as the compiled hydrostatic scan takes it (None: eulag.shots.batch.descend_many)
        self._landings = None
        if compiled.takes(cell.pressure) and cell.is_hydrostatic:
            self._landings = (np.array([c[0] for c in self.corners] + [np.inf]),
                              np.array([c[2] for c in self.corners] + [1.0]),
                              np.array([c[3] for c in self.corners] + [1.0]), cell.H + cell.surcharge,
                              refraction.surface_head(cell), refraction.wall_radius(cell))

    def free_end_starts(self, kind, params):
        """Start states for the batch: (params (m,), states (m, 7), each on an interface? (m,), the
        shots that need no integration, answered directly: all on the series, or astray from the
        start; the friction each shot starts in (m,)).

        Without a load the free-end piece is a piece of the plain cell's cached scale-free family
        (the head alone enters the equation), so it is read off that shot down to the first
        interface below the free end, and only the pieces below are integrated."""
        cell = self.cell
        read, direct = (np.zeros(0), np.zeros((0, 7))), []
        if kind != "wall" and cell.surcharge == 0.0 and self.corners and cell.is_hydrostatic and compiled.enabled():
            return self._closed_starts(params) if kind == "closed" else self._open_starts(params)
        if cell.surcharge == 0.0 and self.corners and kind != "wall" and cell.is_hydrostatic:
            read, rest = family_starts(cell, kind, np.asarray(params, dtype=float), self.corners)
            if kind == "closed" and rest:
                floor, rest = family_floor_ends(cell, np.array(rest), self._w_ifaces)
                direct += [_SeriesEnd(p, "foot", F, slope) for p, F, slope in zip(*floor)]
        else:
            rest = params
        if kind == "closed":                           # a cupola all series to the floor: answered here
            answered = cupolas_on_series(cell, rest)
            direct += [_SeriesEnd(p, "foot", *on_series) for p, on_series in answered if on_series is not None]
            rest = [p for p, on_series in answered if on_series is None]
        p, states = read                               # on an interface: the shot starts in the layer above it
        mus = self._mu_above[np.searchsorted(self._w_ifaces, states[:, 1])]
        return self._left_starts(kind, rest, p, states, np.ones(p.size, dtype=bool), direct, mus)

    def _closed_starts(self, params):
        """free_end_starts of an unloaded layered cell's cupolas, its stages in one compiled call
        (:func:`eulag.shots.compiled.closed_starts`, the same bits), with the frictions the shots
        start in; what the kernel leaves (FreeEndShot's own cases, brentq's) is decided here, as the
        stages decide it."""
        cell = self.cell
        p, states, on, mus, floor_p, floor_y, series, left = compiled.closed_starts(
            scale_free_shot("closed"), np.asarray(params, dtype=float), cell.H, self._w_ifaces, _SERIES_REACH["closed"],
            FAMILY_NEWTON, self._w_ifaces, cell.H, 0.0, SERIES_HANDOVER["closed"], CUPOLA_HANDOVER,
            CUPOLA_HANDOVER[1], self._layer_heights, self._layer_mus, self._mu_above)
        direct = [_SeriesEnd(q, "foot", F, slope) for q, F, slope in
                  zip(floor_p.tolist(), (floor_y[0] - 1.0).tolist(), refraction.foot_slope(floor_y).tolist())]
        direct += [_SeriesEnd(q, "foot", F, slope) for q, F, slope in zip(*series.tolist())]
        if not left:
            return p, states, on, direct, mus
        extra = []
        for q, code in left:
            on_series = cupola_on_series(cell, q) if code == 3 else None
            if on_series is not None:
                direct.append(_SeriesEnd(q, "foot", *on_series))
            else:
                extra.append(q)
        return self._left_starts("closed", extra, p, states, on, direct, mus)

    def _open_starts(self, params):
        """free_end_starts of an unloaded layered cell's open bands in one compiled call
        (:func:`eulag.shots.compiled.open_starts`, the same bits), with the frictions the shots start
        in; the bands it leaves start as the stages start them."""
        p, states, mus, rest = compiled.open_starts(scale_free_shot("open"), np.asarray(params, dtype=float),
                                                    self._w_ifaces, _SERIES_REACH["open"], FAMILY_NEWTON,
                                                    self._mu_above)
        on = np.ones(p.size, dtype=bool)
        if not rest:
            return p, states, on, [], mus
        return self._left_starts("open", rest, p, states, on, [], mus)

    def _left_starts(self, kind, params, p, states, on, direct, mus):
        """The rows (p, states, on, direct, mus) of the starts made so far with the free ends ``params``
        started too: off the series, or by FreeEndShot's own cases (answered where it decides without
        a shot)."""
        cell = self.cell
        rest_p, rest_y = [], []
        for q, y0 in start_states(cell, kind, params):
            if y0 is None:
                shot = FreeEndShot(cell, kind, q, SCAN_RTOL, dense=False, integrate=False)
                if shot.y0 is None:
                    direct.append(shot)
                    continue
                y0 = shot.y0
            rest_p.append(q)
            rest_y.append(y0)
        if rest_p:
            y_rest = np.array(rest_y, dtype=float).reshape(-1, 7)
            heights = cell.H + cell.surcharge - y_rest[:, 1]
            p = np.concatenate([p, np.array(rest_p, dtype=float)])
            states = np.concatenate([states, y_rest])
            on = np.concatenate([on, np.zeros(len(rest_p), dtype=bool)])
            mus = np.concatenate([mus, self._layer_mus[np.searchsorted(self._layer_heights, heights, side="right")]])
        return p, states, on, direct, mus

    def run(self, requests):
        """Shoot the requested scan points: {family name or (name, k): params}; returns the new
        {family key: (params, value, slope)}, arrays, for every family, upper pieces included."""
        cell = self.cell
        blocks, out = [], {}                           # (key, params, states (k, 7), mus, on an interface?)
        for key, params in requests.items():
            name, k = key if isinstance(key, tuple) else (key, -1)
            if name in self.kinds:
                p, states, on, direct, mus = self.free_end_starts(name, params)
                blocks.append((key, p, states, mus, on))
                if direct:                             # answered without a shot of the batch
                    self.shots += len(direct)
                    landed = np.array([shot.ended == "foot" for shot in direct])
                    p_d = np.array([shot.param for shot in direct], dtype=float)
                    F_d = np.array([shot.residual if ok else math.nan for shot, ok in zip(direct, landed)], dtype=float)
                    S_d = np.array([shot.slope if ok else math.nan for shot, ok in zip(direct, landed)], dtype=float)
                    self._put(out, name, p_d, F_d, S_d)
                    for j in self.deflecting:          # a series-only band meets no interface
                        meets = p_d if name == "open" else p_d[p_d > self.corners[j][1]]
                        if meets.size:
                            self._put(out, ("upper-" + name, j), meets, np.full(meets.size, math.nan),
                                      np.full(meets.size, math.nan))
                continue
            p = np.asarray(params, dtype=float)
            states = np.zeros((p.size, 7))
            w_k, _, mu_b, _ = self.corners[k]
            if name == "corner":                       # a wall band pinned at interface k
                states[:, 0], states[:, 2], states[:, 6] = cell.inner_radius, p, 1.0
            else:                                      # the piece below a stretch along interface k
                states[:, 0], states[:, 4] = p, 1.0
            states[:, 1] = w_k
            blocks.append((key, p, states, np.full(p.size, mu_b), np.zeros(p.size, dtype=bool)))
        blocks = [block for block in blocks if block[1].size]
        if blocks:
            columns = np.concatenate([block[2] for block in blocks]).T
            mus = np.concatenate([block[3] for block in blocks])
            on = np.concatenate([block[4] for block in blocks])
            if self._landings is not None:             # the shots and what is read of them, compiled
                res, slope, cos_above, cos_slope, nfev = compiled.scan_landings(
                    columns, mus, SCAN_RTOL, on, *self._landings, batch.MAX_STEPS, self.deflecting)
                uppers = {j: (cos_above[i], cos_slope[i]) for i, j in enumerate(self.deflecting)}
            else:
                b = batch.descend_many(cell, columns, mus, SCAN_RTOL, start_on_interface=on)
                res, slope, nfev = b.foot_residual(), b.foot_slope(), b.nfev
                uppers = {j: b.interface_cos(j) for j in self.deflecting}
            self.shots += columns.shape[1]
            self.nfev += nfev
            start = 0
            for key, p, _, _, _ in blocks:
                idx = slice(start, start + p.size)
                start += p.size
                self._put(out, key, p, res[idx], slope[idx])
                if isinstance(key, tuple) and key[0] == "lower":
                    # the same shot is a middle piece for every stretch below, met at its critical angle
                    for j in self.below(key[1]):
                        _, _, mu_b, mu_a = self.corners[j]
                        self._put(out, ("middle", key[1], j), p, uppers[j][0][idx] - mu_b / mu_a, uppers[j][1][idx])
                if key in self.kinds:
                    for j in self.deflecting:
                        w_j, h_j, mu_b, mu_a = self.corners[j]
                        # a cupola's apex (or a contact) below the interface does not meet it
                        keep = np.ones(p.size, dtype=bool) if key == "open" else p > h_j
                        self._put(out, ("upper-" + key, j), p[keep], uppers[j][0][idx][keep] - mu_b / mu_a,
                                  uppers[j][1][idx][keep])
        return {key: rows[0] if len(rows) == 1 else tuple(np.concatenate(part) for part in zip(*rows))
                for key, rows in out.items()}

    def below(self, k):
        """The interfaces below interface k that can hold a stretch."""
        return [j for j in self.deflecting if self.corners[j][0] > self.corners[k][0]]

    @staticmethod
    def _put(out, key, p, value, slope):
        """Rows (params, F, F') for the family ``key``: float arrays, or one row as three numbers."""
        if not isinstance(p, np.ndarray):
            p, value, slope = np.array([p], dtype=float), np.array([value], dtype=float), np.array([slope], dtype=float)
        out.setdefault(key, []).append((p, value, slope))


#: Newton steps on the cached shot's dense output to the head of an interface (from the linear guess).
FAMILY_NEWTON = 3


def family_starts(cell, kind, params, corners):
    """Free-end pieces of an unloaded layered cell read off the cached scale-free shot: the state on
    the first interface below the free end (from above), with the family's Jacobi field, the
    dilation (dr, dw, dphi) = (r, w, 0) / lambda (negated for cupolas, whose parameter
    h_top = H - lambda falls as the scale lambda grows).  Returns (their params (k,), their states
    (k, 7), each starting on its interface; the params left to integrate from the free end: a cupola
    with no interface below its apex or whose apex lies just above one, on the series)."""
    shot = scale_free_shot(kind)
    w_ifaces = np.array([c[0] for c in corners])
    if compiled.enabled():                                 # the same operations, compiled
        out_params, states, rest = compiled.family_starts(
            shot, kind == "open", params, params if kind == "open" else cell.H - params, w_ifaces,
            _SERIES_REACH[kind], FAMILY_NEWTON)
        return (out_params, states), rest
    w_nodes = shot.y[1]                                    # increasing along the shot (tested)
    sign = 1.0 if kind == "open" else -1.0                 # the parameter is R_c = lambda, or h_top = H - lambda
    if kind == "open":
        lam = params
        w_first = np.full(params.size, w_ifaces[0])
    else:
        lam = cell.H - params                              # the head at the apex, u_0
        k = np.searchsorted(w_ifaces, lam * (1 + 1e-12), side="right")
        w_first = np.where(k < w_ifaces.size, w_ifaces[np.minimum(k, w_ifaces.size - 1)], np.nan)
    with np.errstate(all="ignore"):
        target = w_first / lam                             # the interface in the scale-free band
    on_series = target <= _SERIES_REACH[kind]
    use = np.isfinite(target) & (lam > 0) & (target > 0) & (target < w_nodes[-1])
    if kind == "closed":
        use &= ~on_series
    read = use & ~on_series
    series = use & on_series                               # (open bands only)
    n_read, n_series = int(np.count_nonzero(read)), int(np.count_nonzero(series))
    rest = params[~use].tolist()
    if not n_read + n_series:
        return (np.zeros(0), np.zeros((0, 7))), rest
    states = np.empty((n_read + n_series, 7))
    out_params = np.empty(n_read + n_series)
    if n_read:
        t_read = target[read]
        yy = _family_newton(shot, t_read)
        L = lam[read]
        rows = states[:n_read]
        out_params[:n_read] = params[read]
        rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3] = L * yy[0], w_first[read], yy[2], L**4 * yy[3]
        rows[:, 4], rows[:, 5], rows[:, 6] = sign * yy[0], sign * t_read, 0.0
    if n_series:                                           # open bands reaching the interface on the series
        x = target[series]                                 # (regular_start's state, for all of them at once)
        L = lam[series]
        out_params[n_read:] = params[series]
        delta, slope, diss = _rhs.open_series(x)
        rows = states[n_read:]
        rows[:, 0], rows[:, 1], rows[:, 3] = L * (1.0 + delta), w_first[series], L**4 * diss
        rows[:, 2] = [math.atan2(-1.0, v) for v in slope.tolist()]     # math's, to the bit (numpy's may differ)
        rows[:, 4], rows[:, 5], rows[:, 6] = 1.0 + delta, x, 0.0
    return (out_params, states), rest


def family_floor_ends(cell, params, w_ifaces):
    """Cupolas of an unloaded layered cell whose apex lies below every interface: each is the plain
    cell's, a piece of the cached scale-free family down to the floor, so its landing is read off
    that shot (:func:`family_starts`' Newton, to the floor's head) and needs no integration.
    Returns ((their params, F = r - R_s at the floor, F' from the dilation), the params left: the
    apexes above an interface, and those whose cupola is all series to the floor or reaches past
    the cached shot's end)."""
    shot = scale_free_shot("closed")
    if compiled.enabled():                                 # the same operations, compiled
        read, y, rest = compiled.family_floor_ends(shot, params, cell.H, w_ifaces[-1], _SERIES_REACH["closed"],
                                                   FAMILY_NEWTON)
        if not read.size:
            return (np.zeros(0), np.zeros(0), np.zeros(0)), rest
        return (read, y[0] - 1.0, refraction.foot_slope(y)), rest
    w_nodes = shot.y[1]
    lam = cell.H - params                                  # the head at the apex
    with np.errstate(all="ignore"):
        target = cell.H / lam                              # the floor in the scale-free band
    use = (lam > 0) & (lam > w_ifaces[-1] * (1 + 1e-12)) & (target > _SERIES_REACH["closed"]) & (target < w_nodes[-1])
    rest = params[~use].tolist()
    if not use.any():
        return (np.zeros(0), np.zeros(0), np.zeros(0)), rest
    t_floor = target[use]
    yy = _family_newton(shot, t_floor)
    L = lam[use]
    y = np.empty((7, t_floor.size))
    y[0], y[1], y[2], y[3] = L * yy[0], cell.H, yy[2], L**4 * yy[3]
    y[4], y[5], y[6] = -yy[0], -t_floor, 0.0              # the dilation, negated: h_top = H - lambda
    return (params[use], y[0] - 1.0, refraction.foot_slope(y)), rest


def _family_newton(shot, targets):
    """The cached shot's states (rows of (4, k)) where its head w reaches ``targets``: Newton on its
    dense output from the linear guess (:func:`eulag.shots.compiled.family_at_heads` where numba
    runs: the same operations, the same bits)."""
    if compiled.enabled():
        return compiled.family_at_heads(shot, targets, FAMILY_NEWTON)
    w_nodes = shot.y[1]
    i = np.clip(np.searchsorted(w_nodes, targets), 1, w_nodes.size - 1)
    a, b = shot.s[i - 1], shot.s[i]
    t = a + (b - a) * (targets - w_nodes[i - 1]) / (w_nodes[i] - w_nodes[i - 1])
    for _ in range(FAMILY_NEWTON):                         # Newton on the dense output, w monotone
        yy = shot.states_on_steps(i, t)
        t = np.clip(t - (yy[1] - targets) / (-np.sin(yy[2])), a, b)
    return shot.states_on_steps(i, t)


#: Where a free end's series reaches, as a fraction of its head (the family's own shot starts there):
#: an interface above it is met on the series.
_SERIES_REACH = {"open": SERIES_HANDOVER["open"], "closed": 1.0 + _rhs.closed_series(SERIES_HANDOVER["closed"])[0]}


#: Where on an interval (as fractions of it) the slope bound is read.
_FRACTIONS = np.linspace(0.0, 1.0, 17)[:, None]
_FRACTIONS.flags.writeable = False
_FRACTIONS_FLAT = np.ascontiguousarray(_FRACTIONS.ravel())


def _uncertain(fam, breaks=(), floor=None):
    """Midpoints of the intervals between landed neighbours without a sign change that the slope
    bound cannot clear (see the module's docstring), and of those where F' is not finite.
    ``floor``: the same family's scan in a nearby cell (a warm search), whose curvature bound on
    each of these intervals is taken where it is the larger (:func:`_curvature_floor`)."""
    p, F, d = fam.params, fam.value, fam.slope
    if p.size < 2:
        return []
    flagged = slope_bound.unclear(p, F, d, breaks, floor, _FRACTIONS_FLAT)
    if flagged is not None:                           # the same operations, compiled
        return list(0.5 * (p[:-1] + p[1:])[flagged])
    with np.errstate(all="ignore"):
        width = np.diff(p)
        dd = np.abs(np.diff(d)) / width
        # the jump of F' across a kink is no curvature: counted, it grew as the interval across
        # the kink shrank, and kept its neighbours unclear through every round of bisection
        for b in breaks:
            dd[(p[:-1] < b) & (p[1:] > b)] = np.nan
        dd_pad = np.concatenate([[np.nan], dd, [np.nan]])
        K = 2.0 * np.fmax.reduce(np.vstack([dd_pad[:-2], dd_pad[1:-1], dd_pad[2:]]), axis=0)
        if floor is not None:
            K = np.fmax(K, _curvature_floor(floor, p))
        same = np.isfinite(F[:-1]) & np.isfinite(F[1:]) & (F[:-1] * F[1:] > 0)
        same &= width > 1e-12 * np.maximum(1.0, np.abs(p[:-1]))
        for b in breaks:                                  # F has a kink there: no slope bound across it
            same &= ~((p[:-1] < b) & (p[1:] > b))
        sign = np.sign(F[:-1])
        x = _FRACTIONS * width
        lower_a = sign * F[:-1] + sign * d[:-1] * x - 0.5 * K * x * x
        lower_b = sign * F[1:] - sign * d[1:] * (width - x) - 0.5 * K * (width - x) ** 2
        bound = np.min(np.maximum(lower_a, lower_b), axis=0)
        unclear = same & ~(bound > 0)                     # NaN slopes or K: not cleared either
    return list(0.5 * (p[:-1] + p[1:])[unclear])


def _curvature_floor(near, p):
    """The curvature bound of a nearby cell's scan of the same family on each interval of the grid
    ``p``: twice the largest divided difference of its F' over the intervals of its own, denser grid
    that meet this interval or its two neighbours (NaN where it has none).  ``near``: (its params,
    the divided differences of its F' on them, NaN where they count for nothing: :func:`_near_curvature`)."""
    q, dd = near
    if q.size < 2:
        return np.full(p.size - 1, np.nan)
    # the near intervals from the one holding each of our nodes to the one holding the next
    start = np.clip(np.searchsorted(q, p, side="right") - 1, 0, dd.size - 1)
    span = np.fmax.reduceat(dd, start[:-1]) if start.size > 1 else dd[start[:1]]
    span = np.fmax(span, dd[start[1:]])
    pad = np.concatenate([[np.nan], span, [np.nan]])
    return 2.0 * np.fmax.reduce(np.vstack([pad[:-2], pad[1:-1], pad[2:]]), axis=0)


def _near_curvature(near, kinks, ends):
    """A nearby cell's family ``near`` as :func:`_curvature_floor` reads it: its params and the
    divided differences of its F', none from next to its ``kinks``, the edges of its landed ranges
    and the ``ends`` of its range that moved, which move with the cell (a warm grid is as dense as
    the cold one there)."""
    q, d = near.params, near.slope
    if q is None or q.size < 2:
        return np.zeros(0), np.zeros(0)
    with np.errstate(all="ignore"):
        dd = np.abs(np.diff(d)) / np.diff(q)
    dd = np.where(np.isfinite(dd), dd, np.nan)
    window = FEATURE_WINDOW * (q[-1] - q[0])
    for b in list(kinks) + _edge_points(near) + list(ends):
        dd[(q[1:] >= b - window) & (q[:-1] <= b + window)] = np.nan
    return q, dd


def _moved_ends(ours, theirs):
    """The ends of two grids of one family's parameter that differ: [ours, theirs] for each."""
    if ours is None or theirs is None or not (ours.size and theirs.size):
        return []
    return [x for mine, other in ((ours[0], theirs[0]), (ours[-1], theirs[-1]))
            if abs(mine - other) > 1e-12 * max(1.0, abs(mine)) for x in (mine, other)]


def _merged_ends(params, new):
    """The first and last of a family's scan ``params`` (or None) once the points ``new`` are merged in."""
    if params is None or not params.size:
        return np.array([new.min(), new.max()]) if new.size else None
    return np.array([min(params[0], new.min()), max(params[-1], new.max())]) if new.size else params[[0, -1]]


def _edge_points(fam):
    """Where the family's landed ranges end: the midpoints between a landed shot and one astray."""
    if fam.params is None:
        return []
    ok = fam.landed
    i = np.nonzero(ok[:-1] != ok[1:])[0]
    return list(0.5 * (fam.params[i] + fam.params[i + 1]))


#: The width of an edge's interval, in the cold grid's spacing, below which a warm search puts no
#: more points in it (as narrow as the cold search's rounds make it).
_NARROW_EDGE = (EDGE_POINTS + 1.0) ** -EDGE_ROUNDS


def _edges(fam, spacing=None):
    """Interior points of each interval where a landed shot neighbours one that went astray.
    ``spacing`` (a warm search): the cold grid's spacing at a parameter; an interval already as
    narrow as the cold search makes it (EDGE_ROUNDS rounds of EDGE_POINTS) asks for none."""
    ok = fam.landed
    pts = []
    for i in np.nonzero(ok[:-1] != ok[1:])[0]:
        a, b = fam.params[i], fam.params[i + 1]
        if spacing is not None and b - a <= spacing(a) * _NARROW_EDGE:
            continue
        if b - a > 1e-13 * max(1.0, abs(a)):
            pts += list(a + (b - a) * np.arange(1, EDGE_POINTS + 1) / (EDGE_POINTS + 1))
    return pts


def _refine(families, requests, run, breaks=(), near=None, certify_rounds=CERTIFY_ROUNDS, spacing=None):
    """Shoot ``requests`` ({family key: params}) with ``run`` (which returns {key: [(param, F, F')]}
    for every family its shots feed), then, round by round, more points towards the edges of the
    landed ranges (EDGE_ROUNDS) and where the slope bound cannot rule a root out (``certify_rounds``).
    ``breaks``: the interface heights, where a cupola's or a contact's F has a kink.  ``near``: a
    nearby cell's families (a warm search), whose curvature bounds count too, and ``spacing``
    {key: the cold grid's spacing at a parameter} (:func:`_edges`).  Returns whether the slope bound
    clears every interval in the end (the certificate a warm search needs)."""
    last = max(EDGE_ROUNDS, certify_rounds)

    prepared = {}

    def floor(key, ours=None):
        """The nearby cell's scan of this family as _curvature_floor reads it, or None; ``ours``: this
        search's first and last points (default: the family's scan so far)."""
        if near is None or key not in near.families:
            return None
        fam = near.families[key]
        # the ends of its range where they moved (ours are this search's first and last points)
        ends = tuple(_moved_ends(families[key].params if ours is None else ours, fam.params))
        if (key, ends) not in prepared:
            prepared[key, ends] = _near_curvature(fam, near.breaks if fam.kinked else (), ends)
        return prepared[key, ends]
    unclear = {}                                  # each family's intervals the bound could not clear
    for round_ in range(1 + last):
        changed = run(requests)
        asked = {}                                # the round's new points, merged in compiled code
        for key, (params, value, slope) in changed.items():
            fam = families[key]
            got = None
            if round_ < last:
                got = scan_round.family_round(fam, params, value, slope, breaks if fam.kinked else (),
                                              round_ < certify_rounds, round_ < EDGE_ROUNDS, EDGE_POINTS,
                                              _FRACTIONS_FLAT,
                                              None if near is None else floor(key, _merged_ends(fam.params, params)),
                                              None if spacing is None else spacing[_source(key)].grid, _NARROW_EDGE)
            if got is None:
                fam.add(params, value, slope)
            else:
                fam.params, fam.value, fam.slope, asked[key], unclear[key] = got
        if round_ == last:
            break
        # new points: towards edges, and where the slope bound cannot rule a root out (a family no
        # shot of the last round fed asks for nothing new: what it asked for was shot, and fed it)
        requests = {}
        for key in changed:
            fam = families[key]
            if key in asked:
                pts = asked[key]
            else:
                unclear[key] = (_uncertain(fam, breaks if fam.kinked else (), floor(key)) if round_ < certify_rounds
                                else [])
                pts = (_edges(fam, None if spacing is None else spacing[_source(key)]) if round_ < EDGE_ROUNDS
                       else []) + unclear[key]
            if pts:
                # the upper pieces are free-end shots: their new points are shot as such
                shoot_as = key
                if isinstance(key, tuple) and key[0].startswith("upper-"):
                    shoot_as = key[0][len("upper-"):]
                elif isinstance(key, tuple) and key[0] == "middle":    # shot as the lower piece of its stretch
                    shoot_as = ("lower", key[1])
                requests[shoot_as] = _union(requests[shoot_as], pts) if shoot_as in requests else _union(pts)
        if not requests:
            return near is None or not any(unclear.values())
    return near is None or not any(_uncertain(fam, breaks if fam.kinked else (), floor(key))
                                   for key, fam in families.items())


@dataclasses.dataclass
class SearchRecord:
    """What a search leaves for the next one, in a nearby cell (:func:`is_near`): its unit cell, the
    kinds it scanned, every family's scan (params, F, F') and the roots it polished."""
    cell: object
    kinds: tuple
    families: dict
    found: dict
    breaks: tuple = ()         # the interface heights, where its cupolas' and contacts' F has a kink
    #: {(kind, 'least' or 'stable'): origin} of each kind's least band a minimum may return (index 0,
    #: or constrained) and of its least stable one (index 0: what a stable branch is): the
    #: ((family key, root), ...) of its pieces, bottom first (:func:`followed_candidates`)
    least: dict = dataclasses.field(default_factory=dict)


#: How far a nearby cell's search may be to start a warm one: each of the cell's parameters within
#: this fraction of its scale (H; an interface's height and the load's head by H + h0; a friction, the
#: wall's, 1/lambda relatively; the inner radius by 1 - R_i).
NEAR = 0.05
#: A warm search's grid: the cold grid's construction with this fraction of its points, and the
#: nearby cell's roots; its rounds of bisection where the slope bound cannot clear an interval.
WARM_FRACTION, WARM_ROUNDS = 1 / 3, 6
#: Around a family's kinks (the interfaces, for cupolas and contacts), the edges of its landed ranges
#: and the ends of its parameter range, within this fraction of that range, a warm search shoots the
#: cold grid's points and borrows no curvature: they move with the cell, and the curvature can grow
#: without bound at them.
FEATURE_WINDOW = 0.02


def is_near(record, cell, kinds):
    """Whether the search ``record`` (a SearchRecord) can start a warm search of ``cell`` for ``kinds``:
    the same kinds, scene and structure of layers, every parameter within :data:`NEAR` of its scale."""
    a = record.cell if record is not None else None
    if a is None or tuple(record.kinds) != tuple(kinds) or len(a.layers) != len(cell.layers):
        return False
    if (a.has_wall, a.surcharge > 0, a.is_hydrostatic, a.pressure_law is None) != (
            cell.has_wall, cell.surcharge > 0, cell.is_hydrostatic, cell.pressure_law is None):
        return False
    if cell.pressure_law is not None and cell.pressure_law is not a.pressure_law:
        return False
    top = cell.H + cell.surcharge
    close = [abs(cell.H - a.H) <= NEAR * cell.H, abs(cell.surcharge - a.surcharge) <= NEAR * top]
    for (h_b, mu_b), (h_a, mu_a) in zip(cell.layers, a.layers):
        close += [abs(h_b - h_a) <= NEAR * top, abs(mu_b - mu_a) <= NEAR * mu_b]
    if cell.has_wall:
        close += [abs(cell.inner_radius - a.inner_radius) <= NEAR * (1.0 - cell.inner_radius),
                  abs(cell.wall_friction - a.wall_friction) <= NEAR * cell.wall_friction]
    if cell.has_janssen or a.has_janssen:
        inv = lambda c: 1.0 / c.janssen_length if c.has_janssen else 0.0
        close.append(abs(inv(cell) - inv(a)) <= NEAR * max(inv(cell), inv(a)))
    return all(close)


def _cold_grid(cell, scan, kinds, fraction=COLD_FRACTION):
    """Each requested family's scan points (free-end kinds, the pieces below stretches, the corner
    angles), the cold search's, or built alike with another ``fraction`` of the full construction's
    points (a warm search's)."""
    n = lambda k: max(4, int(round(k * fraction)))
    # A cupola's (or a contact's) residual is smooth only while the apex stays in one layer: each
    # layer's span of heights is scanned on its own, clustered to both of its ends.
    heights = [0.0] + sorted(c[1] for c in scan.corners) + [cell.H]
    tops = _union(_param_grid("closed", cell, n(24), n(30)),
                  *(_grid_ends(lo, hi, n(24)) for lo, hi in zip(heights, heights[1:])))
    inner = cell.inner_radius                  # open bands and stretches reach no further in
    radii = inner + (1.0 - inner) * _open_fractions(n(24), n(30), n(44))
    requests = {kind: (radii if kind == "open" else tops) for kind in kinds}
    for k in scan.deflecting:
        requests[("lower", k)] = inner + (1.0 - inner) * _grid_ends(0.0, 1.0, n(44))
    if "wall" in kinds:
        for k, (lo, hi) in scan.pinning.items():
            requests[("corner", k)] = _grid_ends(lo, hi, n(24))
    return requests, heights


class _Spacing:
    """The spacing of a grid at a parameter: of its interval that holds it (its nearest at the ends);
    ``grid``, as the compiled round reads it."""

    def __init__(self, grid):
        self.grid = np.ascontiguousarray(grid, dtype=float)
        self._gaps = np.diff(self.grid)

    def __call__(self, x):
        return float(self._gaps[min(max(int(np.searchsorted(self.grid, x)) - 1, 0), self._gaps.size - 1)])



def _source(key):
    """The requested family whose shots give the family ``key`` (an upper piece's are free-end
    shots of its kind, a middle piece's the lower piece's of its stretch)."""
    if isinstance(key, tuple) and key[0].startswith("upper-"):
        return key[0][len("upper-"):]
    if isinstance(key, tuple) and key[0] == "middle":
        return ("lower", key[1])
    return key


def _families(scan, kinds):
    """{key: an empty Family} of every family the cell's scan for ``kinds`` has."""
    families = {kind: Family(kind) for kind in kinds}
    for k in scan.deflecting:
        families[("lower", k)] = Family("lower", k)
        for j in scan.below(k):
            families[("middle", k, j)] = Family("middle", k)
        for kind in scan.kinds:
            families[("upper-" + kind, k)] = Family("upper-" + kind, k)
    if "wall" in kinds:
        for k in scan.pinning:
            families[("corner", k)] = Family("corner", k)
    return families


def _scanned(cell, scan, kinds, warm):
    """Every family's scan, refined and certified (:func:`_refine`), warm from the SearchRecord
    ``warm`` or cold (None); None where a warm scan is not certified."""
    families = _families(scan, kinds)
    requests, heights = _cold_grid(cell, scan, kinds, WARM_FRACTION if warm is not None else COLD_FRACTION)
    if warm is not None:
        if set(warm.families) != set(families):
            return None
        cold, _ = _cold_grid(cell, scan, kinds)
        spacing = {key: _Spacing(grid) for key, grid in cold.items()}
        for key, fam in warm.families.items():
            source = _source(key)
            if source not in requests:
                continue
            # the nearby cell's roots, in the family that shoots them, and the cold grid's points
            # next to its (and this cell's) kinks and next to the edges of its landed ranges
            grid = cold[source]
            window = FEATURE_WINDOW * (grid[-1] - grid[0])
            # (at an interface the warm grid is clustered as the cold one, to both sides: an edge
            # there, where a cupola's apex meets the interface, needs no more than the edge rounds)
            kinks = list(warm.breaks) + list(heights[1:-1]) if fam.kinked else []
            features = [e for e in _edge_points(fam) if all(abs(e - b) > window for b in kinks)]
            if key == source:                          # the ends of its range, if they moved
                features += _moved_ends(grid, fam.params)
            near_feature = np.zeros(grid.size, dtype=bool)
            for b in features:
                near_feature |= np.abs(grid - b) <= window
            # and its own points that the edge rounds put next to each edge (the last two rounds')
            close = np.zeros(fam.params.size, dtype=bool)
            for b in _edge_points(fam):
                close |= np.abs(fam.params - b) <= spacing[source](b) * (EDGE_POINTS + 1.0) ** (2 - EDGE_ROUNDS)
            requests[source] = _union(requests[source], np.asarray(warm.found.get(key, []), dtype=float),
                                      grid[near_feature], fam.params[close])
        certified = _refine(families, requests, scan.run, heights[1:-1], warm, WARM_ROUNDS, spacing)
        if not certified:
            return None
    else:
        _refine(families, requests, scan.run, heights[1:-1])
    return families


#: Newton steps a followed root may take (its polish's own stop: the step below 1e-14 relative).
FOLLOW_STEPS = 12


def _followed_root(quick, r0, fam):
    """The root of F (``quick(p)`` -> (F, F') in this cell) that continues the root ``r0`` of a nearby
    cell's scanned family ``fam``: Newton from r0, every iterate between r0's second scan neighbours
    and F' of one sign all the way (no fold between: the same root, not a neighbour); None
    otherwise, or where a shot does not land or Newton does not converge in FOLLOW_STEPS steps."""
    p = fam.params
    i = int(np.searchsorted(p, r0))
    lo, hi = p[max(i - 2, 0)], p[min(i + 1, p.size - 1)]
    t, rising, last_step = float(r0), None, None
    for _ in range(FOLLOW_STEPS):
        got = quick(t)
        if got is None:
            return None
        f, d = got
        if f == 0.0:
            return t
        if not (math.isfinite(f) and math.isfinite(d)) or d == 0.0 or (rising is not None and (d > 0) != rising):
            return None
        rising = d > 0
        new = t - f / d
        if not lo < new < hi:
            return None
        if _converged(abs(new - t), t, last_step, None):
            return new
        last_step, t = abs(new - t), new
    return None


def followed_candidates(cell, rtol, record, kinds=None):
    """Each kind's least band and least stable band of a nearby cell's search ``record`` (a
    SearchRecord, :func:`is_near`) followed into ``cell``: every root of its pieces polished by
    Newton from the nearby one in this cell (:func:`_followed_root`), and the band made of them as
    the search makes it.  The derivative of a band along its branch, at no search's cost (a fit's
    sensitivities): no scan, so a band born between the two cells is not seen (nor one where the
    nearby cell had none).
    Returns (the MethodResult, or None where the record is not near or a root is not followed;
    the shots, nfev spent)."""
    t0 = time.perf_counter()
    scan = _Scan(cell)
    kinds = scan.kinds if kinds is None else tuple(kinds)
    spent = [0, 0]

    def count(n):
        spent[0] += 1
        spent[1] += n
    if record is None or not is_near(record, cell, kinds) or set(_families(scan, kinds)) != set(record.families):
        return None, spent
    moved = {}                                          # (key, the nearby root): this cell's root
    origins = list(dict.fromkeys(record.least.values()))     # each band once
    for origin in origins:
        for key, r0 in origin:
            if (key, r0) not in moved:
                root = _followed_root(_quick(cell, key, scan, rtol, count), r0, record.families[key])
                if root is None:
                    return None, spent
                moved[key, r0] = root
    found = {}
    for (key, _), root in moved.items():
        found.setdefault(key, []).append(root)
    stats = lambda: SolverStats("reverse (followed)", spent[0], spent[1], time.perf_counter() - t0)
    made = {origin: band for band, origin in _made_bands(cell, scan, kinds, found, rtol, count, stats)}
    bands = []
    for origin in origins:
        band = made.get(tuple((key, moved[key, r0]) for key, r0 in origin))
        if band is None:                                # its pieces no longer make it
            return None, spent
        bands.append(band)
    bands.sort(key=lambda b: b.dissipation)              # none where the nearby cell had none
    return MethodResult(Status.SUCCESS, tuple(bands), "", stats() if not bands else bands[0].stats), spent


def layered_candidates(cell, rtol, kinds=None, warm=None, follow=None):
    """Every extremal of a layered (or Couette) unit cell, refracted at each interface, and every band
    deflected along an interface, least D first, as a MethodResult whose stats count every shot.
    ``kinds``: the free-end kinds to scan (default: all of the cell's, :func:`cell_kinds`).

    ``warm``: the SearchRecord of a nearby cell's search (:func:`is_near`; ignored otherwise).  The
    scan then starts from :data:`WARM_FRACTION` of the full grid (the cold one has
    :data:`COLD_FRACTION`) and that cell's roots, and the slope bound on each interval takes the
    larger of this scan's curvature and that cell's denser one; the warm scan stands only if the
    bound clears every interval within :data:`WARM_ROUNDS` rounds, else the cold search is run (the
    warm attempt's shots counted too).  The result's ``search`` is this search's SearchRecord, for
    the next cell.

    ``follow``: the SearchRecord of a nearby cell whose least bands are followed into this one
    (:func:`followed_candidates`), with no search; where one cannot be, the cold search runs (the
    attempt's shots counted too)."""
    t0 = time.perf_counter()
    spent = [0, 0]
    if follow is not None:
        followed, spent = followed_candidates(cell, rtol, follow, kinds)
        if followed is not None:
            return followed
    scan = _Scan(cell)
    kinds = scan.kinds if kinds is None else tuple(kinds)
    warmed = warm is not None and is_near(warm, cell, kinds)
    families = None
    if warmed:
        families = _scanned(cell, scan, kinds, warm)
        warmed = families is not None
    if families is None:                                # cold (after a warm scan not certified: both counted)
        families = _scanned(cell, scan, kinds, None)

    accurate = list(spent)                              # shots, nfev (of a follow that did not stand, too)

    def count(n):
        accurate[0] += 1
        accurate[1] += n

    # polish every bracket of every family, then make its band with the profile's own shots
    found = {}
    scan_breaks = tuple(sorted(c[1] for c in scan.corners))     # where cupolas' and contacts' F has a kink
    for key, fam in families.items():
        p, F, slope = fam.params, fam.value.copy(), fam.slope.copy()
        ok = fam.landed
        roots = []
        quick = _quick(cell, key, scan, rtol, count)
        # a scan value within the scan's error of zero may have the wrong sign (a close pair's
        # middle point read +1.5e-7 where F is -1e-7, and the pair was lost): shot accurately
        accurate_near_zero(quick, p, F, slope, ok, scan_breaks if fam.kinked else ())
        # the intervals that can hold a root: a zero, a sign change, or F' turning towards zero
        # (what _may_turn_through_zero asks first), every other one skipped at once
        with np.errstate(invalid="ignore"):
            sign = np.sign(F[:-1])
            turning = (sign * slope[:-1] < 0) & (sign * slope[1:] > 0) & (F[:-1] * F[1:] > 0)
            maybe = ok[:-1] & ok[1:] & ((F[:-1] == 0.0) | (F[:-1] * F[1:] < 0) | turning)
        for i in np.nonzero(maybe)[0].tolist():
            if F[i] == 0.0:
                roots.append(p[i])
            elif F[i] * F[i + 1] < 0:
                root = _polish(quick, p[i], p[i + 1], F[i], F[i + 1], slope[i], slope[i + 1])
                if root is not None:
                    roots.append(root)
                if root is None or not p[i] <= root <= p[i + 1]:
                    # the scan's signs were off: accurate ends of one sign may hold a close pair
                    roots += _close_pair(quick, p[i], p[i + 1])
            elif _may_turn_through_zero(F[i], F[i + 1], slope[i], slope[i + 1], p[i + 1] - p[i]):
                roots += _close_pair(quick, p[i], p[i + 1])
        for i in np.nonzero(ok[:-1] != ok[1:])[0]:
            j, u = (i, i + 1) if ok[i] else (i + 1, i)
            roots += _root_at_edge(quick, p[j], p[u], F[j], slope[j])
        # two brackets astride one root (a scan point within the scan's error of it) give it twice
        roots = sorted(roots)
        found[key] = [r for i, r in enumerate(roots) if i == 0 or r - roots[i - 1] > 1e-10 * max(1.0, abs(r))]
    stats = lambda: SolverStats("reverse (warm)" if warmed else "reverse", scan.shots + accurate[0],
                                scan.nfev + accurate[1], time.perf_counter() - t0)
    made = _made_bands(cell, scan, kinds, found, rtol, count, stats)
    made.sort(key=lambda m: m[0].dissipation)
    # each kind's least band that a minimum may return (constrained minimisers have no index), and
    # its least stable one
    least = {}
    for band, origin in made:
        if band.morse_index in (0, None):
            least.setdefault((band.kind, "least"), origin)
        if band.morse_index == 0:
            least.setdefault((band.kind, "stable"), origin)
    record = SearchRecord(cell, kinds, families, found, scan_breaks, least)
    out = tuple(band for band, _ in made)
    if not out:
        return MethodResult(Status.NOT_CONVERGED, message=f"no extremal or deflected band found "
                            f"({scan.shots + accurate[0]} shots)", stats=stats(), search=record)
    return MethodResult(Status.SUCCESS, out, "", out[0].stats, search=record)


def _made_bands(cell, scan, kinds, found, rtol, count, stats):
    """[(band, origin)] of every candidate made from the roots ``found`` ({family key: roots}), each
    band shot once more by the shots that make its profile; ``origin``: the ((family key, root), ...)
    of its pieces, bottom first.  ``count(nfev)`` counts each shot; ``stats()`` gives the search's
    stats once every shot is made, for every band."""
    refracted = []
    for kind in kinds:
        for root in found.get(kind, []):
            shot = FreeEndShot(cell, kind, float(root), rtol, dense=False)
            count(shot.nfev)
            if shot.ended == "foot" and abs(shot.residual) < 1e-9:
                refracted.append((shot, ((kind, root),)))
    for key in (key for key in found if isinstance(key, tuple) and key[0] == "corner"):
        w_k, h_k, mu_b, _ = scan.corners[key[1]]
        for root in found[key]:
            shot = FreeEndShot(cell, "wall", h_k, rtol, dense=False, contact_phi=float(root), mu_start=mu_b)
            count(shot.nfev)
            if shot.ended == "foot" and abs(shot.residual) < 1e-9:
                refracted.append((shot, ((key, root),)))
    # the pieces of deflected bands: below the first stretch, between two, above the last, each with
    # its origin
    lowers, middles, uppers = {}, {}, {}             # by interface k; middles by (k above, j below)
    for key in found:
        if not (isinstance(key, tuple) and key[0] in ("lower", "middle")):
            continue
        w_k, _, mu_b, _ = scan.corners[key[1]]
        stop_at = scan.corners[key[2]][0] if key[0] == "middle" else None
        for r_a in found[key]:
            piece = LowerShot(cell, w_k, mu_b, float(r_a), rtol, stop_at=stop_at)
            count(piece.nfev)
            if piece.landed:
                (lowers.setdefault(key[1], []) if key[0] == "lower" else middles.setdefault(key[1:], [])).append(
                    (piece, (key, r_a)))
    reached = set(lowers) | {k for k, _ in middles}      # the stretches some chain reaches
    for k in scan.deflecting:
        w_k, _, mu_b, mu_a = scan.corners[k]
        uppers[k] = []
        if k not in reached:
            continue
        for kind in scan.kinds:
            key = ("upper-" + kind, k)
            for root in found.get(key, []):
                up = FreeEndShot(cell, kind, float(root), rtol, dense=False, stop_at=w_k)
                count(up.nfev)
                if up.ended == "interface" and abs(up.residual - mu_b / mu_a) < 1e-11:
                    uppers[k].append((up, (key, root)))
    deflected = []                                      # (interfaces of the stretches, lower, middles, upper)

    def chains(path, lower, pieces):
        """Every chain that continues the stretches ``path`` (bottom first) upward."""
        k = path[-1]
        for up in uppers[k] + [None]:
            deflected.append((path, lower, pieces, up))
        for (top, j), found_middles in middles.items():
            if j == k:                                  # (assemble keeps those that leave each stretch inside r_a)
                for middle in found_middles:
                    chains(path + [top], lower, pieces + [middle])
    for k, found_lowers in lowers.items():
        for low in found_lowers:
            chains([k], low, [])
    done = stats()                                      # every shot is made: one stats for every band
    made = [(shot.band(done), origin) for shot, origin in refracted]
    for path, low, pieces, up in deflected:
        band = assemble(cell, [scan.corners[k] for k in path], low[0], [m[0] for m in pieces],
                        None if up is None else up[0], rtol, done)
        if band is not None:
            made.append((band, (low[1],) + tuple(m[1] for m in pieces) + (() if up is None else (up[1],))))
    return made


def _root_at_edge(quick, landed, astray, F, slope):
    """A root between the scan's last landed point and the edge of the landed range, or none.

    Where the range ends at a critical angle F runs like F_e + a sqrt(distance to the edge), so a
    root can lie closer to the edge than any scan point (1.4e-6 in a loaded two-layer cell).  The
    landed point's F and F' are extrapolated to the far end of the interval, linearly and as a
    square root (F + 2 d F'); only where either changes sign is the edge located by bisection on
    accurate shots and F read there."""
    d = astray - landed
    if not (math.isfinite(F) and math.isfinite(slope)) or F == 0.0:
        return []
    if (F + d * slope) * F > 0 and (F + 2.0 * d * slope) * F > 0:
        return []
    inside, outside, f_in = landed, astray, None
    for _ in range(60):
        if abs(outside - inside) <= 1e-13 * max(1.0, abs(inside)):
            break
        mid = 0.5 * (inside + outside)
        got = quick(mid)
        if got is None:
            outside = mid
        else:
            inside, f_in = mid, got[0]
    end = quick(landed)
    if f_in is None or end is None or f_in * end[0] >= 0:
        return []
    a, b, fa, fb = (inside, landed, f_in, end[0]) if inside < landed else (landed, inside, end[0], f_in)
    root = _polish(quick, a, b, fa, fb)
    return [root] if root is not None and a <= root <= b else []


def _quick(cell, key, scan, rtol, count):
    """F(p), F'(p) of the family ``key`` from one accurate shot (:func:`eulag.shots.quickshot.land`);
    ``quick(p, loose=True)``: from a shot at :data:`eulag.search.polish.LOOSE_RTOL`, where that is
    accurate enough (Newton's first step from a wide bracket, a sign near zero)."""
    name, k = (key[0], key[1]) if isinstance(key, tuple) else (key, -1)
    top = cell.H + cell.surcharge

    def free_end(kind, p, land_rtol, stop_at=None):
        y0 = start_states(cell, kind, [p])[0][1]          # FreeEndShot's start, without the object
        if y0 is None:                                     # the cases of its own: FreeEndShot decides
            shot = FreeEndShot(cell, kind, float(p), rtol, dense=False, integrate=False)
            if shot.y0 is None:
                return shot
            y0 = shot.y0
        return quickshot.land(cell, y0, land_rtol, cell.mu(top - y0[1]), stop_at=stop_at)

    def quick(p, loose=False):
        tol = max(rtol, LOOSE_RTOL) if loose else rtol
        if name in scan.kinds:
            got = free_end(name, p, tol)
            if isinstance(got, FreeEndShot):           # all on the series: no integration
                return (got.residual, got.slope) if got.ended == "foot" else None
            count(got.nfev)
            return quickshot.foot_residual_and_slope(got) if got.ended == "foot" else None
        w_k, _, mu_b, mu_a = scan.corners[k]
        if name == "corner":
            got = quickshot.land(cell, [cell.inner_radius, w_k, float(p), 0.0, 0.0, 0.0, 1.0], tol, mu_b)
            count(got.nfev)
            return quickshot.foot_residual_and_slope(got) if got.ended == "foot" else None
        if name == "lower":
            got = quickshot.land(cell, [float(p), w_k, 0.0, 0.0, 1.0, 0.0, 0.0], tol, mu_b)
            count(got.nfev)
            return quickshot.foot_residual_and_slope(got) if got.ended == "foot" else None
        if name == "middle":                           # stopped at the stretch below, at its critical angle
            w_j, _, mu_bj, mu_aj = scan.corners[key[2]]
            got = quickshot.land(cell, [float(p), w_k, 0.0, 0.0, 1.0, 0.0, 0.0], tol, mu_b, stop_at=w_j)
            count(got.nfev)
            if got.ended != "stopped":
                return None
            c, slope = refraction.stop_cos_and_slope(got.y, cell.pressure)
            return float(c) - mu_bj / mu_aj, float(slope)
        got = free_end(name[len("upper-"):], p, tol, stop_at=w_k)
        if isinstance(got, FreeEndShot):               # all on the series: it meets no interface
            return None
        count(got.nfev)
        if got.ended != "stopped":
            return None
        c, slope = refraction.stop_cos_and_slope(got.y, cell.pressure)
        return float(c) - mu_b / mu_a, float(slope)
    return quick
