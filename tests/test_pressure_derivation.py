"""The derivation for any pressure head P(z) (eulag.equations.pressure): the Euler-Lagrange
equation, the end conditions, Janssen's pressure, and an independent check that the derived
equation is the one a direct minimiser of the discretised functional satisfies."""
import numpy as np
import pytest
import sympy as sp
from scipy.optimize import minimize

from eulag.equations import pressure as P


def test_the_general_equation_and_its_hydrostatic_instance():
    f, Ps, dPs = P.euler_lagrange_rhs()
    assert sp.simplify(f - (1 + P.p**2) * (2 * Ps + dPs * P.p * P.r_) / (Ps * P.r_)) == 0
    assert P.hydrostatic_check() == 0


def test_janssen_is_hydrostatic_for_an_infinite_length():
    J = P.janssen_head()
    assert sp.limit(J, P.lam, sp.oo) == P.h0 + P.z
    assert sp.simplify(J.subs(P.z, 0)) == P.h0
    assert sp.simplify(sp.diff(J, P.z).subs(P.z, 0) - (1 - P.h0 / P.lam)) == 0


def test_a_free_surface_is_the_plain_cells_regular_singular_point_for_any_pressure():
    sigma = P.sigma
    assert P.surface_indicial_polynomial(P.generic_surface_pressure()) == sigma**2
    assert P.surface_indicial_polynomial(P.janssen_head(load=0)) == sigma**2
    with pytest.raises(ValueError, match="pressure"):
        P.surface_indicial_polynomial(P.janssen_head())           # P(0) = h0 > 0: not singular


def test_under_a_surface_pressure_the_band_meets_the_surface_vertically():
    assert P.loaded_end_condition(P.janssen_head()) == sp.Eq(P.p, 0)
    assert P.loaded_end_condition(P.h0 + P.z) == sp.Eq(P.p, 0)
    with pytest.raises(ValueError, match="regular singular point"):
        P.loaded_end_condition(P.janssen_head(load=0))


def test_a_cupola_closes_on_the_axis_regularly_for_any_pressure():
    sigma = P.sigma
    assert P.apex_indicial_polynomial(P.generic_apex_pressure()) == sigma * (sigma + 1)
    assert P.apex_indicial_polynomial(P.janssen_head(load=0)) == sigma * (sigma + 1)


def _direct_minimum(head, H, n=400):
    """The band minimising the discretised functional sum mu r_mid^2 sqrt(1 + r'^2) P(z_mid) dh,
    r(0) = 1, the top end free: L-BFGS with the exact gradient of the sum (no equation used)."""
    dh = H / n
    z_mid = H - (np.arange(n) + 0.5) * dh
    weight = head(z_mid)

    def D(x):
        r = np.concatenate([[1.0], x])
        rm, slope = 0.5 * (r[1:] + r[:-1]), np.diff(r) / dh
        root = np.sqrt(1 + slope**2)
        value = np.sum(weight * rm**2 * root) * dh
        d_rm = weight * 2 * rm * root * dh
        d_slope = weight * rm**2 * slope / root
        grad = np.zeros(n + 1)
        grad[1:] += 0.5 * d_rm + d_slope
        grad[:-1] += 0.5 * d_rm - d_slope
        return value, grad[1:]
    x0 = 1.0 - 0.5 * (np.arange(1, n + 1) * dh) ** 2
    best = minimize(D, x0, jac=True, method="L-BFGS-B", options=dict(maxiter=20000, ftol=1e-15, gtol=1e-12))
    return np.arange(n + 1) * dh, np.concatenate([[1.0], best.x])


@pytest.mark.parametrize("length", [0.25, 0.5])
def test_the_derived_equation_is_what_the_direct_minimiser_satisfies(length):
    """Janssen's pressure at lambda/R_s = 0.25 and 0.5, H/R_s = 0.3: the derived r'' = f(z, r, r')
    holds on the minimiser to its discretisation error, the hydrostatic one misses by far more."""
    H = 0.3
    J = P.janssen_head(load=0).subs(P.lam, length)
    head = sp.lambdify(P.z, J, "numpy")
    h, r = _direct_minimum(head, H, n=200)     # finer grids only amplify the optimiser's residual by 1/dh^2
    derived = sp.lambdify((P.z, P.r_, P.p), P.rhs_for(J), "numpy")
    hydrostatic = sp.lambdify((P.z, P.r_, P.p), P.rhs_for(P.z), "numpy")
    dh = h[1] - h[0]
    inside = slice(10, int(0.8 * h.size))                 # away from the foot and the singular surface
    r_pp = (r[2:] - 2 * r[1:-1] + r[:-2]) / dh**2
    r_p = (r[2:] - r[:-2]) / (2 * dh)
    z = H - h[1:-1]
    miss_derived = np.max(np.abs(r_pp - derived(z, r[1:-1], r_p))[inside])
    miss_hydrostatic = np.max(np.abs(r_pp - hydrostatic(z, r[1:-1], r_p))[inside])
    scale = np.max(np.abs(r_pp[inside]))
    assert miss_derived < 3e-3 * scale                   # measured 0.9e-3 and 2.1e-3 of the scale
    assert miss_hydrostatic > 50 * miss_derived           # measured 480 and 120 times
