"""Asymptotics derived by SymPy against the solver: small H, large H, and the corner cone's spiral."""

import numpy as np
import pytest
import sympy as sp

import eulag
from eulag.equations import derivation as d
from eulag.shots import scale_free

x = sp.Symbol("x", positive=True)


def fitted_slope(xs, err):
    return np.polyfit(np.log(xs), np.log(err), 1)[0]


def test_small_height_series_is_exact_and_regular():
    S = d.small_height_series(5)
    assert S == x**2 / 2 + x**4 / 4 + sp.Rational(17, 72) * x**6 + sp.Rational(631, 2304) * x**8 \
        + sp.Rational(40669, 115200) * x**10
    # the profile meets r(0) = R_s, r'(H) = 0 (no log term: regular), and gives the same R_c
    profile = d.small_height_profile(5)
    h = sp.Symbol("h", positive=True)
    assert sp.expand(profile.subs(h, 0)) == 1
    assert sp.expand(sp.diff(profile, h).subs(h, x)) == 0
    assert sp.expand(1 - profile.subs(h, x) - S) == 0


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_small_height_partial_sums_converge_with_the_predicted_power(n):
    # error of the partial sum through x**(2n) falls as x**(2n + 2) over a decade of x
    S = d.small_height_series(n)
    xs = np.geomspace(0.04, 0.4, 8)
    deficit = np.array([eulag.solve(k).deficit for k in xs])
    partial = np.array([float(S.subs(x, k)) for k in xs])
    assert abs(fitted_slope(xs, np.abs(deficit - partial)) - (2 * n + 2)) < 0.2


def test_large_height_series():
    top, profiles = d.large_height_series(3)
    assert top == 1 / (6 * x) + sp.Rational(23, 1080) / x**3 + sp.Rational(241, 45360) / x**5
    rho = d.rho
    for h_of_rho in profiles:                 # each order's cupola reaches the floor at rho = R_s
        assert sp.simplify(h_of_rho.subs(rho, 1)) == 0


@pytest.mark.parametrize("n", [1, 2, 3])
def test_large_height_partial_sums_converge_with_the_predicted_power(n):
    top, _ = d.large_height_series(3)
    terms = [top.coeff(x, -(2 * m + 1)) for m in range(n)]
    xs = np.geomspace(3.0, 30.0, 8)
    h_top = np.array([eulag.solve(k).h_top for k in xs])
    partial = np.array([sum(float(c) * k ** -(2 * m + 1) for m, c in enumerate(terms)) for k in xs])
    assert abs(fitted_slope(xs, np.abs(h_top - partial)) + (2 * n + 1)) < 0.2


def test_corner_cone_exact_values():
    cone = d.corner_cone()
    assert cone.slope == sp.sqrt(2) and cone.ratio == 1 / sp.sqrt(2)
    assert set(cone.exponents) == {-2 + sp.sqrt(2) * sp.I, -2 - sp.sqrt(2) * sp.I}
    assert sp.simplify(cone.fold_ratio + sp.exp(sp.sqrt(2) * sp.pi)) == 0
    assert sp.simplify(cone.radius_ratio - sp.exp(sp.pi / sp.sqrt(2))) == 0


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_folds_and_extremals_spiral_at_the_predicted_rates(kind):
    cone = d.corner_cone()
    H_c, fold_ratio, radius_ratio = float(cone.ratio), float(cone.fold_ratio), float(cone.radius_ratio)
    shot = scale_free.scale_free_shot(kind)
    y = shot.sol(shot.folds)
    dist = y[1] / y[0] - H_c                      # H_k - H_c at the folds
    for k in range(3):
        # corrections are O(|H_k - H_c|); the folds' H/R_s near the corner are known to 4e-11
        # (3.6e-11 off the mpmath fold at the closed branch's third), which dominates at k = 2
        tol = 2 * abs(dist[k]) + 2 * 4e-11 / abs(dist[k + 1])
        assert abs(dist[k] / dist[k + 1] / fold_ratio - 1) < tol
    # successive extremals at H = H_c: R_c (open) or apex depth (closed) = 1/r at the crossing
    r = shot.sol(np.array(shot.crossings(H_c)))[0]
    for k in range(3):
        # corrections O(1/r**2); an error dH in H/R_s moves a crossing by d ln r ~ dH/|H_k - H_c|
        assert abs(r[k + 1] / r[k] / radius_ratio - 1) < 3 / r[k] ** 2 + 4 * 4e-11 / abs(dist[k])
    # and the Morse index grows by one per fold: index k at the k-th extremal at H_c
    bands = [b for b in eulag.extremals(H_c) if b.kind == kind]
    assert sorted(b.morse_index for b in bands)[:4] == [0, 1, 2, 3]
