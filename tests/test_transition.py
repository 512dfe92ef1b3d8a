"""The open-closed transition: folds, Maxwell point, stability, continuity of the family."""
import math

import numpy as np
import pytest
from scipy.optimize import approx_fprime

import eulag
from eulag.scenes import branches
from eulag.shots.scale_free import fold_function
from eulag.tools import reference

TOL = 1e-10


@pytest.fixture(scope="module")
def tr():
    return branches.transition()


def test_pruning_bounds_bracket_the_folds(tr):
    # eulag.solve skips a kind whose minimum cannot exist; its bounds must contain the computed folds.
    from eulag.methods import solvers
    assert solvers.PLAIN_H1 <= tr.H1 < solvers.PLAIN_H1 + 1e-9
    assert solvers.PLAIN_H2 - 1e-9 < tr.H2 <= solvers.PLAIN_H2


def test_folds_match_the_reference(tr):
    H2, D2 = reference.fold("open", tr.H2 / tr.band_H2.R_c)
    H1, D1 = reference.fold("closed", 1 / (tr.H1 - tr.band_H1.h_top))
    assert abs(tr.H2 - float(H2)) < TOL and abs(tr.band_H2.dissipation - float(D2)) < TOL
    assert abs(tr.H1 - float(H1)) < TOL and abs(tr.band_H1.dissipation - float(D1)) < TOL
    assert tr.H1 < tr.H_star < tr.H2


def test_maxwell_point_matches_the_reference(tr):
    o, c = tr.bands_H_star
    offset = reference.maxwell_offset(tr.H_star, tr.H_star / o.R_c, 1 / (tr.H_star - c.h_top))
    assert abs(float(offset)) < TOL
    assert abs(o.dissipation - c.dissipation) < 1e-13


def test_two_minima_coexist_exactly_between_the_folds(tr):
    def minima(k):
        return sorted(b.kind for b in eulag.extremals(k) if b.stable)
    assert minima(tr.H1 - 1e-7) == ["open"]
    assert minima(tr.H1 + 1e-7) == ["closed", "open"]
    assert minima(tr.H2 - 1e-7) == ["closed", "open"]
    assert minima(tr.H2 + 1e-7) == ["closed"]
    # global minimum switches kind at H*
    assert eulag.solve(tr.H_star - 1e-6).kind == "open"
    assert eulag.solve(tr.H_star + 1e-6).kind == "closed"


def test_paper_account_of_the_folds_does_not_hold(tr):
    # At H1 the cupola has not reached the surface, and at H2 the open top has not shrunk to a point.
    assert tr.band_H1.h_top < 0.75 * tr.H1
    assert tr.band_H2.R_c > 0.39


def test_stability_changes_at_each_fold():
    open_shot = branches.scale_free_shot("open")
    for i, s in enumerate(open_shot.folds[:3]):
        # a band just before/after the fold along the branch: index i, then i + 1
        for ds, index in ((-1e-3 * s, i), (1e-3 * s, i + 1)):
            rr, ww = open_shot.sol(s + ds)[:2]
            match = [b for b in eulag.extremals(ww / rr) if b.kind == "open"
                     and abs(b.R_c - 1 / rr) < 1e-9]
            assert len(match) == 1 and match[0].morse_index == index


def _weight_from_derivation(H, h0=0.0):
    """n(r, h) of the one weight stated in eulag.equations.derivation, as a numpy function (no second copy)."""
    import sympy as sp

    from eulag.equations import derivation as d
    n = d.weight(d.r_, d.h).subs({d.H: H, d.h0: h0, d.mu: 1})
    return sp.lambdify((d.h, d.r_), n, "numpy")


def _discrete_D(y, x, weight, fixed_end):
    """D of a polygon y(x) (midpoint rule), with y[0] held at fixed_end."""
    y = np.concatenate([[fixed_end], y])
    dx = np.diff(x)
    xm, ym = (x[1:] + x[:-1]) / 2, (y[1:] + y[:-1]) / 2
    return np.sum(weight(xm, ym) * np.sqrt(dx**2 + np.diff(y) ** 2))


def _lowest_eigenvalues(band, n=120):
    """Lowest Hessian eigenvalues of the discretised D at the band's samples (independent check)."""
    H = band.H
    n_of = _weight_from_derivation(H, band.surcharge)
    if band.kind == "open":              # graph r(h), r(0) = 1 fixed, top free
        x = np.linspace(0, H, n + 1)
        y = band.radius(x[1:])
        weight = lambda h, r: n_of(h, r)
    else:                                # graph h(r) from r = 1 inward, h(1) = 0 fixed, apex free
        t = np.linspace(0, 1, 4000)
        rr, hh = band.point(t)
        x = np.linspace(1, 0, n + 1)
        y = np.interp(x[1:], rr[::-1], hh[::-1])
        weight = lambda r, h: n_of(h, r)
    grad = lambda y: approx_fprime(y, _discrete_D, 1e-7, x, weight, 1.0 if band.kind == "open" else 0.0)
    hess = np.array([(grad(y + e) - grad(y - e)) / 2e-5 for e in 1e-5 * np.eye(n)])
    return np.linalg.eigvalsh((hess + hess.T) / 2)[:3]


@pytest.mark.parametrize("k", [0.3, pytest.param(0.70, marks=pytest.mark.slow), pytest.param(0.72, marks=pytest.mark.slow),
                               pytest.param(1.2, marks=pytest.mark.slow)])
def test_hessian_of_discretised_D_confirms_stability(k):
    # 0.3 by default; saddles (index 1) against a Hessian by default: the refracted pair of
    # test_layers and the deflected open bands of test_layers
    # open bands as r(h), cupolas as h(r); at 0.70 a closed minimum and a closed saddle
    for band in eulag.extremals(k):
        eig = _lowest_eigenvalues(band)
        negative = int(np.sum(eig < 0))
        assert negative == band.morse_index, (band, eig)


@pytest.mark.parametrize("x, p", [pytest.param(0.3, 0.5, marks=pytest.mark.slow), pytest.param(0.45, 1.0, marks=pytest.mark.slow),
                                  pytest.param(0.35, 1.0, marks=pytest.mark.slow)])
def test_hessian_confirms_stability_under_a_load(x, p):
    # (0.45, 1.0) lies in the coexistence region: an open minimum, an open saddle, a cupola
    for band in eulag.extremals(x, surcharge=p):
        if band.kind == "open" and band.R_c < 0.05:
            continue                     # a radius of a few grid cells: the polygon cannot carry it
        eig = _lowest_eigenvalues(band)
        assert int(np.sum(eig < 0)) == band.morse_index, (band, eig)


def test_jacobi_field_gives_the_folds_index_in_the_plain_cell():
    # The general count (zeros of the Jacobi field of the free-end family, from the variational
    # equations) against the scale-free one (folds of w/r); both must give today's indices.
    from eulag.shots.free_ends import free_end_index
    for k in (0.70, 0.71, 0.72, 0.74):
        for b in eulag.extremals(k):
            param = b.R_c if b.kind == "open" else b.h_top
            if param < 1e-3:
                continue
            assert free_end_index(b.cell, b.kind, param) == b.morse_index, b


def test_morse_index_changes_at_the_junction_without_a_fold():
    # Under a load of 1, the open saddle branch ends where R_c -> 0 at H1 and the stable cupolas
    # start there: index 1 just above the junction (open), 0 for the cupola.
    tr = eulag.transition(surcharge=1.0)
    bands = eulag.extremals(tr.H1 + 1e-3, surcharge=1.0)
    assert sorted((b.kind, b.morse_index) for b in bands) == [("closed", 0), ("open", 0), ("open", 1)]
    assert min(b.R_c for b in bands if b.kind == "open") < 0.05


def test_effective_exponent():
    assert abs(branches.effective_exponent(1e-3) - 2) < 1e-5
    a = [branches.effective_exponent(k) for k in (0.4, 0.5, 0.6, 0.7)]
    assert all(x < y for x, y in zip(a, a[1:])) and a[0] > 2.1
    # against a centred difference of the reference-accurate deficit
    k, d = 0.5, 1e-4
    num = (math.log(eulag.solve(k * (1 + d)).deficit) - math.log(eulag.solve(k * (1 - d)).deficit)) / (
        math.log(1 + d) - math.log(1 - d))
    assert abs(branches.effective_exponent(k) - num) < 1e-6


def test_family_is_continuous_through_the_corner():
    # Both branches tend to the corner cone r = sqrt(2)(H - h): H/R_s -> 1/sqrt(2), D/R_s^4 -> sqrt(3)/8.
    for kind in ("open", "closed"):
        shot = branches.scale_free_shot(kind)
        r, w, _, D = shot.y[:, -1]
        # integration error accumulates to ~1e-12 over nine decades of scale
        assert abs(w / r - 1 / math.sqrt(2)) < 1e-11
        assert abs(D / r**4 - math.sqrt(3) / 8) < 1e-9
        # no gap: between step nodes H/R_s = w/r changes by no more than its rate times the step
        k = shot.y[1] / shot.y[0]
        rate = np.abs(fold_function(shot.y)) / shot.y[0] ** 2          # |d(w/r)/ds|
        bound = np.maximum(rate[:-1], rate[1:]) * np.diff(shot.s) * 1.5 + 1e-12
        assert np.all(np.abs(np.diff(k)) <= bound)
        assert len(shot.folds) >= 5


def test_sweep_matches_independent_solves():
    """The sweep (the cached family read at many H) against the general scan of free-end shots at
    each H (eulag.search.candidates, which shares no shot with the family)."""
    from eulag.model import Cell
    from eulag.search import candidates
    from eulag.shots import compiled
    # the scan's shots at rtol 1e-12: the compiled kernel's D within 2.9e-13 of the family's
    # (measured), the numpy path's batch integrator within 1.1e-12 (measured)
    D_bound = 1e-12 if compiled.enabled() else 3e-12
    ks = np.linspace(0.65, 0.8, 31)
    for k, bands in zip(ks, branches.sweep(ks)):
        rev = sorted(candidates.layered_candidates(Cell(float(k)), 1e-12).bands, key=lambda b: b.dissipation)
        assert [(b.kind, b.morse_index) for b in bands] == [(b.kind, b.morse_index) for b in rev]
        for a, b in zip(bands, rev):
            assert abs(a.R_c - b.R_c) < 1e-10 and abs(a.h_top - b.h_top) < 1e-10   # measured: 4.4e-12
            assert abs(a.dissipation - b.dissipation) < D_bound


@pytest.mark.parametrize("method", ["reverse", "family"])
def test_minima_just_inside_the_folds_are_found(method, tr):
    # 1e-9 inside a fold the two crossings astride it are ~1e-4 apart in arc length.
    assert eulag.solve(tr.H2 - 1e-9, method=method).kind == "closed"
    just_inside = [b for b in eulag.extremals(tr.H2 - 1e-9, method=method) if b.kind == "open" and b.stable]
    assert len(just_inside) == 1
    closed = [b for b in eulag.extremals(tr.H1 + 1e-9, method=method) if b.kind == "closed"]
    assert [b.stable for b in closed] == [True, False]
    from eulag.methods.reverse import ReverseShooting
    from eulag.model import Cell
    assert ReverseShooting().minimum(Cell(tr.H2 - 1e-9), "open", 1e-13).success
    assert ReverseShooting().minimum(Cell(tr.H1 + 1e-9), "closed", 1e-13).success
    assert ReverseShooting().minimum(Cell(tr.H2 + 1e-9), "open", 1e-13).status is eulag.Status.NO_BRANCH
