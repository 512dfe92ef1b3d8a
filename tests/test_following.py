"""Bands followed into a nearby cell (eulag.methods.continuation.Following): each root of the least
bands' pieces polished by Newton from the nearby search's, no search, as a fit's sensitivities use
them; the followed bands are the ones a search of the cell finds, and a root that does not continue
(past a fold) sends the cell to the search."""
import math

import numpy as np
import pytest

import eulag
from eulag.data import fit as fitting
from eulag.data import measurements
from eulag.data.predict import CellSpec
from eulag.methods import reverse
from eulag.model import Cell
from eulag.search import candidates
from eulag.tools import following_bench

RTOL = 1e-12

#: The benchmark's cells, and a Couette cell whose least wall band is constrained (no index).
CELLS = dict(following_bench.CELLS, **{
    "Couette, a constrained wall band least": dict(H=0.5, layers=((0.2, 2.0),), inner_radius=0.7, wall_friction=0.9)})
nudged, least_of_each_kind = following_bench.nudged, following_bench.least_of_each_kind


@pytest.mark.parametrize("scene", CELLS)
@pytest.mark.parametrize("eps", following_bench.STEPS)      # a fit's sensitivity steps, h and -h/2
def test_a_followed_band_is_the_band_a_search_finds(scene, eps):
    base = reverse._candidates(Cell(**CELLS[scene]), RTOL)
    cell = Cell(**nudged(CELLS[scene], eps))
    followed = reverse._candidates(cell, RTOL, follow=base.search)
    searched = reverse._candidates(cell, RTOL)
    assert followed.stats.method.endswith("(followed)")
    # every shot counted, and a small share of a search's
    assert 0 < followed.stats.shots <= searched.stats.shots / 8 or (followed.stats.shots == 0 and not base.search.least)
    assert {kind for kind, _ in base.search.least} == set(least_of_each_kind(searched.bands))
    # each kind's least band a minimum may return, and its least stable one (a stable branch's)
    for indices in ((0, None), (0,)):
        got, want = least_of_each_kind(followed.bands, indices), least_of_each_kind(searched.bands, indices)
        assert set(got) == set(want)
        for kind, band in got.items():
            ref = want[kind]
            assert (len(band.segments), len(band.crossings)) == (len(ref.segments), len(ref.crossings))
            assert abs(band.R_c - ref.R_c) < 1e-10 and abs(band.h_top - ref.h_top) < 1e-10
            assert abs(band.dissipation - ref.dissipation) < 1e-10 * ref.dissipation
            # and its profile: the radius at heights inside it
            h = np.linspace(0.05, 0.95, 7) * (band.H if kind == "open" else band.h_top)
            assert np.max(np.abs(band.radius(h) - ref.radius(h))) < 1e-9


def test_solve_through_a_follower_gives_the_searched_band():
    run = eulag.Continuation()
    args = CELLS["two layers, a lid and an open band"]
    eulag.solve(Cell(**args), continuation=run)
    follower = run.follower()
    cell = Cell(**nudged(args, 1e-3))
    band = eulag.solve(cell, continuation=follower)
    ref = eulag.solve(cell)
    assert (follower.followed, follower.cold) == (1, 0)
    assert band.kind == ref.kind and band.deflected == ref.deflected
    assert abs(band.dissipation - ref.dissipation) < 1e-10 * ref.dissipation
    assert band.stats.shots < ref.stats.shots / 8


def _open_fold(layers):
    """The height past which the open band of the cell with ``layers`` is gone (bisection on searches)."""
    has = lambda H: any(b.kind == "open" for b in reverse._candidates(Cell(H, layers=layers), RTOL).bands)
    a, b = 0.74, 0.78
    assert has(a) and not has(b)
    while b - a > 1e-6:
        m = 0.5 * (a + b)
        a, b = (m, b) if has(m) else (a, m)
    return a


def test_past_a_fold_the_band_is_not_followed_and_the_cell_is_searched():
    layers = ((0.3, 0.95),)
    fold = _open_fold(layers)
    base = reverse._candidates(Cell(fold - 2e-4, layers=layers), RTOL)
    assert ("open", "least") in base.search.least
    past = Cell(fold + 1e-4, layers=layers)
    got, spent = candidates.followed_candidates(past, RTOL, base.search)
    assert got is None and spent[0] > 0                   # tried, and its shots counted
    run = eulag.Continuation()
    run.record = base.search
    follower = run.follower()
    band = eulag.solve(past, continuation=follower)
    assert (follower.followed, follower.cold) == (0, 1)
    ref = eulag.solve(past)
    assert band.kind == ref.kind == "closed" and abs(band.h_top - ref.h_top) < 1e-12
    assert band.stats.shots > spent[0]                    # the search's shots and the attempt's


def test_a_followed_root_is_newton_from_the_nearby_one_and_stops_at_a_fold():
    fam = candidates.Family("open", params=np.linspace(0.0, 1.0, 11), value=np.zeros(11), slope=np.ones(11))
    calls = []

    def line(p):
        calls.append(p)
        return math.tanh(p - 0.4123), 1.0 / math.cosh(p - 0.4123) ** 2
    root = candidates._followed_root(line, 0.41, fam)
    assert abs(root - 0.4123) < 1e-15 and calls[0] == 0.41
    # a pair of roots (a fold's): each nearby root continues to its own
    pair = lambda p: ((p - 0.5) ** 2 - 1e-4, 2 * (p - 0.5))
    assert abs(candidates._followed_root(pair, 0.495, fam) - 0.49) < 1e-15
    assert abs(candidates._followed_root(pair, 0.512, fam) - 0.51) < 1e-15
    # the pair annihilated: Newton steps over the turning point (F' changes sign), not followed
    gone = lambda p: ((p - 0.5) ** 2 + 1e-4, 2 * (p - 0.5))
    assert candidates._followed_root(gone, 0.492, fam) is None
    assert candidates._followed_root(gone, 0.51, fam) is None
    # a root that runs beyond the nearby root's second scan neighbours is another root
    far = lambda p: (p - 0.75, 1.0)
    assert candidates._followed_root(far, 0.41, fam) is None


def _model(spec, free, rows):
    table = measurements.read(rows)
    return fitting._Model(table, spec, free, "global", None)


#: Fresh cells of a fit: two layers (mu_2 and its height free), a Couette cell (the wall's friction).
FITS = {
    "two layers": (CellSpec(layers=((0.27, 0.63),)), ["layer_mu_1", "layer_height_1"],
                   [(H, f * H, 0.9, 0.01) for H in (0.37, 0.52, 0.66) for f in (0.3, 0.7)]),
    "Couette": (CellSpec(Rs=85.0, inner_radius=65.0, wall_friction=0.57), ["wall_friction"],
                [(H, f * H, 80.0, 0.5) for H in (58.0, 66.0, 77.0) for f in (0.05, 0.15)]),
}


@pytest.mark.parametrize("name", FITS)
def test_the_fits_followed_sensitivities_are_its_searched_differences(name):
    spec, free, rows = FITS[name]
    model = _model(spec, free, rows)
    theta = np.array([fitting.value_of(spec, n) for n in free])
    scales = np.abs(theta)
    box = [fitting.default_bounds(spec, n, model.table) for n in free]
    followed = fitting.sensitivities(model.near(theta), theta, scales, box)
    assert model.followed > 0 and model.searched_in_followed == 0        # every band followed
    searched = fitting.sensitivities(lambda t: model.radii(t)[0], theta, scales, box)
    assert np.all(np.abs(searched) > 0)                                 # every row moves with every parameter
    assert np.max(np.abs(followed - searched) / np.abs(searched)) < 1e-6


def test_a_fit_with_followed_sensitivities_is_the_fit_with_searched_ones(monkeypatch):
    """The values agree to 1e-7 relative and the errors to 1e-4 with the same fit whose
    sensitivities search every cell (the code before the bands were followed)."""
    rows = []
    for i, H in enumerate((0.38, 0.51, 0.64)):
        band = eulag.solve(H, layers=((0.22, 0.7),))
        for j, f in enumerate((0.25, 0.55, 0.8)):
            rows.append((H, f * H, float(band.radius(f * H)) + 0.002 * math.sin(3 * i + j), 0.002))
    fitted = eulag.fit(rows, ["layer_mu_1"], layers=((0.22, 1.0),))
    assert fitted.followed_evaluations > 0 and fitted.as_dict()["followed_evaluations"] == fitted.followed_evaluations
    monkeypatch.setattr(fitting._Model, "near", lambda self, theta: (lambda t: self.radii(t)[0]))
    searched = eulag.fit(rows, ["layer_mu_1"], layers=((0.22, 1.0),))
    assert searched.followed_evaluations == 0
    value, ref = fitted.params["layer_mu_1"], searched.params["layer_mu_1"]
    assert abs(value - ref) < 1e-7 * abs(ref) and abs(value - 0.7) < 0.05
    assert abs(fitted.errors["layer_mu_1"] - searched.errors["layer_mu_1"]) < 1e-4 * searched.errors["layer_mu_1"]


def test_the_following_benchmarks_rows_say_what_was_measured():
    found = following_bench.rows(repeats=1)
    assert [r[0] for r in found] == [f"{label} ({eps:+g})" for label in following_bench.CELLS
                                     for eps in following_bench.STEPS]
    for label, t_search, t_follow, n_search, n_follow, diff in found:
        assert t_search > 0 and t_follow > 0, label
        assert 0 < n_follow < n_search / 8, label           # every shot counted, few of a search's
        assert diff < 1e-10, label
