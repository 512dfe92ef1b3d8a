"""Shooting: integrate the arc-length equations from one end and meet the other.

Both free ends are regular singular points (see :mod:`eulag.derivation`), so
only a one-parameter family of solutions is regular there.  Two ways to use
that:

Reverse shooting starts *at* the singular end on the regular series and
integrates towards the bottom.  Because of the scaling symmetry the regular
band with top radius R_c is R_c times the one with R_c = 1, and the cupola
with apex depth u_0 is u_0 times the one with u_0 = 1.  So a single
scale-free shot per kind, ``ScaleFreeShot``, carries every extremal: the cell
(H, R_s) it passes through is any point (r, w) on it, with H/R_s = w/r.
Finding the extremals at H/R_s = k is finding where w - k r changes sign.

Forward shooting starts at (R_s, 0) with an unknown angle phi0 and aims at the
singular end.  Near it, solutions that miss the regular one are bent away
(the log(w) or 1/rho solution takes over), so the shot is stopped at a small
cut-off (or wherever it turns back) and compared with the tangent the regular
series gives at that point.  That residual is bounded and continuous in phi0
(each kind of stop hands over to the next with the same value), so a bracket
scan followed by brentq finds every extremal it can resolve.
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from . import _rhs
from .model import Band, SolveError, SolverStats

#: x = w/R_c (open) or rho/u_0 (closed) where the series hands over to the ODE.
#: The 12-term series' last terms there are 5e-19 (open, radius of convergence
#: about 1.7) and 2e-19 (closed, about 3); the test suite checks the hand-over.
SERIES_HANDOVER = {"open": 0.3, "closed": 0.5}
#: Scale-free shots stop when r reaches this: bands with R_c (or apex depth)
#: below 1e-9 R_s are not resolved; their H/R_s differs from 1/sqrt(2) by < 1e-17.
FAR_RADIUS = 1e9
DEFAULT_RTOL = 1e-13


# ----------------------------------------------------------------- series helpers

def regular_start(kind, x):
    """State (r, w, phi, D) of the scale-free regular band at series parameter x.

    open: R_c = 1, depth w = x, tangent pointing down.  closed: u_0 = 1,
    radius r = x, tangent pointing outward and down.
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
    """r**2 d(w/r)/ds along a shot: its zeros are the folds of H/R_s.

    It is also the normal component of the dilation about the corner (0, H),
    the Jacobi field of the family at fixed H; its zeros inside a band count
    the band's Morse index.
    """
    r, w, phi = y[0], y[1], y[2]
    return -r * np.sin(phi) - w * np.cos(phi)


# ----------------------------------------------------------------- scale-free shots

class ScaleFreeShot:
    """The regular band of one kind, from its singular end out to r = FAR_RADIUS.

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

    def series_crossing(self, k):
        """Series parameter x of a crossing w = k r inside the series segment, or None."""
        x0 = SERIES_HANDOVER[self.kind]
        if self.kind == "open":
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
        all k at once), refined by brentq on the dense output.
        """
        ks = np.asarray(ks, dtype=float)
        if not hasattr(self, "_breaks"):
            s = np.union1d(self.s, self.folds)
            y = self.sol(s)
            self._breaks = (s, y[1] / y[0])
        s, ratio = self._breaks
        g = ratio[None, :] - ks[:, None]
        ki, si = np.nonzero(np.sign(g[:, :-1]) * np.sign(g[:, 1:]) < 0)
        t = np.empty(si.size)
        for j, (i, n) in enumerate(zip(si, ki)):
            f = lambda u, k=ks[n]: (lambda y: y[1] / y[0] - k)(self.sol(u))
            t[j] = brentq(f, s[i], s[i + 1], xtol=1e-15 * max(1.0, s[i]), rtol=1e-15)
        exact = np.nonzero(g == 0.0)
        ki = np.concatenate([ki, exact[0]])
        t = np.concatenate([t, s[exact[1]]])
        return ki, t

    def morse_index(self, s):
        """Folds strictly between the singular end and arc length s."""
        return int(np.count_nonzero(self.folds < s))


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


def make_band(kind, k, R_c, h_top, dissipation, deficit, morse_index, curve, stats):
    """A Band at R_s = 1; its profile samples come from ``curve`` when first asked for."""
    for name, value in (("R_c", R_c), ("h_top", h_top), ("dissipation", dissipation), ("deficit", deficit)):
        if not math.isfinite(value):
            raise SolveError(f"{stats.method}: {name} came out as {value} at H/Rs = {k:g}")
    return Band(kind=kind, H=float(k), Rs=1.0, R_c=float(R_c), h_top=float(h_top),
                dissipation=float(dissipation), deficit=float(deficit),
                stable=None if morse_index is None else morse_index == 0,
                morse_index=morse_index, stats=stats, _curve=curve)


def band_on_shot(shot, k, s=None, x=None, stats=None):
    """The band of the cell H/R_s = k through the scale-free shot at arc length s (or series x)."""
    kind = shot.kind
    if x is not None:                      # crossing inside the series segment
        r_u, w_u = (float(v) for v in series_point(kind, x))
        series = _rhs.open_series if kind == "open" else _rhs.closed_series
        delta, _, diss = series(x)
        lam = 1.0 / r_u
        pieces = [(1.0, _series_piece(kind, x, 0.0, lam, k))]
        index = 0
    else:
        r_u, w_u, _, diss = shot.sol(s)
        delta = r_u - 1.0 if kind == "open" else w_u - 1.0
        lam = 1.0 / r_u
        ode = lambda tau, s=s: _scaled(shot.sol(s * (1.0 - np.asarray(tau))), lam, k)
        pieces = [(s, ode), (SERIES_HANDOVER[kind], _series_piece(kind, SERIES_HANDOVER[kind], 0.0, lam, k))]
        index = shot.morse_index(s)
    if kind == "open":
        R_c, h_top, deficit = lam, k, delta / (1.0 + delta)
    else:
        R_c, h_top, deficit = 0.0, delta * lam, 1.0
    return make_band(kind, k, R_c, h_top, diss * lam**4, deficit, index, PiecewiseCurve(pieces), stats)


def _scaled(y, lam, k):
    return lam * y[0], k - lam * y[1]


def _series_piece(kind, x_from, x_to, lam, k):
    def f(tau):
        r_u, w_u = series_point(kind, x_from + (x_to - x_from) * np.asarray(tau))
        return lam * r_u, k - lam * w_u
    return f


# ----------------------------------------------------------------- methods

class ReverseShooting:
    """Shoot from the singular end (series start) for this H/R_s alone.

    One scale-free IVP per kind; every crossing of w = k r is an extremal.  Well conditioned: the regular solution is the stable direction
    when integrating away from the singular point.  The minimum of a kind is
    its first crossing, before the first fold, so :meth:`minimum` stops there.
    """
    name = "reverse"
    default_rtol = DEFAULT_RTOL

    def minimum(self, kind, k, rtol):
        """The local minimum of ``kind`` at H/R_s = k, or None if that branch has none."""
        t0 = time.perf_counter()
        probe = ScaleFreeShot.__new__(ScaleFreeShot)
        probe.kind = kind
        x = probe.series_crossing(k)
        if x is not None:
            stats = SolverStats(self.name, 0, 0, time.perf_counter() - t0)
            return band_on_shot(probe, k, x=x, stats=stats)
        event = lambda s, y: y[1] - k * y[0]
        event.terminal = True
        shot = ScaleFreeShot(kind, rtol, events=[event], stop_at_fold=True)
        stats = SolverStats(self.name, 1, shot.nfev, time.perf_counter() - t0)
        # The event can miss a crossing just before the fold (no sign change across the
        # last step), so read crossings off the nodes plus the fold as well.
        found = list(shot.event_times[0]) or shot.crossings(k)
        if not found:
            return None                     # the branch folded back before reaching k
        return band_on_shot(shot, k, s=found[0], stats=stats)

    def extremals(self, k, rtol):
        bands = []
        for kind in ("open", "closed"):
            t0 = time.perf_counter()
            # Crossings from the step nodes plus folds, not solve_ivp events: two crossings
            # astride a fold can fall inside one step with no sign change at its ends.
            shot = ScaleFreeShot(kind, rtol)
            x = shot.series_crossing(k)
            crossings = shot.crossings(k)
            stats = SolverStats(self.name, 1, shot.nfev, time.perf_counter() - t0)
            if x is not None:
                bands.append(band_on_shot(shot, k, x=x, stats=stats))
            bands += [band_on_shot(shot, k, s=s, stats=stats) for s in crossings]
        return bands


class ForwardShooting:
    """Shoot from (R_s, 0) with angle phi0 and aim at the regular free end.

    ``scan`` angles phi0 = pi/2 + (pi/2) / (1 + exp(-z)), z uniform in
    [-9, 9], bracket both residuals; brentq refines each sign change, and a
    root is kept only if the shot ended on the cut-off with a small residual.
    """
    name = "forward"
    default_rtol = 1e-12
    # Near H/Rs ~ 0.7 a regular cupola and a jump of the residual lie 0.07 rad apart;
    # 160 angles resolve them.  The scan needs only signs, so a loose tolerance.
    scan = 160
    scan_rtol = 1e-6
    near = 0.06            # radius (R_s = 1) of a turn-back that prompts a finer scan
    cutoff = 1e-3          # stop this close to the singular end (relative); the series bridges the rest
    ivp_method = "DOP853"

    def __init__(self, ivp_method=None):
        if ivp_method is not None:
            self.ivp_method = ivp_method
            self.name = f"forward-{ivp_method}"

    def _shoot(self, k, phi0, target, rtol, dense=False):
        """Integrate from the bottom; returns (residual, solution, how it ended)."""
        eps_w, eps_r = self.cutoff * k, self.cutoff
        top = lambda s, y: y[1] - eps_w
        axis = lambda s, y: y[0] - eps_r
        top.terminal = axis.terminal = True
        top.direction = axis.direction = -1
        if target == "open":
            turn = lambda s, y: math.sin(y[2])          # h turns down
            turn.direction = -1
        else:
            turn = lambda s, y: math.cos(y[2])          # turns back outward
            turn.direction = 1
        turn.terminal = True
        length = 20.0 * (1.0 + k)
        sol = solve_ivp(_rhs.arc_rhs, (0.0, length), [1.0, k, phi0, 0.0], method=self.ivp_method,
                        rtol=rtol, atol=rtol * 1e-3, events=[top, axis, turn], dense_output=dense)
        self.nfev += sol.nfev
        self.shots += 1
        if sol.status != 1:
            return None, sol, "none"
        which = next(i for i, te in enumerate(sol.t_events) if te.size)
        r, w, phi, D = sol.y_events[which][0]
        ended = ("top", "axis", "turn")[which]
        if target == "open":
            value = math.cos(phi)
            if ended == "top":
                R_c = self._top_radius(r, w)
                slope = _rhs.open_series(w / R_c)[1]
                value -= -slope / math.hypot(1.0, slope)
        else:
            value = math.sin(phi)
            if ended == "axis":
                u0 = self._apex_depth(r, w)
                slope = _rhs.closed_series(r / u0)[1]
                value -= slope / math.hypot(1.0, slope)
        return value, sol, ended

    @staticmethod
    def _top_radius(r, w):
        """R_c of the regular band through (r, w): solve r = R_c (1 + delta(w / R_c))."""
        R_c = r
        for _ in range(4):
            R_c = r / (1.0 + _rhs.open_series(w / R_c)[0])
        return R_c

    @staticmethod
    def _apex_depth(r, w):
        """u_0 of the regular cupola through (r, w): solve w = u_0 (1 + delta(r / u_0))."""
        u0 = w
        for _ in range(4):
            u0 = w / (1.0 + _rhs.closed_series(r / u0)[0])
        return u0

    def _brackets(self, k, angles, target, rtol, depth=2):
        """(a, b, f(a), f(b)) for every sign change of the residual over ``angles``.

        Near H/R_s ~ 0.7 two regular cupolas can share one scan interval.  A
        cupola shot that turns back close to the axis marks such a place, so
        intervals next to one are scanned again 8 times finer (twice at most).
        """
        shots = [self._shoot(k, a, target, rtol) for a in angles]
        values = [v for v, _, _ in shots]
        near = [target == "closed" and v is not None and sol is not None and sol.y[0, -1] < self.near
                for v, sol, _ in shots]
        out = []
        for i in range(len(angles) - 1):
            a, b, fa, fb = angles[i], angles[i + 1], values[i], values[i + 1]
            if depth and (near[i] or near[i + 1]):
                out += self._brackets(k, np.linspace(a, b, 9), target, rtol, depth - 1)
            elif fa is not None and fb is not None and fa * fb <= 0:
                out.append((a, b, fa, fb))
        return out

    def minimum(self, kind, k, rtol):
        """The least-dissipation regular band of ``kind`` this scan finds, or None."""
        try:
            bands = [b for b in self.extremals(k, rtol, kinds=(kind,)) if b.stable]
        except SolveError:
            return None
        return min(bands, key=lambda b: b.dissipation) if bands else None

    def extremals(self, k, rtol, kinds=("open", "closed")):
        t0 = time.perf_counter()
        self.nfev = self.shots = 0
        z = np.linspace(-9.0, 9.0, self.scan)
        angles = math.pi / 2 + (math.pi / 2) / (1.0 + np.exp(-z))
        roots = []
        for target in kinds:
            brackets = self._brackets(k, angles, target, max(rtol, self.scan_rtol))
            for a, b, fa, fb in brackets:
                if fa is None or fb is None or fa * fb > 0:
                    continue
                f = lambda a: self._shoot(k, a, target, rtol)[0]
                try:
                    root = brentq(f, a, b, xtol=1e-15, rtol=1e-15, maxiter=200)
                except (ValueError, RuntimeError):
                    continue
                roots.append((target, root))
        bands = []
        for target, phi0 in roots:
            value, sol, ended = self._shoot(k, phi0, target, rtol, dense=True)
            # A jump of the residual ends on 'turn'; a regular end reaches the cut-off, where
            # the residual's noise floor is the integration error amplified by the singular mode.
            if ended != ("top" if target == "open" else "axis") or abs(value) > 1e-3:
                continue
            bands.append(self._band(k, target, sol, rtol, t0))
        if not bands:
            raise SolveError(f"forward shooting ({self.ivp_method}, rtol={rtol:g}, {self.scan} angles "
                             f"scanned, {self.shots} shots) found no regular band at H/Rs = {k:g}")
        return bands

    def _band(self, k, kind, sol, rtol, t0):
        s_end = sol.t[-1]
        r, w, phi, D = sol.y[:, -1]
        ode = lambda tau: (lambda y: (y[0], k - y[1]))(sol.sol(s_end * np.asarray(tau)))
        folds = np.count_nonzero(np.diff(np.sign(fold_function(sol.y[:, 1:-1]))))
        if kind == "open":
            R_c = self._top_radius(r, w)
            _, _, tail = _rhs.open_series(w / R_c)
            D += tail * R_c**4
            h_top, deficit = k, 1.0 - R_c
            top = lambda tau: (R_c * (1.0 + _rhs.open_series(w * (1 - np.asarray(tau)) / R_c)[0]),
                               k - w * (1 - np.asarray(tau)))
        else:
            u0 = self._apex_depth(r, w)
            _, _, tail = _rhs.closed_series(r / u0)
            D += tail * u0**4
            R_c, h_top, deficit = 0.0, k - u0, 1.0
            top = lambda tau: (r * (1 - np.asarray(tau)),
                               k - u0 * (1.0 + _rhs.closed_series(r * (1 - np.asarray(tau)) / u0)[0]))
        stats = SolverStats(self.name, self.shots, self.nfev, time.perf_counter() - t0)
        curve = PiecewiseCurve([(s_end, ode), (self.cutoff * (1 + k), top)])
        return make_band(kind, k, R_c, h_top, D, deficit, int(folds), curve, stats)
