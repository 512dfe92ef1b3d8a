"""A run of nearby cells (eulag.Continuation): each search starts from the last one's, and finds
what a cold search of the same cell finds, along walks through every scene that continues."""
import numpy as np
import pytest

import eulag
from eulag.methods import reverse
from eulag.methods.continuation import Continuation
from eulag.model import Cell
from eulag.search import candidates, scan_round


def _signature(result):
    """The extremals of a search, comparable: (kind, stretches, crossings, index) and where they end."""
    return sorted(((b.kind, len(b.segments), len(b.crossings), b.morse_index), b.R_c, b.h_top, b.dissipation)
                  for b in result.bands)


def assert_same_extremals(warm, cold, where):
    a, b = _signature(warm), _signature(cold)
    assert [x[0] for x in a] == [x[0] for x in b], where
    for (_, r1, h1, d1), (_, r2, h2, d2) in zip(a, b):
        assert abs(r1 - r2) < 1e-10 and abs(h1 - h2) < 1e-10 and abs(d1 - d2) < 1e-10 * d2, where


#: Walks through the scenes: a cell at each step (the steps 1-2 % of a parameter's scale).
WALKS = {
    "two layers, interface rising": lambda i: Cell(0.5, layers=((0.05 + 0.004 * i, 0.5),)),
    "two layers, deflecting, H rising": lambda i: Cell(0.43 * (1 + 0.015 * i), layers=((0.17, 2.3),)),
    "three layers under a load, one friction falling": lambda i: Cell(
        0.61, surcharge=0.17, layers=((0.13, 0.7), (0.29, 1.9 * (1 - 0.01 * i)), (0.41, 0.8))),
    "two layers, the load growing": lambda i: Cell(0.45, surcharge=0.3 * (1 + 0.02 * i), layers=((0.2, 0.6),)),
    "Couette, the wall's friction growing": lambda i: Cell(0.5, inner_radius=0.6, wall_friction=0.3 + 0.012 * i),
    "Couette, H rising": lambda i: Cell(0.6 + 0.02 * i, inner_radius=65 / 85, wall_friction=0.6),
    "Couette with a layer": lambda i: Cell(0.5 + 0.01 * i, layers=((0.25, 1.5),), inner_radius=0.5, wall_friction=0.7),
    "Janssen's pressure with a layer": lambda i: Cell(0.5 + 0.01 * i, layers=((0.25, 0.6),), janssen_length=0.5),
}


def walk(make, steps):
    """Every step searched warm (from the last step's search) and cold; (warm starts, steps)."""
    record, warm_starts = None, 0
    for i in range(steps):
        cell = make(i)
        cold = candidates.layered_candidates(cell, 1e-12)
        warm = candidates.layered_candidates(cell, 1e-12, warm=record)
        assert_same_extremals(warm, cold, f"step {i}: {cell.describe()}")
        warm_starts += warm.stats.method == "reverse (warm)"
        record = warm.search
    return warm_starts


@pytest.mark.parametrize("scene", WALKS)
def test_a_warm_search_finds_what_a_cold_one_finds(scene):
    steps = 5
    warm_starts = walk(WALKS[scene], steps)
    # the certificate held where the cells were near (a walk that always fell back would pass unseen)
    assert warm_starts >= steps - 2


@pytest.mark.slow
@pytest.mark.parametrize("scene", WALKS)
def test_a_warm_search_finds_what_a_cold_one_finds_along_long_walks(scene):
    assert walk(WALKS[scene], 30) >= 26


@pytest.mark.slow
@pytest.mark.parametrize("contrast", [0.25, 0.5, 2.0, 4.0])
def test_a_layer_maps_row_of_warm_searches_is_its_cold_searches(contrast):
    H = 0.5
    assert walk(lambda i: Cell(H, layers=((H * (0.1 + 0.008 * i), contrast),)), 100) >= 95


def test_the_warm_search_finds_the_pair_a_fold_brings():
    """Janssen's cupola pair is born between H = 0.5785 and 0.579 (lambda = R_s/2): the warm search
    from the cell before, which has no cupola, finds both."""
    record = None
    for H in (0.5780, 0.5785, 0.5790, 0.5795):
        cell = Cell(H, janssen_length=0.5)
        warm = candidates.layered_candidates(cell, 1e-12, warm=record)
        assert_same_extremals(warm, candidates.layered_candidates(cell, 1e-12), H)
        record = warm.search
        if H >= 0.579:
            assert warm.stats.method == "reverse (warm)"
            assert sum(b.kind == "closed" for b in warm.bands) == 2


def test_a_cell_that_is_not_near_is_searched_cold():
    record = candidates.layered_candidates(Cell(0.5, layers=((0.25, 0.5),)), 1e-12).search
    for far in (Cell(0.55, layers=((0.25, 0.5),)), Cell(0.5, layers=((0.25, 0.54),)),
                Cell(0.5, layers=((0.25, 0.5), (0.4, 1.2))), Cell(0.5, surcharge=0.1, layers=((0.25, 0.5),))):
        assert not candidates.is_near(record, far, ("open", "closed"))
        assert candidates.layered_candidates(far, 1e-12, warm=record).stats.method == "reverse"
    near = Cell(0.51, layers=((0.26, 0.51),))
    assert candidates.is_near(record, near, ("open", "closed"))


def test_a_warm_scan_the_certificate_does_not_clear_runs_cold_and_counts_both(monkeypatch):
    """Where the slope bound of a warm scan keeps an interval unclear through its rounds (here made
    to), the cold search runs, and the search's stats count the warm attempt's shots too."""
    a, b = Cell(0.5, layers=((0.25, 2.0),)), Cell(0.505, layers=((0.252, 2.0),))
    record = candidates.layered_candidates(a, 1e-12).search
    cold = candidates.layered_candidates(b, 1e-12)
    real, real_round = candidates._uncertain, scan_round.family_round

    def never_clear(fam, breaks=(), floor=None):
        found = real(fam, breaks, floor)
        return found + [0.5 * (fam.params[0] + fam.params[1])] if floor is not None and fam.name == "open" else found

    def never_clear_compiled(fam, params, value, slope, breaks, unclear_too, edges_too, edge_points, fractions,
                             near=None, grid=None, narrow=0.0):
        got = real_round(fam, params, value, slope, breaks, unclear_too, edges_too, edge_points, fractions, near,
                         grid, narrow)
        if got is None or near is None or fam.name != "open" or not unclear_too:
            return got
        extra = [0.5 * (got[0][0] + got[0][1])]
        return got[:3] + (got[3] + extra, got[4] + extra)
    monkeypatch.setattr(candidates, "_uncertain", never_clear)
    monkeypatch.setattr(scan_round, "family_round", never_clear_compiled)
    fallback = candidates.layered_candidates(b, 1e-12, warm=record)
    monkeypatch.undo()
    assert fallback.stats.method == "reverse"
    assert_same_extremals(fallback, cold, "fallback")
    assert fallback.stats.shots > cold.stats.shots + 20


def test_the_nearby_scans_curvature_flags_a_dip_the_coarse_grid_steps_over():
    """F with a narrow dip through zero between two coarse scan points, flat at both: the coarse
    points' own curvature bound clears the interval (it cannot see the dip); the nearby cell's
    dense scan of the same family, whose F' varies fast in the dip, makes the bound flag it."""
    def family(p):
        F = 0.5 - 0.6 * np.exp(-((p - 0.503) / 0.004) ** 2)
        dF = 0.6 * np.exp(-((p - 0.503) / 0.004) ** 2) * 2 * (p - 0.503) / 0.004 ** 2
        fam = candidates.Family("open")
        fam.add(p, F, dF)
        return fam
    coarse = family(np.array([0.0, 0.2, 0.4, 0.45, 0.55, 0.6, 0.8, 1.0]))
    dense = family(np.linspace(0.0, 1.0, 401))
    assert candidates._uncertain(coarse) == []
    flagged = candidates._uncertain(coarse, floor=candidates._near_curvature(dense, (), ()))
    assert any(abs(x - 0.5) < 1e-12 for x in flagged) and all(0.4 < x < 0.6 for x in flagged)


def test_the_nearby_curvature_leaves_out_what_moves_with_the_cell():
    """Next to a kink, an edge of the landed range and a moved end of the range the nearby scan's
    divided differences count for nothing (they move with the cell)."""
    p = np.linspace(0.0, 1.0, 101)
    fam = candidates.Family("closed")
    value = np.where(p < 0.7, 1.0 + p, np.nan)                  # lands below 0.7 only
    fam.add(p, value, np.where(p < 0.3, 1.0, 3.0) * np.isfinite(value))
    q, dd = candidates._near_curvature(fam, kinks=(0.3,), ends=(1.0,))
    window = candidates.FEATURE_WINDOW * 1.0
    for b in (0.3, 0.695, 1.0):
        near = (q[1:] >= b - window) & (q[:-1] <= b + window)
        assert np.all(np.isnan(dd[near]))
    assert np.all(dd[(q[1:] < 0.27)] == 0.0)


def test_solve_takes_a_continuation_and_counts_its_searches():
    run = Continuation()
    bands = [eulag.solve(0.5, layers=((f * 0.5, 0.5),), continuation=run) for f in np.linspace(0.3, 0.34, 4)]
    assert (run.warm, run.cold) == (3, 1)
    assert [b.stats.method for b in bands] == ["reverse"] + ["reverse (warm)"] * 3
    reverse.layered_candidates.cache_clear()
    for f, band in zip(np.linspace(0.3, 0.34, 4), bands):
        cold = eulag.solve(0.5, layers=((f * 0.5, 0.5),))
        assert (band.kind, band.R_c, band.h_top) == pytest.approx((cold.kind, cold.R_c, cold.h_top), abs=1e-11)
    # extremals too, and the plain Couette cell's wall family
    run = Continuation()
    for mu_w in (0.5, 0.51, 0.52):
        got = eulag.extremals(85.0, Rs=85.0, inner_radius=65.0, wall_friction=mu_w, continuation=run)
        want = eulag.extremals(85.0, Rs=85.0, inner_radius=65.0, wall_friction=mu_w)
        assert [(b.kind, round(b.R_c, 9), round(b.h_top, 9)) for b in got] == \
            [(b.kind, round(b.R_c, 9), round(b.h_top, 9)) for b in want]
    assert run.warm == 2
    with pytest.raises(ValueError, match="continuation"):
        eulag.solve(0.5, layers=((0.25, 0.5),), continuation="yes")


def test_a_layer_maps_cells_are_independent_solves():
    rows = eulag.branches.layer_map(0.5, [0.5, 2.0], [0.3, 0.31, 0.32, 0.33])
    assert sum(band.stats.method == "reverse (warm)" for *_, band in rows) >= 5
    reverse.layered_candidates.cache_clear()
    for m, f, behaviour, band in rows:
        alone = eulag.solve(0.5, layers=((f * 0.5, m),))
        assert behaviour == eulag.branches.band_behaviour(alone)
        assert (band.kind, band.R_c, band.h_top, band.dissipation) == pytest.approx(
            (alone.kind, alone.R_c, alone.h_top, alone.dissipation), abs=1e-11)
