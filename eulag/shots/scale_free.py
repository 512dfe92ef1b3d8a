"""The plain cell's scale-free shots: one trajectory per kind gives every cell.

In the plain cell D scales as lambda**4 under a dilation, so one shot from the surface (open) or
the axis (closed) in scaled variables carries the whole family of bands; a cell's bands are the
points where the family's trajectory meets r = R_s (:func:`family_bands`).  The shot is cached
per process (:func:`scale_free_shot`), which makes the plain cell's fast path.
"""
from __future__ import annotations

import bisect
import functools
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from eulag.equations import _rhs
from eulag.model import SolveError, profile
from eulag.shots.common import DEFAULT_RTOL, PiecewiseCurve, StepsTable, brentq, make_band
from eulag.shots.free_ends import SERIES_HANDOVER, _series_piece, regular_start, series_point

#: Scale-free shots stop when r reaches this: bands with R_c (or apex depth)
#: below 1e-9 R_s are not resolved; their H/R_s differs from 1/sqrt(2) by < 1e-17.
FAR_RADIUS = 1e9


def fold_function(y):
    """r**2 d(w/r)/ds along a scale-free shot: its zeros are the folds of H/R_s.

    It is also the normal component of the dilation about the corner (0, H),
    the Jacobi field of the plain cell's family at fixed H; its zeros inside
    a band count the band's Morse index.
    """
    r, w, phi = y[0], y[1], y[2]
    return -r * np.sin(phi) - w * np.cos(phi)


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
        s, ratio = self._ratio_on_breaks()
        g = ratio[None, :] - ks[:, None]
        ki, si = np.nonzero(np.sign(g[:, :-1]) * np.sign(g[:, 1:]) < 0)
        t = np.array([self._refine(ks[n], s[i], s[i + 1], g[n, i], g[n, i + 1]) for i, n in zip(si, ki)])
        exact = np.nonzero(g == 0.0)
        ki = np.concatenate([ki, exact[0]])
        t = np.concatenate([t, s[exact[1]]])
        return ki, t

    def _ratio_on_breaks(self):
        """(the step nodes and the folds, w/r at each): w/r is monotone between two of them."""
        if not hasattr(self, "_breaks"):
            s = np.union1d(self.s, self.folds)
            y = self.sol(s)
            self._breaks = (s, y[1] / y[0])
        return self._breaks

    def first_crossing(self, k):
        """The arc length of the crossing w = k r before the first fold, or None: the first of
        :meth:`crossings` below the first fold, to the bit.  w/r is monotone up to that fold, so the
        crossing is one bisection of its nodes away (a stable band's solve needs no other)."""
        if not hasattr(self, "_before_fold"):
            s, ratio = self._ratio_on_breaks()
            end = int(np.searchsorted(s, self.folds[0])) + 1 if self.folds.size else s.size
            sign = 1.0 if ratio[end - 1] >= ratio[0] else -1.0
            self._before_fold = (s[:end].tolist(), ratio[:end].tolist(), (sign * ratio[:end]).tolist(), sign)
        s, ratio, ascending, sign = self._before_fold
        i = bisect.bisect_left(ascending, sign * k)
        if i < len(s) and ratio[i] == k:
            found = s[i]
        elif 0 < i < len(s):
            found = self._refine(k, s[i - 1], s[i], ratio[i - 1] - k, ratio[i] - k)
        else:
            return None
        first_fold = self.folds[0] if self.folds.size else math.inf
        return found if found < first_fold else None

    def _refine(self, k, a, b, ga, gb):
        """Root of w/r - k on [a, b] (one sign change, ga and gb its values at the ends): Newton from
        the secant, with bisection as the safeguard."""
        sa = math.copysign(1.0, ga)
        t = a - ga * (b - a) / (gb - ga)
        if not a < t < b:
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
            elif abs(step) <= 1e-9 * max(1.0, abs(t)):
                return new               # quadratic convergence: new is off by about step**2 g''/g'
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

    def stacked(self):
        """The DOP853 interpolants' arrays, step by step: (t_old, h, F (steps, stages, 4), y_old)."""
        if not hasattr(self, "_stacked"):
            parts = self.sol.interpolants
            self._stacked = (np.array([p.t_old for p in parts]), np.array([p.h for p in parts]),
                             np.stack([p.F for p in parts]), np.stack([p.y_old for p in parts]))
        return self._stacked

    def states_on_steps(self, i, t):
        """The dense output at arc lengths ``t`` (m,), each t[j] on the step that ends at node i[j]:
        scipy's DOP853 interpolants evaluated all at once (calling ``sol`` costs a Python call per step)."""
        t_old, h, F, y_old = self.stacked()
        seg = np.asarray(i) - 1
        x = ((np.asarray(t) - t_old[seg]) / h[seg])[:, None]
        x_back = 1 - x
        stages = F[seg]                                          # one gather; the stages are its views
        y = np.zeros((x.shape[0], y_old.shape[1]))
        for n, q in enumerate(reversed(range(F.shape[1]))):     # as Dop853DenseOutput, vectorised over steps
            y += stages[:, q]
            y *= x if n % 2 == 0 else x_back
        return (y + y_old[seg]).T

    def table(self):
        """(r, w) of the dense output as a :class:`StepsTable` over the arc length, each step's
        interpolant rewritten once as monomials in its fraction x: what a band's samples read
        (a third fewer array operations than the interpolant's own nested form)."""
        if not hasattr(self, "_table"):
            parts = self.sol.interpolants
            F = np.stack([p.F[::-1, :2] for p in parts])                 # as Dop853DenseOutput applies them
            degree = F.shape[1]
            c = np.zeros((len(parts), degree + 1, 2))                   # monomials in x, lowest first
            for q in range(degree):                                      # c = (c + F_q) * (x or 1 - x)
                c[:, 0] += F[:, q]
                shifted = np.zeros_like(c)
                shifted[:, 1:] = c[:, :-1]
                c = shifted if q % 2 == 0 else c - shifted
            c[:, 0] += np.stack([p.y_old[:2] for p in parts])
            t_old = np.array([p.t_old for p in parts])
            h = np.array([p.h for p in parts])
            self._table = StepsTable(t_old, h, c.transpose(2, 1, 0))     # the steps ascend in s
        return self._table

    def steps_read_back(self):
        """(each step's end in s, the steps' monomials in v = 1 - x (2, degree + 1, steps)): each
        step's polynomial read from its far end back, made once (read-only): what a plain band's
        profile reads from its foot up (:class:`_ScaledPiece`)."""
        if not hasattr(self, "_read_back"):
            table = self.table()
            back = np.einsum("akn,kj->ajn", table.coefficients, profile.reversal(table.coefficients.shape[1]))
            ends = table.left + table.dt
            for a in (back, ends):
                a.flags.writeable = False
            self._read_back = ends, back
        return self._read_back

    def morse_index(self, s):
        """Folds strictly between the singular end and arc length s."""
        return int(np.count_nonzero(self.folds < s))


@functools.lru_cache(maxsize=8)
def _scale_free_shot(kind, rtol):
    t0 = time.perf_counter()
    shot = ScaleFreeShot(kind, rtol)
    shot.seconds = time.perf_counter() - t0
    return shot


class _ScaleFreeShots:
    """``scale_free_shot(kind, rtol=DEFAULT_RTOL)``: the cached scale-free regular band of ``kind``
    ('open' or 'closed'), one shot a tolerance whether the tolerance is given or left to its default
    (an lru_cache keys the two apart); ``cache_info()`` and ``cache_clear()`` are the cache's."""

    def __call__(self, kind, rtol=DEFAULT_RTOL):
        return _scale_free_shot(kind, float(rtol))

    @staticmethod
    def cache_info():
        return _scale_free_shot.cache_info()

    @staticmethod
    def cache_clear():
        _scale_free_shot.cache_clear()


scale_free_shot = _ScaleFreeShots()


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
        ode = _ScaledPiece(shot, s, lam, k)
        pieces = [(s, ode), (SERIES_HANDOVER[kind], _series_piece(kind, SERIES_HANDOVER[kind], 0.0, lam, k))]
        index = shot.morse_index(s)
    if kind == "open":
        R_c, h_top, deficit = lam, k, delta / (1.0 + delta)
    else:
        R_c, h_top, deficit = 0.0, delta * lam, 1.0
    return make_band(cell, kind, R_c, h_top, diss * lam**4, deficit, index, PiecewiseCurve(pieces), stats)


def stable_cupola_top(k):
    """h_top / R_s of the plain cell's stable cupola at H/R_s = k, as :func:`band_on_shot` makes it
    (the same bits) without the band, or None where the cupola branch folds back before k."""
    x = ScaleFreeShot.series_crossing("closed", k)
    if x is not None:
        r_u, _ = (float(v) for v in series_point("closed", x))
        return _rhs.closed_series(x)[0] * (1.0 / r_u)
    shot = scale_free_shot("closed")
    s = shot.first_crossing(k)
    if s is None:
        return None
    r_u, w_u, _, _ = shot.state_at(s)
    return (w_u - 1.0) * (1.0 / r_u)


class _ScaledPiece:
    """tau -> (r, h) of a plain band on the scale-free shot, from arc length s (its foot) up to 0,
    scaled by lam, h = k - lam w; read from the shot's table (:meth:`ScaleFreeShot.table`).
    Its ``intervals`` are the shot's own steps, cut at the foot and scaled: the band's dense
    profile reads the integrator's interpolant as it is, and samples nothing."""

    def __init__(self, shot, s, lam, k):
        self.shot, self.table, self.s, self.lam, self.k = shot, shot.table(), s, lam, k

    def __call__(self, tau):
        r, w = self.table(self.s * (1.0 - np.asarray(tau, dtype=float)))
        return self.lam * r, self.k - self.lam * w

    @property
    def intervals(self):
        """(start, length, coefficients (2, degree + 1, steps): r's and h's) in tau, tau increasing
        from the foot: each step's polynomial read from its far end (the shot's own, rewritten once:
        :meth:`ScaleFreeShot.steps_read_back`), the step met by the foot cut there, and scaled."""
        table, s, lam = self.table, self.s, self.lam
        ends, back = self.shot.steps_read_back()
        k = max(bisect.bisect_left(table.left, s), 1) - 1          # the step met by the foot
        rows = back[:, :, k::-1] * lam                                  # bottom first
        np.negative(rows[1], out=rows[1])                                # r = lam r_u, h = k - lam w_u
        cut = (s - float(table.left[k])) / float(table.dt[k])           # the foot's fraction of its step
        r_cut, w_cut = profile.recentred(table.coefficients[:, :, k], cut, -cut)   # from the foot up
        rows[0, :, 0] = [lam * c for c in r_cut]
        rows[1, :, 0] = [-lam * c for c in w_cut]
        rows[1, 0] += self.k
        start = 1.0 - ends[k::-1] / s
        start[0] = 0.0
        length = table.dt[k::-1] / s
        length[0] = (s - float(table.left[k])) / s
        return start, length, rows


def family_bands(cell, kind, shot, stats):
    """Every band of ``kind`` in the plain cell on the scale-free shot."""
    k = cell.H
    bands = []
    x = ScaleFreeShot.series_crossing(kind, k)
    if x is not None:
        bands.append(band_on_shot(kind, shot, cell, x=x, stats=stats))
    bands += [band_on_shot(kind, shot, cell, s=s, stats=stats) for s in shot.crossings(k)]
    return bands
