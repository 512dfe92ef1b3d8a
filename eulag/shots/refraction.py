"""Layered cells: shots that cross interfaces, refracting by Snell's law.

Inside a layer mu is constant and cancels from the Euler-Lagrange equation,
so a shot integrates the same arc-length system as in the plain cell
(:mod:`eulag.equations._rhs`).  At an interface h = h_k the Weierstrass-Erdmann
condition (:func:`eulag.equations.derivation.corner_condition`) keeps mu sin a
continuous, a the band's angle from the vertical.  A shot descends (from its
free end towards the floor), with tangent angle phi: dr/ds = cos(phi),
dh/ds = sin(phi) < 0, so sin a = -cos(phi) and Snell's law reads

    mu_below cos(phi_below) = mu_above cos(phi_above).

When ``|mu_above cos(phi_above)| > mu_below`` no band continues below: the shot
ends as 'critical'.

The Jacobi field (dr, dw, dphi) carried by the variational equations jumps
at the interface by the linearised corner condition.  The crossing point moves
along the interface by ds* = dw / sin(phi) of arc length, where the field's
normal part is continuous in sign (the saltation of a state-dependent jump):

    x_int = d + f_above ds*,   dphi_below = (mu_r sin phi_above / sin phi_below) dphi_int,
    d_below = (dr_int, 0, dphi_below) - f_below ds*.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np
from scipy.integrate import solve_ivp

from eulag.equations import pressure_rhs
from eulag.model import Crossing
from eulag.model.profile import reversal
from eulag.shots import compiled
from eulag.shots.common import StepsTable, stacked_dense_output

#: Shots stop when r falls to this (the axis): no band of a layered cell ends there on the way down.
AXIS_RADIUS = 1e-12


#: Loads h0/R_s below this start an open band's free end on the plain cell's regular series (in
#: heads, the band of the plain cell of height H + h0): the load's own boundary layer at the surface
#: changes the band by O(h0**2 ln(1/h0)) < 2e-15 there, and a regular start at w = h0 this small
#: would make the shot stiff (1/w overflows below about 1e-300).
TINY_LOAD = 1e-8


def surface_head(cell):
    """The head below which a shot has turned back up through the surface: h0 under a load, a
    rounding error of the depth without one (or under a load too small to start the free end on,
    :data:`TINY_LOAD`, where the band starts on the plain series)."""
    h0, bottom = cell.surcharge, cell.H + cell.surcharge
    return (h0 if h0 > TINY_LOAD else max(h0, 1e-12 * bottom)) * (1 - 1e-12)


def wall_radius(cell):
    """Where a descending shot has gone astray inward: the axis, or a Couette cell's inner cylinder
    (a band that reaches it on the way down would cross into the still cylinder).  A wall band's
    shot starts on the cylinder, so the threshold lies a rounding error inside it."""
    return max(AXIS_RADIUS, cell.inner_radius * (1 - 1e-12))


def interfaces(cell):
    """:attr:`eulag.model.cell.Cell.interfaces`: (w_k, h_k, mu_below, mu_above) of every interface
    where mu changes, from the top down (w increasing)."""
    return cell.interfaces


def angle_from_vertical(phi, ascending=False):
    """The band's angle a from the vertical, signed (a < 0 leans inward), at a descending (or
    ascending) tangent phi."""
    return math.pi / 2 - phi if ascending else -phi - math.pi / 2


def transmitted_cos(cos_from, mu_from, mu_to):
    """Snell's law for the tangent angle phi (sin a = -+cos(phi)): cos(phi) on the far side of an
    interface, mu_from cos(phi_from) / mu_to, or None past the critical angle."""
    c = mu_from * cos_from / mu_to
    return None if abs(c) > 1.0 else c


def refract(phi_above, mu_below, mu_above):
    """phi below the interface for a descending shot, or None past the critical angle."""
    c = transmitted_cos(math.cos(phi_above), mu_above, mu_below)
    return None if c is None else -math.acos(c)


def jump(y, mu_below, mu_above, pk=pressure_rhs.HYDROSTATIC):
    """The state and Jacobi field just below an interface from those just above, for a state y (7,)
    or the columns of y (7, n) with their frictions: (state below, critical), ``critical`` true past
    the critical angle (the state below is then meaningless)."""
    r, w, phi, D, dr, dw, dphi = np.asarray(y, dtype=float)
    c = mu_above * np.cos(phi) / mu_below                # Snell's law, transmitted_cos
    critical = np.abs(c) > 1.0
    phi_b = -np.arccos(np.clip(c, -1.0, 1.0))
    sp_a, sp_b = np.sin(phi), np.sin(phi_b)
    with np.errstate(all="ignore"):
        ds = dw / sp_a                               # the crossing moves by ds* = -dw / (dw/ds)
        f_a = pressure_rhs.rhs_variational_many(np.array([r, w, phi, D, dr, dw, dphi]), pk)
        f_b = pressure_rhs.rhs_variational_many(np.array([r, w, phi_b, D, dr, dw, dphi]), pk)
        dr_int = dr + f_a[0] * ds
        dphi_int = dphi + f_a[2] * ds
        dphi_b = (mu_above * sp_a / (mu_below * sp_b)) * dphi_int
    return np.array([r, w, phi_b, D, dr_int - f_b[0] * ds, -f_b[1] * ds, dphi_b - f_b[2] * ds]), critical


def _jump(y, mu_below, mu_above, pk=pressure_rhs.HYDROSTATIC):
    """:func:`jump` for one shot: the state below as a list, or None past the critical angle."""
    below, critical = jump(y, mu_below, mu_above, pk)
    return None if critical else list(below)


def normal_variation(y):
    """Normal component dr sin(phi) + dw cos(phi) of a variation (dr, dw) at the state y (or columns)."""
    return y[4] * np.sin(y[2]) + y[5] * np.cos(y[2])


def foot_slope(y, to_radius=False):
    """d(foot residual)/d(parameter) of a landed shot: the Jacobi field's normal part, as a change
    of the radius at fixed head (or of the head at fixed radius, ``to_radius``)."""
    with np.errstate(all="ignore"):
        return normal_variation(y) / (np.cos(y[2]) if to_radius else np.sin(y[2]))


def stop_cos_and_slope(y, pk=pressure_rhs.HYDROSTATIC):
    """cos(phi) of a shot stopped on an interface and its derivative along the family (state or
    columns): the crossing moves by ds = dw / sin(phi) along the shot."""
    y = np.asarray(y, dtype=float)
    with np.errstate(all="ignore"):
        ds = y[5] / np.sin(y[2])
        curvature = pressure_rhs.rhs_variational_many(y, pk)[2]
        return np.cos(y[2]), -np.sin(y[2]) * (y[6] + curvature * ds)


@dataclasses.dataclass
class Descent:
    """A shot through the layers: how it ended and what it met on the way.

    ``ended``: 'foot' (h = 0, or r = R_s with ``to_radius``), 'stopped' (at the interface it was
    asked to stop at), 'critical' (past the critical angle), 'axis', 'surface' or 'lost'.
    ``y`` is the end state, ``dissipation`` the mu-weighted D from the start, ``signs`` the signs
    of the Jacobi field's normal part at every step, ``crossings`` the interfaces crossed (from
    the top down), ``stages`` the (solution, s_start, s_end, mu) of every layer.
    """
    ended: str = "lost"
    y: object = None
    s_end: float = 0.0
    dissipation: float = math.nan
    nfev: int = 0
    signs: list = dataclasses.field(default_factory=list)
    crossings: list = dataclasses.field(default_factory=list)
    stages: list = dataclasses.field(default_factory=list)
    critical_at: float = math.nan
    sign_changes: Optional[int] = None      # counted by the compiled shot (which keeps no signs)
    #: a compiled dense shot's steps, rows (sigma, r, w, dr/dsigma, dw/dsigma, layer), for its profile
    trace: Optional[np.ndarray] = None

    def morse_sign_changes(self):
        if self.sign_changes is not None:
            return self.sign_changes
        s = np.concatenate(self.signs) if self.signs else np.zeros(0)
        s = s[s != 0]
        return int(np.count_nonzero(s[1:] != s[:-1]))


def descend(cell, y0, rtol, dense=True, stop_at=None, to_radius=False, mu_start=None):
    """Integrate the arc system with its variational equations from y0 down through the layers.

    ``stop_at`` = w of an interface at which to stop (before refracting).  The start lies in the
    layer of mu ``mu_start`` (default: the layer of y0's head).
    """
    top = cell.H + cell.surcharge
    bottom = top
    below = [iface for iface in interfaces(cell) if iface[0] > y0[1] * (1 + 1e-15)]
    mu = cell.mu(top - y0[1]) if mu_start is None else mu_start
    if compiled.takes(cell.pressure):
        return _compiled_descent(cell, y0, rtol, mu, stop_at, to_radius)
    out = Descent()
    # D = sum over layers of mu (D_end - D_start) = mu_last D_end + sum over corners of
    # (mu_above - mu_below) D_corner: exactly D_end for a shot that meets no interface
    corners = 0.0
    y, s = list(y0), 0.0
    length = 50.0 * (1.0 + bottom)
    if to_radius:
        foot = lambda s, y: y[0] - 1.0
    else:
        foot = lambda s, y: y[1] - bottom
    foot.terminal, foot.direction = True, 1
    axis = lambda s, y, inner=wall_radius(cell): y[0] - inner
    axis.terminal, axis.direction = True, -1
    surface = lambda s, y, w_s=surface_head(cell): y[1] - w_s
    surface.terminal, surface.direction = True, -1
    while True:
        events = [foot, axis, surface]
        nxt = below[0] if below else None
        if nxt is not None:
            iface = lambda s, y, w_k=nxt[0]: y[1] - w_k
            iface.terminal, iface.direction = True, 1
            events.append(iface)
        sol = solve_ivp(pressure_rhs.rhs_variational(cell.pressure), (s, s + length), y, method="DOP853",
                        rtol=rtol, atol=rtol * 1e-3, events=events, dense_output=dense)
        out.nfev += sol.nfev
        fired = [i for i, te in enumerate(sol.t_events) if te.size]
        if sol.status != 1 or not fired:
            out.stages.append((sol, s, sol.t[-1], mu))
            return out
        which = fired[0]
        s_ev, y_ev = sol.t_events[which][0], list(sol.y_events[which][0])
        out.stages.append((sol, s, s_ev, mu))
        out.signs.append(np.sign(normal_variation(np.column_stack([sol.y[:, :-1], y_ev]))))
        out.y, out.s_end, out.dissipation = y_ev, s_ev, mu * y_ev[3] + corners
        if which < 3:
            out.ended = ("foot", "axis", "surface")[which]
            return out
        w_k, h_k, mu_below, mu_above = nxt
        if stop_at is not None and abs(w_k - stop_at) <= 1e-14 * max(1.0, w_k):
            out.ended = "stopped"
            return out
        y_ev[1] = w_k                                          # exactly on the interface
        jumped = _jump(y_ev, mu_below, mu_above, cell.pressure)
        if jumped is None:
            out.ended, out.critical_at = "critical", h_k
            return out
        out.crossings.append(Crossing(height=h_k, radius=float(y_ev[0]), angle_below=angle_from_vertical(float(jumped[2])),
                                      angle_above=angle_from_vertical(float(y_ev[2])),
                                      mu_below=mu_below, mu_above=mu_above))
        corners += (mu_above - mu_below) * y_ev[3]
        y, s, mu = jumped, s_ev, mu_below
        below = below[1:]


def _compiled_descent(cell, y0, rtol, mu, stop_at, to_radius):
    """:func:`descend` by the compiled shot (:class:`eulag.shots.compiled.Shot`): the same end, D,
    crossings and Morse count; no arc length; its steps always kept (``trace``) for its profile."""
    corners = interfaces(cell)
    # every accurate shot keeps its steps (a few hundred rows): the band it lands on is then read
    # from them, never shot again for its profile
    shot, = compiled.shots(corners, cell.H + cell.surcharge, surface_head(cell), wall_radius(cell), y0, mu, rtol,
                           to_radius=to_radius, stop_at=stop_at, dense=True, pk=cell.pressure)
    out = Descent(ended=shot.ended, y=list(shot.y), s_end=math.nan, dissipation=shot.dissipation, nfev=shot.nfev,
                  sign_changes=shot.sign_changes, trace=shot.trace)
    for k in range(len(corners)):
        stopped_here = shot.ended == "stopped" and abs(corners[k][0] - stop_at) <= 1e-14 * max(1.0, corners[k][0])
        if not np.isfinite(shot.above[k, 0]) or k == shot.critical_at or stopped_here:
            continue                                 # not reached, or met but not crossed
        w_k, h_k, mu_below, mu_above = corners[k]
        y_above = list(shot.above[k])
        # the angle below by Snell's law, in :func:`jump`'s operations (its Jacobi field is not needed)
        phi_below = -np.arccos(np.clip(mu_above * np.cos(np.float64(y_above[2])) / mu_below, -1.0, 1.0))
        out.crossings.append(Crossing(height=h_k, radius=float(y_above[0]), angle_below=angle_from_vertical(float(phi_below)),
                                      angle_above=angle_from_vertical(float(y_above[2])),
                                      mu_below=mu_below, mu_above=mu_above))
    if shot.ended == "critical":
        out.critical_at = corners[shot.critical_at][1]
    return out


def stage_pieces(descent, top):
    """PiecewiseCurve pieces (bottom first) of a dense descent: (arc length, tau -> (r, h))."""
    if descent.trace is not None:
        return trace_pieces(descent.trace, top)
    pieces = []
    for sol, s_a, s_b, _ in reversed(descent.stages):
        if s_b <= s_a:
            continue
        f = lambda tau, y=stacked_dense_output(sol.sol), s_a=s_a, s_b=s_b: _graph_of(
            y(s_b - (s_b - s_a) * np.asarray(tau)), top, np.shape(tau))
        pieces.append((s_b - s_a, f))
    return pieces


#: The continuous extension of Dormand-Prince 5(4) (scipy's RK45.P): y(x) = y_old + step K^T P
#: (x, x**2, x**3, x**4) on a step, x in [0, 1], K the step's seven stages.
_DP_DENSE = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])
#: Monomial coefficients in x to those in v = 1 - x (a step read backwards, from the bottom up).
_REVERSED = reversal(5)


def step_polynomials(start, step, stages):
    """Each step's continuous extension of one component as monomial coefficients (steps, 5) in
    v = 1 - x, read from the step's lower end: ``start`` its value where the step starts, ``step``
    the step's length, ``stages`` (steps, 7) its seven stages' derivatives of the component."""
    c = np.empty((step.size, 5))
    c[:, 0] = start
    c[:, 1:] = step[:, None] * (stages @ _DP_DENSE)
    return c @ _REVERSED


def trace_pieces(trace, top):
    """PiecewiseCurve pieces (bottom first) of a compiled dense shot's steps, one a layer: each its
    steps' continuous extensions (quartic, the accuracy of the step), kept for the band's profile
    (:class:`StepsPiece`), made in one compiled call (:func:`eulag.shots.compiled.trace_layers`)."""
    return [(length, StepsPiece(left, dt, coefficients, length))
            for left, dt, coefficients, length in compiled.trace_layers(trace, top, _DP_DENSE, _REVERSED)
            if left.size]


class StepsPiece(StepsTable):
    """One layer of a compiled dense shot as tau -> (r, h), tau in [0, 1] from the bottom: its steps'
    continuous extensions.  ``intervals`` = (tau at each interval's start, its length in tau, the
    monomial coefficients (2, 5, intervals) in v in [0, 1] of r and of h on it), tau increasing;
    ``length`` the layer's chord length (its share of the band's curve)."""

    def __init__(self, left, dt, coefficients, length):
        super().__init__(left, dt, coefficients)
        self.length = length


def _graph_of(y, top, shape):
    """(r, h) from stacked (r, w) columns, in the shape of the parameters asked for."""
    return y[0].reshape(shape), (top - y[1]).reshape(shape)
