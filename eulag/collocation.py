"""Collocation: scipy.integrate.solve_bvp with its singular term at the free end.

Open band as a graph r(w) on 0 <= w <= H (depth), closed as u(rho) on
0 <= rho <= R_s (u the depth), each with the linear singular part split off
(generated in ``_rhs``): y'' = -m y'/x + regular(x, y, y'), m = 1 (surface) or
2 (apex).  solve_bvp's S term then forces y'(0) = 0, the regular end.  The
dissipation is a third component with D(0) = 0.  Open and closed guesses are
solved separately; whichever converges is an extremal.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_bvp

from . import _rhs
from .model import SolveError, SolverStats
from .shooting import PiecewiseCurve, make_band

TINY = 1e-300   # x = 0 only ever meets q = 0 there, so q**3/x -> 0


class Collocation:
    """solve_bvp on the graph forms; ``rtol`` is solve_bvp's ``tol``."""
    name = "bvp"
    default_rtol = 1e-8
    max_nodes = 20000
    initial_nodes = 40

    def minimum(self, kind, k, rtol):
        """The band of ``kind`` from that guess alone, or None if it does not converge."""
        t0 = time.perf_counter()
        self.nfev = 0
        sol, _ = self._solve(kind, k, rtol)
        return None if sol is None else self._band(kind, k, sol, t0)

    def extremals(self, k, rtol, kinds=("open", "closed")):
        t0 = time.perf_counter()
        self.nfev = 0
        bands, messages = [], []
        for kind in kinds:
            sol, message = self._solve(kind, k, rtol)
            if sol is None:
                messages.append(f"{kind}: {message}")
                continue
            bands.append(self._band(kind, k, sol, t0))
        if not bands:
            raise SolveError(f"solve_bvp (tol={rtol:g}, max_nodes={self.max_nodes}) converged for "
                             f"neither guess at H/Rs = {k:g}: " + "; ".join(messages))
        return bands

    def _solve(self, kind, k, tol):
        m = 1.0 if kind == "open" else 2.0
        regular = _rhs.open_graph_regular if kind == "open" else _rhs.closed_graph_regular

        def fun(x, y):
            self.nfev += x.size
            y0, q = y[0], y[1]
            return np.vstack([q, regular(np.maximum(x, TINY), y0, q),
                              (y0**2 * x if kind == "open" else x**2 * y0) * np.sqrt(1 + q**2)])

        end = k if kind == "open" else 1.0
        x = np.linspace(0.0, end, self.initial_nodes)
        if kind == "open":       # small-H profile r = R_s - H^2/2 + w^2/2
            y = np.vstack([1 - k**2 / 2 + x**2 / 2, x, x**2 / 2])
            bc = lambda ya, yb: np.array([yb[0] - 1.0, ya[1], ya[2]])
        else:                    # large-H cupola u = u0 + rho^2/(6 u0), h_top = 1/(6H)
            u0 = max(k - 1 / (6 * k), 0.3 * k)
            y = np.vstack([u0 + x**2 / (6 * u0), x / (3 * u0), x**3 * u0 / 3])
            bc = lambda ya, yb: np.array([yb[0] - k, ya[1], ya[2]])
        S = np.diag([0.0, -m, 0.0])
        with np.errstate(all="ignore"):
            sol = solve_bvp(fun, bc, x, y, S=S, tol=tol, max_nodes=self.max_nodes)
        if sol.status != 0:
            return None, sol.message
        y0 = sol.y[0]
        if not np.all(np.isfinite(sol.y)) or np.any(y0 <= 0):
            return None, "solution left the physical domain"
        if kind == "closed" and y0[0] >= k:
            return None, "cupola apex above the surface"
        return sol, ""

    def _band(self, kind, k, sol, t0):
        x, y = sol.x, sol.y
        if kind == "open":
            R_c, h_top, D = y[0, 0], k, y[2, -1]
            jacobi = y[0] - x * y[1]            # dilation about the corner, normal part
            curve = PiecewiseCurve([(1.0, lambda t: (lambda s: (s[0], k - k * (1 - np.asarray(t))))(
                sol.sol(k * (1 - np.asarray(t)))))])
            deficit = 1.0 - R_c
        else:
            R_c, h_top, D = 0.0, k - y[0, 0], y[2, -1]
            jacobi = y[0] - x * y[1]
            curve = PiecewiseCurve([(1.0, lambda t: (1 - np.asarray(t), k - sol.sol(1 - np.asarray(t))[0]))])
            deficit = 1.0
        index = int(np.count_nonzero(np.diff(np.sign(jacobi[1:-1]))))
        stats = SolverStats(self.name, 1, self.nfev, time.perf_counter() - t0)
        return make_band(kind, k, R_c, h_top, D, deficit, index, curve, stats)
