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

    def parts(self):
        """[(t_start, t_end, f)] of the pieces, bottom first: what a band's dense profile is built from."""
        return [(float(self.edges[i]), float(self.edges[i + 1]), f) for i, (_, f) in enumerate(self.pieces)]


def stacked_dense_output(sol, components=(0, 1)):
    """A scipy DOP853 ``OdeSolution`` evaluated at many points at once, ``components`` of the state
    only: one ``searchsorted`` over its steps and the steps' interpolants stacked (calling ``sol``
    costs a Python call per step met).  Returns f(s) -> array (len(components), len(s))."""
    parts = sol.interpolants
    comps = list(components)
    t_old = np.array([p.t_old for p in parts])
    h = np.array([p.h for p in parts])
    F = np.stack([p.F[:, comps] for p in parts])
    y_old = np.stack([p.y_old[comps] for p in parts])
    ts = np.asarray(sol.ts, dtype=float)
    ascending = ts[-1] >= ts[0]
    edges = ts if ascending else ts[::-1]

    def evaluate(s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        seg = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, len(parts) - 1)
        if not ascending:
            seg = len(parts) - 1 - seg
        x = ((s - t_old[seg]) / h[seg])[:, None]
        y = np.zeros((s.size, len(comps)))
        for n, q in enumerate(reversed(range(F.shape[1]))):     # as Dop853DenseOutput, vectorised over steps
            y += F[seg, q]
            y *= x if n % 2 == 0 else 1 - x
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


def brentq(*args, **kwargs):
    """scipy.optimize.brentq, imported on first use (scipy.optimize costs a quarter second to import)."""
    from scipy.optimize import brentq as _brentq
    return _brentq(*args, **kwargs)
