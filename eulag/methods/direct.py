"""Direct minimisation of the discretised functional (no Euler-Lagrange equation).

The band is r_i >= 0 at n + 1 equally spaced heights h_i, r_0 = R_s; closed
bands appear as r = 0 above h_top, as in the paper.  D_n is D of the polygon
through these points, the weight integrated exactly along each segment
(``_rhs.segment_weight``, generated from the one weight in
:mod:`eulag.equations.derivation`).

``DirectGradient`` minimises D_n with L-BFGS-B and the analytic gradient;
``DirectRandom`` is the paper's way: random changes of r kept only when D_n
drops, with a noise level that decreases.  Either returns one local minimum
(the one reached from the small-H profile or the large-H cupola), not every extremal;
``rtol`` sets the resolution, n = ceil(1/sqrt(rtol)) (discretisation error
~ 1/n**2).
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy.optimize import minimize

from eulag.equations import _rhs
from eulag.model import MethodResult, SolveError, SolverStats, Status
from eulag.shots.common import PiecewiseCurve, _success, _unsupported, make_band


def mesh(cell, n):
    """Node heights: n equal steps, or in a layered cell equal steps inside each layer with a
    node on every interface (so that each segment lies in one layer), about n in all."""
    if not cell.layers:
        return np.linspace(0.0, cell.H, n + 1)
    edges = [0.0] + [h for h, _ in cell.layers] + [cell.H]
    parts = [np.linspace(a, b, max(2, round(n * (b - a) / cell.H)) + 1)[:-1] for a, b in zip(edges, edges[1:])]
    return np.concatenate(parts + [[cell.H]])


def segment_friction(cell, h):
    """mu of each segment [h_i, h_i+1] (the layer of its midpoint)."""
    mid = 0.5 * (h[1:] + h[:-1])
    return np.array([cell.mu(x) for x in mid]) if cell.layers else np.ones(mid.size)


def discrete_dissipation(r, H, with_gradient=False, surcharge=0.0, h=None, mu=None):
    """D of the polygon through (r_i, h_i) (exact on each segment), and dD/dr.

    h defaults to i H / n; mu (one per segment) to 1.  The weight
    mu r**2 (H - h) is integrated exactly along each straight segment: a
    midpoint rule would under-weight the long, nearly horizontal segment with
    which a polygon closes onto the axis (or runs along an interface), and let
    the discrete minimum undercut the true one.
    """
    n = r.size - 1
    h = np.linspace(0.0, H, n + 1) if h is None else h
    dh = np.diff(h)
    a, b = r[:-1], np.diff(r)
    c = H + surcharge - h[:-1]
    F, Fa, Fb = _rhs.segment_weight(a, b, c, dh)
    if mu is not None:
        F, Fa, Fb = F * mu, Fa * mu, Fb * mu
    L = np.hypot(dh, b)
    D = float(np.sum(F * L))
    if not with_gradient:
        return D
    g = np.zeros_like(r)
    g[:-1] += (Fa - Fb) * L - F * b / L
    g[1:] += Fb * L + F * b / L
    return D, g


def resolution(rtol):
    return int(min(20000, max(8, math.ceil(1 / math.sqrt(rtol)))))


def initial_profile(kind, k, n, h0=0.0, h=None):
    """Start of the descent: the small-H profile (open) or the large-H cupola (closed)."""
    h = np.linspace(0.0, k, n + 1) if h is None else h
    if kind == "open":
        return np.clip(1.0 - (k * h - h**2 / 2), 0.0, None)
    h_top = min(1 / (6 * (k + h0)), 0.9 * k)          # h = h_top (1 - r^2), inverted
    return np.sqrt(np.clip(1.0 - h / h_top, 0.0, None))


class _Direct:
    """Shared band construction and self-check for the direct methods.

    Each solve is repeated at 3/5 of the resolution (grids not nested); the difference bounds the
    error whether it falls as 1/n (near the free end) or 1/n**2.  When it exceeds
    ``TRUST * rtol`` the answer is not returned but reported as a SolveError:
    this is how a stalled descent (e.g. on a cupola, whose nodes at r = 0
    carry no weight) is caught.
    """
    TRUST = 10.0
    self_check = True     # the work-precision chart turns it off to time the bare minimiser

    def not_searched(self, cell):
        """A descent ends in the local minimum its start leads to."""
        return "any band but the local minimum its descent reached"

    def extremals(self, cell, rtol, n=None, start=None):
        if cell.has_wall:
            return _unsupported(self.name, cell, "bands ending on an inner cylinder are found by 'reverse'")
        try:
            band = self._checked(cell, rtol, n, start)
        except SolveError as exc:
            return MethodResult(Status.NOT_CONVERGED, message=str(exc))
        return _success([band], band.stats)

    def _checked(self, cell, rtol, n=None, start=None):
        t0 = time.perf_counter()
        k = cell.H
        n = n or self.resolution(rtol)
        fine = self._minimise(cell, n, start)
        if not self.self_check:
            return fine
        coarse = self._minimise(cell, max(4, (3 * n) // 5), start)   # not nested: node positions differ
        # The fine grid's error is 0.56 of the gap if it falls as 1/n**2 and 1.5 times it as 1/n.
        estimate = 1.5 * max(abs(fine.R_c - coarse.R_c), abs(fine.h_top - coarse.h_top),
                             abs(fine.dissipation - coarse.dissipation))
        if fine.kind == "closed":           # the apex can only sit on a node: h_top is known to dh
            estimate = max(estimate, k / n)
        if fine.kind != coarse.kind or estimate > self.TRUST * rtol:
            raise SolveError(f"{self.name} at H/Rs = {k:g}: estimated error {estimate:.1e} > "
                             f"{self.TRUST:g} x rtol = {self.TRUST * rtol:.1e} (resolutions n = {n} and "
                             f"{max(4, (3 * n) // 5)} give {fine.kind} and {coarse.kind} bands"
                             f"{'; a cupola apex sits on a node, so h_top is known only to H/n' if fine.kind == 'closed' else ''})")
        stats = dataclasses.replace(fine.stats, nfev=fine.stats.nfev + coarse.stats.nfev,
                                    seconds=time.perf_counter() - t0, error_estimate=estimate)
        return dataclasses.replace(fine, stats=stats)

    def minimum(self, cell, kind, rtol):
        """The minimum reached from a start of this kind, if it is of this kind."""
        result = self.extremals(cell, rtol, start=kind)
        if not result.success:
            return result
        if result.bands[0].kind != kind:
            return MethodResult(Status.NO_BRANCH, message=f"descent from a {kind} start ended on a "
                                f"{result.bands[0].kind} band", stats=result.stats)
        return result

    def _band(self, r, cell, t0, nfev, iterations):
        k = cell.H
        n = r.size - 1
        h = mesh(cell, n)
        D = discrete_dissipation(r, k, surcharge=cell.surcharge, h=h, mu=segment_friction(cell, h))
        zero = np.nonzero(r <= 1e-12)[0]
        if zero.size and zero[0] > 0:
            i = zero[0]
            kind, R_c, h_top, deficit = "closed", 0.0, float(h[i]), 1.0
            r, h = r[: i + 1].copy(), h[: i + 1]
            r[-1] = 0.0
        else:
            kind, R_c, h_top, deficit = "open", float(r[-1]), k, float(1.0 - r[-1])
        curve = PiecewiseCurve([(1.0, lambda t: (np.interp(np.asarray(t) * h[-1], h, r), np.asarray(t) * h[-1]))])
        stats = SolverStats(self.name, iterations, nfev, time.perf_counter() - t0)
        return make_band(cell, kind, R_c, h_top, D, deficit, 0, curve, stats)


class DirectGradient(_Direct):
    """L-BFGS-B on D_n with its analytic gradient."""
    name = "direct-gradient"
    default_rtol = 1e-4      # n = 100; each halving of rtol costs ~3x in time
    resolution = staticmethod(resolution)

    def _minimise(self, cell, n, start):
        t0 = time.perf_counter()
        k, h0 = cell.H, cell.surcharge
        h = mesh(cell, n)
        mu = segment_friction(cell, h)
        n = h.size - 1
        r0 = initial_profile(start or ("open" if k < 0.7 else "closed"), k, n, h0, h)
        fun = lambda x: (lambda D, g: (D, g[1:]))(
            *discrete_dissipation(np.concatenate([[1.0], x]), k, True, h0, h, mu))
        res = minimize(fun, r0[1:], jac=True, method="L-BFGS-B", bounds=[(0.0, 2.0)] * n,
                       options={"maxiter": 200 * n, "maxfun": 400 * n, "ftol": 1e-14, "gtol": 1e-10})
        if not res.success and "ABNORMAL" not in str(res.message):
            raise SolveError(f"direct-gradient (L-BFGS-B, n={n}) at H/Rs = {k:g}: {res.message}")
        return self._band(np.concatenate([[1.0], res.x]), cell, t0, res.nfev, res.nit)


class DirectRandom(_Direct):
    """The paper's stochastic optimisation: keep random changes that lower D_n."""
    name = "direct-random"
    default_rtol = 1e-3
    sweeps = 400          # passes over the nodes
    seed = 0
    resolution = staticmethod(lambda rtol: min(resolution(rtol), 200))

    def _minimise(self, cell, n, start):
        t0 = time.perf_counter()
        k, h0 = cell.H, cell.surcharge
        rtol = 1.0 / n**2
        rng = np.random.default_rng(self.seed)
        h = mesh(cell, n)
        mu = segment_friction(cell, h)
        n = h.size - 1
        dh = np.diff(h)
        r = initial_profile(start or ("open" if k < 0.7 else "closed"), k, n, h0, h)

        def local(r, i):                       # the two segments that touch node i
            seg = np.arange(max(i - 1, 0), min(i, n - 1) + 1)
            a, b = r[seg], r[seg + 1] - r[seg]
            return np.sum(mu[seg] * _rhs.segment_weight(a, b, k + h0 - h[seg], dh[seg])[0] * np.hypot(dh[seg], b))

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
        return self._band(r, cell, t0, evals, total)
