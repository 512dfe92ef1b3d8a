"""Symbolic derivation: the single source of eulag's equations.

(One module of about 850 lines, on purpose: every equation, condition, series and limit is
derived from the one weight below in one SymPy namespace, so that the notebook, the generator
of ``_rhs.py`` and the tests read the same symbols; split, the derivation would import itself in
pieces.)

Everything numeric in eulag is derived here from one expression, the
weight of the sliding model (friction coefficient times lever arm squared
times pressure),

    n(r, h) = mu * r^2 * (H + h0 - h),        L(h, r, r') = n sqrt(1 + r'^2),

with h0 = P0/(rho g) the surcharge (0 for the plain cell) and mu the friction
coefficient of the layer (1 in the bottom layer, constant inside a layer).

and then written out as plain-``math`` Python by :func:`generate` into
``eulag/_rhs.py``.  The numeric path never imports this module (nor sympy).

Regenerate the right-hand sides with::

    python -m eulag.equations.derivation

Notation: ``w = H + h0 - h`` is the pressure head (the depth below the free
surface for the plain cell, h0 more under a load), ``phi`` the angle of the
band's tangent in the (r, h) half-plane, ``s`` arc length.  Inside a layer mu
is constant and cancels from the Euler-Lagrange equation, which in (r, w) is
the same for every scene: a scene changes only the end and corner conditions.

Examples
--------
>>> from eulag.equations import derivation as d
>>> d.euler_lagrange_rhs()
(p**2 + 1)*(p*r + 2*w)/(r*w)
>>> d.transversality_at_free_end()
h0*mu*p*r**2/sqrt(p**2 + 1)
>>> d.transversality_at_free_end().subs(d.h0, 0)
0
>>> d.free_end_condition()
Eq(p, 0)
>>> d.corner_condition()
Eq(mu_1*p_1/sqrt(p_1**2 + 1), mu_2*p_2/sqrt(p_2**2 + 1))
>>> d.wall_contact_condition()[0]
Eq(1/sqrt(p**2 + 1), mu_w/mu)
>>> d.indicial_polynomial('open'), d.indicial_polynomial('closed')
(sigma**2, sigma*(sigma + 1))
>>> d.open_series(3)[0]
R_c + w**2/(2*R_c) - w**6/(72*R_c**5)
"""
from __future__ import annotations

import dataclasses
import functools
import pathlib
import sys

import sympy as sp
from sympy.calculus.euler import euler_equations
from sympy.printing.pycode import pycode

# Independent variables and parameters.
h, H = sp.symbols("h H", positive=True)
h0 = sp.Symbol("h0", nonnegative=True)     # surcharge head P0/(rho g)
mu = sp.Symbol("mu", positive=True)        # friction coefficient of the layer (bottom layer: 1)
w = sp.Symbol("w", positive=True)          # pressure head H + h0 - h
R_c = sp.Symbol("R_c", positive=True)      # top radius of an open band
u_0 = sp.Symbol("u_0", positive=True)      # pressure head at a closed band's apex, H + h0 - h_top
rho = sp.Symbol("rho", positive=True)      # radius used as the variable of h(rho)
phi = sp.Symbol("phi", real=True)          # tangent angle in the (r, h) plane
sigma = sp.Symbol("sigma")                 # Frobenius exponent
# Dependent variable and its slope as plain symbols.
r_, p = sp.symbols("r p", real=True)
r = sp.Function("r")
h_of_r = sp.Function("h")

#: Default number of non-constant series terms written to ``_rhs.py``.
SERIES_TERMS = 12

GENERATED_PATH = pathlib.Path(__file__).with_name("_rhs.py")
REGENERATE_COMMAND = "python -m eulag.equations.derivation"


def weight(radius, height):
    """The integrand per unit arc length, mu r**2 (H + h0 - h): friction, lever arm, pressure.

    This is the one place where the model is stated; every equation below,
    and everything generated into ``_rhs.py``, follows from it.
    """
    return mu * radius**2 * (H + h0 - height)


def pressure_head(height):
    """H + h0 - h, the variable ``w`` in which the equations are written."""
    return sp.factor(weight(1, height) / mu)


def plain(expr):
    """The plain cell: no surcharge, the bottom layer's friction."""
    return expr.subs({h0: 0, mu: 1})


def lagrangian():
    """``L(h, r, r') = mu r**2 sqrt(1 + r'**2) (H + h0 - h)``, the band as a graph r(h)."""
    return weight(r(h), h) * sp.sqrt(1 + r(h).diff(h) ** 2)


def lagrangian_closed():
    """The same functional with the band written as a graph h(rho) (the cupola)."""
    return weight(rho, h_of_r(rho)) * sp.sqrt(1 + h_of_r(rho).diff(rho) ** 2)


def _to_plain(expr):
    """Replace r(h), r'(h) by plain symbols r, p and H + h0 - h by w."""
    expr = expr.subs(r(h).diff(h), p).subs(r(h), r_)
    (height,) = sp.solve(sp.Eq(pressure_head(h), w), h)
    return sp.simplify(expr.subs(h, height))


@functools.lru_cache(maxsize=None)
def euler_lagrange_equation():
    """The Euler-Lagrange equation of :func:`lagrangian` as SymPy gives it."""
    return euler_equations(lagrangian(), r(h), h)[0]


@functools.lru_cache(maxsize=None)
def euler_lagrange_rhs():
    """r'' = f(w, r, p) from the Euler-Lagrange equation (p = r', w = H - h)."""
    eq = euler_lagrange_equation()
    (rpp,) = sp.solve(eq, r(h).diff(h, 2))
    return sp.factor(_to_plain(rpp))


def momentum():
    """The canonical momentum dL/dr' (the transversality expression)."""
    return _to_plain(sp.diff(lagrangian(), r(h).diff(h)))


def transversality_at_free_end():
    """dL/dr' at the free surface h = H (w = h0).

    For the plain cell (h0 = 0) it is identically zero, whatever r and r'
    are: the weight vanishes there, so the natural boundary condition carries
    no information and the end condition comes from regularity instead (see
    :func:`indicial_polynomial`).  Under a load (h0 > 0) it is a genuine
    condition, :func:`free_end_condition`.
    """
    surface = pressure_head(H)
    return sp.simplify(momentum().subs(w, surface))


def free_end_condition():
    """The end condition at the surface of a loaded cell: dL/dr' = 0 with h0 > 0 gives r'(H) = 0."""
    expr = transversality_at_free_end()
    (slope,) = sp.solve(sp.Eq(expr, 0), p)
    return sp.Eq(p, slope)


def corner_condition():
    """Weierstrass-Erdmann at an interface h = h_i between layers mu_1 (below) and mu_2 (above).

    The corner can move only along the interface (its height is fixed), so
    only dL/dr' is continuous; r and w are continuous and cancel, leaving
    Snell's law mu_1 sin a_1 = mu_2 sin a_2, with sin a = p / sqrt(1 + p**2)
    the sine of the band's angle a from the vertical.
    """
    p1, p2, mu1, mu2 = sp.symbols("p_1 p_2 mu_1 mu_2", real=True)
    mom = momentum()
    left = sp.simplify(mom.subs({p: p1, mu: mu1}) / (r_**2 * w))
    right = sp.simplify(mom.subs({p: p2, mu: mu2}) / (r_**2 * w))
    return sp.Eq(left, right)


def snell_law():
    """The corner condition in the angles from the vertical: mu_1 sin a_1 = mu_2 sin a_2."""
    a1, a2 = sp.symbols("a_1 a_2", real=True)
    cond = corner_condition()
    p1, p2 = sp.symbols("p_1 p_2", real=True)
    # p = r' = tan(a), |a| < pi/2, so sqrt(1 + p**2) = 1/cos(a) with cos(a) > 0.
    to_angle = lambda e, pk, ak: sp.simplify(e.subs(sp.sqrt(pk**2 + 1), 1 / sp.cos(ak)).subs(pk, sp.tan(ak)))
    return sp.Eq(to_angle(cond.lhs, p1, a1), to_angle(cond.rhs, p2, a2))


def critical_angle():
    """sin a_c = mu_2/mu_1: a band leaving layer 1 at a steeper angle than a_c cannot refract into layer 2."""
    a1, a2 = sp.symbols("a_1 a_2", real=True)
    mu1, mu2 = sp.symbols("mu_1 mu_2", positive=True)
    law = snell_law()
    (sin_a2,) = sp.solve(law.subs(sp.sin(a2), sp.Symbol("S")), sp.Symbol("S"))
    # refraction needs |sin a_2| <= 1; at equality a_1 is critical
    (sin_ac,) = sp.solve(sp.Eq(sin_a2.subs(sp.sin(a1), sp.Symbol("S1")), 1), sp.Symbol("S1"))
    return sp.simplify(sin_ac.subs({sp.Symbol("mu_1", real=True): mu1, sp.Symbol("mu_2", real=True): mu2}))


def deflection_conditions():
    """A band that runs along an interface h = h_k (a deflected band), from the weight alone.

    The stretch from r_b inward of r_a lies on the side of friction mu_s and costs
    integral_{r_b}^{r_a} weight dr (it is horizontal).  Moving its ends along the interface, with
    dD_piece/d(end) = -+ dL/dr' of the piece there (the endpoint formula), gives at r_a (the
    band arrives from below, friction mu_1) and at r_b (it leaves upward into mu_2):

        mu_1 sin a_1 + mu_s = 0,    mu_2 sin a_2 + mu_s = 0.

    With mu_s the lower of the two frictions (the band runs on the weak side) the side of the
    stretch arrives or leaves tangentially (sin a = -1) and the other at the critical angle.
    ``lift`` is d(weight)/dh along the stretch: negative, so a stretch rises off the interface
    unless the layer above is the stronger one (a stretch above the interface always rises).
    Returns (sin a_1 from the first condition, sin a_2 from the second, lift).
    """
    a1, a2, r_a, r_b = sp.symbols("a_1 a_2 r_a r_b", real=True)
    mu1, mu2, mus = sp.symbols("mu_1 mu_2 mu_s", positive=True)
    x = sp.Symbol("x", positive=True)
    stretch = sp.integrate(weight(x, H + h0 - w).subs(mu, mus), (x, r_b, r_a))
    # dL/dr' at an end of a piece, with r' = tan a (|a| < pi/2): mu r**2 w sin a
    end_momentum = lambda m, radius, a: (momentum().subs({p: sp.tan(a), mu: m, r_: radius})
                                         .subs(sp.sqrt(sp.tan(a)**2 + 1), 1 / sp.cos(a)))
    arrive = sp.Eq(sp.simplify(end_momentum(mu1, r_a, a1) + sp.diff(stretch, r_a)), 0)
    leave = sp.Eq(sp.simplify(-end_momentum(mu2, r_b, a2) + sp.diff(stretch, r_b)), 0)
    S = sp.Symbol("S")
    (sin_a1,) = sp.solve(arrive.subs(sp.sin(a1), S), S)
    (sin_a2,) = sp.solve(leave.subs(sp.sin(a2), S), S)
    lift = sp.diff(weight(r_, h), h)
    return sin_a1, sin_a2, lift


def wall_contact_condition():
    """Where a band ends on a still inner cylinder r = R_i (a split-bottom Couette cell).

    Above the contact height h_w the grains slip along the cylinder, at the cost
    mu_w R_i**2 integral_{h_w}^{H} (H + h0 - h) dh.  The contact moves along the wall (r stays
    R_i), so the endpoint formula gives dD/dh_w = (L - r' dL/dr') - mu_w R_i**2 (H + h0 - h_w);
    setting it to zero, the weight mu R_i**2 w cancels and leaves

        ``1/sqrt(1 + r'**2) = mu_w/mu``:

    the tangent's vertical component at the contact is mu_w/mu (cos a = mu_w/mu, a the angle
    from the vertical), so a frictionless wall is met horizontally and mu_w = mu tangentially;
    above mu_w > mu the grains shear beside the wall at the layer's mu, which is then the
    wall's.  The head w cancels too, so the condition is the same at every depth; but where
    w -> 0 (the contact rising to an unloaded surface) the curvature at the contact,
    -cos(phi)/w - 2 sin(phi)/r, grows as 1/w: the band turns vertical within a depth of order
    w_w, the open band's regular end.  Returns (the condition, r' at the contact, the
    curvature dphi/ds of the descending band there).
    """
    mu_w = sp.Symbol("mu_w", positive=True)
    R_i, h_w = sp.symbols("R_i h_w", positive=True)
    L = _to_plain(lagrangian())
    energy = sp.simplify(L - p * sp.diff(L, p))            # L - r' dL/dr'
    slip = sp.diff(sp.integrate(mu_w * R_i**2 * pressure_head(h), (h, h_w, H)), h_w)
    first_variation = energy.subs({r_: R_i, w: pressure_head(h_w)}) + slip
    vertical = sp.Symbol("c", positive=True)               # the tangent's vertical component
    cond = sp.solve(sp.Eq(sp.simplify(first_variation.subs(sp.sqrt(p**2 + 1), 1 / vertical)), 0), vertical)
    (c,) = cond
    # the band leans inward at the contact (r decreases upward): the negative root
    slope = -sp.sqrt(sp.simplify(1 / c**2 - 1))
    # the descending tangent angle phi has sin(phi) = -c, cos(phi) = sqrt(1 - c**2)
    curvature = sp.simplify(-sp.sqrt(1 - c**2) / w + 2 * c / R_i)
    return sp.Eq(1 / sp.sqrt(1 + p**2), c), slope, curvature


@functools.lru_cache(maxsize=None)
def jacobi_equation():
    """The accessory (Jacobi) equation of the second variation along an extremal r(h).

    ``delta**2 D = integral (P eta'**2 + Q eta**2) dh`` with P = L_pp and
    Q = L_rr - d/dh L_rp; its Euler-Lagrange equation (P eta')' - Q eta = 0 is
    returned solved for eta'' (r'' eliminated with the Euler-Lagrange
    equation) as a function of (w, r, p, eta, eta_h = eta').  A band's Morse
    index is the number of zeros of the solution that meets the free-end
    condition, counted between the free end and the foot.
    """
    eta = sp.Function("eta")
    e0, e1 = sp.symbols("eta eta_h", real=True)
    L = lagrangian()
    rp = r(h).diff(h)
    P = sp.diff(L, rp, 2)
    Q = sp.diff(L, r(h), 2) - sp.diff(sp.diff(L, r(h), rp), h)
    eq = sp.diff(P * eta(h).diff(h), h) - Q * eta(h)
    (epp,) = sp.solve(eq, eta(h).diff(h, 2))
    epp = epp.subs(r(h).diff(h, 2), euler_lagrange_rhs().subs({p: rp, r_: r(h), w: pressure_head(h)}))
    epp = epp.subs({eta(h).diff(h): e1, eta(h): e0})
    return e0, e1, sp.factor(_to_plain(epp))


def transversality_at_apex():
    """dL/dh' of the closed parametrisation at the axis rho = 0: identically zero."""
    hr = h_of_r(rho).diff(rho)
    mom = sp.diff(lagrangian_closed(), hr)
    return sp.simplify(mom.subs(rho, 0))


@functools.lru_cache(maxsize=None)
def depth_equation():
    """The Euler-Lagrange equation in depth, r_ww = g(w, r, r_w), for r(w) = r(H - w)."""
    q = sp.Symbol("q", real=True)    # r_w = -r'
    return q, sp.factor(euler_lagrange_rhs().subs(p, -q))


@functools.lru_cache(maxsize=None)
def closed_equation():
    """The Euler-Lagrange equation of the cupola as u_rr = g(rho, u, u_r), u = H + h0 - h."""
    eq = euler_equations(lagrangian_closed(), h_of_r(rho), rho)[0]
    (hrr,) = sp.solve(eq, h_of_r(rho).diff(rho, 2))
    u, q = sp.symbols("u q", real=True)
    # h = H + h0 - u: h_r = -u_r, h_rr = -u_rr.
    expr = -hrr.subs(h_of_r(rho).diff(rho), -q).subs(h_of_r(rho), H + h0 - u)
    return u, q, sp.factor(sp.simplify(expr))


def indicial_polynomial(end):
    """Frobenius indicial polynomial of the linearised equation at a free end.

    ``'open'``: at the surface w = 0 about r = R_c, r'(H) = 0.  The roots are
    0, 0: the local solutions are 1 and log(w), so only a one-parameter family
    (the one without log(w), i.e. with r'(H) = 0) is regular.
    ``'closed'``: at the axis rho = 0 about u = u_0.  The roots are 0 and -1;
    regularity excludes 1/rho, leaving h'(0) = 0.
    """
    eta = sp.Function("eta")
    eps = sp.Symbol("epsilon")
    if end == "open":
        q, g = depth_equation()
        x = w
        base, sym = R_c, r_
        residual_of = lambda y: sp.diff(y, x, 2) - g.subs({q: sp.diff(y, x), sym: y})
    elif end == "closed":
        u, q, g = closed_equation()
        x = rho
        base, sym = u_0, u
        residual_of = lambda y: sp.diff(y, x, 2) - g.subs({q: sp.diff(y, x), u: y})
    else:
        raise ValueError(f"end must be 'open' or 'closed', not {end!r}")
    lin = sp.diff(residual_of(base + eps * eta(x)), eps).subs(eps, 0)
    lin = lin.subs(eta(x), x**sigma).doit()
    lead = sp.simplify(lin * x**(2 - sigma))
    return sp.factor(sp.limit(lead, x, 0))


# Power series as lists of rational coefficients, truncated at a given order: the series below
# are solved and integrated this way because a full symbolic expansion of their products costs seconds.

def _times(a, b, n):
    """The product of the coefficient lists a and b through order n."""
    out = [sp.Integer(0)] * (n + 1)
    for i, ai in enumerate(a[:n + 1]):
        if ai:
            for j, bj in enumerate(b[:n + 1 - i]):
                out[i + j] += ai * bj
    return out


def _derivative(a):
    return [m * a[m] for m in range(1, len(a))] or [sp.Integer(0)]


def _sqrt1p(z, n):
    """sqrt(1 + z) through order n, for a coefficient list z = O(var**2)."""
    total, power = [sp.Integer(1)] + [sp.Integer(0)] * n, [sp.Integer(1)]
    for k in range(1, n // 2 + 1):
        power = _times(power, z, n)
        total = [t + sp.binomial(sp.Rational(1, 2), k) * p for t, p in zip(total, power + [0] * (n + 1))]
    return total


def _solve_even_series(g, y_sym, slope_sym, var, terms):
    """The coefficients of y = 1 + sum_k c_k var**(2k) solving y'' = g(var, y, y') order by order.

    With g = num/den, the residual y'' den - num is polynomial in y and its
    derivatives, and c_k enters linearly at the lowest order not yet
    satisfied, var**(2k - 1): its coefficient is A + B c_k, read at c_k = 0 and 1.
    """
    num, den = sp.fraction(sp.together(g))
    num_terms = sp.Poly(num, y_sym, slope_sym, var).terms()
    den_terms = sp.Poly(den, y_sym, slope_sym, var).terms()

    def evaluate(terms, y, y1, n):
        """sum coeff y**a y1**b var**m over the polynomial's terms, through order n."""
        total = [sp.Integer(0)] * (n + 1)
        for (a, b, m), coeff in terms:
            if m <= n:
                term = [sp.Integer(0)] * m + [coeff]
                for _ in range(a):
                    term = _times(term, y, n)
                for _ in range(b):
                    term = _times(term, y1, n)
                total = [t + u for t, u in zip(total, term + [0] * (n + 1))]
        return total

    def lowest(coeffs, n):
        """The coefficient of var**n in the residual of y = sum coeffs[m] var**m."""
        y = (coeffs + [sp.Integer(0)] * (n + 3))[:n + 3]          # y'' at order n needs y at n + 2
        y1 = _derivative(y)
        return _times(_derivative(y1), evaluate(den_terms, y, y1, n), n)[n] - evaluate(num_terms, y, y1, n)[n]

    coeffs = [sp.Integer(1)]
    for k in range(1, terms + 1):
        coeffs += [sp.Integer(0), sp.Integer(0)]
        A = lowest(coeffs, 2 * k - 1)
        coeffs[2 * k] = sp.Integer(1)
        coeffs[2 * k] = -A / (lowest(coeffs, 2 * k - 1) - A)
    return coeffs


def _dissipation(weight, y, n, var):
    """The integral from 0 of weight sqrt(1 + y'**2) d var, through order n + 1 (coefficient lists in)."""
    integrand = _times(weight, _sqrt1p(_times(_derivative(y), _derivative(y), n), n), n)
    return sum(c * var ** (m + 1) / (m + 1) for m, c in enumerate(integrand))


@functools.lru_cache(maxsize=None)
def open_series(terms=SERIES_TERMS):
    """Regular solution at the surface: r(w) = R_c + w**2/(2 R_c) + ..., and D(w).

    Returns ``(r_series, dissipation_series)``; the second is the integral of
    r**2 w sqrt(1 + r_w**2) dw from the surface down to depth w, correct to
    the order w**(2 terms + 2) that the truncated r(w) supports.
    """
    q, g = depth_equation()
    # Solved at R_c = 1, where every coefficient is a rational number, and scaled back:
    # the equation is invariant under (r, w) -> lambda (r, w), and D scales as lambda**4.
    unit = _solve_even_series(g, r_, q, w, terms)
    order = 2 * terms + 1
    unit_d = _dissipation([0] + _times(unit, unit, order - 1), unit, order, w)      # weight r**2 w
    unit = sum(c * w**m for m, c in enumerate(unit))
    scaled = {w: w / R_c}
    return sp.expand(R_c * unit.subs(scaled)), sp.expand(R_c**4 * unit_d.subs(scaled))


@functools.lru_cache(maxsize=None)
def closed_series(terms=SERIES_TERMS):
    """Regular cupola at the axis: u(rho) = u_0 + rho**2/(6 u_0) + ..., and D(rho).

    ``u = H + h0 - h`` is the pressure head; so h = h_top - rho**2/(6 u_0) + ...
    The dissipation series is the integral of rho**2 u sqrt(1 + u_rho**2) from the apex.
    """
    u, q, g = closed_equation()
    # at u_0 = 1 and scaled back, as in open_series
    unit = _solve_even_series(g, u, q, rho, terms)
    order = 2 * terms + 3
    unit_d = _dissipation([0, 0] + unit, unit, order, rho)                          # weight rho**2 u
    unit = sum(c * rho**m for m, c in enumerate(unit))
    scaled = {rho: rho / u_0}
    return sp.expand(u_0 * unit.subs(scaled)), sp.expand(u_0**4 * unit_d.subs(scaled))


@functools.lru_cache(maxsize=None)
def arc_length_curvature():
    """d(phi)/ds for the band as a curve (r(s), h(s)), finite where r(h) turns horizontal.

    Derived from the Euler-Lagrange equation: with r' = cot(phi) and
    ds = dh / sin(phi), d(phi)/ds = -sin(phi)**3 r''.
    """
    f = euler_lagrange_rhs().subs(p, sp.cot(phi))
    return sp.simplify(sp.expand_trig(-sp.sin(phi) ** 3 * f))


def arc_length_system():
    """The first-order system in arc length for the state (r, w, phi, D)."""
    return {
        "r": sp.cos(phi),
        "w": -sp.sin(phi),            # w = H - h, dh/ds = sin(phi)
        "phi": arc_length_curvature(),
        "D": r_**2 * w,               # dissipation per unit arc length
    }


def arc_variational_system():
    """Variational equations of the arc-length system: d/ds of (dr, dw, dphi) = J (dr, dw, dphi).

    Their solution along a shot, started on the derivative of the free-end
    condition with respect to the family's parameter, is a Jacobi field; its
    normal component dr sin(phi) + dw cos(phi) vanishes exactly where
    :func:`jacobi_equation`'s solution does.
    """
    system = arc_length_system()
    state = [r_, w, phi]
    deltas = sp.symbols("dr dw dphi", real=True)
    J = sp.Matrix([[sp.diff(system[k], v) for v in state] for k in ("r", "w", "phi")])
    return deltas, list(J * sp.Matrix(deltas))


def segment_weight():
    """Exact weight of a straight segment for direct minimisation, and its derivatives.

    The segment runs from (r, w) = (a, c) to (a + b, c - dh); returns
    (F, dF/da, dF/db) with F = integral_0^1 n(a + b t, h) / mu dt.
    """
    a, b, c, dh, t = sp.symbols("a b c dh t", real=True)
    height = sp.solve(sp.Eq(pressure_head(h), c - dh * t), h)[0]
    F = sp.factor(sp.integrate(sp.expand(weight(a + b * t, height) / mu), (t, 0, 1)))
    return (a, b, c, dh), (F, sp.diff(F, a), sp.diff(F, b))


def large_load_limit():
    """p = h0/R_s -> infinity: the weight tends to ``h0 mu r**2`` (uniform pressure).

    Returns (limit of weight / h0, the Euler-Lagrange r'' of that weight); the
    surface condition stays r'(H) = 0.  The band then no longer feels gravity:
    it minimises the ``r**2``-weighted length, ``r'' = 2 (1 + r'**2) / r``.
    """
    limit_weight = sp.limit(weight(r_, h) / h0, h0, sp.oo)
    rhs = sp.limit(euler_lagrange_rhs().subs(w, H + h0 - h), h0, sp.oo)
    return limit_weight, sp.factor(rhs)


def small_height_limit():
    """Leading order for H << R_s: r = R_s - (H h - h**2/2)/R_s, so R_c = R_s - H**2/(2 R_s).

    Scale depth as w = eps*omega and the radius as r = R_s + eps**2 y(omega);
    the depth equation at order eps**0 is linear, y'' = 2/R_s - y'/omega.  Its
    general solution is C1 + C2 log(omega) + omega**2/(2 R_s); regularity at
    the surface removes the log and r(h = 0) = R_s fixes the constant.
    Returns ``(profile r(h), R_c, leading-order equation)``.
    """
    Rs, eps, omega = sp.symbols("R_s epsilon omega", positive=True)
    y = sp.Function("y")
    q, g = depth_equation()
    scaled = g.subs({q: eps * y(omega).diff(omega), r_: Rs + eps**2 * y(omega)}).subs(w, eps * omega)
    leading = sp.limit(sp.simplify(scaled), eps, 0)
    ode = sp.Eq(y(omega).diff(omega, 2), leading)
    general = sp.expand(sp.dsolve(ode, y(omega)).rhs)
    constants = sorted(general.free_symbols - {omega, Rs}, key=str)
    log_const = [c for c in constants if general.coeff(sp.log(omega)).has(c)][0]
    (free_const,) = [c for c in constants if c != log_const]
    regular = general.subs(log_const, 0)
    # eps**2 y(omega) with y quadratic in omega is y evaluated at the depth itself.
    radius = Rs + regular.subs(omega, H - h)
    (cval,) = sp.solve(sp.Eq(radius.subs(h, 0), Rs), free_const)
    profile = sp.expand(radius.subs(free_const, cval))
    return profile, sp.expand(profile.subs(h, H)), ode


def large_height_limit():
    """Cupola for H >> h_top: h = h_top - rho**2/(6 H), h_top = R_s**2/(6 H).

    The leading terms of :func:`closed_series` with u_0 = H - h_top ~ H, and
    h(R_s) = 0.
    """
    Rs, htop = sp.symbols("R_s h_top", positive=True)
    series, _ = closed_series(1)
    height = sp.expand(htop - (series - u_0).subs(u_0, H))
    (top,) = sp.solve(sp.Eq(height.subs(rho, Rs), 0), htop)
    return height, top


# ---------------------------------------------------------------- asymptotics

def _truncate_in(expr, var, order):
    """The polynomial expr in var with every power above ``order`` dropped."""
    P = sp.Poly(sp.expand(expr), var)
    return sp.Add(*[c * var**m for (m,), c in P.terms() if m <= order])


@functools.lru_cache(maxsize=None)
def _small_height_terms(order):
    """y_1 ... y_order of r = 1 + sum x**(2n) y_n(omega), omega = depth / H, R_s = 1.

    With w = x omega the depth equation r_ww = (1 + r_w**2)(2/r - r_w/w) reads
        (omega y_n')' / omega = [x**(2n)] (2 x**2/r + 2 r_omega**2/r - r_omega**3/(x**2 omega)),
    whose right side holds only y_1 ... y_(n-1).  Regularity at the surface (no log omega)
    gives y_n' = (1/omega) int_0^omega t S_n(t) dt, and r(h = 0) = R_s gives y_n(1) = 0.
    """
    eps, om, t = sp.symbols("epsilon omega t", positive=True)      # eps = x**2
    ys = []
    for n in range(1, order + 1):
        cut = lambda e: _truncate_in(e, eps, n + 1)                       # keep eps**(n + 1) at most
        delta = sp.expand(sum(eps**m * y for m, y in enumerate(ys, start=1)))
        d_om = sp.diff(delta, om)
        inv_r = sp.Integer(1)
        for _ in range(n):                                                # 1/r = 1 - delta + delta**2 ...
            inv_r = cut(1 - delta * inv_r)
        # eps * omega * (right side) is a polynomial in eps; its eps**(n + 1) coefficient / omega
        d2 = cut(d_om * d_om)
        scaled = cut(2 * eps**2 * om * inv_r + 2 * eps * om * cut(d2 * inv_r) - cut(d2 * d_om))
        S = sp.expand(sp.Poly(scaled, eps).coeff_monomial(eps ** (n + 1)) / om)
        slope = sp.expand(sp.integrate(sp.expand(t * S.subs(om, t)), (t, 0, om)) / om)
        y = sp.expand(sp.integrate(slope, (om, 1, om)))
        ys.append(y)
    return om, tuple(ys)


def small_height_series(order=5):
    """1 - R_c/R_s as an exact polynomial in x = H/R_s through x**(2 order), by regular perturbation.

    >>> small_height_series(2)
    x**4/4 + x**2/2
    """
    x = sp.Symbol("x", positive=True)
    om, ys = _small_height_terms(order)
    return sp.expand(-sum(x ** (2 * n) * y.subs(om, 0) for n, y in enumerate(ys, start=1)))


def small_height_dissipation(order=3):
    """D/R_s**4 of the small-H band as an exact polynomial in x = H/R_s through x**(2 order + 2):
    the functional on the series profile (:func:`small_height_profile`), integrated over the depth.
    The torque is T = 2 pi g rho mu R_s**4 D/R_s**4 = pi g rho mu R_s**2 H**2 (1 - x**2/4 - ...);
    the profile's error O(x**(2 order + 2)) enters D only at second order (D is stationary).

    >>> small_height_dissipation(2)
    -x**6/48 - x**4/8 + x**2/2
    """
    x, u = sp.symbols("x u", positive=True)
    om, ys = _small_height_terms(order)
    # h = x u (units of R_s), the depth fraction omega = 1 - u
    r = 1 + sum(x ** (2 * n) * y.subs(om, 1 - u) for n, y in enumerate(ys, start=1))
    r_h = -sp.diff(r, u) / x
    top = 2 * order + 2
    stretch = sp.series(sp.sqrt(1 + r_h**2), x, 0, top).removeO()
    integrand = _truncate_in(sp.expand(r**2 * stretch * (1 - u)), x, top - 2)
    return _truncate_in(sp.expand(x**2 * sp.integrate(integrand, (u, 0, 1))), x, top)


def small_height_profile(order=5):
    """r(h)/R_s of the band through the same order, with x = H/R_s and h in units of R_s."""
    x, hh = sp.symbols("x h", positive=True)
    om, ys = _small_height_terms(order)
    return sp.expand(1 + sum(x ** (2 * n) * y.subs(om, (x - hh) / x) for n, y in enumerate(ys, start=1)))


def large_height_series(order=3):
    """h_top/R_s as an exact series in 1/x (x = H/R_s) with ``order`` terms, and the cupola h(rho).

    The regular cupola u(rho) = u_0 + rho**2/(6 u_0) - 7 rho**4/(1080 u_0**3) + ... (the
    closed series) reaches the floor, u = H, at rho = R_s = 1; with u_0 = H - h_top this is
    solved for h_top order by order in s = 1/x.  Returns (h_top series, [h(rho) truncated
    after each order]).
    """
    x = sp.Symbol("x", positive=True)
    s = sp.Symbol("s", positive=True)
    terms = order + 1
    u_ser, _ = closed_series(terms)
    coeffs = sp.symbols(f"a1:{2 * order + 1}")
    top = sum(c * s**k for k, c in enumerate(coeffs, start=1))       # h_top = sum a_k s**k
    u0 = 1 / s - top
    # u(1) - H = 0 as a series in s: u_0 + sum_k c_k u_0**(1 - 2k) - 1/s
    expr = u_ser.subs(rho, 1).subs(u_0, u0) - 1 / s
    expansion = sp.series(expr, s, 0, 2 * order + 1).removeO()
    solution = {}
    for k in range(1, 2 * order + 1):
        eq = sp.expand(expansion.subs(solution)).coeff(s, k)
        (value,) = sp.solve(eq, coeffs[k - 1]) if eq.has(coeffs[k - 1]) else (sp.Integer(0),)
        solution[coeffs[k - 1]] = value
    h_top = sp.expand(top.subs(solution).subs(s, 1 / x))
    profiles = []
    top_s = top.subs(solution)
    for n in range(1, order + 1):
        partial = _truncate_in(top_s, s, 2 * n - 1)                       # h_top through s**(2n - 1)
        shape = (u_ser - u_0).subs(u_0, 1 / s - partial)                  # u(rho) - u_0, the cupola's drop
        drop = sp.series(shape, s, 0, 2 * n).removeO()
        profiles.append(sp.expand((partial - drop).subs(s, 1 / x)))
    return h_top, profiles


@dataclasses.dataclass(frozen=True)
class CornerCone:
    """The corner cone r = slope (H - h) and the spiral of extremals into it (exact SymPy values).

    ``exponents`` are the roots sigma of the indicial equation of the equation linearised
    about the cone, in the scale-invariant variable ln w: a deviation decays as
    w**Re(sigma) and turns by Im(sigma) ln w, so along the scale-free family H/R_s - H_c
    oscillates with a factor ``fold_ratio`` (signed) between successive folds, and the
    extremals at H/R_s = H_c have R_c (or apex depth) in the ratio ``radius_ratio``.
    """
    slope: object
    ratio: object              # H_c/R_s = 1/slope
    indicial: object
    exponents: tuple
    fold_ratio: object
    radius_ratio: object


def corner_cone():
    """The cone r = k (H - h) that solves the Euler-Lagrange equation, and its linearisation.

    With r = w f(tau), tau = ln w, the depth equation becomes autonomous,
    f'' + f' = (1 + (f + f')**2)(2/f - f - f'); the cone is f = k; f = k + e**(sigma tau)
    linearises it to an indicial polynomial with complex roots, so both branches spiral in.
    """
    tau = sp.Symbol("tau", real=True)
    k, sg = sp.symbols("k sigma")
    f = sp.Function("f")
    q, g = depth_equation()
    fw = f(tau)
    # r = w f(ln w): r_w = f + f', r_ww = (f' + f'')/w
    r_w = fw + fw.diff(tau)
    r_ww = (fw.diff(tau) + fw.diff(tau, 2)) / w
    ode = sp.simplify((r_ww - g.subs({q: r_w, r_: w * fw})) * w)
    (slope,) = [s for s in sp.solve(ode.subs(fw, k).doit(), k) if s.is_positive]
    eps = sp.Symbol("epsilon")
    lin = sp.diff(ode.subs(fw, slope + eps * sp.exp(sg * tau)).doit(), eps).subs(eps, 0)
    indicial = sp.factor(sp.simplify(lin * sp.exp(-sg * tau)))
    indicial = sp.Poly(sp.numer(sp.together(indicial)), sg).monic().as_expr()
    roots = tuple(sorted(sp.solve(indicial, sg), key=lambda z: sp.im(z)))
    re, im = sp.re(roots[1]), sp.im(roots[1])
    half_turn = sp.pi / im                       # Delta ln w between successive folds (and crossings)
    return CornerCone(slope=slope, ratio=1 / slope, indicial=indicial, exponents=roots,
                      fold_ratio=sp.simplify(-sp.exp(-re * half_turn)),
                      radius_ratio=sp.simplify(sp.exp(half_turn)))


# ---------------------------------------------------------------- code generation

def _horner_coefficients(poly, var):
    """Float coefficients of poly in var**2, lowest power first (poly is even in var)."""
    P = sp.Poly(sp.expand(poly), var)
    deg = P.degree()
    return [float(P.coeff_monomial(var ** k)) for k in range(0, deg + 1, 2)]


def _emit_horner(name, coeffs, xname):
    """Python source for sum_k coeffs[k] * x2**k by Horner's rule."""
    body = repr(coeffs[-1])
    for c in reversed(coeffs[:-1]):
        body = f"({body}) * {xname} + {c!r}"
    return f"{name} = {body}"


def _emit_horner_in_place(name, coeffs, xname):
    """Source lines for the same Horner's rule as :func:`_emit_horner`, each step in place (an array
    is not copied at every step; the same operations in the same order, so the same bits)."""
    lines = [f"{name} = {coeffs[-1]!r} * {xname}"]
    for k, c in enumerate(reversed(coeffs[:-1])):
        lines.append(f"{name} += {c!r}")
        if k < len(coeffs) - 2:
            lines.append(f"{name} *= {xname}")
    return lines


def _emit_system(name, args, state, exprs, doc, numpy_arrays=False, into=False):
    """Source lines of a function returning ``exprs`` (common subexpressions shared): plain math, or
    with ``numpy_arrays`` numpy functions on arrays, returning one stacked array, or with ``into``
    writing them into ``out``."""
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"))
    code = (lambda e: pycode(e).replace("math.", "numpy.")) if numpy_arrays else pycode
    out = ["", "", f"def {name}({args}):", f'    """{doc}"""']
    if into:                                   # no tuple unpacking of an array, no list: compilable
        used = {str(v) for e in exprs for v in e.free_symbols}
        out += [f"    {v} = y[{i}]" for i, v in enumerate(state.split(", ")) if v in used]
    else:
        out += [f"    {state} = y"]
    out += [f"    {sym} = {code(ex)}" for sym, ex in subs]
    if into:
        return out + [f"    out[{i}] = {code(e)}" for i, e in enumerate(reduced)]
    if numpy_arrays:
        return out + ["    return numpy.array([" + ", ".join(code(e) for e in reduced) + "])"]
    return out + ["    return [" + ", ".join(code(e) for e in reduced) + "]"]


def generated_source(terms=SERIES_TERMS):
    """The full text of ``_rhs.py``."""
    system = arc_length_system()
    names = ["r", "w", "phi", "D"]
    exprs = [system[k] for k in names]
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"))

    lines = [
        f"# GENERATED by `{REGENERATE_COMMAND}` from eulag/equations/derivation.py -- do not edit.",
        '"""Right-hand sides and free-end series of the shear-band equations.',
        "",
        f"Generated by eulag.equations.derivation from the weight n = {weight(r_, h)} (w = H + h0 - h);",
        "plain `math` arithmetic so that the numeric path does not import sympy.  mu is",
        "constant inside a layer and cancels from the equations; h0 enters only through w.",
        '"""',
        "import math",
        "",
        "import numpy",
        "",
        f"SERIES_TERMS = {terms}",
        "",
        "",
        "def arc_rhs(s, y):",
        '    """d/ds of (r, w, phi, D): arc-length form, w = H + h0 - h, phi the tangent angle."""',
        "    r, w, phi, D = y",
    ]
    for sym, ex in subs:
        lines.append(f"    {sym} = {pycode(ex)}")
    lines.append("    return [" + ", ".join(pycode(e) for e in reduced) + "]")

    # The same with the variational equations appended (Jacobi fields along a shot).
    deltas, variations = arc_variational_system()
    lines += _emit_system("arc_rhs_variational", "s, y", "r, w, phi, D, dr, dw, dphi", exprs + variations,
                          "d/ds of (r, w, phi, D, dr, dw, dphi): the arc-length form and its variational equations.")
    # The same for many shots at once (rows of a (7, m) array): the batched scan of a cell.
    lines += _emit_system("arc_rhs_variational_many", "y", "r, w, phi, D, dr, dw, dphi", exprs + variations,
                          "The same as arc_rhs_variational for many shots at once: y is a (7, m) array of states.",
                          numpy_arrays=True)

    # The same writing into an array, scalar arithmetic only: what a compiler (numba) can take.
    lines += _emit_system("arc_rhs_variational_into", "y, out", "r, w, phi, D, dr, dw, dphi", exprs + variations,
                          "The same as arc_rhs_variational, written into the array ``out`` (7,) (the compiled scan's).",
                          into=True)

    # The same for any pressure head (eulag.equations.pressure): the head terms P_w, g = P'/P and
    # dg = g' where the shot stands are arguments (eulag.model.heads evaluates them).
    from eulag.equations import pressure
    system = pressure.arc_length_system()
    exprs_p = [system[k] for k in names]
    _, variations_p = pressure.arc_variational_system()
    heads = "P_w, g, dg"
    lines += _emit_system("arc_rhs_heads", f"s, y, {heads}", "r, w, phi, D", exprs_p,
                          "d/ds of (r, w, phi, D) for a pressure head P: P_w = P, g = P'/P, dg = g' at the state.")
    lines += _emit_system("arc_rhs_heads_variational", f"s, y, {heads}", "r, w, phi, D, dr, dw, dphi",
                          exprs_p + variations_p, "The same with the variational equations (dg enters them).")
    lines += _emit_system("arc_rhs_heads_variational_many", f"y, {heads}", "r, w, phi, D, dr, dw, dphi",
                          exprs_p + variations_p, "The same for many shots at once (the head terms arrays too).",
                          numpy_arrays=True)
    lines += _emit_system("arc_rhs_heads_variational_into", f"y, out, {heads}", "r, w, phi, D, dr, dw, dphi",
                          exprs_p + variations_p, "The same written into ``out`` (7,) (compiled).", into=True)

    # The band as a graph r(w) with its Jacobi field: the loaded cell's fast path (regular surface).
    q, g = depth_equation()
    rr, qq, eta, etaq = sp.symbols("r q eta eta_q", real=True)
    g = g.subs({r_: rr, q: qq})
    graph = [qq, g, rr**2 * w * sp.sqrt(1 + qq**2), etaq,
             sp.diff(g, rr) * eta + sp.diff(g, qq) * etaq]
    lines += _emit_system("depth_graph_variational", "w, y", "r, q, D, eta, eta_q", graph,
                          "d/dw of (r, q = dr/dw, D, eta, eta_w): the band as a graph r(w) and its Jacobi field.")
    lines += _emit_system("depth_graph_variational_into", "w, y, out", "r, q, D, eta, eta_q", graph,
                          "The same as depth_graph_variational, written into ``out`` (5,) (compiled).", into=True)

    # The cupola as a graph u(rho) (u the head) with its Jacobi field: the loaded cupola's fast path.
    u, qc, gc = closed_equation()
    uu, qq, eta, etaq = sp.symbols("u q eta eta_q", real=True)
    gc = gc.subs({u: uu, qc: qq})
    cupola = [qq, gc, rho**2 * uu * sp.sqrt(1 + qq**2), etaq,
              sp.diff(gc, uu) * eta + sp.diff(gc, qq) * etaq]
    lines += _emit_system("cupola_graph_variational", "rho, y", "u, q, D, eta, eta_q", cupola,
                          "d/drho of (u, q = du/drho, D, eta, eta_rho): the cupola as a graph u(rho), u the "
                          "head, and its Jacobi field.")
    lines += _emit_system("cupola_graph_variational_into", "rho, y, out", "u, q, D, eta, eta_q", cupola,
                          "The same as cupola_graph_variational, written into ``out`` (5,) (compiled).", into=True)

    # Exact weight of a straight segment (direct minimisation), vectorised.
    args, (F, Fa, Fb) = segment_weight()
    lines += ["", "", f"def segment_weight({', '.join(map(str, args))}):",
              '    """(F, dF/da, dF/db): exact weight / mu of the segment (r, w) = (a, c) -> (a + b, c - dh)."""',
              f"    return ({pycode(sp.expand(F))},", f"            {pycode(sp.expand(Fa))},",
              f"            {pycode(sp.expand(Fb))})"]
    np_print = lambda e: pycode(e).replace("math.", "numpy.")

    # Graph forms for collocation: y'' = -m y'/x + regular(x, y, y'), the linear singular
    # part split off for solve_bvp's S term (m = 1 at the surface, 2 at the apex).
    q, g = depth_equation()
    u, qc, gc = closed_equation()
    parts = (("open_graph_regular", "w, r, q", sp.expand(g + q / w),
              "r_ww + r_w/w as a function of (w, r, q = r_w); the band as r(w)."),
             ("closed_graph_regular", "rho, u, q", sp.expand(gc + 2 * qc / rho),
              "u_rr + 2 u_r/rho as a function of (rho, u, q = u_r); the cupola as u(rho)."))
    for fname, args, expr, doc in parts:
        expr = expr.subs({sp.Symbol("q", real=True): sp.Symbol("q")})
        lines += ["", "", f"def {fname}({args}):", f'    """{doc}"""',
                  f"    return {np_print(sp.simplify(expr))}"]

    # Series, written in the scale-free variable x = w / R_c (open) or rho / u_0 (closed).
    x = sp.Symbol("x", positive=True)
    r_ser, d_ser = open_series(terms)
    delta = sp.expand(((r_ser - R_c) / R_c).subs(w, x * R_c))
    slope = sp.expand(sp.diff(r_ser, w).subs(w, x * R_c))
    diss = sp.expand((d_ser / R_c**4).subs(w, x * R_c))
    u_ser, dc_ser = closed_series(terms)
    u_delta = sp.expand(((u_ser - u_0) / u_0).subs(rho, x * u_0))
    u_slope = sp.expand(sp.diff(u_ser, rho).subs(rho, x * u_0))
    cdiss = sp.expand((dc_ser / u_0**4).subs(rho, x * u_0))

    def emit_series(fname, doc, parts, in_place=False, powers=()):
        out = ["", "", f"def {fname}(x{''.join(', ' + p for p in powers)}):", f'    """{doc}"""', "    x2 = x * x"]
        for var, expr, shift in parts:
            # expr = x**shift * (even polynomial in x)
            even = sp.expand(expr / x**shift)
            coeffs = _horner_coefficients(even, x)
            if in_place:
                out += ["    " + line for line in _emit_horner_in_place(var, coeffs, "x2")]
            else:
                out.append("    " + _emit_horner(var, coeffs, "x2"))
            if shift:
                power = str(shift) if not powers else powers[shift - 2]
                out.append(f"    {var} *= x{'' if shift == 1 else ' ** ' + power}")
        out.append("    return " + ", ".join(v for v, _, _ in parts))
        return out

    lines += emit_series(
        "open_series",
        "Regular band at the surface, x = w/R_c: ((r - R_c)/R_c, dr/dw, D/R_c**4 from the top).",
        [("delta", delta, 2), ("slope", slope, 1), ("dissipation", diss, 2)],
    )
    lines += emit_series(
        "closed_series",
        "Regular cupola at the axis, x = rho/u_0: ((u - u_0)/u_0, du/drho, D/u_0**4 from the apex).",
        [("delta", u_delta, 2), ("slope", u_slope, 1), ("dissipation", cdiss, 3)],
    )
    # the same with its powers as arguments: compiled code then calls the C library's pow as Python
    # does for x ** 2 and x ** 3 (numba would multiply for a constant exponent: other last bits)
    lines += emit_series(
        "closed_series_powers",
        "closed_series with x ** 2 and x ** 3 as x ** two and x ** three (two = 2.0, three = 3.0: the same bits).",
        [("delta", u_delta, 2), ("slope", u_slope, 1), ("dissipation", cdiss, 3)], powers=("two", "three"),
    )
    # the shape alone, for reading a band's profile (a third of the work of the full series; on
    # arrays of samples, so Horner's steps in place)
    lines += emit_series("open_series_shape", "(r - R_c)/R_c of :func:`open_series` alone.", [("delta", delta, 2)],
                         in_place=True)
    lines += emit_series("closed_series_shape", "(u - u_0)/u_0 of :func:`closed_series` alone.",
                         [("delta", u_delta, 2)], in_place=True)
    return "\n".join(lines) + "\n"


def generate(path=GENERATED_PATH):
    """Write the generated module; returns its path."""
    path = pathlib.Path(path)
    path.write_text(generated_source())
    return path


def main(argv=None):
    path = generate()
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
