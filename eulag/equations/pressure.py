"""The derivation for any pressure: the weight mu r**2 P(z) with P a function of the depth z = H - h.

The paper assumes hydrostatic pressure, P = h0 + z (a head: the pressure over rho g), and sets the
Janssen effect aside.  This module derives the band's equations for a general pressure head P(z),
as the hydrostatic ones are derived in :mod:`eulag.equations.derivation`, and shows where they
differ:

- the Euler-Lagrange equation (:func:`euler_lagrange_rhs`) gains P'(z)/P(z) where the hydrostatic
  one has 1/w, and reduces to it for P = h0 + z (:func:`hydrostatic_check`);
- at a free surface where the pressure vanishes, P(0) = 0 with P'(0) != 0, the end is a regular
  singular point whose indicial polynomial is sigma**2, the plain cell's, whatever P is beyond
  its first order (:func:`surface_indicial_polynomial`): regularity is again the end condition;
- under a surface pressure, P(0) > 0, transversality gives r'(H) = 0 (:func:`loaded_end_condition`);
- on the axis the weight vanishes with r whatever P is: the exponents are 0 and -1, and
  regularity gives h'(0) = 0 (:func:`apex_indicial_polynomial`).

Janssen's pressure (:func:`janssen_head`) is P(z) = lambda + (h0 - lambda) exp(-z/lambda) with the
Janssen length lambda = R_w/(2 K mu_wall) of a container of radius R_w (K the ratio of horizontal to
vertical stress); it is h0 + z as lambda -> oo.

(Stage 2, the equations: SymPy only, imported by the notebook and the tests; the numeric path does
not import it.)
"""
from __future__ import annotations

import functools

import sympy as sp
from sympy.calculus.euler import euler_equations

z = sp.Symbol("z", positive=True)            # depth below the surface, H - h
h, H = sp.symbols("h H", positive=True)
mu = sp.Symbol("mu", positive=True)
h0 = sp.Symbol("h0", nonnegative=True)
lam = sp.Symbol("lambda", positive=True)     # the Janssen length
R_c = sp.Symbol("R_c", positive=True)
u_0 = sp.Symbol("u_0", positive=True)
sigma = sp.Symbol("sigma")
r_, p = sp.symbols("r p", real=True)
#: The pressure head, a function of the depth (the pressure over rho g).
P = sp.Function("P")
r = sp.Function("r")


def lagrangian(pressure=None):
    """``mu r**2 sqrt(1 + r'**2) P(H - h)``, the band as a graph r(h); ``pressure``: an expression in
    z to put for P (default the undetermined function P)."""
    head = P(H - h) if pressure is None else pressure.subs(z, H - h)
    return mu * r(h) ** 2 * sp.sqrt(1 + r(h).diff(h) ** 2) * head


@functools.lru_cache(maxsize=None)
def euler_lagrange_rhs():
    """r'' = f(z, r, p, P, P') for the general pressure: SymPy's Euler-Lagrange equation of
    :func:`lagrangian` solved for r'', written with the depth z, p = r', ``P`` = P(z) and
    ``dP`` = P'(z) as plain symbols.  Returns (f, P symbol, dP symbol)."""
    eq = euler_equations(lagrangian(), r(h), h)[0]
    (rpp,) = sp.solve(eq, r(h).diff(h, 2))
    Ps, dPs = sp.symbols("P dP", real=True)
    expr = rpp.subs(r(h).diff(h), p).subs(r(h), r_)
    # d/dh P(H - h) = -P'(H - h): SymPy writes it as Subs(Derivative(P(xi), xi), xi, H - h)
    expr = expr.replace(lambda e: isinstance(e, sp.Subs), lambda e: dPs)
    expr = expr.subs(P(H - h), Ps).subs(H - h, z).subs(h, H - z)
    return sp.factor(sp.simplify(expr)), Ps, dPs


def rhs_for(pressure):
    """r'' = f(z, r, p) for a given pressure head (an expression in z)."""
    f, Ps, dPs = euler_lagrange_rhs()
    return sp.simplify(f.subs({Ps: pressure, dPs: sp.diff(pressure, z)}))


def hydrostatic_check():
    """The general equation with P = h0 + z minus the hydrostatic one of
    :mod:`eulag.equations.derivation` (written there in w = H + h0 - h = h0 + z): zero."""
    from eulag.equations import derivation
    general = rhs_for(h0 + z)
    plain = derivation.euler_lagrange_rhs().subs(derivation.w, h0 + z).subs(
        {derivation.r_: r_, derivation.p: p})
    return sp.simplify(general - plain)


def janssen_head(depth=z, length=lam, load=h0):
    """Janssen's pressure head lambda + (h0 - lambda) exp(-z/lambda) (h0 the surface's head)."""
    return length + (load - length) * sp.exp(-depth / length)


def generic_surface_pressure():
    """a1 z + a2 z**2 + a3 z**3 with symbolic coefficients (a1 != 0): a pressure that vanishes at
    the surface, as any smooth one does to third order."""
    a1, a2, a3 = sp.symbols("a1 a2 a3", positive=True)
    return a1 * z + a2 * z**2 + a3 * z**3


def surface_indicial_polynomial(pressure):
    """The indicial polynomial of the equation linearised about r = R_c at a surface where the
    pressure vanishes (P(0) = 0, P'(0) != 0): in the depth z, about the regular band's r'(H) = 0.
    It is sigma**2 whatever P is beyond its first order (the plain cell's: one regular solution)."""
    if sp.simplify(pressure.subs(z, 0)) != 0:
        raise ValueError("pressure: the surface end is singular only where the pressure vanishes there")
    # the leading behaviour is all the indicial polynomial sees: the pressure's Taylor polynomial
    # through z**3 (an exponential's limit would cost SymPy minutes)
    pressure = sp.series(pressure, z, 0, 4).removeO()
    f = rhs_for(pressure)
    # depth form: r_zz = f with p = -r_z (z = H - h)
    eta = sp.Function("eta")
    eps = sp.Symbol("epsilon")
    y = R_c + eps * eta(z)
    q = sp.diff(y, z)
    residual = sp.diff(y, z, 2) - f.subs({p: -q, r_: y})
    lin = sp.diff(residual, eps).subs(eps, 0).subs(eta(z), z**sigma).doit()
    lead = sp.simplify(lin * z ** (2 - sigma))
    return sp.factor(sp.limit(lead, z, 0))


def momentum(pressure=None):
    """dL/dr' (the transversality expression) with r, p as plain symbols, at depth z."""
    L = lagrangian(pressure)
    mom = sp.diff(L, r(h).diff(h)).subs(r(h).diff(h), p).subs(r(h), r_)
    return sp.simplify(mom.subs(h, H - z))


def loaded_end_condition(pressure):
    """Transversality at the surface (z = 0) under a surface pressure P(0) > 0: dL/dr' = 0 there
    gives r'(H) = 0."""
    head = sp.simplify(pressure.subs(z, 0))
    if head == 0:
        raise ValueError("pressure: with P(0) = 0 the surface end is the regular singular point "
                         "(surface_indicial_polynomial), not a transversality condition")
    mom = momentum(pressure).subs(z, 0)
    (slope,) = sp.solve(sp.Eq(mom, 0), p)
    return sp.Eq(p, slope)


def generic_apex_pressure():
    """b0 + b1 (z - u_0) + b2 (z - u_0)**2 with b0 > 0: any smooth pressure about an apex's depth."""
    b0, b1, b2 = sp.symbols("b0 b1 b2", positive=True)
    return b0 + b1 * (z - u_0) + b2 * (z - u_0) ** 2


def apex_indicial_polynomial(pressure):
    """The indicial polynomial at a cupola's apex on the axis for a pressure head P: the band as a
    graph u(rho) of the depth, linearised about u = u_0 (P(u_0) > 0).  The weight mu rho**2 P(u)
    vanishes with rho whatever P is: the roots are 0 and -1, and regularity gives u'(0) = 0."""
    rho = sp.Symbol("rho", positive=True)
    pressure = sp.series(pressure, z, u_0, 4).removeO()       # about the apex's depth, as above
    u = sp.Function("u")
    L = mu * rho**2 * sp.sqrt(1 + u(rho).diff(rho) ** 2) * pressure.subs(z, u(rho))
    eq = euler_equations(L, u(rho), rho)[0]
    (urr,) = sp.solve(eq, u(rho).diff(rho, 2))
    eta = sp.Function("eta")
    eps = sp.Symbol("epsilon")
    y = u_0 + eps * eta(rho)
    residual = sp.diff(y, rho, 2) - urr.subs(u(rho).diff(rho), sp.diff(y, rho)).subs(u(rho), y)
    lin = sp.diff(residual, eps).subs(eps, 0).subs(eta(rho), rho**sigma).doit()
    lead = sp.simplify(lin * rho ** (2 - sigma))
    return sp.factor(sp.simplify(sp.limit(lead, rho, 0).rewrite(sp.exp)))


# ---------------------------------------------------------------- the arc-length system for any pressure

#: The head terms a shot needs where it stands: the pressure head P, g = P'/P (P' = dP/dz) and
#: dg = dg/dz.  They are the only place the pressure enters the arc-length system below.
P_head, g_head, dg_head = sp.symbols("P_w g dg", real=True)
phi = sp.Symbol("phi", real=True)
w_geo = sp.Symbol("w", positive=True)        # the geometric coordinate h0 + z (the hydrostatic head)


@functools.lru_cache(maxsize=None)
def arc_length_curvature():
    """d(phi)/ds for any pressure, from :func:`euler_lagrange_rhs` with r' = cot(phi),
    ds = dh/sin(phi) and P' = g P: -cos(phi) g - 2 sin(phi)/r (the hydrostatic one has g = 1/w)."""
    f, Ps, dPs = euler_lagrange_rhs()
    f = f.subs(dPs, g_head * Ps).subs(p, sp.cos(phi) / sp.sin(phi))
    return sp.expand(sp.simplify(-sp.sin(phi) ** 3 * f))


def arc_length_system():
    """The first-order system in arc length for the state (r, w, phi, D) with w = h0 + z, the
    geometric depth coordinate of the hydrostatic system (so interfaces, the floor and the
    wall keep their heads): the pressure enters through g = P'/P in the curvature and through P
    in the dissipation r**2 P per unit length."""
    return {"r": sp.cos(phi), "w": -sp.sin(phi), "phi": arc_length_curvature(), "D": r_**2 * P_head}


def arc_variational_system():
    """Variational equations of :func:`arc_length_system`: d/ds of (dr, dw, dphi), g a function of
    w whose derivative is ``dg`` (w - h0 = z)."""
    system = arc_length_system()
    G = sp.Function("G")
    state = [r_, w_geo, phi]
    deltas = sp.symbols("dr dw dphi", real=True)
    rows = []
    for k in ("r", "w", "phi"):
        e = system[k].subs(g_head, G(w_geo))
        row = [sp.diff(e, v) for v in state]
        rows.append([sp.simplify(c.subs(sp.Derivative(G(w_geo), w_geo), dg_head).subs(G(w_geo), g_head))
                     for c in row])
    return deltas, list(sp.Matrix(rows) * sp.Matrix(deltas))


def janssen_terms_check():
    """Janssen's head terms against :func:`janssen_head`: P, g = P'/P and dg = -g (1/lambda + g)
    (the closed form :mod:`eulag.model.heads` evaluates, with P' = (1 - h0/lambda) e^(-z/lambda)):
    each difference simplified, all zero."""
    head = janssen_head()
    g = sp.diff(head, z) / head
    claimed_P = h0 * sp.exp(-z / lam) + lam * (1 - sp.exp(-z / lam))
    claimed_g = (1 - h0 / lam) * sp.exp(-z / lam) / claimed_P
    claimed_dg = -claimed_g * (1 / lam + claimed_g)
    return [sp.simplify(head - claimed_P), sp.simplify(g - claimed_g), sp.simplify(sp.diff(g, z) - claimed_dg)]
