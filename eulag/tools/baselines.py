"""The peers that ``eulag bench`` times eulag against: careful solve_bvp users, one per kind of band.

Each is the strongest version of what a scipy user would write for the band of a known kind:
the band as a graph on one mesh (segments stacked on tau in [0, 1], one per layer, joined by
interior conditions written as boundary conditions), the linear singular term at a regular
singular end given to solve_bvp as its S term, analytic Jacobians of the right-hand side and of
the boundary conditions (SymPy, from the generated graph forms of :mod:`eulag.equations._rhs`, lambdified
once), several initial guesses, and the least D of those that converge kept.  They compute no
stability (a user who knows the kind needs none), and they return (parameter, D) or None.

=====================  =====================================================================
band                   formulation
=====================  =====================================================================
loaded open            log-head xi = ln w, y = (r, v = w dr/dw, D): v_xi = 2(w**2 + v**2)/r - v**3/w**2
loaded or one-layer    the head u(rho) on 0 <= rho <= R_s, singular term -2 q/rho at the apex
cupola
refracted open         r(depth), one segment per layer, Snell's law mu q/sqrt(1 + q**2)
(two layers)           continuous; singular term -q/tau at an unloaded surface
cupola, apex in the    u(rho) in two segments split at the unknown crossing radius rho_k
top layer              (a parameter), Snell's law mu/sqrt(1 + q**2) continuous
lid (deflected)        the piece below the stretch as u(rho) on [r_a, R_s], r_a a parameter,
                       horizontal at r_a; the stretch adds mu_b w_k r_a**3/3
=====================  =====================================================================
"""
from __future__ import annotations

import functools
import math

import numpy as np
import sympy as sp
from scipy.integrate import solve_bvp

from eulag.equations import _rhs
from eulag.shots.refraction import interfaces

TAU = sp.Symbol("tau")
#: The singular factor 1/tau where the term it multiplies vanishes at tau = 0 (q = 0 there).
INV_TAU = 1 / sp.Max(TAU, 1e-300)


class _Formulation:
    """A boundary-value problem and its Jacobians, lambdified once: f(tau, y, p, c), bc(ya, yb, p, c)."""

    def __init__(self, n, n_params, n_consts, make):
        y = sp.symbols(f"y0:{n}")
        ya, yb = sp.symbols(f"ya0:{n}"), sp.symbols(f"yb0:{n}")
        p = sp.symbols(f"p0:{n_params}") if n_params else ()
        c = sp.symbols(f"c0:{n_consts}")
        f, bc = make(y, ya, yb, p, c)
        f, bc = sp.Matrix(f), sp.Matrix(bc)
        args = (TAU, y, p, c)
        self.n, self.k = n, n_params
        self._f = sp.lambdify(args, list(f), "numpy")
        self._fy = sp.lambdify(args, f.jacobian(y).tolist(), "numpy")
        self._fp = sp.lambdify(args, f.jacobian(p).tolist(), "numpy") if n_params else None
        bargs = (ya, yb, p, c)
        self._bc = sp.lambdify(bargs, list(bc), "numpy")
        self._bca = sp.lambdify(bargs, bc.jacobian(ya).tolist(), "numpy")
        self._bcb = sp.lambdify(bargs, bc.jacobian(yb).tolist(), "numpy")
        self._bcp = sp.lambdify(bargs, bc.jacobian(p).tolist(), "numpy") if n_params else None

    def solve(self, tau, y, p, c, tol, S=None, max_nodes=20000):
        """solve_bvp with the analytic Jacobians: the solution, or None where it did not converge."""
        nfev = [0]
        full = lambda rows, shape: np.array([[np.broadcast_to(v, shape) for v in row] for row in rows], dtype=float)

        def fun(x, yy, pp=()):
            nfev[0] += x.size
            return np.array([np.broadcast_to(v, x.shape) for v in self._f(x, yy, pp, c)], dtype=float)

        def fun_jac(x, yy, pp=()):
            dy = full(self._fy(x, yy, pp, c), x.shape)
            return (dy, full(self._fp(x, yy, pp, c), x.shape)) if self.k else dy

        def bc(a, b, pp=()):
            return np.array(self._bc(a, b, pp, c), dtype=float)

        def bc_jac(a, b, pp=()):
            out = [np.array(g(a, b, pp, c), dtype=float).reshape(self.n + self.k, -1)
                   for g in (self._bca, self._bcb) + ((self._bcp,) if self.k else ())]
            return tuple(out)
        with np.errstate(all="ignore"):
            sol = solve_bvp(fun, bc, tau, y, p=np.asarray(p, dtype=float) if self.k else None, S=S,
                            fun_jac=fun_jac, bc_jac=bc_jac, tol=tol, max_nodes=max_nodes)
        if sol.status != 0 or not np.all(np.isfinite(sol.y)):
            return None
        return sol


def _apex_regular(u, q, scale):
    """u_rr + 2 u_r/rho (the generated closed_graph_regular) at rho = scale tau, its 1/rho made
    INV_TAU/scale: the -2 q/rho goes to solve_bvp's S term, and q**3/rho -> 0 at the apex."""
    R = sp.Symbol("R", positive=True)
    return _rhs.closed_graph_regular(R, u, q).xreplace({R**-1: INV_TAU / scale}).subs(R, scale * TAU)


def _open_depth(q, r, w):
    """r_ww from the generated graph form (r_ww + r_w/w is open_graph_regular)."""
    return _rhs.open_graph_regular(w, r, q) - q / w


def _cupola(q, u, rho):
    """u_rhorho from the generated graph form (u_rr + 2 u_r/rho is closed_graph_regular)."""
    return _rhs.closed_graph_regular(rho, u, q) - 2 * q / rho


@functools.lru_cache(maxsize=None)
def _formulation(name):
    if name == "loaded-open":                        # xi from ln h0 to ln(H + h0); c = ()
        def make(y, ya, yb, p, c):
            r, v, D = y
            w = sp.exp(TAU)
            return ([v, 2 * (w**2 + v**2) / r - v**3 / w**2, r**2 * w * sp.sqrt(w**2 + v**2)],
                    [ya[1], ya[2], yb[0] - 1])
        return _Formulation(3, 0, 0, make)
    if name == "cupola":                             # rho in [0, 1]; c = (top,): the head at the floor
        def make(y, ya, yb, p, c):
            u, q, D = y
            # u_rr = -2 q/rho + regular: the -2 q/rho to S; q**3/rho -> 0 at the apex (q = 0 there)
            return [q, _apex_regular(u, q, 1), TAU**2 * u * sp.sqrt(1 + q**2)], [yb[0] - c[0], ya[1], ya[2]]
        return _Formulation(3, 0, 1, make)
    if name in ("open-two", "open-two-singular"):   # depths: c = (d1, d2, h0, mu_top, mu_bottom)
        def make(y, ya, yb, p, c):
            rA, qA, DA, rB, qB, DB = y
            d1, d2, h0, mu_a, mu_b = c
            wA, wB = h0 + d1 * TAU, h0 + d1 + d2 * TAU
            if name == "open-two-singular":          # wA = d1 tau: -qA/tau to S
                topq = d1 * (1 + qA**2) * 2 / rA - qA**3 * INV_TAU
            else:
                topq = d1 * _open_depth(qA, rA, wA)
            f = [d1 * qA, topq, d1 * rA**2 * wA * sp.sqrt(1 + qA**2),
                 d2 * qB, d2 * _open_depth(qB, rB, wB), d2 * rB**2 * wB * sp.sqrt(1 + qB**2)]
            sA, sB = yb[1] / sp.sqrt(1 + yb[1]**2), ya[4] / sp.sqrt(1 + ya[4]**2)
            return f, [ya[1], ya[2], ya[3] - yb[0], mu_a * sA - mu_b * sB, ya[5], yb[3] - 1]
        return _Formulation(6, 0, 5, make)
    if name == "cupola-two":                         # p = (rho_k,); c = (w_k, top, mu_top, mu_bottom)
        def make(y, ya, yb, p, c):
            uA, qA, DA, uB, qB, DB = y
            rho_k, = p
            w_k, top, mu_a, mu_b = c
            L, rhoB = 1 - rho_k, rho_k + (1 - rho_k) * TAU
            f = [rho_k * qA, rho_k * _apex_regular(uA, qA, rho_k), rho_k * (rho_k * TAU)**2 * uA * sp.sqrt(1 + qA**2),
                 L * qB, L * _cupola(qB, uB, rhoB), L * rhoB**2 * uB * sp.sqrt(1 + qB**2)]
            bc = [ya[1], ya[2], yb[0] - w_k, ya[3] - w_k, ya[5], yb[3] - top,
                  mu_a / sp.sqrt(1 + yb[1]**2) - mu_b / sp.sqrt(1 + ya[4]**2)]
            return f, bc
        return _Formulation(6, 1, 4, make)
    if name == "lid":                                # p = (r_a,); c = (w_k, top)
        def make(y, ya, yb, p, c):
            u, q, D = y
            r_a, = p
            w_k, top = c
            L, rho = 1 - r_a, r_a + (1 - r_a) * TAU
            return ([L * q, L * _cupola(q, u, rho), L * rho**2 * u * sp.sqrt(1 + q**2)],
                    [ya[0] - w_k, ya[1], ya[2], yb[0] - top])
        return _Formulation(3, 1, 2, make)
    raise ValueError(f"formulation: no {name!r}")


def _least(found):
    found = [f for f in found if f is not None]
    return min(found, key=lambda t: t[1]) if found else None


def loaded_open(cell, tol=1e-8, nodes=100):
    """The loaded cell's open band in the log-head (h0 > 0): (R_c, D) of the least of three guesses."""
    h0, top = cell.surcharge, cell.H + cell.surcharge
    form = _formulation("loaded-open")
    xi = np.linspace(math.log(h0), math.log(top), nodes)
    w = np.exp(xi)
    found = []
    for R_c in (1.0 - min(0.9, ((top**2 - h0**2) / 2 - h0**2 * math.log(top / h0))), 0.7, 0.9):
        lift = (w**2 - h0**2) / 2 - h0**2 * np.log(w / h0)            # the small-H profile, r'(H) = 0
        r = R_c + lift * (1.0 - R_c) / max(lift[-1], 1e-300)
        v = w * np.gradient(r, w)
        sol = form.solve(xi, np.vstack([r, v, np.zeros_like(xi)]), (), (), tol)
        if sol is not None and np.all(sol.y[0] > 0):
            found.append((float(sol.y[0, 0]), float(sol.y[2, -1])))
    return _least(found)


def _cupola_one(top, u0s, tol, apex_above=0.0, nodes=40):
    """A cupola in one layer: (apex head, D) of the least of the guesses ``u0s`` (apex below ``apex_above``)."""
    form = _formulation("cupola")
    rho = np.linspace(0.0, 1.0, nodes)
    found = []
    for u0 in u0s:
        y = np.vstack([u0 + (top - u0) * rho**2, 2 * (top - u0) * rho, np.zeros_like(rho)])
        sol = form.solve(rho, y, (), (top,), tol, S=np.diag([0.0, -2.0, 0.0]))
        if sol is not None and np.all(sol.y[0] > 0) and sol.y[0, 0] > apex_above:
            found.append((float(sol.y[0, 0]), float(sol.y[2, -1])))
    return _least(found)


def loaded_closed(cell, tol=1e-8):
    """The loaded cell's cupola: (h_top, D) of the least of three guesses."""
    top, h0 = cell.H + cell.surcharge, cell.surcharge
    got = _cupola_one(top, [h0 + f * (top - h0) for f in (0.3, 0.6, 0.9)], tol, apex_above=h0)
    return None if got is None else (top - got[0], got[1])


def _interface(cell):
    corners = interfaces(cell)
    if len(corners) != 1:
        raise ValueError(f"cell: the two-layer baselines need one interface, not {len(corners)}")
    return corners[0]


def layered_open(cell, tol=1e-9, nodes=40):
    """The refracted open band of a two-layer cell: (R_c, D) of the least of three guesses."""
    w_k, h1, mu_b, mu_a = _interface(cell)
    h0, x = cell.surcharge, cell.H
    d1, d2 = x - h1, h1
    form = _formulation("open-two-singular" if h0 == 0 else "open-two")
    tau = np.linspace(0.0, 1.0, nodes)
    wA, wB = h0 + d1 * tau, h0 + d1 + d2 * tau
    found = []
    for R_c in (1 - x * x / 2, 0.6, 0.85):
        y = np.vstack([R_c + (wA**2 - h0**2) / 2, wA, np.zeros_like(tau),
                       R_c + (wB**2 - h0**2) / 2, wB, np.zeros_like(tau)])
        sol = form.solve(tau, y, (), (d1, d2, h0, mu_a, mu_b), tol,
                         S=np.diag([0.0, -1.0, 0, 0, 0, 0]) if h0 == 0 else None)
        if sol is not None and np.all(sol.y[[0, 3]] > 0):
            found.append((float(sol.y[0, 0]), float(mu_a * sol.y[2, -1] + mu_b * sol.y[5, -1])))
    return _least(found)


def layered_closed(cell, tol=1e-9, nodes=40, apex_layer=None):
    """The cupola of a two-layer cell: (h_top, D) of the least of three guesses with the apex in
    ``apex_layer`` ('bottom' or 'top'), or of six (three in each) where it is not given."""
    w_k, h1, mu_b, mu_a = _interface(cell)
    h0, top = cell.surcharge, cell.H + cell.surcharge
    found = []
    if apex_layer != "top":                                # the apex in the bottom layer: one segment
        below = _cupola_one(top, [w_k + f * (top - w_k) for f in (0.2, 0.5, 0.8)], tol, apex_above=w_k)
        if below is not None:
            found.append((top - below[0], mu_b * below[1]))
    if apex_layer == "bottom":
        return _least(found)
    form = _formulation("cupola-two")
    tau = np.linspace(0.0, 1.0, nodes)
    S = np.zeros((6, 6))
    S[1, 1] = -2.0
    for f in (0.2, 0.5, 0.8):                              # the apex in the top layer
        u0 = h0 + f * (w_k - h0)
        rho_k = math.sqrt((w_k - u0) / (top - u0))
        rhoB = rho_k + (1 - rho_k) * tau
        uA, uB = u0 + (top - u0) * (rho_k * tau)**2, u0 + (top - u0) * rhoB**2
        y = np.vstack([uA, 2 * (top - u0) * rho_k * tau, np.zeros_like(tau),
                       uB, 2 * (top - u0) * rhoB, np.zeros_like(tau)])
        sol = form.solve(tau, y, (rho_k,), (w_k, top, mu_a, mu_b), tol, S=S)
        if sol is not None and 0 < sol.p[0] < 1 and h0 < sol.y[0, 0] < w_k:
            found.append((float(top - sol.y[0, 0]), float(mu_a * sol.y[2, -1] + mu_b * sol.y[5, -1])))
    return _least(found)


def deflected_lid(cell, tol=1e-9, nodes=40):
    """The lid of a two-layer cell with the stronger layer on top: (r_a, D) of the least of three guesses."""
    w_k, h1, mu_b, mu_a = _interface(cell)
    if not mu_a > mu_b:
        return None                                       # a weaker top layer holds no stretch
    top = cell.H + cell.surcharge
    form = _formulation("lid")
    tau = np.linspace(0.0, 1.0, nodes)
    found = []
    for r_a in (0.3, 0.5, 0.7):
        y = np.vstack([w_k + (top - w_k) * tau**2, 2 * (top - w_k) * tau / (1 - r_a), np.zeros_like(tau)])
        sol = form.solve(tau, y, (r_a,), (w_k, top), tol)
        if sol is not None and 0 < sol.p[0] < 1:
            r = float(sol.p[0])
            found.append((r, float(mu_b * (sol.y[2, -1] + w_k * r**3 / 3))))
    return _least(found)


#: The baseline of each kind of least band (kind, deflected) in a two-layer cell.
LAYERED = {("open", False): layered_open, ("closed", False): layered_closed, ("closed", True): deflected_lid}
#: ... and in a loaded one-layer cell.
LOADED = {"open": loaded_open, "closed": loaded_closed}
