"""Accuracy against the independent mpmath reference (tests/reference.py, 30 digits)."""
import math

import pytest

import eulag
from eulag import reference

TOL = 1e-10
# H/R_s points spread over both branches, the coexistence region and the ends of the range.
OPEN_POINTS = [0.001, 0.01, 0.05, 0.15, 0.3, 0.45, 0.6, 0.7, 0.72, 0.74]
CLOSED_POINTS = [0.7, 0.72, 0.75, 1.2, 2.0, 10.0, 100.0]


def _check(kind, k, method=None):
    bands = [b for b in eulag.extremals(k, method=method) if b.kind == kind and b.stable]
    assert len(bands) == 1
    b = bands[0]
    guess = k / b.R_c if kind == "open" else 1.0 / (b.H - b.h_top)
    R_c, h_top, D = (float(v) for v in reference.band(kind, k, guess))
    assert abs(b.R_c - R_c) < TOL
    assert abs(b.h_top - h_top) < TOL
    assert abs(b.dissipation - D) < TOL
    return b, (R_c, h_top, D)


@pytest.mark.parametrize("k", OPEN_POINTS)
def test_open_band_matches_reference(k):
    _check("open", k)


@pytest.mark.parametrize("k", CLOSED_POINTS)
def test_closed_band_matches_reference(k):
    _check("closed", k)


def test_value_given_in_the_issue():
    # Issue 2: at H/R_s = 0.67144784912244625754, R_c/R_s = 0.67144784912244625754 and
    # D/R_s^4 = 0.19714324815845695107 (the reference here gives ...853317; both within 1e-10).
    b = eulag.solve(0.67144784912244625754)
    assert b.kind == "open"
    assert abs(b.R_c - 0.67144784912244625754) < TOL
    assert abs(b.dissipation - 0.19714324815845695107) < TOL


def test_small_height_deficit_without_cancellation():
    b = eulag.solve(1e-3)
    R_c = reference.band("open", "0.001", 1e-3)[0]
    exact = float(1 - R_c)
    assert abs(b.deficit / exact - 1) <= 1e-6
    assert math.isclose(exact, 0.5e-6, rel_tol=1e-5)       # ~ H^2 / (2 R_s^2)
