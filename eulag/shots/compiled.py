"""The shots compiled by numba (a runtime dependency; imported only when a kernel is first needed).

:func:`eulag.shots.batch.descend_many` integrates a scan's shots as the columns of
numpy arrays; a step then costs about a hundred small array operations, whatever
the number of shots, and the accurate shots of scipy call back into Python for
every right-hand side: Python overhead dominated a layered solve (the profile in
the README).  This module runs the same algorithms shot by shot in compiled
code, on the generated right-hand sides (:func:`eulag.equations._rhs.arc_rhs_variational_into`
and the graph forms' ``_into``): the scan (the same Dormand-Prince 5(4) tableau
and step control, the same events on the step's cubic Hermite interpolant, the
same refraction with the Jacobi field's saltation: equal to the numpy scan to
rounding), the accurate shots (:func:`shots`: the same, stepping onto each event
instead of interpolating it), and the graph shots of a loaded cell
(:func:`graph_integrate`).  Tested both ways; without numba (or with ``EULAG_COMPILED=0``)
the numpy and scipy paths run.
"""
from __future__ import annotations

import glob
import importlib.util
import math
import os
import sys
import time

import numpy as np

from eulag.equations import _rhs
from eulag.model import heads, profile

#: numba is installed (found without importing it: the import costs about 0.4 s, which a command
#: that needs no kernel, a plain solve among them, should not pay).
AVAILABLE = importlib.util.find_spec("numba") is not None
#: The compiled paths run: numba is installed and ``EULAG_COMPILED=0`` is not set (False: the numpy
#: and scipy paths, the same results to rounding; the tests switch it).
ENABLED = AVAILABLE and os.environ.get("EULAG_COMPILED", "1") != "0"
_told = False


def enabled():
    """Whether a compiled kernel runs (:data:`ENABLED`).  Where numba would run but is not
    installed (a platform without its wheels), the first call says once on stderr that the numpy
    path runs instead: the same bands, slower."""
    global _told
    if not ENABLED and not AVAILABLE and not _told and os.environ.get("EULAG_COMPILED", "1") != "0":
        _told = True
        print("eulag: numba is not installed here, so the numpy path runs (the same bands, slower)",
              file=sys.stderr, flush=True)
    return ENABLED

# the codes of eulag.shots.batch.ENDED (kept equal by a test)
_RUNNING, _FOOT, _AXIS, _SURFACE, _CRITICAL, _LOST, _STOPPED = range(7)

#: Dormand-Prince 5(4) (the tableau of scipy's RK45), shared with eulag.shots.batch: nodes, stages (row j:
#: the weights of stages 0 .. j-1), 5th-order weights, error weights (with the FSAL stage).
DP_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
DP_A = np.array([[0, 0, 0, 0, 0], [1 / 5, 0, 0, 0, 0], [3 / 40, 9 / 40, 0, 0, 0],
                 [44 / 45, -56 / 15, 32 / 9, 0, 0], [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
                 [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
DP_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
DP_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])


def takes(pressure):
    """Whether a compiled kernel runs for a cell of this pressure: numba runs (:func:`enabled`) and the
    pressure is the hydrostatic or Janssen's head, which the kernels carry (a user's law runs the
    numpy path)."""
    return enabled() and heads.is_closed_form(pressure)


def _rhs_into(y, out, pk):
    """The variational arc system at y into ``out`` for the pressure pk = (kappa, h0): the
    hydrostatic one where kappa = 0, else with Janssen's head terms (eulag.model.heads)."""
    if pk[0] == 0.0:
        _hydrostatic_into(y, out)
    else:
        P, g, dg = _janssen_terms(y[1], pk[0], pk[1])
        _heads_into(y, out, P, g, dg)


def _rhs_scaled(y, out, pk):
    """d/dsigma of the state (ds = g dsigma, g = r w / (r + w)), as eulag.shots.batch._rhs_scaled."""
    _rhs_into(y, out, pk)
    g = y[0] * y[1] / (y[0] + y[1])
    for i in range(7):
        out[i] *= g


def _clip01(x):
    """x clipped to [0, 1], NaN kept (as numpy.clip)."""
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


def hermite_crossing(theta, g0, g1, d0, d1, h):
    """(value, d/dtheta) at fraction theta of a step of the cubic Hermite interpolant of a scalar
    (g: its values at both ends, d: its derivatives): plain arithmetic, for arrays (eulag.shots.batch)
    and, compiled, for one shot."""
    t2 = theta * theta
    value = ((2 * t2 * theta - 3 * t2 + 1) * g0 + (t2 * theta - 2 * t2 + theta) * h * d0
             + (-2 * t2 * theta + 3 * t2) * g1 + (t2 * theta - t2) * h * d1)
    slope = ((6 * t2 - 6 * theta) * g0 + (3 * t2 - 4 * theta + 1) * h * d0
             + (-6 * t2 + 6 * theta) * g1 + (3 * t2 - 2 * theta) * h * d1)
    return value, slope


def _event_fraction(g0, g1, d0, d1, h):
    """As eulag.shots.batch._event_fraction, for one shot."""
    theta = _clip01(g0 / (g0 - g1)) if g0 != g1 else math.nan
    for _ in range(6):
        value, slope = _hermite_crossing(theta, g0, g1, d0, d1, h)
        step = value / slope if slope != 0 else 0.0
        theta = _clip01(theta - step)
    return theta if math.isfinite(theta) else 1.0


def _rk_step(y, f, h, K, tmp, y_new, f_new, A, B, pk):
    """One Dormand-Prince 5(4) step of size h from (y, f): y_new, f_new, and the stages in K."""
    for i in range(7):
        K[0, i] = f[i]
    for st in range(1, 6):
        for i in range(7):
            acc = 0.0
            for q in range(st):
                acc += A[st, q] * K[q, i]
            tmp[i] = y[i] + h * acc
        _rhs_scaled(tmp, f_new, pk)
        for i in range(7):
            K[st, i] = f_new[i]
    for i in range(7):
        acc = 0.0
        for q in range(6):
            if B[q] != 0.0:
                acc += B[q] * K[q, i]
        y_new[i] = y[i] + h * acc
    _rhs_scaled(y_new, f_new, pk)
    for i in range(7):
        K[6, i] = f_new[i]


def _normal_sign(y):
    """The sign of the Jacobi field's normal part dr sin(phi) + dw cos(phi) (its zeros: the Morse index)."""
    v = y[4] * math.sin(y[2]) + y[5] * math.cos(y[2])
    return 1 if v > 0 else (-1 if v < 0 else 0)


#: A dense shot's trace row: sigma, r, w at the end of a step, the step's length in sigma (0 where a
#: layer starts), its seven stages' dr/dsigma and dw/dsigma, the layer (:data:`TRACE_WIDTH` columns).
TRACE_WIDTH = 19


def _record(trace, n, s, y, step, K, layer):
    """Row n of a dense shot's trace (see :data:`TRACE_WIDTH`); n + 1 (n where the trace is full)."""
    if n >= trace.shape[0]:
        return n
    trace[n, 0], trace[n, 1], trace[n, 2], trace[n, 3] = s, y[0], y[1], step
    for q in range(7):
        trace[n, 4 + q], trace[n, 11 + q] = K[q, 0], K[q, 1]
    trace[n, 18] = layer
    return n + 1


def _descend(y0, mu_start, rtol, to_radius, start_on, w_iface, mu_b_iface, mu_a_iface, bottom,
             surface_w, inner, max_steps, exact, stop_k, A, B, E, trace, pk):
    """The shots of eulag.shots.batch.descend_many, one after another: (ended, y, dissipation, above,
    critical_at, sign_changes, nfev of each shot, steps, rows of ``trace`` written).  ``exact``: land
    on every event by stepping to it (a step of the integrator, not the interpolant: the accuracy of
    the step); ``stop_k``: the interface where a shot stops (ended STOPPED) before refracting, or -1;
    ``trace`` (rows, :data:`TRACE_WIDTH`): where it has rows, the first shot's every accepted step
    with its stages (a dense shot: the steps' continuous extensions are its profile), a new layer
    after each refraction."""
    n_if = w_iface.size - 1
    m = y0.shape[1]
    y_out = y0.copy()
    ended = np.zeros(m, dtype=np.int64)
    critical_at = -np.ones(m, dtype=np.int64)
    changes = np.zeros(m, dtype=np.int64)
    above = np.full((n_if, 7, m), np.nan)
    dissipation = np.zeros(m)
    atol = rtol * 1e-3
    length = 500.0
    nfev, steps_max = np.ones(m, dtype=np.int64), 0     # each shot's first evaluation
    n_trace, layer, taken = 0, 0, 0.0
    recording = trace.shape[0] > 0
    y, f, ye, fe, tmp = np.empty(7), np.empty(7), np.empty(7), np.empty(7), np.empty(7)
    y_new, f_new, fa, fb = np.empty(7), np.empty(7), np.empty(7), np.empty(7)
    K, K2 = np.empty((7, 7)), np.empty((7, 7))
    targets, comps, dirs = np.empty(4), np.array([1, 0, 1, 1]), np.array([1.0, -1.0, -1.0, 1.0])
    if to_radius:
        comps[0] = 0
    for j in range(m):
        for i in range(7):
            y[i] = y0[i, j]
        nxt = np.searchsorted(w_iface[:-1], y[1] * (1 + 1e-15), side="right")
        mu, corners, code, s = mu_start[j], 0.0, _RUNNING, 0.0
        last_sign, n_changes = _normal_sign(y), 0
        start_cross = False
        if start_on[j]:
            k_on = np.searchsorted(w_iface[:-1], y[1], side="left")
            if k_on < n_if:
                nxt = k_on
                start_cross = True
                for i in range(7):
                    ye[i] = y[i]
        steps = 0
        h = 0.1
        first_pass = True
        while True:
            crossing = start_cross if first_pass else False
            if not first_pass:
                if code != _RUNNING or steps >= max_steps:
                    break
                steps += 1
                _rk_step(y, f, h, K, tmp, y_new, f_new, A, B, pk)
                nfev[j] += 6
                total = 0.0
                for i in range(7):
                    acc = 0.0
                    for q in range(7):
                        if E[q] != 0.0:
                            acc += E[q] * K[q, i]
                    scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
                    total += (h * acc / scale) ** 2
                norm = math.sqrt(total / 7)
                if not math.isfinite(norm):
                    norm = math.inf
                ok = norm <= 1.0
                factor = 5.0 if norm == 0 else min(max(0.9 * norm ** -0.2, 0.2), 5.0)
                h_old = h
                h = h_old * factor if ok else h_old * min(factor, 0.5)
                if not ok:
                    if h_old < 1e-12:
                        code = _LOST
                    continue
                # events: the first one met in the step ends it
                targets[0] = 1.0 if to_radius else bottom
                targets[1], targets[2], targets[3] = inner, surface_w, w_iface[nxt]
                first, best = -1, math.inf
                for e in range(4):
                    c = comps[e]
                    g0, g1 = y[c] - targets[e], y_new[c] - targets[e]
                    if g0 * dirs[e] < 0 and g1 * dirs[e] >= 0:
                        th = _event_fraction(g0, g1, f[c], f_new[c], h_old)
                        if th < best:
                            first, best = e, th
                if first < 0:
                    for i in range(7):
                        y[i], f[i] = y_new[i], f_new[i]
                    s += h_old
                    if recording and j == 0:
                        n_trace = _record(trace, n_trace, s, y, h_old, K, layer)
                    if s > length:
                        code = _LOST
                    sign = _normal_sign(y)
                    if sign != 0:
                        if last_sign != 0 and sign != last_sign:
                            n_changes += 1
                        last_sign = sign
                    continue
                if exact:
                    # step to the event: Newton on the step's length, the event component's rate known
                    c, target = comps[first], targets[first]
                    taken = best * h_old
                    for _ in range(8):
                        taken = best * h_old
                        _rk_step(y, f, taken, K2, tmp, ye, fe, A, B, pk)
                        nfev[j] += 6
                        g = ye[c] - target
                        if fe[c] == 0.0 or abs(g) <= 4e-16 * max(1.0, abs(target)):
                            break
                        best = _clip01(best - g / (h_old * fe[c]))
                else:
                    t2, t3 = best * best, best * best * best
                    for i in range(7):
                        ye[i] = ((2 * t3 - 3 * t2 + 1) * y[i] + (t3 - 2 * t2 + best) * h_old * f[i]
                                 + (-2 * t3 + 3 * t2) * y_new[i] + (t3 - t2) * h_old * f_new[i])
                s += best * h_old
                sign = _normal_sign(ye)
                if sign != 0:
                    if last_sign != 0 and sign != last_sign:
                        n_changes += 1
                    last_sign = sign
                if first < 3:
                    if first == 0:
                        ye[0 if to_radius else 1] = 1.0 if to_radius else bottom
                    for i in range(7):
                        y[i] = ye[i]
                    if recording and j == 0:
                        n_trace = _record(trace, n_trace, s, ye, taken, K2, layer)
                    code = (_FOOT, _AXIS, _SURFACE)[first]
                    continue
                if recording and j == 0:
                    n_trace = _record(trace, n_trace, s, ye, taken, K2, layer)
                crossing = True
            if crossing:
                # on the next interface: record, stop, or refract (Snell's law, the Jacobi field's saltation)
                k = nxt
                ye[1] = w_iface[k]
                for i in range(7):
                    above[k, i, j] = ye[i]
                if k == stop_k:
                    code = _STOPPED
                    for i in range(7):
                        y[i] = ye[i]
                    continue
                mu_b, mu_a = mu_b_iface[k], mu_a_iface[k]
                cos_b = mu_a * math.cos(ye[2]) / mu_b
                critical = abs(cos_b) > 1.0
                phi_b = -math.acos(min(max(cos_b, -1.0), 1.0))
                sp_a, sp_b = math.sin(ye[2]), math.sin(phi_b)
                ds = ye[5] / sp_a
                _rhs_into(ye, fa, pk)
                for i in range(7):
                    tmp[i] = ye[i]
                tmp[2] = phi_b
                _rhs_into(tmp, fb, pk)
                dr_int = ye[4] + fa[0] * ds
                dphi_b = (mu_a * sp_a / (mu_b * sp_b)) * (ye[6] + fa[2] * ds)
                tmp[4] = dr_int - fb[0] * ds
                tmp[5] = -fb[1] * ds
                tmp[6] = dphi_b - fb[2] * ds
                for i in range(7):
                    if not math.isfinite(tmp[i]):
                        critical = True
                if not first_pass:
                    nfev[j] += 3
                if critical:
                    code = _CRITICAL
                    critical_at[j] = k
                    for i in range(7):
                        y[i] = ye[i]
                else:
                    corners += (mu_a - mu_b) * ye[3]
                    for i in range(7):
                        y[i] = tmp[i]
                    mu = mu_b
                    nxt += 1
                    sign = _normal_sign(y)
                    if sign != 0:
                        if last_sign != 0 and sign != last_sign:
                            n_changes += 1
                        last_sign = sign
                    if not first_pass:
                        # the next step starts from the state below the interface: its first stage anew
                        _rhs_scaled(y, f, pk)
                        nfev[j] += 1
                        if recording and j == 0:
                            layer += 1
                            n_trace = _record(trace, n_trace, s, y, 0.0, K, layer)
            if first_pass:
                first_pass = False
                _rhs_scaled(y, f, pk)
                if recording and j == 0:
                    n_trace = _record(trace, n_trace, s, y, 0.0, K, layer)
        if code == _RUNNING:
            code = _LOST
        ended[j] = code
        changes[j] = n_changes
        steps_max = max(steps_max, steps)
        for i in range(7):
            y_out[i, j] = y[i]
        dissipation[j] = mu * y[3] + corners
    return ended, y_out, dissipation, above, critical_at, changes, nfev, steps_max, n_trace


def _graph_rhs(which, x, y, out):
    """The graph forms' right-hand sides: 0 the band r(w), 1 the cupola u(rho)."""
    if which == 0:
        _depth_into(x, y, out)
    else:
        _cupola_into(x, y, out)


#: A dense graph shot's trace row: x, y[0] at the end of a step, the step's length in x (0 in the
#: first row, the start), its seven stages' dy[0]/dx (:data:`GRAPH_TRACE_WIDTH` columns).
GRAPH_TRACE_WIDTH = 10


def _graph_integrate(which, y0, a, b, rtol, max_steps, A, B, E, trace):
    """Dormand-Prince 5(4) from a to b on a graph form (no events): (end state, sign changes of the
    Jacobi field y[3] at the steps, nfev, reached b, rows of ``trace`` written: its accepted steps,
    see :data:`GRAPH_TRACE_WIDTH`, if it has room for them, else none)."""
    n = y0.size
    rows = trace.shape[0]
    n_trace = 0
    if rows > 0:
        trace[0, 0], trace[0, 1], trace[0, 2] = a, y0[0], 0.0
        n_trace = 1
    y, f, tmp, y_new, f_new = y0.copy(), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    K = np.empty((7, n))
    atol = rtol * 1e-3
    x, h = a, 0.01 * (b - a)
    _graph_rhs(which, x, y, f)
    nfev = 1
    last_sign, changes = (1 if y[3] > 0 else (-1 if y[3] < 0 else 0)), 0
    for _ in range(max_steps):
        if (b - x) * (b - a) <= 0:
            return y, changes, nfev, True, n_trace
        if (x + h - b) * (b - a) > 0:
            h = b - x
        for i in range(n):
            K[0, i] = f[i]
        for st in range(1, 6):
            for i in range(n):
                acc = 0.0
                for q in range(st):
                    acc += A[st, q] * K[q, i]
                tmp[i] = y[i] + h * acc
            _graph_rhs(which, x + DP_C[st] * h, tmp, f_new)
            for i in range(n):
                K[st, i] = f_new[i]
        for i in range(n):
            acc = 0.0
            for q in range(6):
                acc += B[q] * K[q, i]
            y_new[i] = y[i] + h * acc
        _graph_rhs(which, x + h, y_new, f_new)
        nfev += 6
        for i in range(n):
            K[6, i] = f_new[i]
        total = 0.0
        for i in range(n):
            acc = 0.0
            for q in range(7):
                acc += E[q] * K[q, i]
            scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
            total += (h * acc / scale) ** 2
        norm = math.sqrt(total / n)
        if not math.isfinite(norm):
            norm = math.inf
        factor = 5.0 if norm == 0 else min(max(0.9 * norm ** -0.2, 0.2), 5.0)
        if norm > 1.0:
            h *= min(factor, 0.5)
            if abs(h) < 1e-14 * max(1.0, abs(x)):
                return y, changes, nfev, False, 0
            continue
        x += h
        for i in range(n):
            y[i], f[i] = y_new[i], f_new[i]
        if n_trace > 0:
            if n_trace < rows:
                trace[n_trace, 0], trace[n_trace, 1], trace[n_trace, 2] = x, y[0], h
                for q in range(7):
                    trace[n_trace, 3 + q] = K[q, 0]
                n_trace += 1
            else:
                n_trace = 0                  # no room for every step: no trace rather than a part of one
        sign = 1 if y[3] > 0 else (-1 if y[3] < 0 else 0)
        if sign != 0:
            if last_sign != 0 and sign != last_sign:
                changes += 1
            last_sign = sign
        h *= factor
    return y, changes, nfev, False, 0


def _family_at_heads(t_old, h, F, y_old, s, w_nodes, target, newton, out):
    """The cached scale-free shot's states where its head w reaches each ``target`` (columns of
    ``out``): on the step the target lies in, Newton on its DOP853 interpolant (w increases along
    the shot), ``newton`` steps from the linear guess, each kept inside the step.  The numpy
    path's operations (:func:`eulag.search.candidates.family_starts`) in the same order: the same
    bits."""
    n_nodes, stages, dims = w_nodes.size, F.shape[1], y_old.shape[1]
    y = np.empty(dims)
    for j in range(target.size):
        i = min(max(np.searchsorted(w_nodes, target[j]), 1), n_nodes - 1)
        a, b, seg = s[i - 1], s[i], i - 1
        t = a + (b - a) * (target[j] - w_nodes[i - 1]) / (w_nodes[i] - w_nodes[i - 1])
        for k in range(newton + 1):
            x = (t - t_old[seg]) / h[seg]
            x_back = 1 - x
            for d in range(dims):
                y[d] = 0.0
            for n in range(stages):                  # as Dop853DenseOutput
                m = x if n % 2 == 0 else x_back
                for d in range(dims):
                    y[d] = (y[d] + F[seg, stages - 1 - n, d]) * m
            for d in range(dims):
                y[d] = y[d] + y_old[seg, d]
            if k < newton:
                t = t - (y[1] - target[j]) / (-np.sin(y[2]))
                t = a if t < a else (b if t > b else t)  # np.clip's (NaN passes)
        for d in range(dims):
            out[d, j] = y[d]


def _shot_arrays(shot):
    """The cached scale-free shot's arrays as the kernels on it take them: its DOP853 interpolants'
    (t_old, h, F, y_old), its nodes' arc lengths s and heads w (loading the kernels first)."""
    load()
    arrays = getattr(shot, "_kernel_arrays", None)
    if arrays is None:                      # made once a shot (a scan round reads them a few times)
        arrays = shot._kernel_arrays = shot.stacked() + (np.ascontiguousarray(shot.s, dtype=float),
                                                         np.ascontiguousarray(shot.y[1], dtype=float))
    return arrays


def family_at_heads(shot, target, newton):
    """:func:`_family_at_heads` of the cached shot ``shot`` (:class:`eulag.shots.scale_free.ScaleFreeShot`)
    at the heads ``target`` (m,), scaled: its states (4, m)."""
    arrays = _shot_arrays(shot)
    target = np.ascontiguousarray(target, dtype=float)
    out = np.empty((arrays[3].shape[1], target.size))
    _family_compiled(*arrays, target, int(newton), out)
    return out


def _horner_column(c, k, v):
    """Column k of coefficient rows c (one power a row, lowest first) at v: Horner's steps in
    eulag.model.profile._horner_rows' order."""
    rows = c.shape[0]
    y = c[rows - 1, k] * v
    y += c[rows - 2, k]
    for p in range(rows - 3, -1, -1):
        y *= v
        y += c[p, k]
    return y


def _profile_radii(ch, slope, cr, i, lo, hi, h, out):
    """:meth:`eulag.model.profile.Profile.radius`' Newton, in its operations and their order (the
    same bits): r at each height h[j] on the interval i[j] of the profile's coefficient rows (ch:
    h's, slope: h's derivative's, cr: r's; one power a row), from the linear guess between that
    interval's heights lo[j], hi[j].  Plain Newton while every iterate of every height stays on its
    interval, then Newton safeguarded by each bracket, as the numpy path switches all at once."""
    n = h.size
    v, g, new = np.empty(n), np.empty(n), np.empty(n)
    a, b, tiny = np.zeros(n), np.ones(n), np.empty(n)
    for j in range(n):
        tiny[j] = 4e-16 * max(1.0, abs(h[j]))
        x = (h[j] - lo[j]) / (hi[j] - lo[j])
        v[j] = min(max(x, 0.0), 1.0)
    bracketed = False
    for _ in range(60):
        all_done = True
        for j in range(n):
            y = _horner_column(ch, i[j], v[j]) - h[j]
            g[j] = y
            if not abs(y) <= tiny[j]:
                all_done = False
        if all_done:
            break
        inside = True
        for j in range(n):
            new[j] = v[j] - g[j] / _horner_column(slope, i[j], v[j])
            if not (new[j] >= 0.0 and new[j] <= 1.0):
                inside = False
        if not bracketed:
            if inside:
                for j in range(n):
                    if not abs(g[j]) <= tiny[j]:
                        v[j] = new[j]
                continue
            bracketed = True
        for j in range(n):
            if g[j] < 0:
                a[j] = v[j]
            else:
                b[j] = v[j]
            step = new[j]
            if not (step >= a[j] and step <= b[j]):
                step = 0.5 * (a[j] + b[j])
            if not abs(g[j]) <= tiny[j]:
                v[j] = step
    for j in range(n):
        out[j] = _horner_column(cr, i[j], v[j])


def profile_radii(ch, slope, cr, i, lo, hi, h):
    """:func:`_profile_radii` of a profile's coefficient rows at the heights h (intervals i, their
    heights lo, hi): the radii, an array of h's size."""
    out = np.empty(h.size)
    _profile_radii_compiled(ch, slope, cr, i, lo, hi, np.ascontiguousarray(h, dtype=float), out)
    return out


def _trace_layers(trace, top, dense, reverse, left, dt, coef, spans):
    """Each layer of a compiled dense shot's trace as polynomials on its steps (what
    :func:`eulag.shots.refraction.trace_pieces` makes a piece of): for each layer, highest
    first, the steps of positive length, bottom first, as ``left`` (tau at each step's start)
    and ``dt`` (its length in tau), tau in [0, 1] the layer's arc length from its bottom, and
    ``coef`` (2, 5, steps): the Dormand-Prince continuous extension (``dense``, scipy's RK45.P)
    of r and of h = top - w in v = 1 - x (``reverse``), read from each step's lower end.  Rows
    of ``spans``: (the layer's first step in the outputs, its steps, its chord length).  Returns
    how many layers were written (one of fewer than two rows is left out)."""
    layers = trace[:, 18]
    values = np.unique(layers)
    written = 0
    at = 0
    c = np.empty(5)
    for q in range(values.size - 1, -1, -1):
        rows = np.nonzero(layers == values[q])[0]
        if rows.size < 2:
            continue
        length = 0.0
        m = 0
        for k in range(1, rows.size):
            length += math.hypot(trace[rows[k], 1] - trace[rows[k - 1], 1], trace[rows[k], 2] - trace[rows[k - 1], 2])
            if trace[rows[k], 3] > 0:
                m += 1
        # the arc length at each kept step's end, from the layer's first row
        sigma = np.empty(m + 1)
        sigma[0] = 0.0
        j = 0
        for k in range(1, rows.size):
            if trace[rows[k], 3] > 0:
                sigma[j + 1] = sigma[j] + trace[rows[k], 3]
                j += 1
        base = trace[rows[0], 0]
        span = (base + sigma[m]) - (base + sigma[0])
        j = 0
        for k in range(1, rows.size):
            step = trace[rows[k], 3]
            if not step > 0:
                continue
            p = at + m - 1 - j                                  # bottom first
            left[p] = ((base + sigma[m]) - (base + sigma[j + 1])) / span
            dt[p] = step / span
            for comp in range(2):                               # r, then w (its stages 11 .. 17)
                first = 4 + 7 * comp
                c[0] = trace[rows[k - 1], 1 + comp]
                for e in range(4):
                    d = 0.0
                    for g in range(7):
                        d += trace[rows[k], first + g] * dense[g, e]
                    c[e + 1] = step * d
                for e in range(5):
                    y = 0.0
                    for g in range(5):
                        y += c[g] * reverse[g, e]
                    coef[comp, e, p] = y if comp == 0 else -y
            coef[1, 0, p] += top
            j += 1
        spans[written, 0], spans[written, 1], spans[written, 2] = at, m, length
        written += 1
        at += m
    return written


def trace_layers(trace, top, dense, reverse):
    """:func:`_trace_layers` of a trace: ([(left, dt, coefficients, chord length)] a layer, highest
    first; views of one table)."""
    n = trace.shape[0]
    left, dt, coef = np.empty(n), np.empty(n), np.empty((2, 5, n))
    spans = np.empty((n, 3))
    count = _trace_layers_compiled(trace, float(top), dense, reverse, left, dt, coef, spans)
    out = []
    for first, m, length in spans[:count].tolist():
        a, b = int(first), int(first) + int(m)
        out.append((left[a:b], dt[a:b], coef[:, :, a:b], length))
    return out


def _profile_points(t_left, dt, rows, t, out):
    """:meth:`eulag.model.profile.Profile.point` in its operations (the same bits): (r, h) into
    out (2, points) at each curve parameter t[j], on the interval of ``t_left`` holding it (its
    length dt), from the coefficient rows (2, degree + 1, intervals) of r and of h."""
    last = t_left.size - 1
    width = rows.shape[1]
    for j in range(t.size):
        k = min(max(np.searchsorted(t_left, t[j], side="right") - 1, 0), last)
        v = t[j] - t_left[k]
        v /= dt[k]
        for a in range(2):
            y = rows[a, width - 1, k] * v
            y += rows[a, width - 2, k]
            for p in range(width - 3, -1, -1):
                y *= v
                y += rows[a, p, k]
            out[a, j] = y


def profile_points(t_left, dt, rows, t):
    """:func:`_profile_points` at the curve parameters t (a flat array): (2, t's size)."""
    out = np.empty((2, t.size))
    _profile_points_compiled(t_left, dt, rows, np.ascontiguousarray(t, dtype=float), out)
    return out


def _family_starts(is_open, params, lam, lam4, w_ifaces, reach, t_old, h, F, y_old, s, w_nodes, newton,
                   out_params, states, rest):
    """eulag.search.candidates.family_starts in its operations (the same bits): the free-end pieces
    of an unloaded layered cell read off the cached scale-free shot to the first interface below
    each free end.  ``lam``: each band's scale (R_c, or the head at a cupola's apex), ``lam4`` its
    fourth power (numpy's).  Rows of ``states`` and ``out_params``: first those read off the shot,
    then (open bands) those that reach their interface on the series, each in the params' order;
    ``rest[j]`` where params[j] is left to integrate.  Returns how many rows were read, how many
    on the series."""
    m, n_if = params.size, w_ifaces.size
    target, w_first = np.empty(m), np.empty(m)
    code = np.zeros(m, dtype=np.int64)                 # 0: rest, 1: read off the shot, 2: on the series
    n_read = n_series = 0
    w_end = w_nodes[w_nodes.size - 1]
    for j in range(m):
        if is_open:
            w_first[j] = w_ifaces[0]
        else:
            k = np.searchsorted(w_ifaces, lam[j] * (1 + 1e-12), side="right")
            w_first[j] = w_ifaces[min(k, n_if - 1)] if k < n_if else np.nan
        target[j] = w_first[j] / lam[j]
        on_series = target[j] <= reach
        use = np.isfinite(target[j]) and lam[j] > 0 and target[j] > 0 and target[j] < w_end
        if not is_open and on_series:
            use = False
        rest[j] = not use
        if use:
            code[j] = 2 if on_series else 1
            if on_series:
                n_series += 1
            else:
                n_read += 1
    t_read = np.empty(n_read)
    i = 0
    for j in range(m):
        if code[j] == 1:
            t_read[i] = target[j]
            i += 1
    yy = np.empty((y_old.shape[1], n_read))
    _family_compiled(t_old, h, F, y_old, s, w_nodes, t_read, newton, yy)
    sign = 1.0 if is_open else -1.0
    i, q = 0, n_read
    for j in range(m):
        if code[j] == 1:
            L = lam[j]
            out_params[i] = params[j]
            states[i, 0], states[i, 1], states[i, 2], states[i, 3] = L * yy[0, i], w_first[j], yy[2, i], lam4[j] * yy[3, i]
            states[i, 4], states[i, 5], states[i, 6] = sign * yy[0, i], sign * t_read[i], 0.0
            i += 1
        elif code[j] == 2:                              # (numpy's x ** 2 on arrays multiplies, as numba does)
            delta, slope, diss = _open_series(target[j])
            out_params[q] = params[j]
            states[q, 0], states[q, 1], states[q, 3] = lam[j] * (1.0 + delta), w_first[j], lam4[j] * diss
            states[q, 2] = math.atan2(-1.0, slope)
            states[q, 4], states[q, 5], states[q, 6] = 1.0 + delta, target[j], 0.0
            q += 1
    return n_read, n_series


def family_starts(shot, is_open, params, lam, w_ifaces, reach, newton):
    """:func:`_family_starts` on the cached shot ``shot``: (params of the rows (k,), their states
    (k, 7), the params left to integrate, as a list)."""
    arrays = _shot_arrays(shot)
    params = np.ascontiguousarray(params, dtype=float)
    lam = np.ascontiguousarray(lam, dtype=float)
    states, out_params, rest = np.empty((params.size, 7)), np.empty(params.size), np.empty(params.size, dtype=np.bool_)
    n_read, n_series = _family_starts_compiled(
        bool(is_open), params, lam, lam**4, np.ascontiguousarray(w_ifaces, dtype=float), float(reach), *arrays,
        int(newton), out_params, states, rest)
    n = n_read + n_series
    return out_params[:n], states[:n], params[rest].tolist()


def _family_floor_ends(params, lam, lam4, H, w_last, reach, t_old, h, F, y_old, s, w_nodes, newton, y, read):
    """eulag.search.candidates.family_floor_ends in its operations (the same bits): the states at the
    floor of the cupolas whose apex (head ``lam`` = H - h_top, ``lam4`` its fourth power, numpy's)
    lies below every interface, read off the cached shot; columns of ``y`` (7, m) in the params'
    order, ``read[j]`` where params[j] is one.  Returns how many."""
    m = params.size
    target = np.empty(m)
    n = 0
    w_end = w_nodes[w_nodes.size - 1]
    for j in range(m):
        target[j] = H / lam[j]
        read[j] = lam[j] > 0 and lam[j] > w_last * (1 + 1e-12) and target[j] > reach and target[j] < w_end
        if read[j]:
            n += 1
    t_floor = np.empty(n)
    i = 0
    for j in range(m):
        if read[j]:
            t_floor[i] = target[j]
            i += 1
    yy = np.empty((y_old.shape[1], n))
    _family_compiled(t_old, h, F, y_old, s, w_nodes, t_floor, newton, yy)
    i = 0
    for j in range(m):
        if read[j]:
            y[0, i], y[1, i], y[2, i], y[3, i] = lam[j] * yy[0, i], H, yy[2, i], lam4[j] * yy[3, i]
            y[4, i], y[5, i], y[6, i] = -yy[0, i], -t_floor[i], 0.0
            i += 1
    return n


def family_floor_ends(shot, params, H, w_last, reach, newton):
    """:func:`_family_floor_ends` on the cached shot ``shot``: (the params read, their states at the
    floor (7, k), the params left, as a list)."""
    arrays = _shot_arrays(shot)
    params = np.ascontiguousarray(params, dtype=float)
    lam = H - params
    y, read = np.empty((7, params.size)), np.empty(params.size, dtype=np.bool_)
    n = _family_floor_compiled(params, lam, lam**4, float(H), float(w_last), float(reach), *arrays, int(newton), y, read)
    return params[read], y[:, :n], params[~read].tolist()


def _open_starts(params, lam4, w_ifaces, reach, t_old, h, F, y_old, s, w_nodes, newton, mu_above,
                 out_params, states, mus, rest):
    """A scan's open bands' start states in one call: :func:`_family_starts` (read off the cached
    shot to the first interface, or on the series to it), with the friction each shot starts in
    (the layer above its interface).  Returns the rows."""
    n_read, n_series = _family_starts_compiled(True, params, params, lam4, w_ifaces, reach, t_old, h, F, y_old, s,
                                               w_nodes, newton, out_params, states, rest)
    n = n_read + n_series
    for i in range(n):
        mus[i] = mu_above[np.searchsorted(w_ifaces, states[i, 1])]
    return n


def open_starts(shot, params, w_ifaces, reach, newton, mu_above):
    """:func:`_open_starts` for the top radii ``params``: (params, states (k, 7), mus of the shots
    to integrate; the params left to Python, as a list)."""
    arrays = _shot_arrays(shot)
    params = np.ascontiguousarray(params, dtype=float)
    m = params.size
    states, out_params, mus, rest = np.empty((m, 7)), np.empty(m), np.empty(m), np.empty(m, dtype=np.bool_)
    n = _open_compiled(params, params**4, np.ascontiguousarray(w_ifaces, dtype=float), float(reach), *arrays,
                       int(newton), mu_above, out_params, states, mus, rest)
    return out_params[:n], states[:n], mus[:n], params[rest].tolist()


def _closed_starts(params, lam, lam4, w_ifaces, reach, t_old, h, F, y_old, s, w_nodes, newton, H, heads, top, h0,
                   x_max, st, handover_head, powers, layer_heights, layer_mus, mu_above,
                   out_params, states, on, mus, floor_params, floor_y, series, left):
    """A scan's cupolas' start states in one call, as eulag.search.candidates._Scan.free_end_starts
    sets them one stage after another, each stage's kernel in its operations (the same bits): the
    apexes above an interface read off the cached shot to it (:func:`_family_starts`), those below
    every interface read off it at the floor (:func:`_family_floor_ends`), those all series to the
    floor (:func:`_cupolas_on_series`), the rest started on the apex series (:func:`_cupola_starts`).
    Rows of ``states``/``out_params``/``on`` (on an interface)/``mus`` (the friction the shot starts
    in): the shots to integrate; columns of ``floor_y`` and ``floor_params``: the floor's states;
    rows of ``series``: (param, residual, slope) of those all series; ``left``: the params left to
    Python with their codes: 1 FreeEndShot's own cases, 2 a start whose series' end needs brentq, 3 a
    cupola all series whose end needs brentq.  Returns (rows, floor columns, series rows, left)."""
    rest = np.empty(params.size, dtype=np.bool_)
    n_read, n_series_open = _family_starts_compiled(False, params, lam, lam4, w_ifaces, reach, t_old, h, F, y_old, s,
                                                    w_nodes, newton, out_params, states, rest)
    n = n_read + n_series_open                          # (its rows first, then the series starts below)
    for i in range(n):
        on[i] = True
        mus[i] = mu_above[np.searchsorted(w_ifaces, states[i, 1])]
    # the apexes below every interface, read at the floor
    r_params, r_lam, r_lam4 = params[rest], lam[rest], lam4[rest]
    n_rest = r_params.size
    read = np.empty(n_rest, dtype=np.bool_)
    yf = np.empty((7, n_rest))
    n_floor = _family_floor_compiled(r_params, r_lam, r_lam4, H, w_ifaces[w_ifaces.size - 1], reach, t_old, h, F,
                                     y_old, s, w_nodes, newton, yf, read)
    floor_params[:n_floor] = r_params[read]
    floor_y[:, :n_floor] = yf[:, :n_floor]
    # the cupolas all series to the floor
    p2 = r_params[~read]
    n2 = p2.size
    rows2 = np.empty((n2, 2))
    decided2 = np.empty(n2, dtype=np.int64)
    _on_series_compiled(p2, heads, top, h0, x_max, handover_head, powers, rows2, decided2)
    n_on, n_left = 0, 0
    for j in range(n2):
        if decided2[j] == 0:
            series[n_on, 0], series[n_on, 1], series[n_on, 2] = p2[j], rows2[j, 0], rows2[j, 1]
            n_on += 1
        elif decided2[j] == 2:
            left[n_left, 0], left[n_left, 1] = p2[j], 3.0
            n_left += 1
    # the rest on the apex series, integrated from its handover
    p3 = p2[decided2 == 1]
    n3 = p3.size
    st3 = np.empty((n3, 7))
    decided3 = np.empty(n3, dtype=np.int64)
    _cupola_compiled(p3, heads, top, h0, x_max, st, powers, st3, decided3)
    for j in range(n3):
        if decided3[j] == 0:
            out_params[n] = p3[j]
            for d in range(7):
                states[n, d] = st3[j, d]
            on[n] = False
            mus[n] = layer_mus[np.searchsorted(layer_heights, top - states[n, 1], side="right")]
            n += 1
        else:
            left[n_left, 0], left[n_left, 1] = p3[j], float(decided3[j])
            n_left += 1
    return n, n_floor, n_on, n_left


def closed_starts(shot, params, H, w_ifaces, reach, newton, heads, top, h0, x_max, st, handover_head,
                  layer_heights, layer_mus, mu_above):
    """:func:`_closed_starts` for the apexes ``params``: (params, states (k, 7), on an interface?,
    mus of the shots to integrate; the floor's params and states (7, f); (params, residuals, slopes)
    of those all series; [(param, code)] left to Python)."""
    arrays = _shot_arrays(shot)
    params = np.ascontiguousarray(params, dtype=float)
    lam = H - params
    m = params.size
    states, out_params, on, mus = np.empty((m, 7)), np.empty(m), np.empty(m, dtype=np.bool_), np.empty(m)
    floor_params, floor_y, series, left = np.empty(m), np.empty((7, m)), np.empty((m, 3)), np.empty((m, 2))
    n, n_floor, n_on, n_left = _closed_compiled(
        params, lam, lam**4, np.ascontiguousarray(w_ifaces, dtype=float), float(reach), *arrays, int(newton), float(H),
        np.ascontiguousarray(heads, dtype=float), float(top), float(h0), float(x_max), np.asarray(st, dtype=float),
        float(handover_head), _POWERS, layer_heights, layer_mus, mu_above,
        out_params, states, on, mus, floor_params, floor_y, series, left)
    return (out_params[:n], states[:n], on[:n], mus[:n], floor_params[:n_floor], floor_y[:, :n_floor],
            series[:n_on].T, [(float(p), int(c)) for p, c in left[:n_left].tolist()])


def _series_reaching_powered(gap, x_max, two, three):
    """eulag.shots.free_ends._series_reaching's Newton, in its operations: x, or NaN where Newton does
    not settle inside the range (brentq decides that one, in Python)."""
    x = min(math.sqrt(6.0 * gap), x_max)
    for _ in range(8):
        delta, slope, _ = _closed_powers(x, two, three)
        new = x - (delta - gap) / slope if slope > 0 else math.nan
        if not 0.0 < new <= x_max:
            return math.nan
        if abs(new - x) <= 4e-16 * new:
            return new
        x = new
    return math.nan


def _cupola_starts(params, heads, top, h0, x_max, st, powers, out, decided):
    """The cupolas' start states of eulag.shots.free_ends.start_states, in its operations (the C
    library's pow through ``powers`` = (2.0, 3.0, 4.0), as Python's ``**``): row j of ``out`` for
    each apex h_top = params[j]; ``decided[j]`` 0 where set, 1 where FreeEndShot must decide (the
    junction, astray, all series), 2 where the series' end needs brentq (left to Python)."""
    two, three, four = powers[0], powers[1], powers[2]
    for j in range(params.size):
        p = params[j]
        u0 = top - p
        below = math.nan
        for w in heads:
            if w > u0:
                below = w
                break
        has_below = not math.isnan(below)
        if not (u0 >= h0 and u0 > 0 and p > 0) or (not has_below and u0 * st[1] >= top):
            decided[j] = 1
            continue
        s0, s1, s2, s3 = st[0], st[1], st[2], st[3]
        if has_below and u0 * st[1] >= below:
            x = _series_reaching_powered(0.5 * (below / u0 - 1.0), x_max, two, three)
            if math.isnan(x):
                decided[j] = 2
                continue
            delta, slope, diss = _closed_powers(x, two, three)
            s0, s1, s2, s3 = x, 1.0 + delta, math.atan2(-slope, 1.0), diss
        out[j, 0], out[j, 1], out[j, 2], out[j, 3] = u0 * s0, u0 * s1, s2, u0 ** four * s3
        out[j, 4], out[j, 5], out[j, 6] = -s0, -s1, 0.0
        decided[j] = 0


def _per_apex(kernel, columns, params, heads, top, h0, x_max, extra):
    """A kernel over apexes (``kernel()`` once loaded: :func:`_cupola_starts`, :func:`_cupolas_on_series`)
    for ``params``: (rows (m, ``columns``), decided (m,))."""
    load()
    params = np.ascontiguousarray(params, dtype=float)
    out = np.empty((params.size, columns))
    decided = np.empty(params.size, dtype=np.int64)
    kernel()(params, np.asarray(heads, dtype=float), float(top), float(h0), float(x_max), extra, _POWERS, out, decided)
    return out, decided


def cupola_starts(params, heads, top, h0, x_max, st):
    """:func:`_cupola_starts` for the apexes ``params``: (states (m, 7), decided (m,))."""
    return _per_apex(lambda: _cupola_compiled, 7, params, heads, top, h0, x_max, np.asarray(st, dtype=float))


def _cupolas_on_series(params, heads, top, h0, x_max, handover_head, powers, out, decided):
    """eulag.shots.free_ends.cupola_on_series for each apex h_top = params[j], in its operations (the
    C library's pow through ``powers``): row j of ``out`` its (residual, slope) and ``decided[j]`` 0
    where the cupola is all series to the floor, 1 where it is not, 2 where the series' end needs
    brentq (left to Python).  ``handover_head``: the apex series' (u - u_0)/u_0 + 1 at its handover."""
    two, three = powers[0], powers[1]
    for j in range(params.size):
        p = params[j]
        u0 = top - p
        decided[j] = 1
        if not (u0 >= h0 and u0 > 0 and p > 0):
            continue
        below = False
        for w in heads:
            if w > u0:
                below = True
        if below or not u0 * handover_head >= top:
            continue
        x = _series_reaching_powered(p / u0, x_max, two, three)
        if math.isnan(x):
            decided[j] = 2
            continue
        delta, slope, _ = _closed_powers(x, two, three)
        out[j, 0] = u0 * x - 1.0
        out[j, 1] = -(x - (1.0 + delta) / slope) if slope != 0.0 else math.nan
        decided[j] = 0


def cupolas_on_series(params, heads, top, h0, x_max, handover_head):
    """:func:`_cupolas_on_series` for the apexes ``params``: (rows (m, 2), decided (m,))."""
    return _per_apex(lambda: _on_series_compiled, 2, params, heads, top, h0, x_max, float(handover_head))


#: The exponents the compiled series take as arguments (so that the C library's pow runs, as for
#: Python's ``x ** 2``; a constant exponent numba would turn into multiplications).
_POWERS = np.array([2.0, 3.0, 4.0])
_closed_powers, _open_series = _rhs.closed_series_powers, _rhs.open_series
_hydrostatic_into, _heads_into = _rhs.arc_rhs_variational_into, _rhs.arc_rhs_heads_variational_into
_janssen_terms = heads.janssen_terms
_hermite_crossing = hermite_crossing
_depth_into, _cupola_into = _rhs.depth_graph_variational_into, _rhs.cupola_graph_variational_into
_descend_compiled = _graph_compiled = _family_compiled = _cupola_compiled = _on_series_compiled = None
_closed_compiled = _readings_compiled = _open_compiled = None
_profile_radii_compiled = _profile_points_compiled = _family_starts_compiled = _family_floor_compiled = None
_trace_layers_compiled = None
_NO_TRACE = np.empty((0, TRACE_WIDTH))

#: Seconds a first compilation of the kernels takes on the project machine (2 cores, x86_64):
#: measured by `eulag warm` with an empty cache in fresh installs (37.1, 46.5 and 56.2 s at stop 46,
#: on a busier machine; stop 45's kernels compiled in 37.4 s and stop 46's in 37.8 s one after the
#: other on it; 36.9, 34.8 and 31.9 s at stop 45, 24.6 and 24.2 s at stop 44); said on stderr
#: before a compilation starts.
COMPILE_SECONDS = 40


def cache_folder():
    """The one folder numba's cache reads and writes for this module: the first of its locators
    that applies (numba.core.caching.CacheImpl takes the first whose folder it can write, and
    looks nowhere else): ``NUMBA_CACHE_DIR`` where it is set, else the package's ``__pycache__``,
    else (site-packages read-only) the user's cache."""
    import tempfile
    folders = _cache_folders()
    if os.environ.get("NUMBA_CACHE_DIR"):
        return folders[0]
    in_tree, user_wide = folders
    try:                                    # numba's _InTreeCacheLocator.ensure_cache_path
        os.makedirs(in_tree, exist_ok=True)
        tempfile.TemporaryFile(dir=in_tree).close()
        return in_tree
    except OSError:
        return user_wide


def _cache_folders():
    """numba's cache locators' folders for this file, in numba's order (numba.core.caching:
    _UserProvidedCacheLocator, _InTreeCacheLocator, _UserWideCacheLocator)."""
    import hashlib
    here = os.path.dirname(os.path.abspath(__file__))
    # numba's get_suitable_cache_subpath: the parent folder's name and a SHA-1 of its path
    subpath = f"{os.path.basename(here)}_{hashlib.sha1(here.encode()).hexdigest()}"
    folders = []
    if os.environ.get("NUMBA_CACHE_DIR"):
        folders.append(os.path.join(os.environ["NUMBA_CACHE_DIR"], subpath))
    folders.append(os.path.join(here, "__pycache__"))
    if sys.platform.startswith("linux") or sys.platform == "darwin":
        base = (os.path.expanduser("~/Library/Caches") if sys.platform == "darwin" else
                os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"))
    else:
        base = os.path.join(os.environ.get("LOCALAPPDATA", os.path.expanduser("~")), "numba", "Cache")
    folders.append(os.path.join(base, "numba", subpath) if not base.endswith("Cache") else os.path.join(base, subpath))
    return folders


def _fresh_index(folder, name):
    """Whether ``folder`` holds numba's index of kernel ``name`` for this source and this numba:
    its version line is the installed numba's and its stamp the SHA-256 of this file's bytes (numba
    0.68 keys the index by the source's content, not its time)."""
    import hashlib
    import pickle
    from importlib import metadata
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}"
    try:
        version = metadata.version("numba")
    except metadata.PackageNotFoundError:
        return False
    with open(os.path.abspath(__file__), "rb") as f:
        stamp = hashlib.sha256(f.read()).digest()
    for index in glob.glob(os.path.join(folder, f"compiled.{name}-*.{tag}.nbi")):
        try:
            with open(index, "rb") as f:
                if pickle.load(f) != version:
                    continue
                saved, overloads = pickle.loads(f.read())
        except Exception:                  # unreadable or foreign: numba would not use it either
            continue
        if saved == stamp and overloads:
            return True
    return False


#: The modules whose functions the kernels compile in besides this one: numba keys its cache by
#: this file alone, so kernels cached before one of them changed would run their old code.
CALLEE_MODULES = (_rhs, heads)


def _callee_stamp():
    import hashlib
    digest = hashlib.sha256()
    for module in CALLEE_MODULES:
        with open(module.__file__, "rb") as f:
            digest.update(f.read())
    return digest.hexdigest()


def _drop_stale_kernels():
    """Delete this module's cached kernels from every cache folder whose stamp of the callee modules
    is not theirs now, and stamp the folders (numba then compiles afresh, once)."""
    stamp = _callee_stamp()
    for folder in _cache_folders():
        marker = os.path.join(folder, "compiled.callees.sha256")
        try:
            with open(marker) as f:
                if f.read().strip() == stamp:
                    continue
        except OSError:
            pass
        try:
            # a folder without the stamp holds kernels of an older eulag (this one stamps a folder
            # before numba writes to it, making it where it is not there yet)
            os.makedirs(folder, exist_ok=True)
            for path in glob.glob(os.path.join(folder, "compiled.*.nb[ic]")):
                os.remove(path)
            with open(marker, "w") as f:
                f.write(stamp + "\n")
        except OSError:                    # a read-only folder holds no kernels numba wrote for us
            pass


def _cached():
    """Whether numba's on-disk cache holds every kernel for this source, this numba and this Python,
    in the folder numba will read (:func:`cache_folder`: kernels in another folder are not loaded,
    so a compilation there is announced)."""
    folder = cache_folder()
    return all(_fresh_index(folder, name) for name in
               ("_descend", "_scan_readings", "_graph_integrate", "_family_at_heads", "_cupola_starts",
                "_cupolas_on_series", "_open_starts", "_closed_starts", "_profile_radii", "_profile_points",
                "_trace_layers", "_family_starts",
                "_family_floor_ends"))


#: No compile notice (the CLI's --quiet).
QUIET = False
#: Where the compile notice goes (the CLI sends it through its progress bar).
say = None


def _notice(text):
    if say is not None:
        say(text)
    else:
        print(text, file=sys.stderr, flush=True)


def load():
    """Import numba and bind the kernels (compiling them where numba's cache has none): done on
    the first call that needs a kernel, never at import.  Returns the seconds it took."""
    global _descend_compiled, _graph_compiled, _family_compiled, _rhs_into, _rhs_scaled, _clip01, _event_fraction
    global _rk_step, _normal_sign, _hermite_crossing, _depth_into, _cupola_into, _graph_rhs, _record
    global _hydrostatic_into, _heads_into, _janssen_terms, _closed_powers, _series_reaching_powered, _cupola_compiled
    global _open_series, _profile_radii_compiled, _profile_points_compiled, _family_starts_compiled
    global _trace_layers_compiled
    global _family_floor_compiled, _horner_column, _on_series_compiled, _closed_compiled, _readings_compiled
    global _open_compiled
    if _descend_compiled is not None:
        return 0.0
    t0 = time.perf_counter()
    _drop_stale_kernels()
    cached = _cached()
    if not cached and not QUIET:
        _notice(f"eulag: compiling the numba kernels once (about {COMPILE_SECONDS} s; cached on disk for later "
                "runs; `eulag warm` does it ahead)")
    import numba
    jit = numba.njit(cache=True, error_model="numpy")   # IEEE division, as numpy
    # the callees first: numba resolves a kernel's globals when it compiles it
    _hydrostatic_into, _heads_into, _janssen_terms = jit(_hydrostatic_into), jit(_heads_into), jit(_janssen_terms)
    _rhs_into, _rhs_scaled, _clip01, _event_fraction = (
        jit(_rhs_into), jit(_rhs_scaled), jit(_clip01), jit(_event_fraction))
    _rk_step, _normal_sign, _hermite_crossing = jit(_rk_step), jit(_normal_sign), jit(hermite_crossing)
    _record = jit(_record)
    _depth_into, _cupola_into, _graph_rhs = jit(_depth_into), jit(_cupola_into), jit(_graph_rhs)
    _descend_compiled, _graph_compiled = jit(_descend), jit(_graph_integrate)
    _readings_compiled = jit(_scan_readings)
    _family_compiled = jit(_family_at_heads)
    _closed_powers = jit(_closed_powers)
    _series_reaching_powered = jit(_series_reaching_powered)
    _cupola_compiled = jit(_cupola_starts)
    _on_series_compiled = jit(_cupolas_on_series)
    _open_series = jit(_open_series)
    _horner_column = jit(_horner_column)
    _profile_radii_compiled = jit(_profile_radii)
    _profile_points_compiled = jit(_profile_points)
    _trace_layers_compiled = jit(_trace_layers)
    _family_starts_compiled = jit(_family_starts)
    _family_floor_compiled = jit(_family_floor_ends)
    _closed_compiled = jit(_closed_starts)
    _open_compiled = jit(_open_starts)
    profile.compiled_radii = profile_radii          # a band's radius() reads with it from now on
    profile.compiled_points = profile_points        # and its samples and point()
    if not cached:
        compile_every_kernel()
    return time.perf_counter() - t0


#: compile_every_kernel has run in this process.
_every_kernel_called = False


def compile_every_kernel():
    """Call every kernel once, on cells that need them all (numba compiles a kernel on its first
    call, or reads it from its cache): what ``eulag warm`` runs, and what :func:`load` runs where the
    cache lacks a kernel.  Else a process that needs only some kernels (a layered cell's) would
    leave the others uncompiled, and every later process would announce a compilation that does
    not happen.  Once a process (``eulag warm`` after a load that ran it finds nothing to do)."""
    global _every_kernel_called
    if _every_kernel_called:
        return
    _every_kernel_called = True
    import eulag
    band = eulag.solve(0.5, layers=((0.25, 2.0),))   # the scan and accurate shots
    band.radius(0.25), band.h                        # a profile's radii and points
    eulag.solve(0.5, surcharge=0.1)                  # the graph shots of a loaded cell
    eulag.solve(1.0, janssen_length=0.5)             # Janssen's head and its free ends' series


#: Rows of a dense graph shot's trace (at its tolerance a band takes a few hundred steps).
GRAPH_TRACE_ROWS = 2048
_NO_GRAPH_TRACE = np.empty((0, GRAPH_TRACE_WIDTH))


def graph_integrate(which, y0, a, b, rtol, dense=False):
    """The compiled graph shot ('depth': the band r(w); 'cupola': u(rho)) from a to b: (end state,
    Jacobi-field sign changes, nfev), or None where it failed (the step shrank to nothing); ``dense``:
    (end state, sign changes, nfev, its steps, rows of :data:`GRAPH_TRACE_WIDTH`, or None where
    they did not fit in :data:`GRAPH_TRACE_ROWS`)."""
    load()
    trace = np.empty((GRAPH_TRACE_ROWS, GRAPH_TRACE_WIDTH)) if dense else _NO_GRAPH_TRACE
    y, changes, nfev, ok, n_trace = _graph_compiled(
        0 if which == "depth" else 1, np.array(y0, dtype=float), float(a), float(b), float(rtol),
        MAX_STEPS_ACCURATE, DP_A, DP_B, DP_E, trace)
    if not ok:
        return None
    if dense:
        return y, int(changes), int(nfev), trace[:n_trace].copy() if n_trace > 1 else None
    return y, int(changes), int(nfev)


def descend(y0, mu_start, rtol, to_radius, start_on, w_iface, mu_b_iface, mu_a_iface, bottom,
            surface_w, inner, max_steps, exact=False, stop_k=-1, trace=None, pk=(0.0, 0.0)):
    """The compiled shots (see :func:`eulag.shots.batch.descend_many` for the arguments, :func:`_descend`
    for ``exact``, ``stop_k`` and ``trace``)."""
    load()
    trace = _NO_TRACE if trace is None else trace
    return _descend_compiled(np.ascontiguousarray(y0, dtype=float), np.ascontiguousarray(mu_start, dtype=float),
                             float(rtol), bool(to_radius), np.ascontiguousarray(start_on, dtype=np.bool_),
                             np.asarray(w_iface, dtype=float), np.asarray(mu_b_iface, dtype=float),
                             np.asarray(mu_a_iface, dtype=float), float(bottom), float(surface_w), float(inner),
                             int(max_steps), bool(exact), int(stop_k), DP_A, DP_B, DP_E, trace,
                             np.array(pk, dtype=float))


def _scan_readings(ended, y, above, crossed, res, slope, cos_above, cos_slope):
    """What the search reads of a hydrostatic scan's shots (:func:`_descend`'s ``ended``, ``y`` and
    ``above``), in numpy's operations on the batch (eulag.shots.batch.Batch: the same bits where
    numpy's sine and cosine are the C library's): ``res`` r - R_s at the floor and ``slope`` its
    derivative along the family (NaN where a shot did not land), and for each interface index in
    ``crossed`` the rows of ``cos_above`` (cos(phi) just above it) and ``cos_slope`` (its
    derivative along the family; NaN where a shot did not reach it).  (A kernel of its own: one
    that called :func:`_descend` would compile it into itself again, some seconds more.)"""
    m = y.shape[1]
    f = np.empty(7)
    yk = np.empty(7)
    for j in range(m):
        if ended[j] == _FOOT:
            sp = math.sin(y[2, j])
            res[j] = y[0, j] - 1.0
            slope[j] = (y[4, j] * sp + y[5, j] * math.cos(y[2, j])) / sp
        else:
            res[j] = math.nan
            slope[j] = math.nan
        for q in range(crossed.size):
            for d in range(7):
                yk[d] = above[crossed[q], d, j]
            sp = math.sin(yk[2])
            ds = yk[5] / sp
            _hydrostatic_into(yk, f)
            cos_above[q, j] = math.cos(yk[2])
            cos_slope[q, j] = -sp * (yk[6] + f[2] * ds)


def scan_landings(y0, mu_start, rtol, start_on, w_iface, mu_b_iface, mu_a_iface, bottom, surface_w, inner, max_steps,
                  crossed):
    """A hydrostatic scan's shots from the columns of ``y0`` (7, m) (:func:`_descend`) and what the
    search reads of them (:func:`_scan_readings`): (res, slope, cos_above (k, m), cos_slope (k, m),
    nfev) for the interfaces ``crossed`` (k,)."""
    load()
    m = y0.shape[1]
    crossed = np.asarray(crossed, dtype=np.int64)
    ended, y, _, above, _, _, nfev, _, _ = _descend_compiled(
        np.ascontiguousarray(y0, dtype=float), np.ascontiguousarray(mu_start, dtype=float), float(rtol), False,
        np.ascontiguousarray(start_on, dtype=np.bool_), w_iface, mu_b_iface, mu_a_iface, float(bottom),
        float(surface_w), float(inner), int(max_steps), False, -1, DP_A, DP_B, DP_E, _NO_TRACE, _HYDROSTATIC_PK)
    res, slope = np.empty(m), np.empty(m)
    cos_above, cos_slope = np.empty((crossed.size, m)), np.empty((crossed.size, m))
    _readings_compiled(ended, y, above, crossed, res, slope, cos_above, cos_slope)
    return res, slope, cos_above, cos_slope, int(nfev.sum())


_HYDROSTATIC_PK = np.zeros(2)


#: How a shot ended, by code (the codes of eulag.shots.batch.ENDED, and 'stopped').
ENDED = {_FOOT: "foot", _AXIS: "axis", _SURFACE: "surface", _CRITICAL: "critical", _LOST: "lost", _STOPPED: "stopped"}


class Shot:
    """One accurate compiled shot: ``ended`` (see :data:`ENDED`), the end state ``y`` (7,),
    ``dissipation`` (mu-weighted, from the start), ``above`` (n_interfaces, 7): the state just above
    each interface met (NaN elsewhere), ``critical_at`` (interface index or -1), ``sign_changes`` of
    the Jacobi field's normal part along the shot, ``nfev``."""

    def __init__(self, ended, y, dissipation, above, critical_at, sign_changes, nfev, trace=None):
        self.ended, self.y, self.dissipation, self.above = ended, y, dissipation, above
        self.critical_at, self.sign_changes, self.nfev = critical_at, sign_changes, nfev
        #: a dense shot's accepted steps, rows of :data:`TRACE_WIDTH` columns, else None
        self.trace = trace


def shots(corners, bottom, surface_w, inner, y0s, mu_starts, rtol, to_radius=False, stop_at=None, dense=False,
          pk=(0.0, 0.0)):
    """Accurate compiled shots from the columns of ``y0s`` (7, m) (or one state), in one call: a
    list of :class:`Shot`, each what it would be alone (the shots do not interact); ``dense``: one
    shot that keeps its steps (``Shot.trace``)."""
    w_iface = np.array([c[0] for c in corners] + [np.inf])
    stop_k = -1
    if stop_at is not None:
        hits = [k for k, c in enumerate(corners) if abs(c[0] - stop_at) <= 1e-14 * max(1.0, c[0])]
        stop_k = hits[0] if hits else -1
    y0s = np.asarray(y0s, dtype=float).reshape(7, -1)
    m = y0s.shape[1]
    trace = np.empty((MAX_STEPS_ACCURATE + 4 * len(corners) + 4, TRACE_WIDTH)) if dense else None
    ended, y, diss, above, critical_at, changes, nfev, _, n_trace = descend(
        y0s, np.asarray(mu_starts, dtype=float) * np.ones(m), rtol, to_radius, np.zeros(m, dtype=bool),
        w_iface, np.array([c[2] for c in corners] + [1.0]), np.array([c[3] for c in corners] + [1.0]),
        bottom, surface_w, inner, MAX_STEPS_ACCURATE, exact=True, stop_k=stop_k, trace=trace, pk=pk)
    return [Shot(ENDED[int(ended[j])], y[:, j], float(diss[j]), above[:, :, j], int(critical_at[j]), int(changes[j]),
                 int(nfev[j]), trace[:n_trace].copy() if dense and j == 0 else None) for j in range(m)]


#: Steps of one accurate shot at most (at rtol 1e-13 a band takes a few hundred).
MAX_STEPS_ACCURATE = 20000
