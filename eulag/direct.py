"""Direct minimisation of the discretised functional (no Euler-Lagrange equation).

The band is r_i >= 0 at n + 1 equally spaced heights h_i, r_0 = R_s; closed
bands appear as r = 0 above h_top, as in the paper.  With midpoints
r_m, h_m of each segment,

    D_n = sum_i r_m**2 (H - h_m) sqrt(dh**2 + (r_{i+1} - r_i)**2).

``DirectGradient`` minimises D_n with L-BFGS-B and the analytic gradient;
``DirectRandom`` is the paper's way: random changes of r kept only when D_n
drops, with a noise level that decreases.  Either returns one local minimum
(the one reached from the small-H profile or the large-H cupola), not every extremal;
``rtol`` sets the resolution, n = ceil(1/sqrt(rtol)) (discretisation error
~ 1/n**2).
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import minimize

from .model import SolveError, SolverStats
from .shooting import PiecewiseCurve, make_band


def discrete_dissipation(r, H, with_gradient=False):
    """D_n of the polygon through (r_i, h_i), h_i = i H / n, and optionally dD_n/dr."""
    n = r.size - 1
    dh = H / n
    hm = (np.arange(n) + 0.5) * dh
    rm = 0.5 * (r[1:] + r[:-1])
    dr = np.diff(r)
    length = np.hypot(dh, dr)
    weight = rm**2 * (H - hm)
    D = float(np.sum(weight * length))
    if not with_gradient:
        return D
    # d/dr_i of segment i-1 (right end) and segment i (left end)
    dw = rm * (H - hm)                       # d weight / d r_m * 1/2 * 2 = rm (H - hm)
    dl = dr / length
    g = np.zeros_like(r)
    g[1:] += dw * length + weight * dl
    g[:-1] += dw * length - weight * dl
    return D, g


def resolution(rtol):
    return int(min(20000, max(8, math.ceil(1 / math.sqrt(rtol)))))


def initial_profile(kind, k, n):
    """Start of the descent: the small-H profile (open) or the large-H cupola (closed)."""
    h = np.linspace(0.0, k, n + 1)
    if kind == "open":
        return np.clip(1.0 - (k * h - h**2 / 2), 0.0, None)
    h_top = min(1 / (6 * k), 0.9 * k)                 # h = h_top (1 - r^2), inverted
    return np.sqrt(np.clip(1.0 - h / h_top, 0.0, None))


class _Direct:
    """Shared band construction for the direct methods."""

    def minimum(self, kind, k, rtol):
        """The minimum reached from a start of this kind, if it is of this kind."""
        bands = [b for b in self.extremals(k, rtol, start=kind) if b.kind == kind]
        return bands[0] if bands else None

    def _band(self, r, k, t0, nfev, iterations):
        n = r.size - 1
        h = np.linspace(0.0, k, n + 1)
        D = discrete_dissipation(r, k)
        zero = np.nonzero(r <= 1e-12)[0]
        if zero.size and zero[0] > 0:
            i = zero[0]
            kind, R_c, h_top, deficit = "closed", 0.0, float(h[i]), 1.0
            r, h = r[: i + 1].copy(), h[: i + 1]
            r[-1] = 0.0
        else:
            kind, R_c, h_top, deficit = "open", float(r[-1]), k, float(1.0 - r[-1])
        curve = PiecewiseCurve([(1.0, lambda t: (np.interp(np.asarray(t), np.linspace(0, 1, r.size), r),
                                                 np.asarray(t) * h[-1]))])
        stats = SolverStats(self.name, iterations, nfev, time.perf_counter() - t0)
        return make_band(kind, k, R_c, h_top, D, deficit, 0, curve, stats)


class DirectGradient(_Direct):
    """L-BFGS-B on D_n with its analytic gradient."""
    name = "direct-gradient"
    default_rtol = 1e-6

    def extremals(self, k, rtol, n=None, start=None):
        t0 = time.perf_counter()
        n = n or resolution(rtol)
        r0 = initial_profile(start or ("open" if k < 0.7 else "closed"), k, n)
        fun = lambda x: (lambda D, g: (D, g[1:]))(*discrete_dissipation(np.concatenate([[1.0], x]), k, True))
        res = minimize(fun, r0[1:], jac=True, method="L-BFGS-B", bounds=[(0.0, 2.0)] * n,
                       options={"maxiter": 50 * n, "maxfun": 100 * n, "ftol": 1e-15, "gtol": 1e-13})
        if not res.success and "ABNORMAL" not in str(res.message):
            raise SolveError(f"direct-gradient (L-BFGS-B, n={n}) at H/Rs = {k:g}: {res.message}")
        return [self._band(np.concatenate([[1.0], res.x]), k, t0, res.nfev, res.nit)]


class DirectRandom(_Direct):
    """The paper's stochastic optimisation: keep random changes that lower D_n."""
    name = "direct-random"
    default_rtol = 1e-3
    sweeps = 400          # passes over the nodes
    seed = 0

    def extremals(self, k, rtol, n=None, start=None):
        t0 = time.perf_counter()
        n = n or min(resolution(rtol), 200)
        rng = np.random.default_rng(self.seed)
        r = initial_profile(start or ("open" if k < 0.7 else "closed"), k, n)
        dh = k / n
        hm = (np.arange(n) + 0.5) * dh

        def local(r, i):                       # the two segments that touch node i
            lo, hi = max(i - 1, 0), min(i, n - 1)
            seg = np.arange(lo, hi + 1)
            rm = 0.5 * (r[seg + 1] + r[seg])
            return np.sum(rm**2 * (k - hm[seg]) * np.hypot(dh, r[seg + 1] - r[seg]))

        noise, evals = 0.1, 0
        total = self.sweeps * n
        decay = (1e-3 * math.sqrt(rtol) / noise) ** (1.0 / total)
        for step in range(total):
            i = int(rng.integers(1, n + 1))
            old = r[i]
            before = local(r, i)
            r[i] = max(0.0, old + noise * rng.standard_normal())
            evals += 2
            if local(r, i) >= before:
                r[i] = old
            noise *= decay
        return [self._band(r, k, t0, evals, total)]
