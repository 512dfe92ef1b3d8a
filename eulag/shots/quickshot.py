"""One accurate shot through the layers, for Newton's iterations: scipy's Fortran DOP853 (or the
compiled shot of :mod:`eulag.shots.compiled` where numba is installed).

:func:`eulag.shots.refraction.descend` integrates with ``solve_ivp``, whose Python
stepping costs about 2 ms a shot; Newton needs only where a shot lands and
its Jacobi field there.  ``scipy.integrate.ode``'s DOP853 steps in Fortran
and calls back only for the right-hand side.  It has no event location, so
a shot stops at the first step that passes an event (``solout``) and then
lands on it exactly by one more integration with the head w (or the radius)
as the independent variable: near an event the band is not parallel to it.
The final band of a root is shot again by :func:`eulag.shots.refraction.descend`,
so this shot decides only where Newton stops.
"""
from __future__ import annotations

import warnings

import numpy as np
from scipy.integrate import ode

from eulag.equations import pressure_rhs
from eulag.shots import compiled, refraction
from eulag.shots.refraction import interfaces, surface_head, wall_radius

_FOOT, _AXIS, _SURFACE, _INTERFACE = range(4)


def _rhs_in(variable, pk):
    """d/d(component ``variable``) of the other six components of the variational arc system."""
    others = [i for i in range(7) if i != variable]
    rhs = pressure_rhs.rhs_variational(pk)

    def f(x, z):
        y = list(z[:variable]) + [x] + list(z[variable:])
        d = rhs(0.0, y)
        return [d[i] / d[variable] for i in others]
    return f, others


class Landing:
    """Where an accurate shot ended: ``ended`` ('foot', 'stopped', 'critical', 'axis', 'surface',
    'lost'), the end state ``y`` (r, w, phi, D, dr, dw, dphi) and ``nfev``."""

    def __init__(self, ended, y, nfev):
        self.ended, self.y, self.nfev = ended, y, nfev


def _stage(y0, rtol, targets, nfev, pk):
    """Integrate until the first event of ``targets`` [(code, component, value, direction)]; then land
    on it.  Returns (code or None, state, nfev)."""
    count = [0]
    rhs = pressure_rhs.rhs_variational(pk)

    def f(s, y):
        count[0] += 1
        return rhs(s, y)
    last = [np.array(y0, dtype=float)]
    hit = [None]

    def solout(s, y):
        passed = [(code, comp, value) for code, comp, value, direction in targets
                  if (y[comp] - value) * direction >= 0]
        if passed:
            # one step may pass several events (close interfaces): the first met, by linear estimate
            y_last = last[0]
            with np.errstate(all="ignore"):
                frac = [(value - y_last[comp]) / (y[comp] - y_last[comp]) for _, comp, value in passed]
            hit[0] = passed[int(np.nanargmin(np.where(np.isfinite(frac), frac, np.inf)))]
            return -1
        last[0] = np.array(y)
        return 0
    solver = ode(f).set_integrator("dop853", rtol=rtol, atol=rtol * 1e-3, nsteps=20000)
    solver.set_solout(solout)
    solver.set_initial_value(y0, 0.0)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")          # a failed shot is reported by its result, not a warning
        solver.integrate(1e3)
    if hit[0] is None:
        return None, last[0], nfev + count[0]
    code, comp, value = hit[0]
    start = last[0]
    f_land, others = _rhs_in(comp, pk)

    def g(x, z):
        count[0] += 1
        return f_land(x, z)
    lander = ode(g).set_integrator("dop853", rtol=rtol, atol=rtol * 1e-3, nsteps=20000)
    lander.set_initial_value(start[others], start[comp])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        z = lander.integrate(value)
    nfev += count[0]
    if not lander.successful() or not np.all(np.isfinite(z)):
        return None, start, nfev
    y = np.empty(7)
    y[others], y[comp] = z, value
    return code, y, nfev


def land(cell, y0, rtol, mu_start, stop_at=None, to_radius=False):
    """Shoot the state ``y0`` (7 components) down through the layers of the unit ``cell``, refracting by
    Snell's law with the Jacobi field's saltation (:func:`eulag.shots.refraction._jump`).  Where numba is
    installed the compiled shot (:class:`eulag.shots.compiled.Shot`) takes it."""
    bottom = cell.H + cell.surcharge
    if compiled.takes(cell.pressure):
        shot, = compiled.shots(interfaces(cell), bottom, surface_head(cell), wall_radius(cell), y0, mu_start, rtol,
                               to_radius=to_radius, stop_at=stop_at, pk=cell.pressure)
        y = list(shot.y)
        if shot.ended in ("foot", "axis", "surface", "stopped"):
            y[3] = shot.dissipation
        return Landing(shot.ended, y, shot.nfev)
    below = [iface for iface in interfaces(cell) if iface[0] > y0[1] * (1 + 1e-15)]
    surface_w = surface_head(cell)
    foot = (_FOOT, 0, 1.0, 1) if to_radius else (_FOOT, 1, bottom, 1)
    mu, corners, y, nfev = mu_start, 0.0, list(y0), 0
    while True:
        targets = [foot, (_AXIS, 0, wall_radius(cell), -1), (_SURFACE, 1, surface_w, -1)]
        if below:
            targets.append((_INTERFACE, 1, below[0][0], 1))
        code, y_end, nfev = _stage(y, rtol, targets, nfev, cell.pressure)
        if code is None:
            return Landing("lost", y_end, nfev)
        if code != _INTERFACE:
            y_end = list(y_end)
            y_end[3] = mu * y_end[3] + corners
            return Landing(("foot", "axis", "surface")[code], y_end, nfev)
        w_k, h_k, mu_below, mu_above = below.pop(0)
        if stop_at is not None and abs(w_k - stop_at) <= 1e-14 * max(1.0, w_k):
            y_end = list(y_end)
            y_end[3] = mu * y_end[3] + corners
            return Landing("stopped", y_end, nfev)
        jumped = refraction._jump(list(y_end), mu_below, mu_above, cell.pressure)
        if jumped is None:
            return Landing("critical", list(y_end), nfev)
        corners += (mu_above - mu_below) * y_end[3]
        y, mu = jumped, mu_below


def foot_residual_and_slope(landing, to_radius=False):
    """(r - R_s, d/d parameter) at the foot of a landed shot (the Jacobi field's normal part)."""
    return landing.y[0] - 1.0, float(refraction.foot_slope(landing.y, to_radius))
