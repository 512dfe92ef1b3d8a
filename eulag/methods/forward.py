"""Forward shooting: from (R_s, 0) with an unknown angle, aimed at the free end."""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from eulag.equations import _rhs
from eulag.model import Crossing, MethodResult, SolverStats, Status
from eulag.shots import refraction
from eulag.shots.common import KINDS, PiecewiseCurve, _success, _unsupported, brentq, make_band
from eulag.shots.free_ends import free_end_index


class _Stages:
    """A forward shot's layers as one solution: .sol(s), .t[-1], .y[:, -1] (D weighted by mu)."""

    def __init__(self):
        self.parts, self.status, self.crossings = [], 1, []

    def add(self, sol, s_a, s_b):
        self.parts.append((sol, s_a, s_b))

    def finish(self, y_end, mu_end):
        self.t = np.array([self.parts[-1][2]])
        self.y = np.array(y_end, dtype=float)[:, None]
        self.mu_end = mu_end

    def sol(self, s):
        s = np.asarray(s, dtype=float)
        flat = np.atleast_1d(s)
        out = np.empty((4, flat.size))
        for i, (sol, a, b) in enumerate(self.parts):
            m = (flat <= b) | (i == len(self.parts) - 1) if i == 0 else (flat > a) & ((flat <= b) | (i == len(self.parts) - 1))
            if np.any(m):
                out[:, m] = sol.sol(np.clip(flat[m], a, b))
        return out if s.ndim else out[:, 0]


class ForwardShooting:
    """Shoot from (R_s, 0) with angle phi0 and aim at the free end.

    ``scan`` angles phi0 = pi/2 + (pi/2) / (1 + exp(-z)), z uniform in
    [-9, 9], bracket both residuals; brentq refines each sign change, and a
    root is kept only if the shot ended where it aimed with a small residual.
    Under a load the open residual is cos(phi) on the surface: r'(H) = 0.
    """
    name = "forward"
    default_rtol = 1e-12
    # Near H/Rs ~ 0.7 a regular cupola and a jump of the residual lie 0.07 rad apart;
    # 160 angles resolve them.  The scan needs only signs, so a loose tolerance.
    scan = 160
    scan_rtol = 1e-6
    near = 0.06            # radius (R_s = 1) of a turn-back that prompts a finer scan
    cutoff = 1e-3          # stop this close to a singular end (relative); the series bridges the rest
    ivp_method = "DOP853"

    def __init__(self, ivp_method=None):
        if ivp_method is not None:
            self.ivp_method = ivp_method
            self.name = f"forward-{ivp_method}"
        self.nfev = self.shots = 0
        self.critical = []            # interface heights where shots met the critical angle

    def _events(self, cell, target):
        h0, k = cell.surcharge, cell.H
        eps_w = h0 if h0 > 0 else self.cutoff * k
        top = lambda s, y: y[1] - eps_w
        axis = lambda s, y: y[0] - self.cutoff
        top.terminal = axis.terminal = True
        top.direction = axis.direction = -1
        if target == "open":
            turn = lambda s, y: math.sin(y[2])
            turn.direction = -1
        else:
            turn = lambda s, y: math.cos(y[2])
            turn.direction = 1
        turn.terminal = True
        return [top, axis, turn]

    def _shoot(self, cell, phi0, target, rtol, dense=False):
        """Integrate from the bottom; returns (residual, solution, how it ended).

        In a layered cell Snell's law holds at each interface going up (mu_below cos(phi_below) =
        mu_above cos(phi_above)); past the critical angle the shot ends as 'critical' with no
        residual."""
        h0, k = cell.surcharge, cell.H
        bottom = k + h0
        above = list(refraction.interfaces(cell))[::-1]     # from the floor up (popped below)
        y, s, mu, corners = [1.0, bottom, phi0, 0.0], 0.0, 1.0, 0.0
        stages = _Stages()
        length = 20.0 * (1.0 + bottom)
        while True:
            events = self._events(cell, target)
            if above:
                iface = lambda s, y, w_k=above[0][0]: y[1] - w_k
                iface.terminal, iface.direction = True, -1
                events.append(iface)
            sol = solve_ivp(_rhs.arc_rhs, (s, s + length), y, method=self.ivp_method, rtol=rtol,
                            atol=rtol * 1e-3, events=events, dense_output=dense)
            self.nfev += sol.nfev
            fired = [i for i, te in enumerate(sol.t_events) if te.size]
            if sol.status != 1 or not fired:
                self.shots += 1
                return None, stages, "none"
            which = fired[0]
            s_ev, y_ev = sol.t_events[which][0], list(sol.y_events[which][0])
            stages.add(sol, s, s_ev)
            if which < 3:
                break
            w_k, h_k, mu_below, mu_above = above.pop(0)
            c = refraction.transmitted_cos(math.cos(y_ev[2]), mu_below, mu_above)
            if c is None:
                self.shots += 1
                self.critical.append(h_k)
                return None, stages, "critical"
            phi_a = math.acos(c)
            stages.crossings.append(Crossing(
                height=h_k, radius=float(y_ev[0]), mu_below=mu_below, mu_above=mu_above,
                angle_below=refraction.angle_from_vertical(float(y_ev[2]), ascending=True),
                angle_above=refraction.angle_from_vertical(phi_a, ascending=True)))
            corners += (mu_below - mu_above) * y_ev[3]     # D weighted by mu layer by layer
            y, s, mu = [y_ev[0], w_k, phi_a, y_ev[3]], s_ev, mu_above
        self.shots += 1
        stages.finish([y_ev[0], y_ev[1], y_ev[2], mu * y_ev[3] + corners], mu)
        r, w, phi, _ = y_ev
        ended = ("top", "axis", "turn")[which]
        if target == "open":
            value = math.cos(phi)
            if ended == "top" and h0 == 0:
                slope = _rhs.open_series(w / self._top_radius(r, w))[1]
                value -= -slope / math.hypot(1.0, slope)
        else:
            value = math.sin(phi)
            if ended == "axis":
                slope = _rhs.closed_series(r / self._apex_head(r, w))[1]
                value -= slope / math.hypot(1.0, slope)
        return value, stages, ended

    @staticmethod
    def _top_radius(r, w):
        """R_c of the plain cell's regular band through (r, w): solve r = R_c (1 + delta(w / R_c))."""
        R_c = r
        for _ in range(4):
            R_c = r / (1.0 + _rhs.open_series(w / R_c)[0])
        return R_c

    @staticmethod
    def _apex_head(r, w):
        """u_0 of the regular cupola through (r, w): solve w = u_0 (1 + delta(r / u_0))."""
        u0 = w
        for _ in range(4):
            u0 = w / (1.0 + _rhs.closed_series(r / u0)[0])
        return u0

    def _brackets(self, cell, angles, target, rtol, depth=2):
        """(a, b, f(a), f(b)) for every sign change of the residual over ``angles``.

        Near H/R_s ~ 0.7 two regular cupolas can share one scan interval.  A
        cupola shot that turns back close to the axis marks such a place, so
        intervals next to one are scanned again 8 times finer (twice at most).
        """
        shots = [self._shoot(cell, a, target, rtol) for a in angles]
        values = [v for v, _, _ in shots]
        near = [target == "closed" and v is not None and sol is not None and sol.y[0, -1] < self.near
                for v, sol, _ in shots]
        out = []
        for i in range(len(angles) - 1):
            a, b, fa, fb = angles[i], angles[i + 1], values[i], values[i + 1]
            if depth and (near[i] or near[i + 1]):
                out += self._brackets(cell, np.linspace(a, b, 9), target, rtol, depth - 1)
            elif fa is not None and fb is not None and fa * fb <= 0:
                out.append((a, b, fa, fb))
        return out

    def not_searched(self, cell):
        """Forward shots refract at every interface; a band held along one they cannot reach."""
        if any(mu_a > mu_b for _, _, mu_b, mu_a in refraction.interfaces(cell)):
            return "bands deflected along an interface (lids and stretches on a weak layer under a stronger one)"
        return ""

    def minimum(self, cell, kind, rtol):
        """The least-dissipation stable band of ``kind`` this scan finds."""
        if cell.has_wall:
            return _unsupported(self.name, cell, "bands ending on an inner cylinder are found by 'reverse'")
        if any(mu_a > mu_b for _, _, mu_b, mu_a in refraction.interfaces(cell)):
            return _unsupported(self.name, cell, "a weak layer under a stronger one can hold a band "
                                "deflected along the interface, which forward shooting cannot see")
        result = self._extremals(cell, rtol, kinds=(kind,))
        if not result.success:
            return result
        stable = [b for b in result.bands if b.stable]
        if not stable:
            return MethodResult(Status.NO_BRANCH, message=f"no stable {kind} band found", stats=result.stats)
        return _success(stable[:1], result.stats)

    def extremals(self, cell, rtol):
        return self._extremals(cell, rtol)

    def _extremals(self, cell, rtol, kinds=KINDS):
        if cell.has_wall:
            return _unsupported(self.name, cell, "bands ending on an inner cylinder are found by 'reverse'")
        t0 = time.perf_counter()
        self.nfev = self.shots = 0
        self.critical = []
        z = np.linspace(-9.0, 9.0, self.scan)
        angles = math.pi / 2 + (math.pi / 2) / (1.0 + np.exp(-z))
        roots = []
        for target in kinds:
            for a, b, fa, fb in self._brackets(cell, angles, target, max(rtol, self.scan_rtol)):
                f = lambda a: self._shoot(cell, a, target, rtol)[0]
                try:
                    root = brentq(f, a, b, xtol=1e-15, rtol=1e-15, maxiter=200)
                except (ValueError, RuntimeError, TypeError):
                    continue
                roots.append((target, root))
        bands = []
        for target, phi0 in roots:
            value, sol, ended = self._shoot(cell, phi0, target, rtol, dense=True)
            # A jump of the residual ends on 'turn'; a regular end reaches the cut-off, where
            # the residual's noise floor is the integration error amplified by the singular mode.
            if ended != ("top" if target == "open" else "axis") or abs(value) > 1e-3:
                continue
            band = self._band(cell, target, sol, rtol, t0)
            if band is not None:
                bands.append(band)
        stats = SolverStats(self.name, self.shots, self.nfev, time.perf_counter() - t0)
        if not bands:
            past = (f"; {len(self.critical)} shots met an interface (h = "
                    f"{', '.join(f'{h:g}' for h in sorted(set(self.critical)))}) past the critical angle, "
                    "where no band refracts" if self.critical else "")
            return MethodResult(Status.NOT_CONVERGED, message=(
                f"forward shooting ({self.ivp_method}, rtol={rtol:g}, {self.scan} angles scanned, "
                f"{self.shots} shots) found no regular band in the cell {cell.describe()}{past}"), stats=stats)
        return _success(bands, stats)

    def _band(self, cell, kind, sol, rtol, t0):
        k, h0 = cell.H, cell.surcharge
        top_h = k + h0
        s_end = sol.t[-1]
        r, w, phi, D = sol.y[:, -1]
        ode = lambda tau: (lambda y: (y[0], top_h - y[1]))(sol.sol(s_end * np.asarray(tau)))
        pieces = [(s_end, ode)]
        if kind == "open":
            if h0 > 0:
                R_c = r
            else:
                R_c = self._top_radius(r, w)
                D += getattr(sol, "mu_end", 1.0) * _rhs.open_series(w / R_c)[2] * R_c**4
                pieces.append((self.cutoff * (1 + k), lambda tau: (
                    R_c * (1.0 + _rhs.open_series(w * (1 - np.asarray(tau)) / R_c)[0]), k - w * (1 - np.asarray(tau)))))
            h_top, deficit, param = k, 1.0 - R_c, R_c
        else:
            u0 = self._apex_head(r, w)
            if u0 <= h0:
                return None                                 # apex above the surface: not a band of this cell
            D += getattr(sol, "mu_end", 1.0) * _rhs.closed_series(r / u0)[2] * u0**4
            R_c, h_top, deficit = 0.0, top_h - u0, 1.0
            pieces.append((self.cutoff * (1 + k), lambda tau: (
                r * (1 - np.asarray(tau)), top_h - u0 * (1.0 + _rhs.closed_series(r * (1 - np.asarray(tau)) / u0)[0]))))
            param = h_top
        # Stability from the Jacobi field that meets the free-end condition (one shot from that end).
        index = free_end_index(cell, kind, param)
        stats = SolverStats(self.name, self.shots, self.nfev, time.perf_counter() - t0)
        band = make_band(cell, kind, R_c, h_top, D, deficit, index, PiecewiseCurve(pieces), stats)
        crossings = tuple(getattr(sol, "crossings", ()))
        return dataclasses.replace(band, crossings=crossings) if crossings else band
