"""The pressure head where a shot stands: hydrostatic, Janssen's, or a pressure law of the user's own.

The shots keep the hydrostatic system's geometric coordinate w = H + h0 - h (so the floor,
the interfaces and the wall keep their heads); the pressure enters the equations only through
the head terms at w: P (the pressure over rho g), g = P'/P and its derivative dg, P' = dP/dz
with z = w - h0 the depth (:func:`eulag.equations.pressure.arc_length_system`).  A cell's
pressure is the pair ``pk = (kappa, h0)``: kappa = 1/lambda, lambda the Janssen length, and
kappa = 0 the hydrostatic head P = w, whose generated right-hand sides run unchanged (bit for
bit: a hydrostatic cell pays nothing for the pressure it does not have;
:mod:`eulag.equations.pressure_rhs` picks them).

Janssen's head (:func:`janssen_terms`): P = h0 e^(-kappa z) + (1 - e^(-kappa z))/kappa,
P' = (1 - kappa h0) e^(-kappa z), and dg = -g (kappa + g) (Janssen's P' = 1 - kappa P); written
with expm1 so that kappa -> 0 loses no digits (checked against SymPy's
:func:`eulag.equations.pressure.janssen_terms_check` and by the tests).
"""
from __future__ import annotations

import numpy as np


#: The hydrostatic pressure's pk.
HYDROSTATIC = (0.0, 0.0)
#: Taylor coefficients of a user's pressure that its free-end series use.
USER_TERMS = 18


def janssen_terms(w, kappa, h0):
    """(P, g, dg) of Janssen's head at the geometric head w (float or array; kappa > 0)."""
    z = w - h0
    decay = np.exp(-kappa * z)
    P = h0 * decay - np.expm1(-kappa * z) / kappa
    g = (1.0 - kappa * h0) * decay / P
    return P, g, -g * (kappa + g)


def janssen_head(w, kappa, h0):
    """P at the geometric head w (kappa = 0: w itself)."""
    if kappa == 0.0:
        return w
    z = w - h0
    return h0 * np.exp(-kappa * z) - np.expm1(-kappa * z) / kappa


def head_slope(w, kappa, h0):
    """P' = dP/dz at the geometric head w (float or array): 1 for the hydrostatic head, else
    (1 - kappa h0) e^(-kappa z)."""
    if kappa == 0.0:
        return np.ones_like(np.asarray(w, dtype=float)) if np.ndim(w) else 1.0
    return (1.0 - kappa * h0) * np.exp(-kappa * (np.asarray(w, dtype=float) - h0))


def _ramp_integral(z, kappa):
    """The integral of (1 - e^(-kappa t))/kappa dt from 0 to z, (kappa z - 1 + e^(-kappa z))/kappa**2,
    by its series where kappa z is small (the closed form cancels there)."""
    x = kappa * z
    if abs(x) < 0.1:
        term, total, n = z * z / 2.0, 0.0, 2
        while abs(term) > 1e-18 * abs(total) or n < 4:
            total += term
            n += 1
            term *= -x / n
        return total
    return (x + np.expm1(-x)) / kappa**2


def janssen_head_integral(w_from, w_to, kappa, h0):
    """The integral of P dw from w_from to w_to (dw = dz = -dh): the slip along a wall, the
    torque's load term (kappa = 0: (w_to**2 - w_from**2)/2)."""
    if kappa == 0.0:
        return 0.5 * (w_to - w_from) * (w_to + w_from)      # factored: no cancellation near w_from = w_to
    z_from, z_to = w_from - h0, w_to - h0
    # P = h0 e^(-kappa z) + (1 - e^(-kappa z))/kappa
    load = h0 * (np.exp(-kappa * z_from) * -np.expm1(-kappa * (z_to - z_from))) / kappa
    return load + _ramp_integral(z_to, kappa) - _ramp_integral(z_from, kappa)


# ----------------------------------------------------------------- any pressure, by its kind

# A cell's ``pressure`` is the pair (kappa, h0) (hydrostatic or Janssen: compiled kernels exist) or
# a pressure law of the user's own: an object with terms(w), head(w), slope(w), integral(a, b),
# surface_taylor(n) and taylor(w, n) (:class:`eulag.equations.user_pressure.UserPressure`).

def is_closed_form(pressure):
    """The pressure is the hydrostatic or Janssen's head (the pair (kappa, h0)): the compiled
    kernels take it."""
    return isinstance(pressure, tuple)


def is_hydrostatic(pressure):
    """The pressure is the hydrostatic head P = w (kappa = 0)."""
    return is_closed_form(pressure) and pressure[0] == 0.0


def terms(w, pressure):
    """(P, g = P'/P, dg = g') at the geometric head w."""
    if is_closed_form(pressure):
        kappa, h0 = pressure
        if kappa == 0.0:
            return w, 1.0 / w, -1.0 / (w * w)
        return janssen_terms(w, kappa, h0)
    return pressure.terms(w)


def head(w, pressure):
    """P at the geometric head w."""
    return janssen_head(w, *pressure) if is_closed_form(pressure) else pressure.head(w)


def slope(w, pressure):
    """P' = dP/dz at the geometric head w."""
    return head_slope(w, *pressure) if is_closed_form(pressure) else pressure.slope(w)


def integral(w_from, w_to, pressure):
    """The integral of P dw from w_from to w_to."""
    if is_closed_form(pressure):
        return janssen_head_integral(w_from, w_to, *pressure)
    return pressure.integral(w_from, w_to)
