"""A band is a function: its dense profile (eulag.model.profile) against an independent
re-integration of the Euler-Lagrange equation upward from the band's foot, on every scene."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import eulag
from eulag.model import profile
from eulag.shots import compiled


def graph_rhs(h, y, top):
    """The Euler-Lagrange equation of r^2 sqrt(1 + r'^2) (top - h) as a graph r(h), written here by
    hand (not the generated arc-length system): r'' = (1 + r'^2)(2 w + r r')/(r w), w = top - h."""
    r, p = y
    w = top - h
    return [p, (1 + p * p) * (2 * w + r * p) / (r * w)]


def foot_slope(band, top):
    """The slope r'(0) with which the graph form from (R_s, 0) meets the band at a small height h_1:
    the band at its foot (the profile's own slope there, one-sided, is good to only about 1e-10)."""
    h1 = 0.01 * band.h_top / band.Rs
    target = band.radius(h1 * band.Rs) / band.Rs
    miss = lambda p: solve_ivp(graph_rhs, (0.0, h1), [1.0, p], method="DOP853", rtol=1e-13, atol=1e-15,
                               args=(top,)).y[0, -1] - target
    guess = band._dense().foot_slope()
    return brentq(miss, guess - 1e-6 * abs(guess), guess + 1e-6 * abs(guess), xtol=1e-16, rtol=1e-15)


def reintegrated(band, heights):
    """r at ``heights`` by integrating from the foot (R_s, 0) with the band's foot slope, refracting
    by Snell's law (mu sin a continuous, sin a = r'/sqrt(1 + r'^2)) at every interface crossed."""
    cell = band.cell
    Rs = band.Rs
    top = (cell.H + cell.surcharge) / Rs
    interfaces = [(h / Rs, mu) for h, mu in cell.layers]
    y, h, mu = [1.0, foot_slope(band, top)], 0.0, 1.0
    out = {}
    stops = sorted({float(x) for x in heights / Rs} | {hk for hk, _ in interfaces if hk < max(heights) / Rs})
    for target in stops:
        if target > h:
            sol = solve_ivp(graph_rhs, (h, target), y, method="DOP853", rtol=1e-13, atol=1e-15, args=(top,))
            y, h = list(sol.y[:, -1]), target
        out[target] = y[0] * Rs
        for hk, mu_above in interfaces:
            if hk == target:                     # Snell's law, from the band's own side below
                sin_b = y[1] / math.sqrt(1 + y[1] ** 2)
                sin_a = mu * sin_b / mu_above
                y, mu = [y[0], sin_a / math.sqrt(1 - sin_a ** 2)], mu_above
    return np.array([out[float(x) / Rs] for x in heights])


SCENES = {
    "plain open": (0.43, {}, "open"),
    "plain closed": (1.3, {}, "closed"),
    "two layers": (0.52, dict(layers=((0.25, 0.5),)), "open"),
    "three layers": (0.83, dict(layers=((0.2, 1.5), (0.5, 0.7))), None),
    "loaded": (0.31, dict(surcharge=0.5), "open"),
    "loaded cupola": (1.1, dict(surcharge=0.3), "closed"),
    "Couette": (0.47, dict(inner_radius=0.6, wall_friction=0.5), "open"),
    "Couette wall band": (0.8, dict(inner_radius=65 / 85, wall_friction=0.6), "wall"),
}


@pytest.mark.parametrize("Rs", [1.0, 95.0])
@pytest.mark.parametrize("scene", SCENES)
def test_the_profile_is_the_band_an_independent_integration_finds(scene, Rs):
    H, kwargs, kind = SCENES[scene]
    found = [b for b in eulag.extremals(H, **kwargs) if kind is None or b.kind == kind]
    assert found, scene
    for unit in found:
        band = unit.scaled(Rs)
        # below the top end, where the graph form is well conditioned (r' finite, w > 0)
        top = band.h_top * (0.9 if band.kind == "open" and not band.surcharge else 0.8)
        if band.segments:                        # the graph form holds below the first stretch
            top = min(top, 0.95 * band.segments[0].height)
        heights = np.linspace(0.0, top, 41)[1:]
        expected = reintegrated(band, heights)
        got = band.radius(heights)
        np.testing.assert_allclose(got, expected, rtol=1e-10, err_msg=f"{scene}, {band.kind}")
        # one height at a time gives the same numbers as all at once
        assert [band.radius(x) for x in heights[::8]] == list(got[::8])


def test_radius_is_vectorised_and_keeps_the_shape():
    band = eulag.solve(0.37)
    heights = np.linspace(0.0, band.H, 12).reshape(3, 4)
    got = band.radius(heights)
    assert got.shape == (3, 4)
    assert got[0, 0] == pytest.approx(1.0, abs=1e-14) and got[-1, -1] == pytest.approx(band.R_c, rel=1e-12)
    assert isinstance(band.radius(0.1), float)


def test_a_stretch_along_an_interface_is_exact():
    lid = next(b for b in eulag.extremals(0.5, layers=((0.25, 2.0),)) if b.segments)
    stretch = lid.segments[0]
    # at the interface the band is where it arrives from below
    assert lid.radius(stretch.height) == stretch.r_from
    # along the stretch the curve is the straight line at the interface's height
    t = np.linspace(0.0, 1.0, 20001)
    r, h = lid.point(t)
    on = h == stretch.height
    assert np.count_nonzero(on) > 10
    assert np.all((r[on] <= stretch.r_from + 1e-15) & (r[on] >= stretch.r_to - 1e-15))


def test_a_piece_that_bends_fast_at_its_end_is_halved_until_it_is_resolved():
    # the loaded open saddle next to the axis: its curvature grows like 1/R_c towards the surface
    saddle = min((b for b in eulag.extremals(0.3, surcharge=0.5) if b.kind == "open"), key=lambda b: b.R_c)
    assert saddle.kind == "open" and saddle.R_c < 0.05
    dense = saddle._dense()
    assert dense.error <= profile.TOLERANCE * 2
    r, h = saddle._curve(np.linspace(0.0, 1.0, 3001))
    rr, hh = dense.point(np.linspace(0.0, 1.0, 3001))
    assert np.max(np.abs(rr - r)) < 1e-12 and np.max(np.abs(hh - h)) < 1e-12


@pytest.mark.parametrize("scene", ["two layers", "loaded", "Couette wall band"])
def test_the_numpy_path_reads_the_same_profile(scene, monkeypatch):
    """Without numba the profile comes from scipy's DOP853 dense output, with numba from the compiled
    shot's steps: the same band to the shots' accuracy."""
    from eulag.shots import compiled
    H, kwargs, kind = SCENES[scene]
    heights = None
    radii = []
    for on in (True, False):
        monkeypatch.setattr(compiled, "ENABLED", on)
        band = next(b for b in eulag.extremals(H, **kwargs) if b.kind == kind)
        heights = np.linspace(0.0, 0.8 * band.h_top, 30) if heights is None else heights
        radii.append(band.radius(heights))
    np.testing.assert_allclose(radii[0], radii[1], rtol=1e-11, atol=0)


@pytest.mark.parametrize("Rs", [1.0, 95.0])
@pytest.mark.parametrize("H, load", [(0.31, 0.5), (0.05, 0.01), (1.1, 0.3), (1.5, 0.5)])
def test_a_loaded_solves_band_is_read_from_its_last_graph_shot(H, load, Rs, monkeypatch):
    """eulag.solve finds a loaded cell's band by Newton on graph shots; its profile is those shots'
    last one's steps (nothing shot again: a FreeEndShot here would fail the test), and it is the
    band an independent re-integration from its foot finds."""
    from eulag.shots import compiled, free_ends
    if not compiled.enabled():
        pytest.skip("the numpy path's graph shots keep no steps (its profile is shot again)")
    band = eulag.solve(H * Rs, Rs=Rs, surcharge=load * Rs)
    assert band.stats.method == "reverse (graph)"

    def no_shot(*args, **kwargs):
        raise AssertionError("the profile was shot again")
    monkeypatch.setattr(free_ends.FreeEndShot, "__post_init__", no_shot)
    heights = np.linspace(0.0, 0.8 * band.h_top, 41)[1:]
    np.testing.assert_allclose(band.radius(heights), reintegrated(band, heights), rtol=1e-10)
    # the samples run from the foot to the free end, the heights rising along the curve
    assert (band.r[0], band.h[0]) == (band.Rs, 0.0) and band.h[-1] == band.h_top
    r, h = band.point(np.linspace(0.0, 1.0, 4001))
    assert np.all(np.diff(h) >= 0) and abs(r[-1] - (band.R_c if band.kind == "open" else 0.0)) < 1e-9 * Rs
    # t is close to the arc-length fraction (each step's share its chord)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(h)))])
    assert np.max(np.abs(arc / arc[-1] - np.linspace(0.0, 1.0, 4001))) < 2e-3


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_the_scale_free_table_is_the_shots_dense_output(kind):
    """The cached scale-free shot's steps rewritten as monomials (what a plain band's samples read)
    give its DOP853 dense output, checked against scipy's own interpolant."""
    from eulag.shots.scale_free import scale_free_shot
    shot = scale_free_shot(kind)
    nodes = np.asarray(shot.sol.ts)
    s = (nodes[:-1, None] + np.diff(nodes)[:, None] * np.array([0.0, 0.1, 0.37, 0.5, 0.81, 1.0])).ravel()
    expected = shot.sol(s)[:2]                                  # six points on every step
    got = np.array(shot.table()(s))
    assert np.all(np.abs(got - expected) <= 2e-15 * np.maximum(1.0, np.abs(expected)))


@pytest.mark.parametrize("scene", SCENES)
def test_the_samples_are_the_dense_profile(scene):
    """band.h and band.r lie on the dense profile that band.radius reads, on every scene: read off it
    (the same bits) where the band's pieces come as polynomials, which they do for the solve's band
    of each scene here; else from the pieces, to the profile's tolerance."""
    H, kwargs, kind = SCENES[scene]
    for band in eulag.extremals(H, **kwargs) + [eulag.solve(H, **kwargs)]:
        h, r = band.h, band.r
        assert h.size == eulag.model.cell.PROFILE_POINTS
        t = np.linspace(0.0, 1.0, h.size)
        read = "dense" in band._samples                 # the samples were read off the profile
        rr, hh = band._dense().point(t[1:-1])
        if read:
            assert np.array_equal(r[1:-1], rr) and np.array_equal(h[1:-1], hh), scene
        np.testing.assert_allclose(r[1:-1], rr, rtol=0, atol=1e-12)
        np.testing.assert_allclose(h[1:-1], hh, rtol=0, atol=1e-12)
        if band.kind in ("open", "closed") and not band.segments:
            inside = (h > 0) & (h < 0.8 * band.h_top)
            np.testing.assert_allclose(band.radius(h[inside]), r[inside], rtol=1e-12)


@pytest.mark.skipif(not compiled.enabled(), reason="the stored steps are the compiled shots'")
def test_a_solve_lays_out_the_band_it_returns_and_a_run_of_cells_none_until_read():
    """A layered band is laid out from its shot's stored steps: a solve does it for the band it
    returns (its first band.h reads samples only), a run of cells (a map's) only when a band is
    read, and then to the same samples, bit for bit; the search's other bands wait until read."""
    from eulag.methods import reverse
    from eulag.shots import common
    cell = dict(layers=((0.25, 0.5),))
    reverse.layered_candidates.cache_clear()
    band = eulag.solve(0.5, **cell)
    assert isinstance(band._curve, common._StoredSteps) and band._curve.curve is not None
    reverse.layered_candidates.cache_clear()
    others = [b for b in eulag.extremals(0.7, layers=((0.35, 1.2),)) if isinstance(b._curve, common._StoredSteps)]
    assert len(others) >= 2 and all(b._curve.curve is None for b in others)
    reverse.layered_candidates.cache_clear()
    followed = eulag.solve(0.5, continuation=eulag.Continuation(), **cell)
    assert followed._curve.curve is None
    assert followed.h.tobytes() == band.h.tobytes() and followed.r.tobytes() == band.r.tobytes()
    assert followed._curve.curve is not None


#: Cupolas of every scene whose apex is a series piece: plain (the series inside and beyond the
#: hand-over), loaded (found by graph shots), layered.
CUPOLAS = {"plain": (1.3, {}), "plain, apex series only": (3.0, {}), "loaded": (0.9, dict(surcharge=3.0)),
           "two layers": (0.9, dict(layers=((0.45, 0.5),)))}


@pytest.mark.parametrize("scene", CUPOLAS)
def test_a_cupolas_radius_up_to_its_apex_is_the_series_it_ends_on(scene):
    """Near its apex a cupola is the closed series; its radius there, solved pointwise from the
    series by brentq (no profile involved), against band.radius up to the apex itself, where
    r(h) turns (dr/dh grows without bound: an error e in the profile's h shows as e dr/dh in r)."""
    from eulag.equations import _rhs
    from eulag.shots.free_ends import series_point
    H, kwargs = CUPOLAS[scene]
    band = min((b for b in eulag.extremals(H, **kwargs) if b.kind == "closed"), key=lambda b: b.dissipation)
    curve = band._curve
    while hasattr(curve, "resolved"):     # (the numpy path's band is shot densely once drawn, laid out then)
        curve = curve.resolved()
    apex = curve.pieces[-1][1]                             # the series piece: r = lam x, h = top - lam w(x)
    lam, top, x_from = apex.lam, apex.top, apex.x_from
    assert apex.x_to == 0.0 and top - lam == pytest.approx(band.h_top, abs=1e-14)
    w = lambda x: float(series_point("closed", x)[1])
    for k in range(1, 12):
        h = band.h_top * (1 - 10.0 ** -k)
        if top - lam * w(x_from) > h:                        # below the series piece
            continue
        x = brentq(lambda x: top - lam * w(x) - h, 0.0, x_from, xtol=1e-300, rtol=8.9e-16)
        delta = _rhs.closed_series_shape                        # w = 1 + delta: dh/dr = -delta'(x)
        dr_dh = 1e-6 * x / (delta(x * (1 + 1e-6)) - delta(x))
        assert abs(band.radius(h) - lam * x) <= 1e-12 + 1e-14 * abs(dr_dh), (scene, k)
    # the apex itself: the band's top end
    assert abs(band.radius(band.h_top)) <= 1e-12


@pytest.mark.parametrize("H", [0.05, 0.43, 1.3, 3.0])
def test_a_plain_bands_profile_is_its_scale_free_shot_and_series_read_as_they_are(H):
    """A plain band's dense profile reads the cached scale-free shot's own steps (cut at the band's
    foot, rewritten from it up, scaled) and the series piece every band of a kind shares (made once,
    scaled): it is the band's curve, each piece evaluated directly, to rounding (the series' shared
    quintics to within their tolerance), at H where the band crosses in the series (0.05: open; 3.0:
    closed) and beyond it."""
    for band in eulag.extremals(H):
        dense = band._dense()
        assert dense.error == 0.0                            # nothing sampled for this band
        t = np.linspace(0.0, 1.0, 4001)
        r, h = band._curve(t)
        rr, hh = dense.point(t)
        ode = t < band._curve.edges[1] if len(band._curve.pieces) > 1 else np.zeros(t.size, dtype=bool)
        scale = max(1.0, band.H)
        assert np.max(np.abs(rr - r)[ode], initial=0.0) <= 4e-15 * scale, (H, band.kind)
        assert np.max(np.abs(hh - h)[ode], initial=0.0) <= 4e-15 * scale, (H, band.kind)
        bound = profile.TOLERANCE * scale                 # the shared series' quintics, within the tolerance
        assert np.max(np.abs(rr - r)) <= bound and np.max(np.abs(hh - h)) <= bound, (H, band.kind)


def test_a_deflected_bands_profile_is_read_from_its_pieces_stored_steps(monkeypatch):
    """A deflected band's pieces were shot by the compiled shots, which keep their steps: its
    profile is laid out from them when first read (a shot here fails the test), and it is the band
    the numpy path gives, whose pieces are shot again densely."""
    from eulag.shots import compiled
    if not compiled.enabled():
        pytest.skip("the numpy path's pieces keep no steps (its profile is shot again)")
    cells = [(0.5, dict(layers=((0.25, 2.0),))),
             (0.61, dict(surcharge=0.17, layers=((0.13, 0.7), (0.29, 1.9), (0.41, 0.8))))]
    found = [(H, kwargs, b) for H, kwargs in cells for b in eulag.extremals(H, **kwargs) if b.segments]
    assert len(found) >= 2 and any(b.kind == "open" for _, _, b in found)     # with an upper piece, and a lid

    def no_shot(*args, **kwargs):
        raise AssertionError("a piece was shot again")
    t = np.linspace(0.0, 1.0, 301)
    with monkeypatch.context() as patch:
        patch.setattr(compiled, "shots", no_shot)
        read = [b.point(t) for _, _, b in found]
    monkeypatch.setattr(compiled, "ENABLED", False)
    for (H, kwargs, band), (r, h) in zip(found, read):
        again = next(b for b in eulag.extremals(H, **kwargs) if b.segments and b.kind == band.kind
                     and abs(b.dissipation - band.dissipation) < 1e-10)
        rr, hh = again.point(t)
        np.testing.assert_allclose(r, rr, rtol=0, atol=1e-11)
        np.testing.assert_allclose(h, hh, rtol=0, atol=1e-11)


#: Bands of every scene whose radii the compiled and the numpy Newton must give to the bit: a
#: stretch along an interface (the lid), cupolas read up to their apex, where r(h) turns and the
#: Newton leaves its interval (the safeguarded branch), and a loaded, a Couette and a Janssen band.
SAME_BITS_CELLS = [(0.5, {}), (1.2, {}), (0.5, dict(layers=((0.25, 0.5),))), (0.8, dict(layers=((0.5, 2.0),))),
                   (0.3, dict(surcharge=0.5)), (1.0, dict(layers=((0.4, 0.6),))),
                   (0.5, dict(inner_radius=0.6, wall_friction=0.5)), (0.6, dict(janssen_length=0.5))]


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled Newton needs numba")
def test_a_profiles_radii_are_the_same_bits_compiled_and_with_numpy(monkeypatch):
    """radius() reads with the compiled Newton once a process has loaded numba's kernels, and with
    numpy's before, and point() likewise: every band's radii and points must be the same either way,
    so that a band does not read differently for what else its process did.  Every extremal of each cell, at heights spread over
    the band and crowded at its top end (where the safeguarded branch runs)."""
    compiled.load()
    assert profile.compiled_radii is not None
    reached_safeguard = 0
    for H, kwargs in SAME_BITS_CELLS:
        for band in eulag.extremals(H, **kwargs):
            if not band._dense().graph:
                continue
            top = band.h_top / band.Rs
            h = np.concatenate([np.linspace(0.0, top, 257), top * (1 - np.logspace(-1, -15, 40))])
            fast = band._dense().radius(h)
            monkeypatch.setattr(profile, "compiled_radii", None)
            slow = band._dense().radius(h)
            monkeypatch.undo()
            assert np.array_equal(fast, slow), (H, kwargs, band.kind)
            # and its points (the samples, point()), at parameters in order and not
            t = np.concatenate([np.linspace(0.0, 1.0, 241), np.random.default_rng(7).uniform(0.0, 1.0, 50), [1.0]])
            fast = band._dense().point(t)
            monkeypatch.setattr(profile, "compiled_points", None)
            slow = band._dense().point(t)
            monkeypatch.undo()
            assert all(np.array_equal(a, b) for a, b in zip(fast, slow)), (H, kwargs, band.kind)
            # one height alone (the plain branch) and the apex alone (the safeguarded one)
            for alone in (h[100:101], h[-1:]):
                monkeypatch.setattr(profile, "compiled_radii", None)
                slow = band._dense().radius(alone)
                monkeypatch.undo()
                assert np.array_equal(band._dense().radius(alone), slow), (H, kwargs, band.kind)
            reached_safeguard += band.kind == "closed"
    assert reached_safeguard >= 3
    # a piece whose height is level at one point (h - 1/8 = (tau - 1/2)^3): Newton overshoots its
    # interval near it and the bracket's bisection runs, which no band above needed
    level = profile.Profile([(0.0, 1.0, lambda t: (1.0 + t, 0.125 + (t - 0.5) ** 3))])
    h = np.concatenate([np.linspace(0.0, 0.25, 101), 0.125 + np.logspace(-16, -2, 30), 0.125 - np.logspace(-16, -2, 30)])
    fast = level.radius(h)
    monkeypatch.setattr(profile, "compiled_radii", None)
    assert np.array_equal(fast, level.radius(h))
    assert np.max(np.abs(fast - (1.5 + np.cbrt(h - 0.125)))) < 1e-5     # (the cube root magnifies h's rounding)


def test_recentring_a_polynomial_is_the_exact_expansion():
    """profile.recentred (a Taylor shift in floats, then powers of the scale: how a step cut at a
    band's foot or the series cut at its hand-over is read) against the expansion of p(a + b v) in
    exact rationals, on random polynomials of the degrees the pieces have and cuts across [0, 1]."""
    from fractions import Fraction
    from math import comb
    rng = np.random.default_rng(11)
    for width in (5, 6, 8):
        for a, b in [(0.0, 1.0), (0.37, 0.63), (0.999, 0.001), (0.25, -0.25), (0.8, -0.8), (1e-9, 1 - 1e-9)]:
            c = rng.normal(size=(2, width))
            got = np.array(profile.recentred(c, a, b))
            for row, out in zip(c, got):
                exact = [sum(Fraction(row[k]) * comb(k, j) * Fraction(a) ** (k - j) * Fraction(b) ** j
                             for k in range(j, width)) for j in range(width)]
                size = sum(abs(float(x)) for x in row) + 1.0
                assert max(abs(float(e) - g) for e, g in zip(exact, out)) <= 4e-16 * width * size, (width, a, b)


def test_a_curves_shares_of_t_are_its_edges():
    """PiecewiseCurve.parts (what a band's profile is built on) gives the same shares, bit for bit,
    as the edges the curve itself is evaluated on, for one piece to ten."""
    from eulag.shots.common import PiecewiseCurve
    rng = np.random.default_rng(5)
    for count in range(1, 11):
        curve = PiecewiseCurve([(float(x), None) for x in rng.uniform(0.01, 3.0, count)])
        got = [(a, b) for a, b, _ in curve.parts()]
        assert got == [(float(curve.edges[i]), float(curve.edges[i + 1])) for i in range(count)], count


def _layer_pieces_in_numpy(trace, top):
    """The layers of a compiled dense shot's trace as polynomials, written in numpy from the
    continuous extension's definition (y = y_old + step K^T P(x), then read in v = 1 - x): what
    compiled.trace_layers must give, a layer at a time, highest first."""
    from eulag.model.profile import reversal
    from eulag.shots.refraction import _DP_DENSE
    out = []
    layers = trace[:, 18]
    for layer in np.unique(layers)[::-1]:
        rows = trace[layers == layer]
        if rows.shape[0] < 2:
            continue
        step = rows[1:, 3]
        keep = step > 0
        start, K, step = rows[:-1][keep], rows[1:][keep], step[keep]
        sigma = rows[0, 0] + np.concatenate([[0.0], np.cumsum(step)])
        polys = []
        for column, stages in ((1, slice(4, 11)), (2, slice(11, 18))):
            c = np.empty((step.size, 5))
            c[:, 0] = start[:, column]
            c[:, 1:] = step[:, None] * (K[:, stages] @ _DP_DENSE)
            polys.append(c @ reversal(5))
        c_h = -polys[1]
        c_h[:, 0] += top
        span = sigma[-1] - sigma[0]
        out.append(((sigma[-1] - sigma[1:])[::-1] / span, (step / span)[::-1],
                    np.stack([polys[0][::-1].T, c_h[::-1].T]),
                    float(np.sum(np.hypot(np.diff(rows[:, 1]), np.diff(rows[:, 2]))))))
    return out


@pytest.mark.skipif(not compiled.enabled(), reason="a dense shot's trace is the compiled kernel's")
def test_a_traces_layers_are_their_steps_continuous_extensions():
    """compiled.trace_layers (a layered band's pieces made in one call from its shot's trace)
    against the continuous extension written in numpy, on the traces (of one layer and of two) of
    every extremal of two-, three- and four-layer cells, a lid's among them: the same steps, shares
    and coefficients to rounding."""
    from eulag.shots import common
    from eulag.shots.refraction import _DP_DENSE, _REVERSED
    from eulag.methods import reverse
    reverse.layered_candidates.cache_clear()             # bands laid out afresh
    cells = [(0.51, dict(layers=((0.25, 0.5),))), (0.5, dict(layers=((0.25, 2.0),))),
             (0.84, dict(layers=((0.2, 1.5), (0.5, 0.7)))),
             (0.61, dict(surcharge=0.17, layers=((0.13, 0.7), (0.29, 1.9), (0.41, 0.8))))]
    traces = []
    original = compiled.trace_layers

    def keep(trace, *args):
        traces.append((trace.copy(), args[0]))
        return original(trace, *args)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(compiled, "trace_layers", keep)
        for H, kwargs in cells:
            for band in eulag.extremals(H, **kwargs):
                band.h
    assert len(traces) >= 5 and max(len(np.unique(t[:, 18])) for t, _ in traces) >= 2
    for trace, top in traces:
        got = original(trace, top, _DP_DENSE, _REVERSED)
        expected = _layer_pieces_in_numpy(trace, top)
        assert len(got) == len(expected)
        for (left, dt, coef, length), (left_e, dt_e, coef_e, length_e) in zip(got, expected):
            assert left.shape == left_e.shape and coef.shape == coef_e.shape
            np.testing.assert_allclose(left, left_e, rtol=0, atol=4e-16)
            np.testing.assert_allclose(dt, dt_e, rtol=4e-15, atol=0)
            np.testing.assert_allclose(coef, coef_e, rtol=0, atol=2e-15 * np.max(np.abs(coef_e)))
            assert abs(length - length_e) <= 1e-15 * length_e
