"""A pressure of the user's own: a SymPy expression P(z) in the depth z = H - h, derived and
generated at run time through the path Janssen's pressure takes.

The shots need the head terms P, g = P'/P and dg = g' where they stand
(:func:`eulag.equations.pressure.arc_length_system`: the same generated right-hand sides as
Janssen's, :func:`eulag.equations._rhs.arc_rhs_heads_variational`), and the free ends need P's
Taylor coefficients (at the surface for its regular series, at a cupola's apex for its own).
SymPy differentiates the expression once per law; the terms and the coefficients are generated
as numpy code (``sympy.lambdify`` with common subexpressions) and compiled by Python; a cell with
such a pressure runs on the numpy path (the compiled kernels carry the hydrostatic and Janssen
heads only).  :class:`UserPressure` is what a :class:`~eulag.model.Cell` holds (its
``pressure_law``); :func:`as_pressure` turns the API's ``pressure=`` into one.

The surface head P(0) is the load: a cell with this pressure has surcharge h0 = P(0); where
P(0) = 0 the surface end is the regular singular point and needs P'(0) > 0
(:func:`eulag.equations.pressure.surface_indicial_polynomial`).
"""
from __future__ import annotations

import functools
import math

import numpy as np
import sympy as sp

from eulag.model.heads import USER_TERMS

#: Points on (0, H] where a pressure must be positive (and finite).
POSITIVITY_SAMPLES = 4001
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(24)


class Pressure:
    """``Pressure(expression, **values)``: a SymPy expression in the depth ``z`` (a Symbol named z)
    giving the pressure head P = p/(rho g) in the cell's length unit, and the values of its other
    symbols.  ``eulag.solve(H, pressure=Pressure(lam * (1 - sympy.exp(-z / lam)), lam=0.5))``."""

    def __init__(self, expression, **values):
        self.expression, self.values = expression, values


def as_pressure(pressure):
    """The :class:`UserPressure` of the API's ``pressure=`` (a :class:`Pressure` or a bare SymPy
    expression), checked; a ValueError naming ``pressure`` otherwise."""
    if isinstance(pressure, UserPressure):
        return pressure
    if isinstance(pressure, Pressure):
        expression, values = pressure.expression, pressure.values
    else:
        expression, values = pressure, {}
    return UserPressure.of(expression, tuple(sorted((str(k), v) for k, v in values.items())))


class UserPressure:
    """The law: ``terms(w)``, ``head(w)``, ``slope(w)``, ``integral(a, b)``, ``surface_taylor(n)``
    and ``taylor(w, n)`` at the geometric head w = h0 + z (h0 = P(0)), the cell's lengths scaled by
    ``factor`` (P_cell(z) = factor P(z / factor): the unit cell of a cell with R_s = 1/factor)."""

    def __init__(self, key, functions, factor=1.0):
        self.key, self.factor = key, float(factor)
        self._P, self._dP, self._d2P, self._taylor = functions
        self.h0 = self.head_at_depth(0.0)

    @classmethod
    def of(cls, expression, values):
        if not isinstance(expression, sp.Expr):
            raise ValueError(f"pressure must be a SymPy expression in the depth z (or eulag.Pressure(expression, "
                             f"**values)), not {expression!r}")
        key = _key(expression, values)
        return cls(key, _generate(key))

    def scaled(self, f):
        """The same law for the cell with every length times f."""
        return UserPressure(self.key, (self._P, self._dP, self._d2P, self._taylor), self.factor * f)

    def __eq__(self, other):
        return isinstance(other, UserPressure) and (self.key, self.factor) == (other.key, other.factor)

    def __hash__(self):
        return hash((self.key, self.factor))

    def __repr__(self):
        return f"UserPressure({self.key[0]}, {dict(self.key[1])}, factor={self.factor:g})"

    # the head and its derivatives at the depth z (cell units)
    def head_at_depth(self, z):
        return self.factor * self._P(np.asarray(z) / self.factor)

    def _at(self, w):
        z = (np.asarray(w) - self.h0) / self.factor
        return self.factor * self._P(z), self._dP(z), self._d2P(z) / self.factor

    def terms(self, w):
        P, dP, d2P = self._at(w)
        g = dP / P
        return P, g, d2P / P - g * g

    def head(self, w):
        return self._at(w)[0]

    def slope(self, w):
        return self._at(w)[1]

    def integral(self, w_from, w_to):
        """The integral of P dw: Gauss-Legendre on 16 panels (P smooth on the cell)."""
        edges = np.linspace(w_from, w_to, 17)
        total = 0.0
        for a, b in zip(edges, edges[1:]):
            total += 0.5 * (b - a) * float(np.dot(_WEIGHTS, self.head(0.5 * (b - a) * _NODES + 0.5 * (a + b))))
        return total

    def taylor(self, w, n=USER_TERMS):
        """P's Taylor coefficients about the geometric head w (a number, or complex for the complex
        step): P(w + t) = sum c_j t**j."""
        z = (w - self.h0) / self.factor
        c = np.array(self._taylor(z), dtype=complex if isinstance(z, complex) else float)[:n]
        return c * self.factor ** (1.0 - np.arange(c.size))

    def surface_taylor(self, n=USER_TERMS):
        """P's Taylor coefficients at the surface (P(0) = 0 there)."""
        c = self.taylor(self.h0, n + 1)
        c[0] = 0.0
        return c

    def check_on(self, H):
        """A ValueError naming ``pressure`` unless P is finite and positive on (0, H], finite and
        >= 0 at the surface, with P'(0) > 0 where P(0) = 0."""
        z = np.linspace(0.0, H, POSITIVITY_SAMPLES)
        with np.errstate(all="ignore"):
            P = np.asarray(self.head_at_depth(z), dtype=float) * np.ones_like(z)
        if not np.all(np.isfinite(P)):
            raise ValueError(f"pressure: {self.key[0]} is not finite on the depths 0 <= z <= H = {H:.12g}")
        if P[0] < 0 or np.any(P[1:] <= 0):
            bad = z[1:][P[1:] <= 0]
            where = f"z = {bad[0]:.6g}" if bad.size else "the surface"
            raise ValueError(f"pressure: {self.key[0]} must be positive on 0 < z <= H = {H:.12g} (it is not at {where})")
        if P[0] == 0 and not self._dP(0.0) > 0:
            raise ValueError(f"pressure: {self.key[0]} vanishes at the surface with P'(0) = {self._dP(0.0):.6g}; "
                             "a free surface needs P'(0) > 0")


def _key(expression, values):
    z = [s for s in expression.free_symbols if s.name == "z"]
    if not z:
        raise ValueError(f"pressure: {expression} does not depend on the depth z")
    given = dict(values)
    params = {s.name for s in expression.free_symbols} - {"z"}
    missing, extra = params - set(given), set(given) - params
    if missing:
        raise ValueError(f"pressure: give a value for {', '.join(sorted(missing))} (eulag.Pressure(expression, "
                         f"{sorted(missing)[0]}=...))")
    if extra:
        raise ValueError(f"pressure: {', '.join(sorted(extra))} is not a symbol of {expression}")
    for name, v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"pressure: the value of {name} must be a finite real number, not {v!r}")
    return expression, tuple((k, float(v)) for k, v in values)


@functools.lru_cache(maxsize=32)
def _generate(key):
    """SymPy's derivatives of P (through order USER_TERMS for the Taylor coefficients) as numpy
    functions of the depth: P, P', P'' and [P^(j)/j!]."""
    expression, values = key
    z = next(s for s in expression.free_symbols if s.name == "z")
    P = expression.subs({s: dict(values)[s.name] for s in expression.free_symbols if s.name != "z"})
    if z not in P.free_symbols:
        raise ValueError(f"pressure: {expression} does not depend on the depth z")
    derivatives = [P]
    for _ in range(USER_TERMS):
        derivatives.append(sp.diff(derivatives[-1], z))
    make = lambda e: sp.lambdify(z, e, "numpy")
    taylor = sp.lambdify(z, [d / math.factorial(j) for j, d in enumerate(derivatives)], "numpy", cse=True)
    return make(P), make(derivatives[1]), make(derivatives[2]), taylor
