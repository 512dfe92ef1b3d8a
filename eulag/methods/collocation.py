"""Collocation: scipy.integrate.solve_bvp on the graph forms of the band.

Open band as a graph r(d) of the depth d = H - h below the surface on
0 <= d <= H, closed as u(rho) on 0 <= rho <= R_s (u = H + h0 - h, the head),
each written with the pressure head w = h0 + d.  In the plain cell the
surface is a regular singular point: the linear singular part is split off
(generated in ``_rhs``), y'' = -m y'/x + regular(x, y, y'), m = 1 (surface)
or 2 (apex), and solve_bvp's S term forces y'(0) = 0, the regular end.
Under a load the surface is a regular point and r'(H) = 0 is an ordinary
boundary condition.  The dissipation is a third component with D(0) = 0.
Open and closed guesses are solved separately; whichever converges is an
extremal, whose Morse index comes from the Jacobi field of its free-end
family (:func:`eulag.shots.free_ends.free_end_index`).
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_bvp

from eulag.equations import _rhs
from eulag.model import MethodResult, SolverStats, Status
from eulag.shots.common import KINDS, PiecewiseCurve, _success, _unsupported, make_band
from eulag.shots.free_ends import free_end_index
from eulag.shots.graph_shots import small_height_deficit

TINY = 1e-300   # x = 0 only ever meets q = 0 there, so q**3/x -> 0


class Collocation:
    """solve_bvp on the graph forms; ``rtol`` is solve_bvp's ``tol``."""
    name = "bvp"
    default_rtol = 1e-8
    max_nodes = 20000
    initial_nodes = 40

    def minimum(self, cell, kind, rtol):
        """The band of ``kind`` from that guess alone."""
        if cell.has_wall:
            return _unsupported(self.name, cell, "bands ending on an inner cylinder are found by 'reverse'")
        if cell.has_friction_layers:
            return _unsupported(self.name, cell, "one mesh cannot carry the corner at an interface")
        t0 = time.perf_counter()
        self.nfev = 0
        sol, message = self._solve(cell, kind, rtol)
        stats = SolverStats(self.name, 1, self.nfev, time.perf_counter() - t0)
        if sol is None:
            return MethodResult(Status.NOT_CONVERGED, message=f"solve_bvp from the {kind} guess: {message}",
                                stats=stats)
        band = self._band(cell, kind, sol, t0)
        if band.morse_index != 0:
            return MethodResult(Status.NO_BRANCH, message=f"the {kind} guess led to a saddle", stats=stats)
        return _success([band], stats)

    def not_searched(self, cell):
        """Its list holds the band each of its two guesses converged to."""
        return "any extremal but the ones its open and closed guesses converged to (the list only)"

    def extremals(self, cell, rtol):
        if cell.has_wall:
            return _unsupported(self.name, cell, "bands ending on an inner cylinder are found by 'reverse'")
        if cell.has_friction_layers:
            return _unsupported(self.name, cell, "one mesh cannot carry the corner at an interface")
        t0 = time.perf_counter()
        self.nfev = 0
        bands, messages = [], []
        for kind in KINDS:
            sol, message = self._solve(cell, kind, rtol)
            if sol is None:
                messages.append(f"{kind}: {message}")
                continue
            bands.append(self._band(cell, kind, sol, t0))
        stats = SolverStats(self.name, len(KINDS), self.nfev, time.perf_counter() - t0)
        if not bands:
            return MethodResult(Status.NOT_CONVERGED, message=(
                f"solve_bvp (tol={rtol:g}, max_nodes={self.max_nodes}) converged for neither guess: "
                + "; ".join(messages)), stats=stats)
        return _success(bands, stats)

    def _solve(self, cell, kind, tol):
        k, h0 = cell.H, cell.surcharge
        singular = kind == "closed" or h0 == 0
        m = 1.0 if kind == "open" else 2.0
        regular = _rhs.open_graph_regular if kind == "open" else _rhs.closed_graph_regular
        if kind == "open":
            head = lambda x: h0 + x                   # x = depth below the surface
        else:
            head = lambda x: x                        # x = rho; the head is the unknown itself

        def fun(x, y):
            self.nfev += x.size
            y0, q = y[0], y[1]
            if kind == "open":
                w = np.maximum(head(x), TINY)
                second = regular(w, y0, q) - (0.0 if singular else q / w)
                weight = y0**2 * w
            else:
                second = regular(np.maximum(x, TINY), y0, q)
                weight = x**2 * y0
            return np.vstack([q, second, weight * np.sqrt(1 + q**2)])

        x = np.linspace(0.0, k if kind == "open" else 1.0, self.initial_nodes)
        if kind == "open":       # small-H profile r = R_c + (w**2 - h0**2)/2 - h0**2 log(w/h0), w = h0 + x
            w = h0 + x
            lift = (w**2 - h0**2) / 2 - (h0**2 * np.log1p(x / h0) if h0 > 0 else 0.0)
            y = np.vstack([1 - small_height_deficit(k, h0) + lift, w - (h0**2 / w if h0 > 0 else 0.0),
                           (h0 + x / 2) * x])
            bc = lambda ya, yb: np.array([yb[0] - 1.0, ya[1], ya[2]])
        else:                    # large-H cupola u = u0 + rho^2/(6 u0), h_top = 1/(6(H + h0))
            top = k + h0
            u0 = max(top - 1 / (6 * top), 0.3 * top, h0 + 0.5 * (top - h0 - 1 / (6 * top)))
            y = np.vstack([u0 + x**2 / (6 * u0), x / (3 * u0), x**3 * u0 / 3])
            bc = lambda ya, yb: np.array([yb[0] - top, ya[1], ya[2]])
        S = np.diag([0.0, -m, 0.0]) if singular else None
        with np.errstate(all="ignore"):
            sol = solve_bvp(fun, bc, x, y, S=S, tol=tol, max_nodes=self.max_nodes)
        if sol.status != 0:
            return None, sol.message
        y0 = sol.y[0]
        if not np.all(np.isfinite(sol.y)) or np.any(y0 <= 0):
            return None, "solution left the physical domain"
        if kind == "closed" and y0[0] <= h0:
            return None, "cupola apex above the surface"
        return sol, ""

    def _band(self, cell, kind, sol, t0):
        k, h0 = cell.H, cell.surcharge
        y = sol.y
        if kind == "open":
            R_c, h_top, D = y[0, 0], k, y[2, -1]
            curve = PiecewiseCurve([(1.0, lambda t: (sol.sol(k * (1 - np.asarray(t)))[0],
                                                     k * np.asarray(t)))])
            deficit, param = 1.0 - R_c, R_c
        else:
            R_c, h_top, D = 0.0, k + h0 - y[0, 0], y[2, -1]
            curve = PiecewiseCurve([(1.0, lambda t: (1 - np.asarray(t), k + h0 - sol.sol(1 - np.asarray(t))[0]))])
            deficit, param = 1.0, h_top
        index = free_end_index(cell, kind, param)
        stats = SolverStats(self.name, 1, self.nfev, time.perf_counter() - t0)
        return make_band(cell, kind, R_c, h_top, D, deficit, index, curve, stats)
