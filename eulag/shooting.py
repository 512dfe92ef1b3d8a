"""Shooting: integrate the arc-length equations from one end and meet the other.

Every band is a solution of one ODE in (r, w = H + h0 - h), the same in every
scene (:mod:`eulag.derivation`); a scene sets only where the band starts and
ends.  Two ways to shoot:

Reverse shooting starts *at* the free end and integrates down to the floor.
The free end is a one-parameter family (the top radius R_c of an open band,
the apex height h_top of a cupola); the extremals are the parameters whose
band lands on (R_s, 0).  At the surface of a loaded cell the end is regular
and the transversality condition gives r'(H) = 0; at the plain cell's surface
and at any apex it is a regular singular point and the band starts on the
regular series.  The derivative of the family in its parameter, carried by
the variational equations, is the Jacobi field that meets the free-end
condition: its zeros between the free end and the foot count the band's
Morse index, and its normal part at the foot is dF/d(parameter) for Newton.

The plain cell has more structure, which :class:`ScaleFreeShot` uses: the
band with top radius R_c is R_c times the one with R_c = 1 (and likewise for
cupolas), so one scale-free shot per kind carries every extremal of every
plain cell; the cell H/R_s = k meets it where w = k r.  Its Jacobi field is
the dilation about the corner, whose zeros are the folds of w/r.

Forward shooting starts at (R_s, 0) with an unknown angle phi0 and aims at the
free end: under a load at r'(H) = 0 on the surface (a regular end), in the
plain cell and at an apex at the singular point, where the shot is stopped at
a small cut-off (or wherever it turns back) and compared with the tangent the
regular series gives there.  A bracket scan followed by brentq finds every
extremal it can resolve.
"""
from __future__ import annotations

import bisect
import collections
import dataclasses
import functools
import math
import time
import warnings

import numpy as np
from scipy.integrate import solve_ivp

from . import _rhs, compiled, refraction
from .refraction import TINY_LOAD, foot_slope, stop_cos_and_slope
from .model import Band, MethodResult, SolveError, Status

#: x = w/R_c (open) or rho/u_0 (closed) where the series hands over to the ODE.
#: The 12-term series' last terms there are 5e-19 (open, radius of convergence
#: about 1.7) and 2e-19 (closed, about 3); the test suite checks the hand-over.
SERIES_HANDOVER = {"open": 0.3, "closed": 0.5}
#: Scale-free shots stop when r reaches this: bands with R_c (or apex depth)
#: below 1e-9 R_s are not resolved; their H/R_s differs from 1/sqrt(2) by < 1e-17.
FAR_RADIUS = 1e9
DEFAULT_RTOL = 1e-13
#: The compiled graph shot's tolerance, as a multiple of the one asked for (see _graph_integrate).
GRAPH_RTOL_COMPILED = 0.01
KINDS = ("open", "closed")
#: The kinds of a Couette cell: no axis to close on, so the closed kind ends on the cylinder.
WALL_KINDS = ("open", "wall")


def cell_kinds(cell):
    """The kinds of band the cell has: open and closed, or open and wall with an inner cylinder."""
    return WALL_KINDS if cell.has_wall else KINDS


def _unsupported(name, cell, why):
    return MethodResult(Status.UNSUPPORTED, message=f"{name}: {why} ({cell.describe()})")


def _success(bands, stats):
    return MethodResult(Status.SUCCESS, tuple(sorted(bands, key=lambda b: b.dissipation)), "", stats)


def brentq(*args, **kwargs):
    """scipy.optimize.brentq, imported on first use (scipy.optimize costs a quarter second to import)."""
    from scipy.optimize import brentq as _brentq
    return _brentq(*args, **kwargs)


# ----------------------------------------------------------------- series helpers

def regular_start(kind, x):
    """State (r, w, phi, D) of the scale-free regular band at series parameter x.

    open: R_c = 1, w = x, tangent pointing down.  closed: u_0 = 1 (the head
    at the apex), radius r = x, tangent pointing outward and down.
    """
    if kind == "open":
        delta, slope, diss = _rhs.open_series(x)
        return np.array([1.0 + delta, x, math.atan2(-1.0, slope), diss])
    delta, slope, diss = _rhs.closed_series(x)
    return np.array([x, 1.0 + delta, math.atan2(-slope, 1.0), diss])


def series_point(kind, x):
    """Scale-free (r, w) of the regular band at series parameter x (vectorised)."""
    x = np.asarray(x, dtype=float)
    series = _rhs.open_series if kind == "open" else _rhs.closed_series
    delta = series(x)[0]
    return (1.0 + delta, x) if kind == "open" else (x, 1.0 + delta)


def fold_function(y):
    """r**2 d(w/r)/ds along a scale-free shot: its zeros are the folds of H/R_s.

    It is also the normal component of the dilation about the corner (0, H),
    the Jacobi field of the plain cell's family at fixed H; its zeros inside
    a band count the band's Morse index.
    """
    r, w, phi = y[0], y[1], y[2]
    return -r * np.sin(phi) - w * np.cos(phi)


# ----------------------------------------------------------------- building bands

class PiecewiseCurve:
    """curve(t), t in [0, 1] from bottom to top end; pieces weighted by approximate length."""

    def __init__(self, pieces):
        self.pieces = pieces                       # [(length, f(tau) -> (r, h))]
        lengths = np.array([p[0] for p in pieces], dtype=float)
        self.edges = np.concatenate([[0.0], np.cumsum(lengths) / lengths.sum()])

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        flat = np.atleast_1d(t)
        r = np.empty_like(flat)
        h = np.empty_like(flat)
        j = np.clip(np.searchsorted(self.edges, flat, side="right") - 1, 0, len(self.pieces) - 1)
        for i, (_, f) in enumerate(self.pieces):
            m = j == i
            if np.any(m):
                a, b = self.edges[i], self.edges[i + 1]
                r[m], h[m] = f((flat[m] - a) / (b - a))
        return (r.reshape(t.shape), h.reshape(t.shape)) if t.ndim else (float(r[0]), float(h[0]))


def make_band(cell, kind, R_c, h_top, dissipation, deficit, morse_index, curve, stats):
    """A Band of the unit cell; its profile samples come from ``curve`` when first asked for."""
    for name, value in (("R_c", R_c), ("h_top", h_top), ("dissipation", dissipation), ("deficit", deficit)):
        if not math.isfinite(value):
            raise SolveError(f"{stats.method}: {name} came out as {value} in the cell {cell.describe()}")
    return Band(kind=kind, H=cell.H, Rs=1.0, R_c=float(R_c), h_top=float(h_top),
                dissipation=float(dissipation), deficit=float(deficit),
                stable=None if morse_index is None else morse_index == 0,
                morse_index=morse_index, stats=stats, _curve=curve, cell=cell)


def _series_piece(kind, x_from, x_to, lam, top):
    """(r, h) along the scale-free series from x_from to x_to, scaled by lam, h = top - w."""
    def f(tau):
        r_u, w_u = series_point(kind, x_from + (x_to - x_from) * np.asarray(tau))
        return lam * r_u, top - lam * w_u
    return f


# ----------------------------------------------------------------- scale-free shots (plain cell)

class ScaleFreeShot:
    """The plain cell's regular band of one kind, from its singular end out to r = FAR_RADIUS.

    Attributes: ``kind``, ``sol`` (dense output of (r, w, phi, D) in arc
    length s from the series hand-over), ``s`` and ``y`` (the step nodes),
    ``folds`` (arc lengths where H/R_s = w/r is stationary), ``nfev``.
    """

    def __init__(self, kind, rtol=DEFAULT_RTOL, events=(), stop_at_fold=False):
        self.kind = kind
        self.rtol = rtol
        far = lambda s, y: y[0] - FAR_RADIUS
        far.terminal = True
        fold = lambda s, y: fold_function(y)
        fold.terminal = stop_at_fold     # the branch of minima ends at its first fold
        sol = solve_ivp(_rhs.arc_rhs, (0.0, 10 * FAR_RADIUS), regular_start(kind, SERIES_HANDOVER[kind]),
                        method="DOP853", rtol=rtol, atol=rtol * 1e-3, dense_output=True,
                        events=[far, fold, *events])
        if sol.status != 1:
            raise SolveError(f"scale-free {kind} shot (DOP853, rtol={rtol:g}) did not reach "
                             f"r = {FAR_RADIUS:g}: {sol.message}")
        self.sol = sol.sol
        self.s, self.y = sol.t, sol.y
        self.folds = sol.t_events[1]
        self.event_times = sol.t_events[2:]
        self.nfev = sol.nfev

    @staticmethod
    def series_crossing(kind, k):
        """Series parameter x of a crossing w = k r inside the series segment, or None."""
        x0 = SERIES_HANDOVER[kind]
        if kind == "open":
            g = lambda x: x - k * series_point("open", x)[0]
            if g(x0) <= 0:
                return None
            return brentq(g, 0.0, x0, xtol=1e-300, rtol=1e-15)
        g = lambda x: series_point("closed", x)[1] - k * x
        if g(x0) >= 0:
            return None
        # g > 0 at x = 1/(2k), half the leading-order root 1/k.
        return brentq(g, min(x0, 0.5 / k), x0, xtol=1e-300, rtol=1e-15)

    def crossings(self, k):
        """Arc lengths s where the shot meets w = k r, sorted."""
        return sorted(self.crossings_many(np.array([float(k)]))[1].tolist())

    def crossings_many(self, ks):
        """Every crossing for every k in ``ks`` at once: (index into ks, arc length s).

        H/R_s = w/r is monotone between folds, so with the folds added to the
        step nodes each crossing shows as one sign change of w/r - k (found for
        all k at once), refined by Newton on the dense output (its tangent gives
        d(w/r)/ds), safeguarded by the bracket.
        """
        ks = np.asarray(ks, dtype=float)
        if not hasattr(self, "_breaks"):
            s = np.union1d(self.s, self.folds)
            y = self.sol(s)
            self._breaks = (s, y[1] / y[0])
        s, ratio = self._breaks
        g = ratio[None, :] - ks[:, None]
        ki, si = np.nonzero(np.sign(g[:, :-1]) * np.sign(g[:, 1:]) < 0)
        t = np.array([self._refine(ks[n], s[i], s[i + 1], g[n, i]) for i, n in zip(si, ki)])
        exact = np.nonzero(g == 0.0)
        ki = np.concatenate([ki, exact[0]])
        t = np.concatenate([t, s[exact[1]]])
        return ki, t

    def _refine(self, k, a, b, ga):
        """Root of w/r - k on [a, b] (one sign change): Newton with bisection as the safeguard."""
        sa = math.copysign(1.0, ga)
        t = 0.5 * (a + b)
        for _ in range(60):
            r, w, phi, _ = self.state_at(t)
            g = w / r - k
            if g == 0.0:
                return t
            if math.copysign(1.0, g) == sa:
                a = t
            else:
                b = t
            dg = (-math.sin(phi) * r - w * math.cos(phi)) / (r * r)
            step = g / dg if dg != 0.0 else math.inf
            new = t - step
            if not a < new < b:
                new = 0.5 * (a + b)
            if abs(new - t) <= 4e-16 * max(1.0, abs(t)) or b - a <= 4e-16 * max(1.0, abs(t)):
                return new
            t = new
        return t

    def state_at(self, t):
        """``sol(t)`` at one arc length, as floats, to the last bit: the same DOP853 interpolant
        (the step scipy would pick) in float arithmetic, without scipy's Python layers around it
        (a crossing's Newton and a band's end evaluate it a few times each)."""
        if not hasattr(self, "_nodes"):
            self._nodes, self._steps = self.sol.ts.tolist(), {}
        seg = min(max(bisect.bisect_left(self._nodes, t) - 1, 0), len(self._nodes) - 2)
        step = self._steps.get(seg)
        if step is None:
            p = self.sol.interpolants[seg]
            step = self._steps[seg] = (float(p.t_old), float(p.h), p.F[::-1].tolist(), p.y_old.tolist())
        t_old, h, coefficients, y_old = step
        x = (t - t_old) / h
        y0 = y1 = y2 = y3 = 0.0
        for n, (f0, f1, f2, f3) in enumerate(coefficients):     # as Dop853DenseOutput, one point
            m = x if n % 2 == 0 else 1 - x
            y0, y1, y2, y3 = (y0 + f0) * m, (y1 + f1) * m, (y2 + f2) * m, (y3 + f3) * m
        return y0 + y_old[0], y1 + y_old[1], y2 + y_old[2], y3 + y_old[3]

    def states_on_steps(self, i, t):
        """The dense output at arc lengths ``t`` (m,), each t[j] on the step that ends at node i[j]:
        scipy's DOP853 interpolants evaluated all at once (calling ``sol`` costs a Python call per step)."""
        if not hasattr(self, "_stacked"):
            parts = self.sol.interpolants
            self._stacked = (np.array([p.t_old for p in parts]), np.array([p.h for p in parts]),
                             np.stack([p.F for p in parts]), np.stack([p.y_old for p in parts]))
        t_old, h, F, y_old = self._stacked
        seg = np.asarray(i) - 1
        x = ((np.asarray(t) - t_old[seg]) / h[seg])[:, None]
        y = np.zeros((x.shape[0], y_old.shape[1]))
        for n, q in enumerate(reversed(range(F.shape[1]))):     # as Dop853DenseOutput, vectorised over steps
            y += F[seg, q]
            y *= x if n % 2 == 0 else 1 - x
        return (y + y_old[seg]).T

    def morse_index(self, s):
        """Folds strictly between the singular end and arc length s."""
        return int(np.count_nonzero(self.folds < s))


@functools.lru_cache(maxsize=8)
def scale_free_shot(kind, rtol=DEFAULT_RTOL):
    """The cached scale-free regular band of ``kind`` ('open' or 'closed')."""
    t0 = time.perf_counter()
    shot = ScaleFreeShot(kind, rtol)
    shot.seconds = time.perf_counter() - t0
    return shot


def band_on_shot(kind, shot, cell, s=None, x=None, stats=None):
    """The band of the plain cell through the scale-free shot at arc length s (or series x)."""
    k = cell.H
    if x is not None:                      # crossing inside the series segment
        r_u, w_u = (float(v) for v in series_point(kind, x))
        series = _rhs.open_series if kind == "open" else _rhs.closed_series
        delta, _, diss = series(x)
        lam = 1.0 / r_u
        pieces = [(1.0, _series_piece(kind, x, 0.0, lam, k))]
        index = 0
    else:
        r_u, w_u, _, diss = shot.state_at(s)
        delta = r_u - 1.0 if kind == "open" else w_u - 1.0
        lam = 1.0 / r_u
        ode = lambda tau, s=s: (lambda y: (lam * y[0], k - lam * y[1]))(shot.sol(s * (1.0 - np.asarray(tau))))
        pieces = [(s, ode), (SERIES_HANDOVER[kind], _series_piece(kind, SERIES_HANDOVER[kind], 0.0, lam, k))]
        index = shot.morse_index(s)
    if kind == "open":
        R_c, h_top, deficit = lam, k, delta / (1.0 + delta)
    else:
        R_c, h_top, deficit = 0.0, delta * lam, 1.0
    return make_band(cell, kind, R_c, h_top, diss * lam**4, deficit, index, PiecewiseCurve(pieces), stats)


def family_bands(cell, kind, shot, stats):
    """Every band of ``kind`` in the plain cell on the scale-free shot."""
    k = cell.H
    bands = []
    x = ScaleFreeShot.series_crossing(kind, k)
    if x is not None:
        bands.append(band_on_shot(kind, shot, cell, x=x, stats=stats))
    bands += [band_on_shot(kind, shot, cell, s=s, stats=stats) for s in shot.crossings(k)]
    return bands


# ----------------------------------------------------------------- free-end shots (any cell)

@dataclasses.dataclass
class FreeEndShot:
    """The band of ``cell`` that leaves its free end with ``param``, down to the floor.

    ``param`` is R_c (open), h_top (closed) or the contact height h_w on a Couette cell's
    cylinder (wall: the band leaves (R_i, h_w) at the junction angle, and its D includes the
    slip along the cylinder above), at R_s = 1.  ``ended`` is
    'foot' when the band reached h = 0, otherwise where it went astray
    ('axis', 'surface', 'lost', in a layered cell 'critical'; 'interface' when
    stopped at ``stop_at``, where ``residual`` is cos(phi) and ``slope`` its
    derivative).  In a layered cell the shot refracts at every interface
    (:func:`eulag.refraction.descend`) and ``crossings`` lists them.  At the foot: ``residual`` = r - 1,
    ``slope`` = d residual / d param, ``morse_index`` = zeros of the Jacobi
    field's normal part strictly between the free end and the foot.
    """
    cell: object
    kind: str
    param: float
    rtol: float
    to_radius: bool = False       # stop where r = R_s instead of at the floor (branches at fixed load)
    dense: bool = True            # keep the dense output (the band's profile); Newton iterates need not
    ended: str = "lost"
    residual: float = math.nan
    slope: float = math.nan
    morse_index: int = -1
    dissipation: float = math.nan
    foot_head: float = math.nan
    nfev: int = 0
    descent: object = None        # the refraction.Descent of the shot (None when it is all series)
    s_foot: float = 0.0
    pieces_top: tuple = ()

    crossings: tuple = ()         # interfaces crossed, from the bottom up (layered cells)
    stop_at: object = None        # w of an interface to stop at: the top piece of a deflected band
    integrate: bool = True        # False: only set ``y0``, the start below the free end (a batched scan)
    y0: object = None
    # a wall band pinned where an interface meets the cylinder (param = the interface's height):
    # the descending tangent angle there, the shot starting in the layer below (of mu ``mu_start``)
    contact_phi: object = None
    mu_start: object = None

    def __post_init__(self):
        cell, kind, param = self.cell, self.kind, self.param
        corners = refraction.interfaces(cell)
        h0 = cell.surcharge
        top, bottom = cell.H + h0, cell.H + h0           # w at h = 0 is H + h0
        self.bottom = bottom
        if kind == "wall":                                 # the contact (R_i, h_w) on the cylinder
            if not 0.0 < param < cell.H:
                self.ended = "surface"
                return
            # the junction angle (derivation.wall_contact_condition): the descending tangent has
            # vertical component mu_wall/mu; d/d(h_w) moves the start up the wall (dw = -1)
            if self.contact_phi is None:
                y0 = [cell.inner_radius, top - param, -math.asin(contact_cos(cell, param)), 0.0, 0.0, -1.0, 0.0]
            else:                                          # pinned at a corner: the family is in the angle
                y0 = [cell.inner_radius, top - param, self.contact_phi, 0.0, 0.0, 0.0, 1.0]
            self.pieces_top = ()
        elif kind == "open":
            if h0 > TINY_LOAD:                             # regular end: r = R_c, r'(H) = 0
                y0 = surface_start(param, h0)
                self.pieces_top = ()
            else:                                          # singular end: the regular series
                x0 = SERIES_HANDOVER["open"]
                if corners:                                # hand over above the first interface
                    x0 = min(x0, 0.5 * corners[0][0] / param)
                if x0 * param >= bottom:                   # the whole band is series
                    return self._series_only(bottom / param)
                st = regular_start("open", x0)
                y0 = [param * st[0], param * st[1], st[2], param**4 * st[3], st[0], st[1], 0.0]
                self.pieces_top = ((x0 * param, _series_piece("open", x0, 0.0, param, top)),)
        else:
            u0 = top - param                               # head at the apex
            if h0 * (1 - 1e-12) <= u0 < h0:
                u0 = h0                                    # the junction, up to rounding in H + h0 - h_top
            if u0 < h0 or u0 <= 0 or param <= 0:
                self.ended = "surface"                     # apex above the surface or below the floor
                return
            x0 = SERIES_HANDOVER["closed"]
            below = [iface[0] for iface in corners if iface[0] > u0]
            if below and u0 * (1 + _rhs.closed_series(x0)[0]) >= below[0]:
                # the series must end above the first interface below the apex
                gap = 0.5 * (below[0] / u0 - 1.0)
                x0 = _series_reaching(gap, x0)
            st = regular_start("closed", x0)
            if self.to_radius and x0 * u0 >= 1.0:          # r = R_s on the series
                return self._series_only(1.0 / u0)
            if not self.to_radius and not below and u0 * st[1] >= bottom:   # the foot lies on the series
                # the floor is where (u - u_0)/u_0 = h_top/u_0 (no cancellation in bottom/u_0 - 1)
                return self._series_only(_series_reaching(param / u0, x0))
            # d/d(h_top) = -d/d(u0); the family is the dilation of the scale-free cupola
            y0 = apex_start(u0, st)
            self.pieces_top = ((x0 * u0, _series_piece("closed", x0, 0.0, u0, top)),)
        self.y0 = y0
        if self.integrate:
            self._integrate(y0)

    def _series_only(self, x):
        """A band that is all series (tiny H over a large R_c, or a cupola reaching the floor on it)."""
        cell, kind = self.cell, self.kind
        if kind == "open":
            delta, slope, diss = _rhs.open_series(x)
            r_foot = self.param * (1 + delta)
            self.residual, self.ended = r_foot - 1.0, "foot"
            # dilation: d r_foot / d R_c at fixed w = r_foot/R_c - slope * w / R_c
            self.slope = (1 + delta) - slope * x
            self.dissipation = diss * self.param**4
            self.morse_index = 0
            self.pieces_top = ((1.0, _series_piece("open", x, 0.0, self.param, cell.H + cell.surcharge)),)
        else:
            u0 = cell.H + cell.surcharge - self.param
            delta, slope, diss = _rhs.closed_series(x)
            self.residual, self.ended = u0 * x - 1.0, "foot"
            self.foot_head = u0 * (1.0 + delta)
            if self.to_radius:     # d(head at r = 1)/d(h_top) = -d/du0 [u0 (1 + delta(1/u0))]
                self.slope = -((1.0 + delta) - slope * x)
            else:                  # at fixed w = u0 (1 + delta(x)): dx/du0 = -(1 + delta)/(u0 slope)
                self.slope = -(x - (1.0 + delta) / slope) if slope else math.nan
            self.dissipation = diss * u0**4
            self.morse_index = 0
            self.pieces_top = ((1.0, _series_piece("closed", x, 0.0, u0, cell.H + cell.surcharge)),)
        return None

    def _integrate(self, y0):
        """Shoot down to the floor (or to r = R_s), refracting at any interface on the way."""
        descent = refraction.descend(self.cell, y0, self.rtol, dense=self.dense, to_radius=self.to_radius,
                                     stop_at=self.stop_at, mu_start=self.mu_start)
        self.nfev, self.descent = descent.nfev, descent
        self.crossings = tuple(reversed(descent.crossings))
        slip = self.cell.wall_cost(self.param) if self.kind == "wall" else 0.0
        if descent.ended == "stopped":
            # residual: cos(phi) on the interface (the deflection sets it); slope along the family
            self.ended, self.s_foot = "interface", descent.s_end
            self.residual, self.slope = (float(v) for v in stop_cos_and_slope(descent.y))
            self.morse_index = descent.morse_sign_changes()
            self.dissipation = descent.dissipation + slip
            return
        if descent.ended != "foot":
            self.ended = descent.ended
            return
        y = descent.y
        self.ended, self.s_foot = "foot", descent.s_end
        self.residual, self.foot_head = y[0] - 1.0, y[1]
        # d(foot)/d(param): of the radius at fixed head, or of the head at fixed radius
        self.slope = float(foot_slope(y, self.to_radius))
        self.morse_index = descent.morse_sign_changes()
        self.dissipation = descent.dissipation + slip

    def band(self, stats):
        """The Band (valid only when ended == 'foot' with residual ~ 0)."""
        cell, kind = self.cell, self.kind
        top_h = cell.H + cell.surcharge
        if self.descent is not None and not self.dense:   # shot again, densely, when first drawn
            curve = _LazyCurve(lambda: dataclasses.replace(self, dense=True).band(stats)._curve)
        else:
            pieces = refraction.stage_pieces(self.descent, top_h) if self.descent is not None else []
            curve = PiecewiseCurve(pieces + list(self.pieces_top))
        if kind == "open":
            R_c, h_top, deficit = self.param, cell.H, 1.0 - self.param
        elif kind == "wall":
            R_c, h_top, deficit = cell.inner_radius, self.param, 1.0 - cell.inner_radius
        else:
            R_c, h_top, deficit = 0.0, self.param, 1.0
        band = make_band(cell, kind, R_c, h_top, self.dissipation, deficit, self.morse_index, curve, stats)
        if kind == "wall":
            angle = (contact_angle(cell, self.param) if self.contact_phi is None
                     else refraction.angle_from_vertical(self.contact_phi))
            band = dataclasses.replace(band, contact_angle=angle)
            if self.contact_phi is not None:       # a minimiser at a kink of the slip cost, not an extremal
                band = dataclasses.replace(band, morse_index=None, stable=None)
        return dataclasses.replace(band, crossings=self.crossings) if self.crossings else band


def surface_start(R_c, h0):
    """The regular open end on a loaded surface: (R_c, w = h0), vertical (r' = 0, phi = -pi/2), D = 0,
    with the family's Jacobi field d/dR_c = (1, 0, 0) and its normal part 0."""
    return [R_c, h0, -math.pi / 2, 0.0, 1.0, 0.0, 0.0]


def apex_start(u0, st):
    """A cupola's start on the apex series at head u0, ``st`` = regular_start('closed', x0): the
    dilation of the scale-free cupola, and d/dh_top = -d/du0 its Jacobi field."""
    return [u0 * st[0], u0 * st[1], st[2], u0**4 * st[3], -st[0], -st[1], 0.0]


def start_states(cell, kind, params):
    """The start states ``FreeEndShot(cell, kind, p, integrate=False).y0`` of a scan's free ends,
    without a shot object each, where the end needs no case of its own: a loaded surface's regular
    open end, and a cupola whose series hands over at :data:`SERIES_HANDOVER` above any interface
    and above the floor.  [(param, y0 or None where FreeEndShot must decide)], in the params' order."""
    h0, top = cell.surcharge, cell.H + cell.surcharge
    if kind == "open" and h0 > TINY_LOAD:
        return [(float(p), surface_start(float(p), h0)) for p in params]
    if kind != "closed":
        return [(float(p), None) for p in params]
    st = regular_start("closed", SERIES_HANDOVER["closed"])
    heads = [iface[0] for iface in refraction.interfaces(cell)]
    out = []
    for p in params:
        p = float(p)
        u0 = top - p
        below = next((w for w in heads if w > u0), None)
        if not (u0 >= h0 and u0 > 0 and p > 0) or (below is not None and u0 * st[1] >= below) or (
                below is None and u0 * st[1] >= top):
            out.append((p, None))            # the junction, astray, a shortened series, all series
        else:
            out.append((p, apex_start(u0, st)))
    return out


def contact_cos(cell, h_w):
    """The vertical component of a wall band's tangent at a contact at height h_w: mu_wall/mu
    (:func:`eulag.derivation.wall_contact_condition`), 1 where the wall is as rough as the layer."""
    return cell.wall_mu(h_w) / cell.mu(h_w)


def contact_angle(cell, h_w):
    """A wall band's angle from the vertical at its contact, negative (it leans inward)."""
    return -math.acos(contact_cos(cell, h_w))


def corner_angles(cell, h_k, mu_below, mu_above):
    """The descending tangent angles phi (an interval, or None) of a wall band pinned where the
    interface h_k meets the cylinder, arriving from the layer below.

    The contact height's reduced cost Phi(h_w) (the best band to (R_i, h_w) plus the slip) has a
    kink there; it is a local minimum when Phi' <= 0 below and >= 0 above, i.e. when the
    tangent's vertical component c below satisfies mu_b c <= mu_wall_below (the junction of the
    layer below, c1) and, refracted into the layer above by Snell's law, mu_a c_a >= mu_wall_above
    (c >= c2).  The interval is (c2, c1) when c2 < c1, as angles phi = -asin(c)."""
    c1 = min(cell.wall_friction, mu_below) / mu_below
    c_a = min(cell.wall_friction, mu_above) / mu_above
    s2 = min(1.0, mu_above * math.sqrt(max(0.0, 1.0 - c_a * c_a)) / mu_below)
    c2 = math.sqrt(max(0.0, 1.0 - s2 * s2))
    if not c2 < c1:
        return None
    return -math.asin(c1), -math.asin(c2)


def _series_reaching(gap, x_max):
    """The x in (0, x_max] where the apex series' (u - u_0)/u_0 reaches ``gap``: Newton from its
    leading order x**2/6 (delta is increasing there, and du/drho its derivative), brentq where
    Newton does not settle inside the range."""
    x = min(math.sqrt(6.0 * gap), x_max)
    for _ in range(8):
        delta, slope, _ = _rhs.closed_series(x)
        new = x - (delta - gap) / slope if slope > 0 else math.nan
        if not 0.0 < new <= x_max:
            break
        if abs(new - x) <= 4e-16 * new:
            return new
        x = new
    return brentq(lambda x: _rhs.closed_series(x)[0] - gap, 0.0, x_max, xtol=1e-300, rtol=1e-15)


def free_end_index(cell, kind, param, rtol=1e-11):
    """Morse index of the band of ``kind`` with free-end parameter ``param`` (the Jacobi field's zeros)."""
    shot = FreeEndShot(cell, kind, param, rtol)
    return shot.morse_index if shot.ended == "foot" else None


def _param_grid(kind, cell, n, uniform=0):
    """Scan values of the free-end parameter, clustered (logistically) towards both ends of its
    range, with ``uniform`` more evenly spaced over the middle."""
    z = np.linspace(-18.0, 18.0, n)
    frac = 1.0 / (1.0 + np.exp(-z))
    if uniform:
        frac = np.union1d(frac, np.linspace(0.0, 1.0, uniform + 2)[1:-1])
    return frac if kind == "open" else cell.H * frac       # R_c in (0, 1); h_top in (0, H)


class _RootFinder:
    """Roots of the foot residual F(param) = r_foot - R_s along one kind's free-end family."""

    scan_rtol = 1e-7           # brackets need only signs

    def __init__(self, cell, kind, rtol):
        self.cell, self.kind, self.rtol = cell, kind, rtol
        self.shots = self.nfev = 0

    def shoot(self, param, loose=False):
        # no dense output: a band's profile is shot again, densely, when first drawn
        shot = FreeEndShot(self.cell, self.kind, float(param), self.scan_rtol if loose else self.rtol,
                           dense=False)
        return self.count(shot)

    def count(self, shot):
        """Count a shot made for this search (in the band's stats)."""
        self.shots += 1
        self.nfev += shot.nfev
        return shot

    def count_many(self, shots, nfev):
        """Count ``shots`` shots made together, with their ``nfev`` evaluations."""
        self.shots += shots
        self.nfev += nfev

    def newton(self, guess, iterations=8):
        """Plain Newton from a guess (shots without dense output); the converged shot, or None."""
        t = guess
        for _ in range(iterations):
            shot = FreeEndShot(self.cell, self.kind, float(t), self.rtol, dense=False)
            self.shots += 1
            self.nfev += shot.nfev
            if shot.ended != "foot" or not shot.slope:
                return None
            new = t - shot.residual / shot.slope
            if not 0 < new < (1.0 if self.kind == "open" else self.cell.H):
                return None
            if abs(new - t) <= 1e-13 * max(1.0, abs(t)):     # the band is then good to ~1e-13
                return shot
            t = new
        return None

    def scan(self, n=80, uniform=0, edges=0):
        """Every root the scan brackets (:func:`bracketed_roots` over the free-end parameter)."""
        return bracketed_roots(self.shoot, _param_grid(self.kind, self.cell, n, uniform), edges=edges)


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
    from .model import Cell
    return Cell(k) if k <= 100.0 else Cell._beyond_range(k)


@functools.lru_cache(maxsize=64)
def _aux_cell(p):
    from .model import Cell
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
    if compiled.ENABLED and kind == "open" and p > TINY_LOAD:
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


class _LazyCurve:
    """The profile of a band found without dense output: shot again (densely) when first drawn."""

    def __init__(self, make):
        self.make, self.curve = make, None

    def __call__(self, t):
        if self.curve is None:
            self.curve = self.make()
        return self.curve(t)


def _graph_integrate(rhs, y0, a, b, rtol):
    """Fortran DOP853 (scipy.integrate.ode) from a to b: the end state, Jacobi-field sign changes, nfev.

    No events and no dense output: the fast path for bands that stay graphs.  None on failure.
    Where numba is installed the compiled Dormand-Prince 5(4) takes it, at GRAPH_RTOL_COMPILED times
    ``rtol`` (a lower order than DOP853's needs a tighter tolerance for the same accuracy).
    """
    if compiled.ENABLED:
        which = "depth" if rhs is _rhs.depth_graph_variational else "cupola"
        out = compiled.graph_integrate(which, y0, a, b, rtol * GRAPH_RTOL_COMPILED)
        if out is None or not np.all(np.isfinite(out[0])) or abs(out[0][1]) > 1e3:
            return None
        return out
    from scipy.integrate import ode
    field, counter = [], [0]

    def f(t, y):
        counter[0] += 1
        return rhs(t, y)
    solver = ode(f).set_integrator("dop853", rtol=rtol, atol=rtol * 1e-3, nsteps=5000)
    solver.set_solout(lambda t, y: field.append(y[3]))
    solver.set_initial_value(y0, a)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")          # a failed shot is reported by its result, not a warning
        y = solver.integrate(b)
    if not solver.successful() or not np.all(np.isfinite(y)) or abs(y[1]) > 1e3:
        return None
    signs = np.sign(field)
    signs = signs[signs != 0]
    return y, int(np.count_nonzero(signs[1:] != signs[:-1])), counter[0]


def graph_shot(cell, kind, param, rtol):
    """A loaded cell's band as a graph, with its Jacobi field: (residual, d residual/d param, D, index, nfev).

    open: r(w) from r(H) = R_c, r'(H) = 0 down to the floor, residual r_foot - R_s.
    closed: the head u(rho) from the apex series (at rho = u_0/2) out to rho = R_s, residual
    u(R_s) - (H + h0), param h_top.  None where the band does not stay a graph, or (closed)
    where the floor lies on the series.
    """
    h0, bottom = cell.surcharge, cell.H + cell.surcharge
    if kind == "open" and h0 <= TINY_LOAD:
        return None                        # the free end starts on the series (FreeEndShot)
    if kind == "open":
        out = _graph_integrate(_rhs.depth_graph_variational, [param, 0.0, 0.0, 1.0, 0.0], h0, bottom, rtol)
        if out is None:
            return None
        y, index, nfev = out
        return y[0] - 1.0, y[3], y[2], index, nfev
    u0 = bottom - param
    x0 = SERIES_HANDOVER["closed"]
    if u0 <= h0 or x0 * u0 >= 1.0:
        return None
    delta, slope, diss = _rhs.closed_series(x0)
    rho_s, u_s = x0 * u0, u0 * (1.0 + delta)
    # u = u_0 U(rho/u_0): du/du_0 at fixed rho = U - x U', d(u_rho)/du_0 = -x u_rhorho
    curvature = _rhs.cupola_graph_variational(rho_s, [u_s, slope, 0.0, 0.0, 0.0])[1]
    y0 = [u_s, slope, diss * u0**4, (1.0 + delta) - x0 * slope, -x0 * curvature]
    out = _graph_integrate(_rhs.cupola_graph_variational, y0, rho_s, 1.0, rtol)
    if out is None:
        return None
    y, index, nfev = out
    return y[0] - bottom, -y[3], y[2], index, nfev


def fast_minimum(cell, kind, rtol, guess, count=None):
    """Newton on the free-end parameter with graph shots (loose, then at ``rtol``): (param, D, nfev, shots)
    or None; ``count(1, nfev)``, if given, counts each shot, a failed Newton's too (a shot that
    fails to stay a graph with 0 evaluations: it reports none)."""
    c, nfev, shots = guess, 0, 0
    upper = 1.0 if kind == "open" else cell.H
    for tol, stop, iterations in ((1e-7, 1e-6, 12), (rtol, 1e-13, 4)):
        for _ in range(iterations):
            shot = graph_shot(cell, kind, c, tol)
            shots += 1
            if count is not None:
                count(1, 0 if shot is None else shot[4])
            if shot is None or not shot[1]:
                return None
            residual, slope, D, index, n = shot
            nfev += n
            step = residual / slope
            if not 0 < c - step < upper:
                return None
            c -= step
            if abs(step) <= stop:
                break
        else:
            return None
    if index != 0:
        return None
    return c, D, nfev, shots


def small_height_deficit(x, p):
    """Leading-order 1 - R_c/R_s for a shallow cell under a load p (regular perturbation).

    r = 1 + eps**2 y with (w y')' = 2 w, y'(p) = 0: y = w**2/2 - p**2 log w,
    deficit = ((p + x)**2 - p**2)/2 - p**2 log((p + x)/p); x**2/2 at p = 0.
    """
    if p == 0:
        return x * x / 2
    # log((p + x)/p) as a difference of logs: x/p overflows for a subnormal p
    return ((p + x) ** 2 - p * p) / 2 - p * p * (math.log(p + x) - math.log(p))
