"""Accuracy against the independent mpmath reference (eulag/reference.py, 20 digits).

The reference finds its own roots by its own scan (it never starts from eulag's
answer) and decides by itself which root is the least-dissipation band.
"""
import pytest

import eulag
from eulag.tools import reference

TOL = 1e-10
# H/R_s points spread over both branches, the coexistence region and the ends of the range.
# (0.001, 0.05 and 0.3 on the slow suite: the reference's shot to a small depth takes 5-20 s; the small-H
# series tests of test_asymptotics cover shallow cells by default, 0.6 ... 100 the rest)
PLAIN_POINTS = [pytest.param(0.001, marks=pytest.mark.slow), pytest.param(0.05, marks=pytest.mark.slow),
                pytest.param(0.3, marks=pytest.mark.slow), 0.6, 0.7, 0.72, 0.74, 0.75, 1.2, 10.0, 100.0]


def close(a, b, tol=TOL):
    """Absolute tolerance, relative where the value is small (D at small H is ~H**2)."""
    return abs(a - float(b)) <= tol * min(1.0, max(abs(float(b)), 1e-300)) or abs(a - float(b)) <= 1e-300


@pytest.mark.parametrize("k", PLAIN_POINTS)
def test_least_dissipation_band_matches_the_reference(k):
    kind, R_c, h_top, D = reference.minimum(k)
    b = eulag.solve(k)
    assert b.kind == kind
    assert abs(b.dissipation - float(D)) <= TOL * min(1.0, float(D))
    if kind == "open":
        assert abs(b.deficit - float(1 - R_c)) <= TOL * float(1 - R_c)
    else:
        assert abs(b.h_top - float(h_top)) <= TOL * min(1.0, float(h_top))


def test_every_extremal_in_the_coexistence_region_matches_the_reference():
    k = 0.72
    bands = eulag.extremals(k)
    ref = [("open", *b) for b in reference.extremals("open", k)] + \
        [("closed", *b) for b in reference.extremals("closed", k)]
    assert sorted(b.kind for b in bands) == sorted(r[0] for r in ref)
    for kind, R_c, h_top, D in ref:
        match = [b for b in bands if b.kind == kind and abs(b.dissipation - float(D)) < TOL]
        assert len(match) == 1
        assert abs(match[0].R_c - float(R_c)) < TOL and abs(match[0].h_top - float(h_top)) < TOL


def test_value_given_in_the_issue():
    # Issue 2: at H/R_s = 0.67144784912244625754, R_c/R_s = 0.67144784912244625754 and
    # D/R_s^4 = 0.19714324815845695107 (the reference here gives ...853317; both within 1e-10).
    b = eulag.solve(0.67144784912244625754)
    assert b.kind == "open"
    assert abs(b.R_c - 0.67144784912244625754) < TOL
    assert abs(b.dissipation - 0.19714324815845695107) < TOL


@pytest.mark.parametrize("x, p", [pytest.param(0.3, 0.5, marks=pytest.mark.slow),
                                  pytest.param(0.1, 0.1, marks=pytest.mark.slow), (0.02, 1.0),
                                  pytest.param(0.4, 2.0, marks=pytest.mark.slow),
                                  pytest.param(0.6, 0.05, marks=pytest.mark.slow)])
def test_loaded_open_band_matches_the_reference(x, p):
    (R_c, D), *_ = reference.loaded_open(x, p)
    b = eulag.solve(x, surcharge=p)
    assert b.kind == "open" and b.stable
    assert abs(b.deficit - float(1 - R_c)) <= TOL * float(1 - R_c)
    assert abs(b.dissipation - float(D)) <= TOL * min(1.0, float(D))


@pytest.mark.slow
def test_loaded_global_minimum_in_the_coexistence_region_matches_the_reference():
    # x = 0.45, p = 1 lies between H* = 0.442 and H2 = 0.482: both minima exist, the cupola wins
    kind, q, D = reference.loaded_minimum(0.45, 1.0)
    b = eulag.solve(0.45, surcharge=1.0)
    assert b.kind == kind == "closed"
    assert abs(b.h_top - float(q)) < TOL and abs(b.dissipation - float(D)) < TOL


@pytest.mark.parametrize("x, p", [(1.0, 0.5), (2.0, 2.0), (0.7, 0.1), (100.0, 0.5)])
def test_loaded_cupola_matches_the_reference(x, p):
    (h_top, D), *_ = reference.loaded_closed(x, p)
    b = eulag.solve(x, surcharge=p)
    assert b.kind == "closed" and b.stable
    assert abs(b.h_top - float(h_top)) < TOL and abs(b.dissipation - float(D)) < TOL


def test_loaded_maxwell_point_is_a_tie_of_the_two_minima():
    # quick version of the slow reference check: at H* the minima tie, and the cupola there is
    # the reference's own plain cupola of height H* + h0 (which has its apex below the surface).
    tr = eulag.transition(surcharge=0.5)
    o, c = tr.bands_H_star
    assert abs(o.dissipation - c.dissipation) < 1e-12
    (h_top, D_closed), *_ = reference.loaded_closed(tr.H_star, 0.5)
    assert abs(c.h_top - float(h_top)) < TOL and abs(c.dissipation - float(D_closed)) < TOL
    assert tr.H1 < tr.H_star < tr.H2


def test_loaded_transition_matches_the_reference():
    # p = 1: H1 is the junction (apex on the surface), found by the reference in closed form.
    tr = eulag.transition(surcharge=1.0)
    assert tr.H1_kind == "junction"
    assert abs(tr.H1 - float(reference.junction_height(1.0))) < TOL
    # p = 0.1: H1 is the plain cell's closed fold lowered by the load.
    tr = eulag.transition(surcharge=0.1)
    plain_fold, _ = reference.fold("closed", 1 / (eulag.transition().H1 - eulag.transition().band_H1.h_top))
    assert tr.H1_kind == "fold" and abs(tr.H1 - (float(plain_fold) - 0.1)) < TOL


@pytest.mark.slow
def test_loaded_maxwell_point_matches_the_reference():
    # H*: the reference's own open minimum and cupola dissipate equally there.
    tr = eulag.transition(surcharge=0.1)
    o, c = tr.bands_H_star
    (R_c, D_open), *_ = reference.loaded_open(tr.H_star, 0.1)
    (h_top, D_closed), *_ = reference.loaded_closed(tr.H_star, 0.1)
    assert abs(D_open - D_closed) < 1e-11
    assert abs(o.R_c - float(R_c)) < TOL and abs(c.h_top - float(h_top)) < TOL


@pytest.mark.slow
@pytest.mark.parametrize("p", [0.5, 2.0])
def test_loaded_open_fold_matches_the_reference(p):
    H2, R_c = reference.loaded_open_fold(p)
    tr = eulag.transition(surcharge=p)
    assert abs(tr.H2 - float(H2)) < TOL and abs(tr.band_H2.R_c - float(R_c)) < 1e-9


def test_loaded_open_fold_bounds_the_open_minima():
    # quick version of the slow reference check above: the stable open band exists just below
    # H2 and not just above it (found by walking the branch, independently of the fold search)
    tr = eulag.transition(surcharge=0.5)
    from eulag.methods.reverse import ReverseShooting
    from eulag.model import Cell
    m = ReverseShooting()
    m.graph_fast_path = False
    assert m.minimum(Cell(tr.H2 - 1e-6, surcharge=0.5), "open", 1e-12).success
    assert not m.minimum(Cell(tr.H2 + 1e-6, surcharge=0.5), "open", 1e-12).success
