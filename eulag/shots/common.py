"""What every shot and method shares: the kinds of band, a band's curve, the result helpers.

A band is assembled from its pieces' curves (:class:`PiecewiseCurve`, evaluated lazily where it
was shot without dense output: :class:`_LazyCurve`) by :func:`make_band`; a method answers with
:func:`_success` or :func:`_unsupported`.
"""
from __future__ import annotations

import math

import numpy as np

from eulag.model import Band, MethodResult, SolveError, Status

DEFAULT_RTOL = 1e-13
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


# ----------------------------------------------------------------- building bands

class StepsTable:
    """tau -> (r, h), tau in [0, 1], from polynomials on intervals: ``left`` (each interval's start in
    tau, increasing), ``dt`` (its length), ``coefficients`` (2, degree + 1, intervals) the monomial
    coefficients of r and of h in v = (tau - left)/dt, lowest first: one lookup, one gather, one
    Horner.  ``intervals`` (left, dt, coefficients) is what a band's dense profile reads
    (:class:`eulag.model.profile.Profile`)."""

    def __init__(self, left, dt, coefficients):
        self.left, self.dt, self.coefficients = left, dt, np.ascontiguousarray(coefficients)
        self._last = left.size - 1

    @property
    def intervals(self):
        return self.left, self.dt, self.coefficients

    def __call__(self, tau):
        tau = np.asarray(tau, dtype=float)
        flat = np.atleast_1d(tau).ravel()
        i = np.searchsorted(self.left, flat, side="right") - 1
        np.minimum(np.maximum(i, 0, out=i), self._last, out=i)     # np.clip's checks cost more
        v = (flat - self.left[i]) / self.dt[i]
        c = self.coefficients.take(i, axis=2)
        y = c[:, -1] * v
        for p in range(c.shape[1] - 2, 0, -1):
            y += c[:, p]
            y *= v
        y += c[:, 0]
        return y[0].reshape(tau.shape), y[1].reshape(tau.shape)


def _merged(members):
    """One StepsTable over [0, 1] for consecutive StepsTables, ``members`` [(t_a, t_b, piece)] in
    their own share (t_a, t_b) of [0, 1]."""
    if len(members) == 1 and members[0][:2] == (0.0, 1.0):
        return members[0][2]
    return StepsTable(np.concatenate([t_a + (t_b - t_a) * f.left for t_a, t_b, f in members]),
                      np.concatenate([(t_b - t_a) * f.dt for t_a, t_b, f in members]),
                      np.concatenate([f.coefficients for _, _, f in members], axis=2))


_WHOLE = np.array([0.0, 1.0])
_WHOLE.flags.writeable = False


class PiecewiseCurve:
    """curve(t), t in [0, 1] from bottom to top end; pieces weighted by approximate length.
    Consecutive pieces made of polynomials on intervals (a compiled shot's steps) are read as one
    table (:class:`StepsTable`)."""

    def __init__(self, pieces):
        self.pieces = pieces                       # [(length, f(tau) -> (r, h))]
        self._units = None                         # made on the first evaluation: a solve reads none
        self._edges = self._shares = None

    def _share_list(self):
        """The pieces' shares of t as Python floats [0, ..., 1], the lengths summed in order (a few
        pieces' sums cost less in floats than in numpy)."""
        if self._shares is None:
            total = sum(float(p[0]) for p in self.pieces)
            shares, below = [0.0], 0.0
            for length, _ in self.pieces:
                below += float(length)
                shares.append(below / total)
            self._shares = shares
        return self._shares

    @property
    def edges(self):
        """The pieces' shares of t: [0, ..., 1] (what a dense profile needs; the evaluation's merged
        tables are made only when the curve itself is evaluated)."""
        if self._edges is None:
            self._edges = _WHOLE if len(self.pieces) == 1 else np.array(self._share_list())
        return self._edges

    def _layout(self):
        pieces = self.pieces
        if len(pieces) == 1:
            self._edges, self._starts = _WHOLE, _WHOLE[:1]
            self._units = [(0.0, 1.0, pieces[0][1])]
            return
        edges = self.edges
        # what is evaluated: [(t_a, t_b, f)], runs of step pieces merged into one table
        units, run = [], []
        for i, (_, f) in enumerate(pieces):
            if isinstance(f, StepsTable):
                run.append((edges[i], edges[i + 1], f))
                continue
            if run:
                units.append((run[0][0], run[-1][1], run))
                run = []
            units.append((edges[i], edges[i + 1], f))
        if run:
            units.append((run[0][0], run[-1][1], run))
        self._units = [(a, b, _merged([((ta - a) / (b - a), (tb - a) / (b - a), g) for ta, tb, g in f])
                        if isinstance(f, list) else f) for a, b, f in units]
        self._starts = np.array([u[0] for u in self._units])

    def __call__(self, t):
        if self._units is None:
            self._layout()
        t = np.asarray(t, dtype=float)
        flat = np.atleast_1d(t)
        if len(self._units) == 1:
            a, b, f = self._units[0]
            r, h = f((flat - a) / (b - a))
            return (r.reshape(t.shape), h.reshape(t.shape)) if t.ndim else (float(r[0]), float(h[0]))
        r = np.empty_like(flat)
        h = np.empty_like(flat)
        if flat.ndim == 1 and flat.size > 1 and flat[0] <= flat[-1] and np.all(flat[1:] >= flat[:-1]):
            # t in order (a band's samples): each unit takes a slice, found by one lookup
            cut = [0] + np.searchsorted(flat, self._starts[1:], side="left").tolist() + [flat.size]
            for (a, b, f), lo, hi in zip(self._units, cut, cut[1:]):
                if hi > lo:
                    r[lo:hi], h[lo:hi] = f((flat[lo:hi] - a) / (b - a))
            return r.reshape(t.shape), h.reshape(t.shape)
        j = np.searchsorted(self._starts, flat, side="right") - 1
        np.minimum(np.maximum(j, 0, out=j), len(self._units) - 1, out=j)
        for i, (a, b, f) in enumerate(self._units):
            m = j == i
            if m.any():
                r[m], h[m] = f((flat[m] - a) / (b - a))
        return (r.reshape(t.shape), h.reshape(t.shape)) if t.ndim else (float(r[0]), float(h[0]))

    def parts(self):
        """[(t_start, t_end, f)] of the pieces, bottom first: what a band's dense profile is built from."""
        if len(self.pieces) == 1:
            return [(0.0, 1.0, self.pieces[0][1])]
        shares = self._share_list()
        return [(shares[i], shares[i + 1], f) for i, (_, f) in enumerate(self.pieces)]


def stacked_dense_output(sol, components=(0, 1)):
    """A scipy DOP853 ``OdeSolution`` evaluated at many points at once, ``components`` of the state
    only: one ``searchsorted`` over its steps and the steps' interpolants stacked (calling ``sol``
    costs a Python call per step met).  Returns f(s) -> array (len(components), len(s))."""
    parts = sol.interpolants
    comps = list(components)
    t_old = np.array([p.t_old for p in parts])
    h = np.array([p.h for p in parts])
    F = np.stack([p.F[::-1][:, comps] for p in parts])          # as Dop853DenseOutput applies them
    y_old = np.stack([p.y_old[comps] for p in parts])
    ts = np.asarray(sol.ts, dtype=float)
    ascending = ts[-1] >= ts[0]
    edges = ts if ascending else ts[::-1]
    last = len(parts) - 1

    def evaluate(s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        seg = np.searchsorted(edges, s, side="right") - 1
        np.minimum(np.maximum(seg, 0, out=seg), last, out=seg)
        if not ascending:
            seg = last - seg
        x = ((s - t_old[seg]) / h[seg])[:, None]
        x_back = 1.0 - x
        stages = F[seg]                                      # one gather; the steps' stages vectorised
        y = stages[:, 0] * x
        for q in range(1, stages.shape[1]):
            y += stages[:, q]
            y *= x if q % 2 == 0 else x_back
        return (y + y_old[seg]).T
    return evaluate


def make_band(cell, kind, R_c, h_top, dissipation, deficit, morse_index, curve, stats):
    """A Band of the unit cell; its profile samples come from ``curve`` when first asked for."""
    for name, value in (("R_c", R_c), ("h_top", h_top), ("dissipation", dissipation), ("deficit", deficit)):
        if not math.isfinite(value):
            raise SolveError(f"{stats.method}: {name} came out as {value} in the cell {cell.describe()}")
    return Band(kind=kind, H=cell.H, Rs=1.0, R_c=float(R_c), h_top=float(h_top),
                dissipation=float(dissipation), deficit=float(deficit),
                stable=None if morse_index is None else morse_index == 0,
                morse_index=morse_index, stats=stats, _curve=curve, cell=cell)


class _LazyCurve:
    """The profile of a band found without dense output: shot again (densely) when first drawn."""

    def __init__(self, make):
        self.make, self.curve = make, None

    def __call__(self, t):
        return self.resolved()(t)

    def resolved(self):
        if self.curve is None:
            self.curve = self.make()
        return self.curve

    def parts(self):
        return self.resolved().parts()


class _StoredSteps(_LazyCurve):
    """The profile of a band whose shot kept its steps: laid out from them when first read (no shot
    again; a solve lays out the band it returns at once, a search's other bands only when read)."""


def brentq(*args, **kwargs):
    """scipy.optimize.brentq, imported on first use (scipy.optimize costs a quarter second to import)."""
    from scipy.optimize import brentq as _brentq
    return _brentq(*args, **kwargs)
