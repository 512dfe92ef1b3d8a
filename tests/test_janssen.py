"""Janssen's pressure through the solver: the head terms, the free-end series, and the bands
against an independent direct minimiser of the discretised functional (no equation, no shot)."""
import math

import mpmath as mp
import numpy as np
import pytest
import sympy as sp
from scipy.linalg import solve_banded

import eulag
from eulag.equations import _rhs, pressure
from eulag.methods import reverse
from eulag.model import heads
from eulag.shots import compiled, free_ends, pressure_ends, refraction


def _janssen(z, lam, h0=0.0):
    return lam + (h0 - lam) * np.exp(-z / lam)


# ----------------------------------------------------------------- the head terms and the series

def test_the_head_terms_are_sympys_janssen_head():
    assert pressure.janssen_terms_check() == [0, 0, 0]
    J = pressure.janssen_head()
    g = sp.diff(J, pressure.z) / J
    f = sp.lambdify((pressure.z, pressure.lam, pressure.h0), [J, g, sp.diff(g, pressure.z)], "mpmath")
    for lam, h0, z in [(0.25, 0.0, 0.3), (1.0, 0.4, 0.05), (1e4, 0.2, 0.7), (0.5, 0.9, 1.3)]:
        P, gg, dg = heads.janssen_terms(h0 + z, 1.0 / lam, h0)
        with mp.workdps(30):
            want = [float(v) for v in f(mp.mpf(z), mp.mpf(lam), mp.mpf(h0))]
        assert np.allclose([P, gg, dg], want, rtol=1e-13, atol=0)


def test_the_head_integral_is_the_quadrature_of_the_head():
    for lam, h0, a, b in [(0.25, 0.0, 0.0, 0.6), (1e3, 0.3, 0.35, 1.2), (0.7, 0.5, 0.9, 1.0)]:
        with mp.workdps(30):
            want = mp.quad(lambda w: lam + (h0 - lam) * mp.e ** (-(w - h0) / lam), [a, b])
        assert heads.janssen_head_integral(a, b, 1.0 / lam, h0) == pytest.approx(float(want), rel=1e-13)


def test_the_generated_head_form_is_the_hydrostatic_one_for_P_w():
    y = [0.8, 0.45, -1.1, 0.0, 0.3, -0.2, 0.7]
    w = y[1]
    assert np.allclose(_rhs.arc_rhs_heads_variational(0.0, y, w, 1 / w, -1 / w**2),
                       _rhs.arc_rhs_variational(0.0, y), rtol=1e-15, atol=1e-15)


def _open_residual(a, kappa, w):
    r, q = pressure_ends._poly(a, w), pressure_ends._dpoly(a, w)
    k = np.arange(2, a.size)
    r_ww = np.polyval((k * (k - 1) * a[2:])[::-1], w)
    _, g, _ = heads.janssen_terms(w, kappa, 0.0)
    return r_ww - (1 + q * q) * (2 / r - q * g)


def test_the_surface_series_solves_the_equation_and_is_the_plain_one_without_janssen():
    for R_c, kappa in [(0.9, 2.0), (0.6, 4.0), (1.0, 1e-3)]:
        a = pressure_ends.open_coefficients(R_c, kappa)
        assert a[1] == 0.0                                  # regular: r'(H) = 0 on a free surface
        for w in (0.05, 0.1, 0.2 * R_c):
            assert abs(_open_residual(a, kappa, w)) < 1e-12
    a = pressure_ends.open_coefficients(1.0, 0.0)
    for x in (0.1, 0.3):
        assert pressure_ends._poly(a, x) - 1.0 == pytest.approx(_rhs.open_series(x)[0], rel=1e-13)


def test_the_apex_series_solves_the_equation_and_is_the_plain_one_without_janssen():
    for u0, kappa, h0 in [(0.8, 1.5, 0.2), (0.3, 4.0, 0.0), (1.2, 0.5, 0.9)]:
        c, delta = pressure_ends.apex_coefficients(u0, kappa, h0)
        for rho in (0.05, 0.15):
            v = pressure_ends._poly(c, rho)
            v_r = pressure_ends._dpoly(c, rho)
            _, g, _ = heads.janssen_terms(u0 + pressure_ends._poly(delta, rho), kappa, h0)
            assert abs(v_r - (1 + v * v) * (g - 2 * v / rho)) < 1e-12
    c, delta = pressure_ends.apex_coefficients(1.0, 0.0, 0.0)
    assert pressure_ends._poly(delta, 0.5) == pytest.approx(_rhs.closed_series(0.5)[0], rel=1e-13)


def test_the_series_jacobi_field_is_the_derivative_along_the_family():
    """The complex step against central differences of the recursion."""
    d = 1e-6
    a = pressure_ends.open_coefficients(complex(0.9, 1e-30), 2.0).imag / 1e-30
    fd = (pressure_ends.open_coefficients(0.9 + d, 2.0) - pressure_ends.open_coefficients(0.9 - d, 2.0)) / (2 * d)
    assert np.allclose(a[:12], fd[:12], rtol=1e-7, atol=1e-9)
    c = pressure_ends.apex_coefficients(complex(0.8, 1e-30), 1.5, 0.2)[0].imag / 1e-30
    fd = (pressure_ends.apex_coefficients(0.8 + d, 1.5, 0.2)[0]
          - pressure_ends.apex_coefficients(0.8 - d, 1.5, 0.2)[0]) / (2 * d)
    assert np.allclose(c[:12], fd[:12], rtol=1e-7, atol=1e-9)


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loops need numba")
@pytest.mark.parametrize("cell", [eulag.Cell(0.6, janssen_length=0.5), eulag.Cell(0.9, janssen_length=1.0),
                                  eulag.Cell(0.3, janssen_length=0.25, surcharge=0.1),
                                  eulag.Cell(0.5, janssen_length=0.3, layers=((0.1, 1.6), (0.3, 0.7))),
                                  eulag.Cell(0.5, janssen_length=0.5, layers=((0.47, 1.3),))])
def test_a_scans_janssen_ends_set_all_at_once_are_pressure_ends(cell, monkeypatch):
    """start_states under Janssen's head sets a scan's ends in one compiled loop: each is
    FreeEndShot's start (PressureEnd's series, its handover halved at interfaces and its
    quadrature) to rounding, over every end a scan asks for, next to interfaces, the load and the
    floor included; the rest (an apex above the load, no handover) is left to FreeEndShot."""
    monkeypatch.setattr(compiled, "ENABLED", True)
    top = cell.H + cell.surcharge
    heads_w = [c[0] for c in refraction.interfaces(cell)]
    near = [top - w + d for w in heads_w + [top, cell.surcharge] for d in (-1e-9, 0.0, 1e-9, -0.01, 0.01)]
    worst, set_here = 0.0, 0
    for kind, params in (("open", np.linspace(0.01, 0.999, 60)),
                         ("closed", np.concatenate([np.linspace(-0.01, cell.H + 0.01, 80), near]))):
        got = free_ends.start_states(cell, kind, params)
        assert [p for p, _ in got] == [float(p) for p in params]
        for p, y0 in got:
            ref = free_ends.FreeEndShot(cell, kind, p, 1e-6, dense=False, integrate=False).y0
            if y0 is None:
                assert ref is None or (kind == "closed" and top - p < cell.surcharge), (kind, p)
                continue
            ref = np.array(ref)
            scale = np.maximum(np.abs(ref), 1e-3 * np.abs(ref).max())
            worst = max(worst, float(np.max(np.abs(np.array(y0) - ref) / scale)))
            set_here += 1
    assert set_here > 120
    assert worst < 1e-13


# ----------------------------------------------------------------- the independent minimiser

def _minimise(weight, n, length, y_start, guess, radius_is_y=True):
    """Newton on the exact gradient of sum weight * R**2 sqrt(1 + y'**2) d over the nodes of a
    graph y(t) with y(0) fixed, the far end free; R the midpoint of y (a band r(h)) or 1 - t (a
    cupola h(r) with t = 1 - r).  The Hessian is tridiagonal: three probes of the gradient."""
    d = length / n
    tm = (np.arange(n) + 0.5) * d

    def grad(x):
        y = np.concatenate([[y_start], x])
        ym, s = 0.5 * (y[1:] + y[:-1]), np.diff(y) / d
        root = np.sqrt(1 + s * s)
        w = weight(tm, ym)
        R2, dR2 = (ym**2, 2 * ym) if radius_is_y else ((1 - tm) ** 2, 0.0)
        dw = 0.0 if radius_is_y else weight.dy(tm, ym)
        d_ym = (dw * R2 + w * dR2) * root * d
        d_s = w * R2 * s / root
        g = np.zeros(n + 1)
        g[1:] += 0.5 * d_ym + d_s
        g[:-1] += 0.5 * d_ym - d_s
        return np.sum(w * R2 * root) * d, g[1:]

    x = np.array(guess, dtype=float)
    for _ in range(50):
        value, g = grad(x)
        band = np.zeros((3, n))
        for c in range(3):
            e = np.zeros(n)
            e[c::3] = 1e-6
            col = (grad(x + e)[1] - grad(x - e)[1]) / 2e-6
            for j in range(c, n, 3):
                for i in (j - 1, j, j + 1):
                    if 0 <= i < n:
                        band[1 + i - j, j] = col[i]
        step = solve_banded((1, 1), band, -g)
        t = 1.0
        while grad(x + t * step)[0] > value + 1e-15 * abs(value) and t > 1e-4:
            t *= 0.5
        x = x + t * step
        if np.max(np.abs(step)) < 1e-14:
            break
    return np.concatenate([[y_start], x]), grad(x)[0]


def _aitken(x):
    a, b, c = x
    return c - (c - b) ** 2 / ((c - b) - (b - a))


def _richardson(x):
    return (4 * x[2] - x[1]) / 3


GRIDS = (200, 400, 800)


def _open_direct(band, H, lam, h0=0.0, layers=()):
    def weight(h, _):
        mu = np.ones_like(h)
        for h_k, mu_k in layers:
            mu = np.where(h >= h_k, mu_k, mu)
        return mu * _janssen(H - h, lam, h0)
    # started 2 % of R_s away from eulag's band: the minimiser finds its own way back
    heights = [np.arange(1, n + 1) * H / n for n in GRIDS]
    out = [_minimise(weight, n, H, 1.0, band.radius(h) + 0.02 * np.sin(np.pi * h / H)) for n, h in zip(GRIDS, heights)]
    return _aitken([y[-1] for y, _ in out]), _richardson([D for _, D in out])


def _closed_direct(band, H, lam):
    weight = lambda _, h: _janssen(H - h, lam)
    weight.dy = lambda _, h: -np.exp(-(H - h) / lam)             # dP(H - h)/dh
    order = np.argsort(band.r)
    out = []
    for n in GRIDS:
        t = np.arange(1, n + 1) / n
        guess = np.interp(1 - t, band.r[order], band.h[order]) + 0.02 * np.sin(np.pi * t / 2)
        out.append(_minimise(weight, n, 1.0, 0.0, guess, radius_is_y=False))
    return _aitken([y[-1] for y, _ in out]), _richardson([D for _, D in out])


@pytest.mark.parametrize("H, lam", [(0.3, 0.25), (0.3, 0.5), (0.6, 1.0)])
def test_open_janssen_bands_are_the_direct_minimisers(H, lam):
    band = eulag.solve(H, janssen_length=lam)
    plain = eulag.solve(H)
    assert band.kind == "open"
    R_c, D = _open_direct(band, H, lam)
    # the minimiser's top radius converges at a rate near 3.7 (the surface is singular): Aitken's
    # estimate from 200, 400, 800 nodes (measured 4.6e-9 to 1.9e-8 off; from 400, 800, 1600 the
    # 1.9e-8 falls to 4.5e-9: the distance is the minimiser's)
    assert abs(band.R_c - R_c) < 5e-8
    assert band.dissipation == pytest.approx(D, rel=2e-11)   # measured 3e-12 relative at most
    assert abs(plain.R_c - band.R_c) > 1e-3                 # the hydrostatic band is far from it


@pytest.mark.parametrize("H, lam", [(1.0, 1.0), (1.0, 0.5), (0.6, 0.25)])
def test_closed_janssen_bands_are_the_direct_minimisers(H, lam):
    band = eulag.solve(H, janssen_length=lam)
    assert band.kind == "closed"
    h_top, D = _closed_direct(band, H, lam)
    assert abs(band.h_top - h_top) < 6e-8                   # measured 1.2e-8 to 2.3e-8
    assert band.dissipation == pytest.approx(D, rel=2e-11)   # measured 2.5e-13 relative at most
    plain = eulag.solve(H)                                  # the hydrostatic least band is far from it
    assert plain.kind == "open" or abs(plain.h_top - band.h_top) > 1e-2


def test_a_layered_janssen_band_is_the_direct_minimiser():
    layers = ((0.25, 0.6),)
    band = eulag.solve(0.5, janssen_length=0.5, layers=layers)
    R_c, D = _open_direct(band, 0.5, 0.5, layers=layers)
    assert abs(band.R_c - R_c) < 5e-8                       # measured 1.4e-8
    assert band.dissipation == pytest.approx(D, rel=2e-11)   # measured 1.3e-12
    assert abs(eulag.solve(0.5, layers=layers).R_c - band.R_c) > 1e-3


def test_a_loaded_janssen_band_is_the_direct_minimiser():
    band = eulag.solve(0.4, janssen_length=0.5, surcharge=0.3)
    R_c, D = _open_direct(band, 0.4, 0.5, h0=0.3)
    assert abs(band.R_c - R_c) < 1e-10                      # a regular surface: measured 4e-13
    assert band.dissipation == pytest.approx(D, rel=1e-11)   # measured 3.4e-14
    assert abs(eulag.solve(0.4, surcharge=0.3).R_c - band.R_c) > 1e-3


# ----------------------------------------------------------------- limits, paths, the wall, refusals

def test_a_long_janssen_length_tends_to_the_hydrostatic_band_at_first_order():
    plain = eulag.solve(0.4).R_c
    shifts = [eulag.solve(0.4, janssen_length=lam).R_c - plain for lam in (1e2, 1e3)]
    assert shifts[0] < 0 and shifts[1] < 0
    assert shifts[0] / shifts[1] == pytest.approx(10.0, rel=2e-2)


def test_the_compiled_and_numpy_paths_give_the_same_janssen_bands(monkeypatch):
    cells = [dict(H=0.45, janssen_length=0.5), dict(H=0.9, janssen_length=0.7),
             dict(H=0.5, janssen_length=0.6, layers=((0.2, 1.3),)),
             dict(H=0.7, janssen_length=0.8, inner_radius=0.5, wall_friction=0.6)]
    found = {}
    for on in (True, False):
        monkeypatch.setattr(compiled, "ENABLED", on)
        reverse.layered_candidates.cache_clear()
        found[on] = [eulag.solve(**c) for c in cells]
    for a, b in zip(found[True], found[False]):
        assert a.kind == b.kind
        assert a.dissipation == pytest.approx(b.dissipation, rel=1e-10)
        assert a.h_top == pytest.approx(b.h_top, rel=1e-9) and a.R_c == pytest.approx(b.R_c, rel=1e-9)


def test_the_wall_slip_is_the_integral_of_janssens_head():
    cell = eulag.Cell(0.8, inner_radius=0.5, wall_friction=0.6, janssen_length=0.4, layers=((0.3, 0.5),))
    with mp.workdps(30):
        lam = mp.mpf(0.4)
        P = lambda h: lam * (1 - mp.e ** (-(mp.mpf(0.8) - h) / lam))
        want = 0.25 * (mp.quad(lambda h: min(0.6, 1.0) * P(h), [0.2, 0.3])
                       + mp.quad(lambda h: min(0.6, 0.5) * P(h), [0.3, 0.8]))
    assert cell.wall_cost(0.2) == pytest.approx(float(want), rel=1e-13)


def test_a_couette_janssen_band_dissipates_its_profile_and_its_slip():
    band = eulag.solve(0.8, inner_radius=0.5, wall_friction=0.5, janssen_length=0.5)
    assert band.kind == "wall"
    t = np.linspace(0.0, 1.0, 4001)
    r, h = band.point(t)
    ds = np.hypot(np.gradient(r, t), np.gradient(h, t))
    integrand = r**2 * _janssen(0.8 - h, 0.5) * ds
    profile = np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(t))
    assert band.dissipation == pytest.approx(profile + band.cell.wall_cost(band.h_top), rel=1e-6)


@pytest.mark.parametrize("bad", [0.0, -1.0, "long", float("nan"), 0.1, 1e5])
def test_a_bad_janssen_length_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match="janssen_length"):
        eulag.solve(0.5, janssen_length=bad)


def test_a_method_without_janssen_is_refused_naming_both():
    with pytest.raises(ValueError, match="janssen_length.*reverse|bvp.*janssen_length"):
        eulag.solve(0.5, janssen_length=0.5, method="bvp")


def test_an_infinite_janssen_length_is_the_hydrostatic_cell():
    assert eulag.Cell(0.5, janssen_length=math.inf).is_plain
    assert eulag.solve(0.5, janssen_length=math.inf).dissipation == eulag.solve(0.5).dissipation


def test_a_deflected_bands_index_term_tends_to_the_hydrostatic_one():
    """The Riccati excess at a stretch (eulag.search.deflection.upper_boundary_excess) with Janssen's
    head: continuous in kappa -> 0 (a sign slip in its r'' or its heads breaks this), and moved by
    a short Janssen length."""
    from eulag.search import deflection
    y = [0.8, 0.45, -1.1, 0.0, 0.3, -0.2, 0.7]
    plain = deflection.upper_boundary_excess(y, 0.5, 1.0, 1.6)
    near = deflection.upper_boundary_excess(y, 0.5, 1.0, 1.6, (1e-9, 0.0))
    assert near == pytest.approx(plain, rel=1e-8)
    assert abs(deflection.upper_boundary_excess(y, 0.5, 1.0, 1.6, (1.0, 0.0)) - plain) > 1e-2


def test_a_long_janssen_length_keeps_every_extremal_of_a_deflecting_cell():
    """Three extremals (a lid, two open bands): the same kinds, indices and deflections at
    lambda = 1e4 R_s, their D moved by less than 1e-4 relative (and moved)."""
    layers = ((0.3, 1.6),)
    plain = eulag.extremals(0.6, layers=layers)
    long = eulag.extremals(0.6, layers=layers, janssen_length=1e4)
    assert [(b.kind, b.morse_index, b.deflected) for b in long] == [(b.kind, b.morse_index, b.deflected) for b in plain]
    for a, b in zip(long, plain):
        assert 0 < abs(a.dissipation / b.dissipation - 1) < 1e-4


# ----------------------------------------------------------------- the transition

def _stable_kinds(H, lam):
    return {b.kind for b in eulag.extremals(H, janssen_length=lam) if b.stable and not b.deflected}


def test_the_janssen_transition_is_where_its_minima_end_and_dissipate_equally():
    tr = eulag.transition(1.0, janssen_length=0.5)
    plain = eulag.transition(1.0)
    assert tr.H1 < tr.H_star < tr.H2
    for H in (tr.H1, tr.H2):                     # the folds, by solves just inside and outside
        assert _stable_kinds(H - 1e-7, 0.5) == ({"open"} if H == tr.H1 else {"open", "closed"})
        assert _stable_kinds(H + 1e-7, 0.5) == ({"open", "closed"} if H == tr.H1 else {"closed"})
    open_band = eulag.solve(tr.H_star - 1e-9, janssen_length=0.5)
    closed_band = eulag.solve(tr.H_star + 1e-9, janssen_length=0.5)
    assert (open_band.kind, closed_band.kind) == ("open", "closed")
    assert open_band.dissipation == pytest.approx(closed_band.dissipation, rel=1e-7)
    # Janssen's lighter deep pressure moves the transition down, by 13.6 % at lambda = R_s/2
    assert tr.H_star / plain.H_star - 1 == pytest.approx(-0.1363, abs=5e-4)


@pytest.mark.slow
def test_a_long_janssen_length_moves_the_transition_at_first_order():
    """(Slow: two Janssen transitions; the default run checks the bands' first order, above.)"""
    plain = eulag.transition(1.0)
    moved = [eulag.transition(1.0, janssen_length=lam) for lam in (1e3, 1e4)]
    for name in ("H1", "H_star", "H2"):
        d3, d4 = (getattr(t, name) - getattr(plain, name) for t in moved)
        assert d3 < 0 and d4 < 0
        assert d3 / d4 == pytest.approx(10.0, rel=5e-2)


# ----------------------------------------------------------------- the CLI, compare and fit

def test_the_cli_takes_a_janssen_length_and_names_it_when_bad():
    import json
    import subprocess
    import sys
    run = lambda *a: subprocess.run([sys.executable, "-m", "eulag", *a], capture_output=True, text=True)
    out = run("solve", "--H", "57", "--Rs", "95", "--janssen-length", "47.5", "--json")
    assert out.returncode == 0, out.stderr
    best = json.loads(out.stdout)["best"]
    band = eulag.solve(0.6, janssen_length=0.5)
    assert best["janssen_length"] == 47.5 and best["kind"] == band.kind
    assert best["R_c"] == pytest.approx(95 * band.R_c, rel=1e-10)
    bad = run("solve", "--H", "0.5", "--janssen-length", "0.1")
    assert bad.returncode == 2 and "--janssen-length" in bad.stderr and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def _synthetic(lam, heights, sigma, seed):
    rng = np.random.default_rng(seed)
    rows = []
    for H in heights:
        band = eulag.solve(H, janssen_length=lam)
        for h in np.linspace(0.1, 0.9, 4) * H:
            rows.append((H, h, float(band.radius(h)) + rng.normal(0, sigma), sigma))
        rows.append((H, H, band.R_c + rng.normal(0, sigma), sigma))
    return {name: [r[i] for r in rows] for i, name in enumerate(("H", "h", "r", "sigma"))}


def test_compare_reads_janssens_bands_and_records_the_length():
    exact = _synthetic(0.6, (0.3, 0.5), 0.0, 0)
    exact["sigma"] = [1e-3] * len(exact["H"])
    result = eulag.compare(exact, janssen_length=0.6)
    assert max(abs(r.residual) for r in result.rows) < 1e-12
    assert result.as_dict()["cell"]["janssen_length"] == 0.6
    assert eulag.compare(exact).chi2 > 1e3                # the hydrostatic cell misses the data


def test_a_fit_recovers_a_janssen_length():
    data = _synthetic(0.6, (0.3, 0.5), 2e-4, 5)
    result = eulag.fit(data, ["janssen_length"])
    lam, err = result.params["janssen_length"], result.errors["janssen_length"]
    assert 0 < err < 0.02
    assert abs(lam - 0.6) < 3 * err


@pytest.mark.parametrize("kw, words", [(dict(H=4.5, janssen_length=0.25), "saturated over the depth"),
                                       (dict(H=0.45, janssen_length=0.5, surcharge=1.0), "does not grow with depth")])
def test_a_janssen_cell_without_a_resolved_band_says_why(kw, words):
    with pytest.raises(eulag.SolveError, match=words):
        eulag.solve(**kw)


def test_a_deep_janssen_cupola_flattens_onto_the_floor_at_lambda_over_three():
    """Deep under Janssen's pressure the head is lambda: the cupola tends to the disk on the floor,
    D -> lambda/3 (uniform pressure, the integral of r**2 dr), its apex falling as e^(-H/lambda)."""
    tops = []
    for H in (2.5, 3.0):
        band = eulag.solve(H, janssen_length=0.25)
        assert band.kind == "closed"
        assert band.dissipation == pytest.approx(0.25 / 3, rel=1e-4)
        tops.append(band.h_top)
    assert tops[0] / tops[1] == pytest.approx(math.exp(0.5 / 0.25), rel=0.05)


# ----------------------------------------------------------------- every extremal, independently

def _g(w, lam):
    """P'/P of Janssen's unloaded head, written anew: 1/(lambda (e^(w/lambda) - 1))."""
    return 1.0 / (lam * math.expm1(w / lam))


def _independent_foot(y0, H, lam):
    """r - R_s where a band started at y0 = (r, w, phi) reaches the floor: scipy's DOP853 on the
    arc-length equations written here (none of eulag's shots, series or right-hand sides)."""
    from scipy.integrate import solve_ivp

    def rhs(s, y):
        r, w, phi = y
        return [math.cos(phi), -math.sin(phi), -math.cos(phi) * _g(w, lam) - 2 * math.sin(phi) / r]
    floor = lambda s, y: y[1] - H
    floor.terminal, floor.direction = True, 1
    axis = lambda s, y: y[0] - 1e-9
    axis.terminal = True
    surface = lambda s, y: y[1] - 1e-12
    surface.terminal, surface.direction = True, -1
    sol = solve_ivp(rhs, (0, 20), y0, rtol=1e-11, atol=1e-13, events=[floor, axis, surface], method="DOP853")
    return sol.y_events[0][0][0] - 1.0 if sol.t_events[0].size else math.nan


def _independent_extremals(H, lam, n):
    """Roots of the foot residual on grids of R_c and h_top, the ends started a step off their
    regular singular points by the leading terms alone (r = R_c + z**2/(2 R_c); u = u0 + g rho**2/6)."""
    from scipy.optimize import brentq
    z, rho = 1e-5, 1e-5

    def open_foot(R_c):
        return _independent_foot([R_c + z * z / (2 * R_c), z, math.atan2(-1.0, z / R_c)], H, lam)

    def closed_foot(h_top):
        u0 = H - h_top
        g0 = _g(u0, lam)
        return _independent_foot([rho, u0 + g0 * rho * rho / 6, math.atan2(-g0 * rho / 3, 1.0)], H, lam)
    found = {}
    for kind, f, grid in (("open", open_foot, np.linspace(0.02, 1.2, n)),
                          ("closed", closed_foot, np.linspace(1e-4, 0.999 * H, n))):
        values = [f(p) for p in grid]
        found[kind] = [brentq(f, a, b, xtol=1e-13) for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:])
                       if np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0]
    return found


def _check_every_extremal(H, lam, n):
    mine = eulag.extremals(H, janssen_length=lam)
    found = _independent_extremals(H, lam, n)
    for kind, key in (("open", "R_c"), ("closed", "h_top")):
        ours = sorted(getattr(b, key) for b in mine if b.kind == kind)
        assert len(ours) == len(found[kind]), (kind, ours, found[kind])
        assert np.allclose(ours, sorted(found[kind]), rtol=0, atol=1e-8)
    return len(mine)


def test_every_extremal_of_a_janssen_cell_is_found_by_an_independent_enumeration():
    """Inside the hysteresis window at lambda = R_s/2: an open minimum, an open saddle and a cupola."""
    assert _check_every_extremal(0.64, 0.5, 150) == 3


@pytest.mark.slow
@pytest.mark.parametrize("H, lam", [(0.6, 0.5), (0.3, 0.25), (1.0, 1.0), (0.68, 1.0), (0.55, 0.25), (1.5, 0.5)])
def test_every_extremal_of_janssen_cells_is_found_by_an_independent_enumeration(H, lam):
    _check_every_extremal(H, lam, 600)
