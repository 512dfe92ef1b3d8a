"""Many shots at once: a scan's shots integrated together, vectorised over the shots.

A scan of a free-end family needs, of each shot, only where it ended, the
sign of its landing residual and the residual's slope (the Jacobi field at
the foot).  One shot through scipy's ``solve_ivp`` costs about 2 ms, nearly
all of it Python overhead per step; integrating a whole scan as the columns
of one array pays that overhead once per step for every shot together.

The integrator is the Dormand-Prince 5(4) pair (the tableau of scipy's RK45)
on the arc-length system with its variational equations
(:func:`eulag.equations._rhs.arc_rhs_variational_many`), every shot with its own
adaptive step.  Events are located on the cubic Hermite interpolant of the
step: the floor (or r = R_s), the axis (or a Couette cell's inner cylinder), the surface, and each interface,
where the shot refracts by Snell's law with the Jacobi field's saltation
(exactly as :func:`eulag.shots.refraction.descend` does, vectorised) or ends as
'critical'.  At every interface a shot records cos(phi) just above it: the
quantity that the upper piece of a deflected band must bring to the critical
value.  Accuracy is the scan's (rtol 1e-6 by default): roots are polished by
single accurate shots (:mod:`eulag.shots.refraction`).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from eulag.equations import pressure_rhs
from eulag.shots import compiled
from eulag.shots.refraction import foot_slope, interfaces, jump, stop_cos_and_slope, surface_head, wall_radius

#: Dormand-Prince 5(4) (eulag.shots.compiled's tableau): stage j's weights, 5th-order and error weights.
_A = [compiled.DP_A[j, :j] for j in range(6)]
_B, _E = compiled.DP_B, compiled.DP_E

#: How a shot ended (codes of :attr:`Batch.ended`).
RUNNING, FOOT, AXIS, SURFACE, CRITICAL, LOST = range(6)
ENDED = {FOOT: "foot", AXIS: "axis", SURFACE: "surface", CRITICAL: "critical", LOST: "lost"}

#: Global accuracy of a scan shot's residual and D at rtol 1e-6 (measured: up to 4e-5 over a
#: three-layer loaded cell; tested): the polish starts from the scan's brackets and may leave
#: them by their width for that reason.
SCAN_ACCURACY = 1e-4

#: Steps of the whole batch at most; a shot still running then ended 'lost'.
MAX_STEPS = 2000


@dataclasses.dataclass
class Batch:
    """The end of every shot of a batch.

    ``ended`` (codes, see :data:`ENDED`), ``y`` the (7, m) end states (r, w, phi, D, dr, dw, dphi),
    ``dissipation`` mu-weighted D from the start, ``above`` (n_interfaces, 7, m): the state just
    above each interface (w increasing), NaN where a shot did not reach it; ``critical_at`` the
    index of the interface where a shot met the critical angle (-1 otherwise); ``nfev`` the
    right-hand-side evaluations of the batch (each a vector over the shots) and ``steps``.
    """
    ended: np.ndarray
    y: np.ndarray
    dissipation: np.ndarray
    above: np.ndarray
    critical_at: np.ndarray
    nfev: int
    steps: int
    pressure: object = pressure_rhs.HYDROSTATIC    # the cell's pressure, for the curvature at an interface

    def foot_residual(self):
        """r - R_s at the floor (NaN where a shot did not land)."""
        return np.where(self.ended == FOOT, self.y[0] - 1.0, np.nan)

    def interface_cos(self, k):
        """(cos(phi) just above interface k, its derivative along the family) for every shot (NaN
        where a shot did not reach it)."""
        return stop_cos_and_slope(self.above[k], self.pressure)

    def foot_slope(self, to_radius=False):
        """d(residual)/d(parameter) from the Jacobi field at the foot (NaN where a shot did not land)."""
        return np.where(self.ended == FOOT, foot_slope(self.y, to_radius), np.nan)


def _hermite(theta, y0, f0, y1, f1, h):
    """The cubic Hermite interpolant of a step at fraction theta (columns)."""
    t2, t3 = theta * theta, theta * theta * theta
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + theta) * h * f0
            + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * h * f1)


def _event_fraction(g0, g1, d0, d1, h):
    """Fraction theta in [0, 1] where the Hermite interpolant of a scalar component crosses zero
    (g: the component minus its target at both ends, d: its derivatives): Newton from the secant."""
    with np.errstate(all="ignore"):
        theta = np.clip(g0 / (g0 - g1), 0.0, 1.0)
        for _ in range(6):
            value, slope = compiled.hermite_crossing(theta, g0, g1, d0, d1, h)
            step = np.where(slope != 0, value / slope, 0.0)
            theta = np.clip(theta - step, 0.0, 1.0)
    return np.where(np.isfinite(theta), theta, 1.0)


def _rhs_scaled(y, pk=pressure_rhs.HYDROSTATIC):
    """d/dsigma of the state, ds = g dsigma with g = r w / (r + w): near a singular end (w -> 0) or
    the axis the band's features scale with the distance to it, so steps in sigma stay even."""
    g = y[0] * y[1] / (y[0] + y[1])
    return g * pressure_rhs.rhs_variational_many(y, pk)


def descend_many(cell, y0, mu_start, rtol=1e-6, to_radius=False, start_on_interface=None):
    """Integrate the columns of ``y0`` (7, m) down through the layers of the unit ``cell``.

    ``mu_start`` (m,) is the friction of the layer each shot starts in; a shot meets only the
    interfaces below its start; a shot marked in ``start_on_interface`` (m,) starts on the
    interface at its head, from above, and refracts there first.  Returns a :class:`Batch`; ``nfev`` counts the right-hand side
    once for every shot it is evaluated for.
    """
    y = np.array(y0, dtype=float)
    m = y.shape[1]
    bottom = cell.H + cell.surcharge
    corners_list = interfaces(cell)                       # (w_k, h_k, mu_below, mu_above), w increasing
    w_iface = np.array([c[0] for c in corners_list] + [np.inf])
    mu_b_iface = np.array([c[2] for c in corners_list] + [1.0])
    mu_a_iface = np.array([c[3] for c in corners_list] + [1.0])
    surface_w, inner = surface_head(cell), wall_radius(cell)
    pk = cell.pressure
    if compiled.takes(pk):                                # the same algorithm, compiled
        flags = np.zeros(m, dtype=bool) if start_on_interface is None else np.asarray(start_on_interface, dtype=bool)
        ended, y, dissipation, above, critical_at, _, nfev, steps, _ = compiled.descend(
            y, mu_start * np.ones(m), rtol, to_radius, flags, w_iface, mu_b_iface, mu_a_iface, bottom,
            surface_w, inner, MAX_STEPS, pk=cell.pressure)
        return Batch(ended=ended, y=y, dissipation=dissipation, above=above, critical_at=critical_at,
                     nfev=int(nfev.sum()), steps=int(steps), pressure=pk)
    nxt = np.searchsorted(w_iface[:-1], y[1] * (1 + 1e-15), side="right")   # first interface below
    mu = np.array(mu_start, dtype=float) * np.ones(m)
    corners = np.zeros(m)
    ended = np.zeros(m, dtype=int)
    critical_at = -np.ones(m, dtype=int)
    above = np.full((len(corners_list), 7, m), np.nan)
    length = 500.0                                      # in sigma: a shot astray is cut off
    atol = rtol * 1e-3
    s = np.zeros(m)

    def cross(at, ye):
        """Shots ``at`` (on their next interface, states ``ye``): record, refract or end as critical."""
        k = nxt[at]
        ye[1] = w_iface[k]                                # exactly on the interface
        above[k, :, at] = ye.T
        below, critical = jump(ye, mu_b_iface[k], mu_a_iface[k], pk)
        critical = critical | ~np.isfinite(below).all(axis=0)
        ended[at[critical]] = CRITICAL
        critical_at[at[critical]] = k[critical]
        y[:, at[critical]] = ye[:, critical]
        go, kg = at[~critical], k[~critical]
        corners[go] += (mu_a_iface[kg] - mu_b_iface[kg]) * ye[3, ~critical]
        y[:, go] = below[:, ~critical]
        mu[go] = mu_b_iface[kg]
        nxt[go] += 1
        return 3 * at.size

    with np.errstate(all="ignore"):
        # shots that start on an interface (from above: a free-end piece taken off a cached family)
        if start_on_interface is not None:
            nxt_on = np.searchsorted(w_iface[:-1], y[1], side="left")
            on = np.nonzero(np.asarray(start_on_interface) & (nxt_on < len(corners_list)))[0]
        else:
            on = np.zeros(0, dtype=int)
        if on.size:
            nxt[on] = nxt_on[on]
            cross(on, y[:, on].copy())
        f = _rhs_scaled(y, pk)
        h = np.full(m, 0.1)
        nfev, steps = m, 0
        while steps < MAX_STEPS:
            run = ended == RUNNING
            if not run.any():
                break
            steps += 1
            idx = np.nonzero(run)[0]
            yi, fi, hi = y[:, idx], f[:, idx], h[idx]
            K = [fi]
            for j in range(1, 6):
                K.append(_rhs_scaled(yi + hi * sum(a * k for a, k in zip(_A[j], K)), pk))
            y_new = yi + hi * sum(b * k for b, k in zip(_B, K) if b)
            f_new = _rhs_scaled(y_new, pk)
            nfev += 6 * idx.size
            K.append(f_new)
            err = hi * sum(e * k for e, k in zip(_E, K) if e)
            scale = atol + rtol * np.maximum(np.abs(yi), np.abs(y_new))
            norm = np.sqrt(np.mean((err / scale) ** 2, axis=0))
            norm = np.where(np.isfinite(norm), norm, np.inf)
            ok = norm <= 1.0
            factor = np.where(norm == 0, 5.0, np.clip(0.9 * norm ** -0.2, 0.2, 5.0))
            h[idx] = hi * np.where(ok, factor, np.minimum(factor, 0.5))    # a rejected step shrinks
            tiny = ~ok & (hi < 1e-12)
            ended[idx[tiny]] = LOST
            if not ok.any():
                continue
            a = idx[ok]
            y0a, f0a, y1a, f1a, ha = yi[:, ok], fi[:, ok], y_new[:, ok], f_new[:, ok], hi[ok]
            # events, as (target, component, direction): the first one met in the step ends it
            w_next = w_iface[nxt[a]]
            comps = ((1, bottom, 1) if not to_radius else (0, 1.0, 1), (0, inner, -1),
                     (1, surface_w, -1), (1, None, 1))
            theta = np.full((4, a.size), np.inf)
            for e, (c, target, direction) in enumerate(comps):
                tgt = w_next if target is None else target
                g0, g1 = y0a[c] - tgt, y1a[c] - tgt
                crossed = (g0 * direction < 0) & (g1 * direction >= 0)
                if crossed.any():
                    th = _event_fraction(g0[crossed], g1[crossed], f0a[c][crossed], f1a[c][crossed], ha[crossed])
                    theta[e, crossed] = th
            first = np.argmin(theta, axis=0)
            hit = np.isfinite(theta[first, np.arange(a.size)])
            # members without an event take the step
            free = a[~hit]
            y[:, free], f[:, free], s[free] = y1a[:, ~hit], f1a[:, ~hit], s[free] + ha[~hit]
            lost = free[s[free] > length]
            ended[lost] = LOST
            if hit.any():
                th = theta[first[hit], np.nonzero(hit)[0]]
                ye = _hermite(th, y0a[:, hit], f0a[:, hit], y1a[:, hit], f1a[:, hit], ha[hit])
                ah, kinds = a[hit], first[hit]
                s[ah] += th * ha[hit]
                for code, e in ((FOOT, 0), (AXIS, 1), (SURFACE, 2)):
                    sel = kinds == e
                    if sel.any():
                        ye_sel = ye[:, sel]
                        if e == 0:
                            ye_sel[0 if to_radius else 1] = 1.0 if to_radius else bottom
                        y[:, ah[sel]] = ye_sel
                        ended[ah[sel]] = code
                sel = kinds == 3
                if sel.any():
                    nfev += cross(ah[sel], ye[:, sel])
                    # the next step starts from the state below the interface: its first stage anew
                    go = ah[sel][ended[ah[sel]] == RUNNING]
                    f[:, go] = _rhs_scaled(y[:, go], pk)
                    nfev += go.size
        ended[ended == RUNNING] = LOST
    dissipation = mu * y[3] + corners
    return Batch(ended=ended, y=y, dissipation=dissipation, above=above, critical_at=critical_at,
                 nfev=nfev, steps=steps, pressure=pk)
