"""Graph shots of a loaded cell: the band as r(w) (open) or u(rho) (cupola), for Newton's method.

Near a guess the stable band is a root of one smooth function of its free end; shooting the band
as a graph (not by arc length) makes that function cheap, and :func:`fast_minimum` polishes a
guess by Newton on it (compiled where numba is available).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from eulag.equations import _rhs
from eulag.shots import compiled
from eulag.shots.common import PiecewiseCurve, StepsTable
from eulag.shots.free_ends import SERIES_HANDOVER, _series_piece
from eulag.shots.refraction import TINY_LOAD, step_polynomials

#: The compiled graph shot's tolerance, as a multiple of the one asked for (see _graph_integrate).
GRAPH_RTOL_COMPILED = 0.01


def _graph_integrate(rhs, y0, a, b, rtol, dense=False):
    """Fortran DOP853 (scipy.integrate.ode) from a to b: the end state, Jacobi-field sign changes, nfev
    (and, ``dense`` on the compiled path, its steps: :func:`eulag.shots.compiled.graph_integrate`).

    No events: the fast path for bands that stay graphs.  None on failure.
    Where numba is installed the compiled Dormand-Prince 5(4) takes it, at GRAPH_RTOL_COMPILED times
    ``rtol`` (a lower order than DOP853's needs a tighter tolerance for the same accuracy).
    """
    if compiled.enabled():
        which = "depth" if rhs is _rhs.depth_graph_variational else "cupola"
        out = compiled.graph_integrate(which, y0, a, b, rtol * GRAPH_RTOL_COMPILED, dense=dense)
        if out is None or not all(math.isfinite(v) for v in out[0].tolist()) or abs(out[0][1]) > 1e3:
            return None
        return out
    from scipy.integrate import ode
    field, counter = [], [0]

    def f(t, y):
        counter[0] += 1
        return rhs(t, y)
    solver = ode(f).set_integrator("dop853", rtol=rtol, atol=rtol * 1e-3, nsteps=5000)
    solver.set_solout(lambda t, y: field.append(y[3]))
    solver.set_initial_value(y0, a)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")          # a failed shot is reported by its result, not a warning
        y = solver.integrate(b)
    if not solver.successful() or not np.all(np.isfinite(y)) or abs(y[1]) > 1e3:
        return None
    signs = np.sign(field)
    signs = signs[signs != 0]
    out = y, int(np.count_nonzero(signs[1:] != signs[:-1])), counter[0]
    return out + (None,) if dense else out


def graph_shot(cell, kind, param, rtol, dense=False):
    """A loaded cell's band as a graph, with its Jacobi field: (residual, d residual/d param, D, index, nfev).

    open: r(w) from r(H) = R_c, r'(H) = 0 down to the floor, residual r_foot - R_s.
    closed: the head u(rho) from the apex series (at rho = u_0/2) out to rho = R_s, residual
    u(R_s) - (H + h0), param h_top.  None where the band does not stay a graph, or (closed)
    where the floor lies on the series.  ``dense``: a sixth entry, the shot's steps (for
    :func:`graph_curve`), or None where it kept none (the numpy path).
    """
    h0, bottom = cell.surcharge, cell.H + cell.surcharge
    if kind == "open" and h0 <= TINY_LOAD:
        return None                        # the free end starts on the series (FreeEndShot)
    if kind == "open":
        out = _graph_integrate(_rhs.depth_graph_variational, [param, 0.0, 0.0, 1.0, 0.0], h0, bottom, rtol,
                               dense=dense)
        if out is None:
            return None
        y, index, nfev = out[:3]
        found = y[0] - 1.0, y[3], y[2], index, nfev
        return found + (out[3],) if dense else found
    u0 = bottom - param
    x0 = SERIES_HANDOVER["closed"]
    if u0 <= h0 or x0 * u0 >= 1.0:
        return None
    delta, slope, diss = _rhs.closed_series(x0)
    rho_s, u_s = x0 * u0, u0 * (1.0 + delta)
    # u = u_0 U(rho/u_0): du/du_0 at fixed rho = U - x U', d(u_rho)/du_0 = -x u_rhorho
    curvature = _rhs.cupola_graph_variational(rho_s, [u_s, slope, 0.0, 0.0, 0.0])[1]
    y0 = [u_s, slope, diss * u0**4, (1.0 + delta) - x0 * slope, -x0 * curvature]
    out = _graph_integrate(_rhs.cupola_graph_variational, y0, rho_s, 1.0, rtol, dense=dense)
    if out is None:
        return None
    y, index, nfev = out[:3]
    found = y[0] - bottom, -y[3], y[2], index, nfev
    return found + (out[3],) if dense else found


def graph_curve(cell, kind, param, trace):
    """The band of a dense graph shot (its ``trace``, :func:`eulag.shots.compiled.graph_integrate`)
    as a PiecewiseCurve, bottom first: on each step the continuous extension of Dormand-Prince 5(4)
    for the graph's dependent variable (r of w, or the head u of rho) and the independent one
    exactly linear; each step's share of the curve parameter its chord (the arc length to the
    step's accuracy); for a cupola the apex series above the shot's start."""
    steps = trace[1:]
    x_end, y_end, step = steps[:, 0], steps[:, 1], steps[:, 2]
    y_old = trace[:-1, 1]
    n = step.size
    dependent = step_polynomials(y_old, step, steps[:, 3:10])
    independent = np.zeros((n, 5))                           # in v = 1 - theta, from the step's lower end
    independent[:, 0], independent[:, 1] = x_end, -step
    top = cell.H + cell.surcharge
    r, w = (dependent, independent) if kind == "open" else (independent, dependent)
    coefficients = np.empty((2, 5, n))
    coefficients[0] = r.T
    coefficients[1] = -w.T
    coefficients[1, 0] += top                                # h = top - w
    chord = np.hypot(y_end - y_old, step)[::-1]              # bottom first
    length = float(np.sum(chord))
    edges = np.concatenate([[0.0], np.cumsum(chord)]) / length
    piece = StepsTable(edges[:-1], np.diff(edges), coefficients[:, :, ::-1])
    pieces = [(length, piece)]
    if kind == "closed":
        x0, u0 = SERIES_HANDOVER["closed"], top - param
        pieces.append((x0 * u0, _series_piece("closed", x0, 0.0, u0, top)))
    return PiecewiseCurve(pieces)


def fast_minimum(cell, kind, rtol, guess, count=None, dense=False):
    """Newton on the free-end parameter with graph shots (loose, then at ``rtol``): (param, D, nfev, shots)
    or None; ``count(1, nfev)``, if given, counts each shot, a failed Newton's too (a shot that
    fails to stay a graph with 0 evaluations: it reports none).  ``dense``: a fifth entry, the
    last shot's steps and its parameter (for :func:`graph_curve`; None on the numpy path), within
    Newton's last step (at most 1e-13) of the parameter returned."""
    c, nfev, shots = guess, 0, 0
    upper = 1.0 if kind == "open" else cell.H
    for tol, stop, iterations in ((1e-7, 1e-6, 12), (rtol, 1e-13, 4)):
        for _ in range(iterations):
            shot = graph_shot(cell, kind, c, tol, dense=dense and tol == rtol)
            shots += 1
            if count is not None:
                count(1, 0 if shot is None else shot[4])
            if shot is None or not shot[1]:
                return None
            residual, slope, D, index, n = shot[:5]
            last = (shot[5], c) if len(shot) > 5 and shot[5] is not None else None
            nfev += n
            step = residual / slope
            if not 0 < c - step < upper:
                return None
            c -= step
            if abs(step) <= stop:
                break
        else:
            return None
    if index != 0:
        return None
    return (c, D, nfev, shots, last) if dense else (c, D, nfev, shots)


def small_height_deficit(x, p):
    """Leading-order 1 - R_c/R_s for a shallow cell under a load p (regular perturbation).

    r = 1 + eps**2 y with (w y')' = 2 w, y'(p) = 0: y = w**2/2 - p**2 log w,
    deficit = ((p + x)**2 - p**2)/2 - p**2 log((p + x)/p); x**2/2 at p = 0.
    """
    if p == 0:
        return x * x / 2
    # log((p + x)/p) as a difference of logs: x/p overflows for a subnormal p
    return ((p + x) ** 2 - p * p) / 2 - p * p * (math.log(p + x) - math.log(p))
