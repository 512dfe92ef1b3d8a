"""Properties of the bands that follow from the physics: limits, symmetry, optimality."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import eulag


def test_small_height_profile_and_top_radius():
    # r(h) = R_s - (H h - h^2/2)/R_s + O(H^4) and R_c = R_s - H^2/(2 R_s) (alpha = 2).
    H = 0.02
    b = eulag.solve(H)
    h = np.linspace(0, H, 9)
    assert np.max(np.abs(b.radius(h) - (1 - (H * h - h**2 / 2)))) < H**4
    assert abs(b.deficit - H**2 / 2) < H**4
    # effective exponent from two small heights
    d1, d2 = eulag.solve(1e-3).deficit, eulag.solve(2e-3).deficit
    assert abs(math.log(d2 / d1) / math.log(2) - 2) < 1e-5


def test_large_height_cupola():
    # h_top -> R_s^2 / (6 H): 6 H h_top / R_s^2 -> 1, with an O(1/H^2) correction.
    for H in (20.0, 50.0, 100.0):
        b = eulag.solve(H)
        assert b.kind == "closed" and b.R_c == 0.0
        assert abs(6 * H * b.h_top - 1) < 1.5 / H**2


@pytest.mark.parametrize("k", [0.3, 0.72, 2.0])
def test_scaling_invariance(k):
    # (H, R_s) -> (lam H, lam R_s): lengths scale by lam, D by lam^4.
    lam = 3.7
    a, b = eulag.extremals(k), eulag.extremals(lam * k, lam)
    assert [x.kind for x in a] == [x.kind for x in b]
    for x, y in zip(a, b):
        assert math.isclose(y.R_c, lam * x.R_c, rel_tol=1e-12, abs_tol=1e-14)
        assert math.isclose(y.h_top, lam * x.h_top, rel_tol=1e-12)
        assert math.isclose(y.dissipation, lam**4 * x.dissipation, rel_tol=1e-12)
        assert np.allclose(y.r, lam * x.r, rtol=1e-12)


@pytest.mark.parametrize("x, p", [(0.3, 0.5), (1.5, 0.8)])
def test_scaling_invariance_under_a_load(x, p):
    # (H, R_s, h0) -> lam (H, R_s, h0): the loaded cell is scale-free in (H/R_s, h0/R_s) jointly.
    lam = 2.5
    a, b = eulag.solve(x, surcharge=p), eulag.solve(lam * x, lam, surcharge=lam * p)
    assert a.kind == b.kind
    assert math.isclose(b.R_c, lam * a.R_c, rel_tol=1e-12, abs_tol=1e-14)
    assert math.isclose(b.h_top, lam * a.h_top, rel_tol=1e-12)
    assert math.isclose(b.dissipation, lam**4 * a.dissipation, rel_tol=1e-12)


def test_small_load_tends_to_the_plain_cell():
    for k in (0.3, 0.6, 1.2):
        plain = eulag.solve(k)
        loaded = eulag.solve(k, surcharge=1e-7)
        assert loaded.kind == plain.kind
        assert abs(loaded.R_c - plain.R_c) < 1e-5 and abs(loaded.h_top - plain.h_top) < 1e-5
        assert abs(loaded.dissipation - plain.dissipation) < 1e-5


def test_loaded_cupola_is_the_plain_cupola_of_height_H_plus_h0():
    x, p = 1.2, 0.4
    loaded = eulag.solve(x, surcharge=p)
    plain = eulag.solve(x + p)
    assert loaded.kind == plain.kind == "closed"
    assert abs(loaded.h_top - plain.h_top) < 1e-10 and abs(loaded.dissipation - plain.dissipation) < 1e-10


def test_loaded_open_band_meets_the_surface_vertically():
    # transversality with h0 > 0: r'(H) = 0
    b = eulag.solve(0.3, surcharge=0.5)
    d = 1e-5
    slope = (b.radius(b.H) - b.radius(b.H - d)) / d
    assert abs(slope) < 1e-4


def test_shallow_loaded_cell_follows_the_perturbation_limit():
    from eulag.shots.graph_shots import small_height_deficit
    x, p = 0.01, 0.5
    b = eulag.solve(x, surcharge=p)
    assert abs(b.deficit / small_height_deficit(x, p) - 1) < 0.05


def test_unit_friction_layer_is_the_plain_cell():
    a, b = eulag.solve(0.5), eulag.solve(0.5, layers=((0.2, 1.0),))
    assert a.R_c == b.R_c and a.dissipation == b.dissipation


@pytest.mark.parametrize("k, frac", [(0.2, 0.3), (0.5, 0.5), (0.65, 0.8)])
def test_surface_bulk_relation(k, frac):
    # R_c(R_s, H) = R_c(r(h), H - h): the part of an optimal band above h is optimal there.
    b = eulag.solve(k)
    h = frac * k
    upper = eulag.solve(k - h, Rs=b.radius(h))
    assert abs(upper.R_c - b.R_c) < 1e-10


@pytest.mark.parametrize("k", [0.05, pytest.param(0.4, marks=pytest.mark.slow), pytest.param(0.72, marks=pytest.mark.slow),
                               pytest.param(1.2, marks=pytest.mark.slow), pytest.param(2.0, marks=pytest.mark.slow)])
def test_forward_and_reverse_shooting_agree(k):
    # 0.05 is the quick version; the coexistence region (0.72) is covered by default in test_methods
    rev = eulag.extremals(k, method="reverse")
    fwd = eulag.extremals(k, method="forward")
    for f in fwd:       # forward may miss saddles near the spiral; what it finds must match
        match = min(rev, key=lambda r: abs(r.dissipation - f.dissipation) + abs(r.R_c - f.R_c))
        assert f.kind == match.kind and f.morse_index == match.morse_index
        assert abs(f.R_c - match.R_c) < 1e-9 and abs(f.h_top - match.h_top) < 1e-9
        assert abs(f.dissipation - match.dissipation) < 1e-10
    assert any(f.stable for f in fwd)


@pytest.mark.parametrize("k", [0.01, 0.3, 0.7])
def test_family_and_reverse_are_the_same_extremals(k):
    """The cached scale-free family against the general scan of free-end shots that every other
    scene uses (eulag.search.candidates: no scale-free family, its own shots and certificate):
    the same extremals, kinds and Morse indices.  (reverse on a plain cell runs the family's own
    code, so comparing with it could not fail.)"""
    from eulag.model import Cell
    from eulag.search import candidates
    a = eulag.extremals(k)
    b = sorted(candidates.layered_candidates(Cell(k), 1e-12).bands, key=lambda x: x.dissipation)
    assert [(x.kind, x.morse_index) for x in a] == [(y.kind, y.morse_index) for y in b]
    for x, y in zip(a, b):
        assert abs(x.R_c - y.R_c) < 1e-10 and abs(x.h_top - y.h_top) < 1e-10     # measured: 4.4e-12
        assert abs(x.dissipation - y.dissipation) < 1e-12                              # measured: 2.9e-13


@pytest.mark.parametrize("k", [0.3, 0.7])
def test_profile_satisfies_euler_lagrange(k):
    # r'' = (1 + r'^2)(2/r + r'/(H - h)) by central differences of the dense output.
    b = eulag.solve(k)
    d = 1e-4
    h = np.linspace(0.05, 0.9, 12) * k
    r0, rp, rm = b.radius(h), b.radius(h + d), b.radius(h - d)
    p = (rp - rm) / (2 * d)
    rpp = (rp - 2 * r0 + rm) / d**2
    assert np.max(np.abs(rpp - (1 + p**2) * (2 / r0 + p / (k - h)))) < 1e-5


def test_band_fields_and_profile():
    b = eulag.solve(0.4)
    assert b.kind == "open" and b.h_top == b.H and b.stable and b.morse_index == 0
    assert b.h.size >= 200 and b.r.size == b.h.size
    assert b.h[0] == 0 and b.r[0] == 1 and b.h[-1] == b.H and b.r[-1] == b.R_c
    assert np.all(np.diff(b.h) > 0)
    r, h = b.point(np.array([0.0, 1.0]))
    assert np.allclose([r[0], h[0], r[1], h[1]], [1, 0, b.R_c, b.H], atol=1e-12)
    c = eulag.solve(3.0)
    assert c.kind == "closed" and c.R_c == 0 and c.h_top < c.H and c.deficit == 1
    assert abs(c.radius(c.h_top)) < 1e-6
    with pytest.raises(ValueError, match="h"):
        b.radius(2 * b.H)


@settings(max_examples=40, deadline=None)
@given(st.floats(min_value=math.log(1e-3), max_value=math.log(100.0)))
def test_least_dissipation_band_is_a_sensible_minimum(log_k):
    k = min(max(math.exp(log_k), 1e-3), 100.0)   # exp(log(100)) rounds above 100
    bands = eulag.extremals(k)
    best = bands[0]
    assert best.stable and 0 < best.dissipation
    # It beats the straight cylinder (H^2/2) and sliding on the disk itself (H/3).
    assert best.dissipation <= min(k**2 / 2, k / 3) * (1 + 1e-12)
    assert all(x.dissipation >= best.dissipation for x in bands)
    if best.kind == "open":
        assert 0 < best.R_c < 1 and best.h_top == k and 0 < best.deficit < 1
    else:
        assert best.R_c == 0 and 0 < best.h_top < k
    # Below the coexistence region the minimum is open, above it closed.
    if k < 0.69:
        assert best.kind == "open" and len(bands) == 1
    if k > 0.75:
        assert best.kind == "closed" and len(bands) == 1
