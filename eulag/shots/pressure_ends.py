"""The free ends under a pressure other than the hydrostatic one (Janssen's, or a pressure of the
user's own): power series at the surface and at the apex.

The hydrostatic free ends are dilations of one scale-free series each
(:mod:`eulag.shots.free_ends`); a Janssen length (or any other length in the pressure) breaks the
dilation, so each end's series is computed here for its cell, by the recursions that regularity
fixes (the ends are regular
singular points, :func:`eulag.equations.pressure.surface_indicial_polynomial` and
:func:`~eulag.equations.pressure.apex_indicial_polynomial`):

- the surface (P(0) = 0): the band as a graph r(w), ``w r_ww = (1 + q**2)(2 w/r - q G)`` with
  ``G = w P'/P = 1 + O(w)`` and ``q = r_w``.  The regular solution has ``r_w(0) = 0`` and its
  ``w**(n+1)`` coefficient is (the rest of order n)/``(n + 1)**2``;
- the apex (r = 0, head u_0): the cupola as a graph u(rho), ``rho u'' + 2 u' (1 + u'**2) =
  rho (1 + u'**2) g(u)``, whose ``rho**k`` coefficient of u' is (the rest of order k)/(k + 2).

The family's Jacobi field (d/dR_c at fixed w, d/dh_top at fixed rho) is the complex-step
derivative of the same recursion (exact to rounding); the dissipation along the series piece is
its Gauss-Legendre quadrature.  The series hands over where its last term is below 1e-17 of the
leading one (the handover is halved until it is).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from eulag.model import heads
from eulag.shots import compiled

#: Terms of the series (Janssen's; a pressure of the user's own composes numerically, with fewer).
TERMS, USER_TERMS = 28, heads.USER_TERMS
#: The largest handover, in units of the end's own scale (R_c, or the apex's P/P').
HANDOVER = {"open": 0.3, "closed": 0.5}
#: How small the last term must be against the first.
LAST_TERM = 1e-17
_STEP = 1e-30                    # the complex step
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(30)


_POWERS = np.arange(TERMS)


def _powers(x, n):
    """x**k for k < n (x a number, or an array: a row for each of its values)."""
    return np.asarray(x, dtype=float)[..., None] ** _POWERS[:n]


def _poly(a, x):
    """sum a_k x**k (x a number or an array)."""
    return _powers(x, a.size) @ a


def _dpoly(a, x):
    return _dpoly_on(_powers(x, a.size - 1), a)


def _dpoly_on(powers, a):
    """:func:`_dpoly` from the powers of x up to a.size - 2 (contiguous: the same product, the same bits)."""
    return powers @ (_POWERS[1:a.size] * a[1:])


# The recursions below run coefficient by coefficient (real, or complex for the complex step),
# every series known through order n before order n + 1 is needed; plain loops on arrays, which
# numba compiles where it runs (:func:`_bind`).

def surface_G(p):
    """G = w P'/P as a series from P's Taylor coefficients p at the surface (p[0] = 0, p[1] != 0)."""
    n = p.size - 1
    num = np.array([(j + 1) * p[j + 1] for j in range(n)])      # P'
    den = p[1:]                                                   # P/w
    G = np.zeros(n)
    for i in range(n):
        G[i] = (num[i] - np.dot(den[1:i + 1], G[i - 1::-1][:i])) / den[0]
    return G


def janssen_surface_taylor(kappa, n):
    """P's Taylor coefficients at a free surface under Janssen's head: (1 - e^(-kappa z))/kappa."""
    return np.array([0.0] + [-(-kappa) ** j / kappa / math.factorial(j) if kappa else float(j == 1)
                             for j in range(1, n + 1)])


def _open_coefficients(R_c, G, n):
    zero = 0.0 * R_c
    a, q, inv = np.zeros(n) + zero, np.zeros(n) + zero, np.zeros(n) + zero   # r, r_w, 1/r
    qq, inner = np.zeros(n) + zero, np.zeros(n) + zero                       # q**2, 2 w/r - q G
    a[0] = R_c
    inv[0] = 1.0 / R_c
    for m in range(1, n - 1):
        if m > 1:
            acc = zero
            for k in range(1, m):
                acc += a[k] * inv[m - 1 - k]
            inv[m - 1] = -acc / R_c
        acc = zero
        for k in range(1, m):
            acc += q[k] * q[m - k]
        qq[m] = acc
        # order m of (1 + q**2)(2 w/r - q G) without a_(m+1)'s term -q_m G_0, which joins the left
        partial = 2.0 * inv[m - 1]
        for k in range(1, m):
            partial -= q[k] * G[m - k]
        rest = partial
        for k in range(1, m + 1):
            rest += qq[k] * inner[m - k]
        a[m + 1] = rest / (m + 1) ** 2
        q[m] = (m + 1) * a[m + 1]
        inner[m] = partial - q[m] * G[0]
    return a


def _apex_coefficients(u0, kappa, h0, n):
    zero = 0.0 * u0
    c, delta = np.zeros(n) + zero, np.zeros(n) + zero      # u' and u - u0 (delta_k = c_(k-1)/k)
    E, Pd, g, vv = np.zeros(n) + zero, np.zeros(n) + zero, np.zeros(n) + zero, np.zeros(n) + zero
    slope = 1.0 - kappa * h0
    u_re = u0.real
    E[0] = np.exp(-kappa * (u0 - h0))                      # e^(-kappa (u - h0))
    if kappa == 0.0:
        Pd[0] = u0
    else:
        # P(u0) = h0 E + (1 - E)/kappa with expm1's digits, and the complex step's first order
        P_re = h0 * math.exp(-kappa * (u_re - h0)) - math.expm1(-kappa * (u_re - h0)) / kappa
        Pd[0] = P_re + (u0 - u_re) * slope * math.exp(-kappa * (u_re - h0))
    for m in range(1, n):
        i = m - 1                        # order m - 1 of g is needed now; delta is known through m - 1
        if kappa == 0.0:
            if i:
                Pd[i] = delta[i]
            top = 1.0 if i == 0 else 0.0
        else:
            if i:
                acc = zero
                for k in range(1, i + 1):
                    acc += k * delta[k] * E[i - k]
                E[i] = -kappa * acc / i
                Pd[i] = (h0 - 1.0 / kappa) * E[i]
            top = slope * E[i]
        acc = top + zero
        for k in range(1, i + 1):
            acc -= Pd[k] * g[i - k]
        g[i] = acc / Pd[0]
        # rho (1 + v**2) g at order m is (1 + v**2) g at order m - 1; minus 2 v**3 at order m
        rest = g[i]
        for k in range(1, i + 1):
            rest += vv[k] * g[i - k]
        for k in range(1, m):
            rest -= 2.0 * vv[k] * c[m - k]
        c[m] = rest / (m + 2)
        if m + 1 < n:
            delta[m + 1] = c[m] / (m + 1)
        acc = zero
        for k in range(1, m):
            acc += c[k] * c[m - k]
        vv[m] = acc
    return c, delta


# A scan's many free ends at once (Janssen's head): each end as PressureEnd sets it (its
# coefficients, the complex step, the handover and the quadrature), in one loop over the ends, so
# that a scan pays no Python per end.  The sums run term by term (PressureEnd's are BLAS dot
# products of its powers: the same to rounding, not to the bit).

def _sums(a, b, x):
    """(sum a_k x**k, sum b_k x**k), term by term (a and b of one size)."""
    sa = sb = 0.0
    xk = 1.0
    for k in range(a.size):
        sa += xk * a[k]
        sb += xk * b[k]
        xk *= x
    return sa, sb


def _quadrature(first, second, x, nodes, weights, kappa, h0, u0, surface):
    """D / mu from the free end to the series variable x: Gauss-Legendre on the series, whose
    sums at s are (first, second) = (r, r_w) at the ``surface``, (u - u0, u') at an apex."""
    total = 0.0
    for i in range(nodes.size):
        s = 0.5 * x * (nodes[i] + 1.0)
        p, q = _sums(first, second, s)
        if surface:                                    # Janssen's P at w = s, no load at the surface
            total += weights[i] * (p * p * (-math.expm1(-kappa * s) / kappa) * math.sqrt(1.0 + q * q))
        else:                                          # Janssen's P at the head u = u0 + p
            z = u0 + p - h0
            head = h0 * math.exp(-kappa * z) - math.expm1(-kappa * z) / kappa
            total += weights[i] * (s * s * head * math.sqrt(1.0 + q * q))
    return 0.5 * x * total


def _store(states, ok, j, row, good):
    for i in range(7):
        states[j, i] = row[i]
        good = good and math.isfinite(row[i])
    ok[j] = good


def _open_states(R, G, n, kappa, limit_w, nodes, weights, states, ok):
    """Each open end's handover state (PressureEnd(cell, 'open', R[j]).state) into ``states[j]``."""
    k = np.arange(1, n)
    for j in range(R.size):
        R_c = R[j]
        a = _open_coefficients(R_c, G, n)
        da = _open_coefficients(complex(R_c, _STEP), G, n).imag / _STEP
        x = HANDOVER_OPEN * R_c
        while abs(a[n - 1]) * x ** float(n - 1) > LAST_TERM * R_c or x >= limit_w:
            x *= 0.5
        # r_w's coefficients (k + 1) a_(k+1), a last one zero to keep one size
        q_a, q_da = np.zeros(n), np.zeros(n)
        q_a[:n - 1], q_da[:n - 1] = k * a[1:], k * da[1:]
        r, q = _sums(a, q_a, x)
        dr, dq = _sums(da, q_da, x)
        D = _quadrature(a, q_a, x, nodes, weights, kappa, 0.0, 0.0, True)
        _store(states, ok, j, (r, x, math.atan2(-1.0, q), D, dr, 0.0, dq / (1.0 + q * q)), True)


def _apex_states(h_tops, kappa, h0, top, limit_w, n, nodes, weights, states, ok):
    """Each apex's handover state (PressureEnd(cell, 'closed', h_tops[j], limit_w[j]).state) into
    ``states[j]``; ok[j] False where PressureEnd raises (no handover inside the limits)."""
    for j in range(h_tops.size):
        u0 = top - h_tops[j]
        c, delta = _apex_coefficients(u0, kappa, h0, n)
        cc, dd = _apex_coefficients(complex(u0, _STEP), kappa, h0, n)
        dc, ddelta = cc.imag / _STEP, dd.imag / _STEP
        z = u0 - h0
        decay = math.exp(-kappa * z)
        g0 = abs((1.0 - kappa * h0) * decay / (h0 * decay - math.expm1(-kappa * z) / kappa))
        scale = 1.0 / g0 if 0.0 < g0 < math.inf and u0 * g0 > 1e-3 else u0
        x = HANDOVER_CLOSED * scale
        good = True
        while True:
            u, v = _sums(delta, c, x)
            if not (abs(c[n - 1]) * x ** float(n - 1) > LAST_TERM * max(abs(c[1]) * x, 1e-300)
                    or u0 + u >= limit_w[j]):
                break
            x *= 0.5
            if x < 1e-12 * scale:
                good = False
                break
        u, v = _sums(delta, c, x)
        du, dv = _sums(ddelta, dc, x)
        D = _quadrature(delta, c, x, nodes, weights, kappa, h0, u0, False)
        _store(states, ok, j, (x, u0 + u, math.atan2(-v, 1.0), D, 0.0, -(1.0 + du), dv / (1.0 + v * v)), good)


HANDOVER_OPEN, HANDOVER_CLOSED = HANDOVER["open"], HANDOVER["closed"]
_bound = None


def _bind():
    """The recursions and the scan's loops, compiled by numba where the compiled path runs (else
    plain Python)."""
    global _bound, _open_coefficients, _apex_coefficients, _sums, _store, _quadrature
    if _bound is None:
        if compiled.enabled():
            import numba
            jit = numba.njit(cache=True)
            # the callees first: numba resolves a loop's globals when it compiles it
            _open_coefficients, _apex_coefficients = jit(_open_coefficients), jit(_apex_coefficients)
            _sums, _store = jit(_sums), jit(_store)
            _quadrature = jit(_quadrature)
            _bound = (_open_coefficients, _apex_coefficients, jit(_open_states), jit(_apex_states))
        else:
            _bound = (_open_coefficients, _apex_coefficients, _open_states, _apex_states)
    return _bound


def open_coefficients(R_c, pressure, n=TERMS):
    """Coefficients of the regular band r(w) = sum a_k w**k at a surface where P vanishes: Janssen's
    (1 - e^(-kappa w))/kappa for ``pressure`` a number kappa, else a law's (its surface_taylor).
    R_c may be complex (the complex step)."""
    if isinstance(pressure, (int, float)):
        G = _janssen_surface_G(float(pressure), n)
    else:                                             # the law's coefficients: USER_TERMS of them
        n = min(n, USER_TERMS)
        G = surface_G(pressure.surface_taylor(n))
    return _bind()[0](R_c, G, n)


@functools.lru_cache(maxsize=64)
def _janssen_surface_G(kappa, n):
    """G of Janssen's head at the surface: the same for every R_c of a cell (and of a scan), so made
    once (shared: its readers do not write it)."""
    return surface_G(janssen_surface_taylor(kappa, n))


def apex_coefficients(u0, kappa, h0, n=TERMS):
    """Coefficients of u'(rho) = sum c_k rho**k of the regular cupola with its apex at head u0, and
    of u(rho) - u0, under Janssen's head; u0 may be complex."""
    return _bind()[1](u0, float(kappa), float(h0), n)


def apex_coefficients_of(u0, p, n=USER_TERMS):
    """The same for any pressure: ``p`` its Taylor coefficients about the apex's head u0 (numbers
    or complex).  Order m - 1 of g(u0 + delta) needs delta only through order m - 1, so each
    order composes P and P' with the delta known so far (Horner on truncated series)."""
    dtype = complex if np.iscomplexobj(p) or isinstance(u0, complex) else float
    c, delta = np.zeros(n, dtype=dtype), np.zeros(n, dtype=dtype)
    dp = np.array([(j + 1) * p[j + 1] for j in range(len(p) - 1)], dtype=dtype)
    for m in range(1, n):
        d = delta[:m]
        P, dP = np.zeros(m, dtype=dtype), np.zeros(m, dtype=dtype)
        for coeff in p[::-1]:                          # Horner: P(u0 + delta) mod rho**m
            P = np.convolve(P, d)[:m]
            P[0] += coeff
        for coeff in dp[::-1]:
            dP = np.convolve(dP, d)[:m]
            dP[0] += coeff
        g = np.zeros(m, dtype=dtype)
        for i in range(m):
            g[i] = (dP[i] - np.dot(P[1:i + 1], g[i - 1::-1][:i])) / P[0]
        v2 = np.convolve(c[:m], c[:m])[:m + 1]
        rest = g[m - 1] + np.dot(v2[1:m], g[m - 2::-1][:m - 1]) if m > 1 else g[0]
        rest -= 2.0 * np.dot(v2[1:m], c[m - 1:0:-1]) if m > 1 else 0.0
        c[m] = rest / (m + 2)
        if m + 1 < n:
            delta[m + 1] = c[m] / (m + 1)
    return c, delta


class PressureEnd:
    """A free end's series for one cell of a non-hydrostatic pressure and one parameter: ``state`` (7,) at the handover (r, w, phi,
    D, dr, dw, dphi) with the family's Jacobi field, ``length`` the piece's rough length and
    ``piece(tau)`` -> (r, h), tau from the handover (0) to the free end (1).  ``kind`` 'open'
    (``param`` = R_c, the surface's P = 0) or 'closed' (``param`` = h_top)."""

    def __init__(self, cell, kind, param, limit_w=math.inf, limit_r=math.inf):
        pressure, h0 = cell.pressure, cell.surcharge
        closed_form = heads.is_closed_form(pressure)
        top = cell.H + h0
        self.kind, self.top = kind, top
        # an open series end has P(0) = 0: h0 = 0 (a load below TINY_LOAD is taken as none)
        self._pk = (pressure[0], 0.0) if closed_form and kind == "open" else pressure
        if kind == "open":
            R_c = float(param)
            law = pressure[0] if closed_form else pressure
            a = open_coefficients(R_c, law)
            da = open_coefficients(complex(R_c, _STEP), law).imag / _STEP
            x = HANDOVER["open"] * R_c
            while abs(a[-1]) * x ** (a.size - 1) > LAST_TERM * R_c or x >= limit_w:
                x *= 0.5
            self.a, self.da, self.x = a, da, x
            X = _powers(x, a.size)                     # shared by the four sums (a and da have one size)
            r, q = X @ a, _dpoly_on(X[:-1], a)
            dr, dq = X @ da, _dpoly_on(X[:-1], da)
            phi = math.atan2(-1.0, q)
            # the tangent (q, 1)/sqrt(1 + q**2) = (cos phi, -sin phi): dphi/dq = 1/(1 + q**2)
            self.state = np.array([r, x, phi, self.dissipation(x), dr, 0.0, dq / (1 + q * q)])
            self.length = x
        else:
            u0 = top - float(param)
            if closed_form:
                c, delta = apex_coefficients(u0, pressure[0], h0)
                dc, ddelta = (v.imag / _STEP for v in apex_coefficients(complex(u0, _STEP), pressure[0], h0))
            else:
                c, delta = apex_coefficients_of(u0, pressure.taylor(u0, USER_TERMS))
                u0c = complex(u0, _STEP)
                dc, ddelta = (v.imag / _STEP for v in apex_coefficients_of(u0c, pressure.taylor(u0c, USER_TERMS)))
            g0 = abs(heads.terms(u0, pressure)[1])
            # the apex's own length, P/P' (u0 where the head does not change: then as a dilation)
            scale = 1.0 / g0 if 0.0 < g0 < math.inf and u0 * g0 > 1e-3 else u0
            x = HANDOVER["closed"] * scale
            while (abs(c[-1]) * x ** (c.size - 1) > LAST_TERM * max(abs(c[1]) * x, 1e-300)
                   or u0 + _poly(delta, x) >= limit_w or x >= limit_r):
                x *= 0.5
                if x < 1e-12 * scale:
                    raise ArithmeticError("the apex series found no handover inside its limits")
            self.c, self.delta, self.x, self.u0 = c, delta, x, u0
            X = _powers(x, c.size)                     # shared by the four sums (one size)
            v, dv = X @ c, X @ dc
            u, du = u0 + X @ delta, 1.0 + X @ ddelta
            phi = math.atan2(-v, 1.0)
            # d/dh_top = -d/du0 at fixed rho: dphi/dv = -1/(1 + v**2)
            self.state = np.array([x, u, phi, self.dissipation(x), 0.0, -du, dv / (1 + v * v)])
            self.length = x
        if not np.all(np.isfinite(self.state)):
            raise ArithmeticError(f"the {kind} series has no finite handover state")

    def point(self, s):
        """(r, w) on the series at its variable s (w for the open end, rho for the apex)."""
        if self.kind == "open":
            return _poly(self.a, s), s
        return s, self.u0 + _poly(self.delta, s)

    def dissipation(self, x):
        """D / mu from the free end to the series variable x: Gauss-Legendre on the series."""
        s = 0.5 * x * (_NODES + 1.0)
        S = _powers(s, self.a.size if self.kind == "open" else self.c.size)
        if self.kind == "open":
            r, q = S @ self.a, _dpoly_on(np.ascontiguousarray(S[:, :-1]), self.a)
            integrand = r * r * heads.head(s, self._pk) * np.sqrt(1 + q * q)
        else:
            u, v = self.u0 + S @ self.delta, S @ self.c
            integrand = s * s * heads.head(u, self._pk) * np.sqrt(1 + v * v)
        return float(0.5 * x * np.dot(_WEIGHTS, integrand))

    def piece(self, tau):
        r, w = self.point(self.x * (1.0 - np.asarray(tau, dtype=float)))
        return r, self.top - w


def janssen_scan_states(cell, kind, params, limit_w):
    """The handover states of a scan's free ends under Janssen's head (``kind`` 'open': R_c, the
    surface unloaded; 'closed': h_top, its apex at or below the load), as PressureEnd sets them (to
    rounding where the compiled loops run, else PressureEnd's own): (states (m, 7), ok (m,): False
    where PressureEnd finds no finite handover).  ``limit_w``: the head the series must end above
    (one for each end; an open end's is the first interface's half, the same for all)."""
    kappa, h0 = cell.pressure
    params = np.ascontiguousarray(params, dtype=float)
    limits = np.ascontiguousarray(limit_w, dtype=float)
    states, ok = np.full((params.size, 7), np.nan), np.zeros(params.size, dtype=np.bool_)
    if not params.size:
        return states, ok
    if not compiled.enabled():                       # the numpy path: PressureEnd itself, end by end
        for j, p in enumerate(params.tolist()):
            try:
                states[j] = PressureEnd(cell, kind, p, limit_w=float(limits[j])).state
                ok[j] = True
            except ArithmeticError:
                pass
        return states, ok
    bound = _bind()
    if kind == "open":
        bound[2](params, _janssen_surface_G(float(kappa), TERMS), TERMS, float(kappa), float(limits[0]),
                 _NODES, _WEIGHTS, states, ok)
    else:
        bound[3](params, float(kappa), float(h0), cell.H + h0, limits, TERMS, _NODES, _WEIGHTS, states, ok)
    return states, ok
