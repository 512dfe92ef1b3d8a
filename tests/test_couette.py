"""The split-bottom Couette cell: a still inner cylinder with wall friction.

Every number here is checked against the hand-written mpmath reference (its own scans and roots)
or against an independent construction (direct minimisation of a polygon; the plain cupola as
R_i -> 0).  The cells are chosen so that no symmetry can hide a bug: loads, three layers, a
wall friction between the layers' frictions (so that min(mu_w, mu) picks each in turn).
"""
import functools
import math

import mpmath as mp
import numpy as np
import pytest

import eulag
from eulag.model import Cell
from eulag.scenes import couette
from eulag.tools import reference

FENISTEIN = 65 / 85          # R_i/R_s of Fenistein & van Hecke's cell


def wall_bands(bands):
    return [b for b in bands if b.kind == "wall"]


@pytest.mark.parametrize("kwargs, name", [
    (dict(inner_radius=-0.1, wall_friction=0.5), "inner_radius"),
    (dict(inner_radius=1.0, wall_friction=0.5), "inner_radius"),
    (dict(inner_radius=1.5, wall_friction=0.5), "inner_radius"),
    (dict(inner_radius=math.nan, wall_friction=0.5), "inner_radius"),
    (dict(inner_radius="0.5", wall_friction=0.5), "inner_radius"),
    (dict(inner_radius=0.5, wall_friction=0.0), "wall_friction"),
    (dict(inner_radius=0.5, wall_friction=-1.0), "wall_friction"),
    (dict(inner_radius=0.5, wall_friction=math.inf), "wall_friction"),
    (dict(inner_radius=0.5, wall_friction=math.nan), "wall_friction"),
    (dict(wall_friction=0.5), "wall_friction"),
    (dict(inner_radius=0.5), "wall_friction"),
])
def test_bad_wall_input_is_a_value_error_naming_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        eulag.solve(0.5, **kwargs)


def test_no_cylinder_changes_nothing():
    """inner_radius = 0 is the disk geometry: its least band is the independent mpmath
    reference's (R_c and D to 1e-10), and no band ends on a wall.  (It used to compare the
    default call with itself.)"""
    same = eulag.extremals(0.62, inner_radius=0.0)
    kind, R_c, h_top, D = reference.minimum(0.62)
    assert same[0].kind == kind == "open" and abs(same[0].R_c - float(R_c)) < 1e-10
    assert abs(same[0].dissipation - float(D)) < 1e-10 and all(b.kind != "wall" for b in same)


@functools.lru_cache(maxsize=None)
def _reference_walls(x, p, layers, rho, mu_w, grid, near_surface):
    return reference.wall_extremals(x, p, layers, rho, mu_w, grid=grid, near_surface=near_surface)


def _check_walls(bands, ref, tol=1e-10):
    # the wall bands at their junction angle: not pinned (no Morse index) and not along an interface
    got = sorted((b.h_top, b.dissipation) for b in wall_bands(bands) if b.morse_index is not None and not b.deflected)
    assert len(got) == len(ref), (got, ref)
    for (h, D), (h_ref, D_ref) in zip(got, sorted(ref)):
        assert abs(h - float(h_ref)) <= tol and abs(D - float(D_ref)) <= tol * max(1.0, float(D_ref)), \
            (h, float(h_ref), D, float(D_ref))


@pytest.mark.slow
def test_loaded_couette_wall_band_against_reference():
    # slow: the default run checks Couette bands against the reference with the pinned cell below
    """A loaded cell, R_i and mu_w off any special value: contact height and D (slip included)."""
    x, p, rho, mu_w = 0.62, 0.13, 0.72, 0.5
    bands = eulag.extremals(x, surcharge=p, inner_radius=rho, wall_friction=mu_w)
    _check_walls(bands, _reference_walls(x, p, (), rho, mu_w, 8, 0))
    (band,) = wall_bands(bands)
    assert band.R_c == rho and band.morse_index == 0
    # the junction: the tangent's vertical component at the contact is mu_w/mu
    assert math.cos(band.contact_angle) == pytest.approx(mu_w, abs=1e-15)
    r, h = band.point(1.0)
    assert (r, h) == pytest.approx((rho, band.h_top), abs=1e-9)
    assert band.r[-1] == rho and band.h[-1] == band.h_top


LAYERED = (0.85, 0.17, ((0.21, 0.85), (0.37, 1.25), (0.52, 0.9)), 0.55, 0.88)
#: pinned with the tangent's vertical component 0.52 below h = 0.25: inside the range that the
#: refracted junction of the layer above sets (0.39, 0.6), outside (mu_w/mu_above, 0.6)
PINNED_LOW = (0.8, 0.15, ((0.25, 1.1), (0.52, 0.95)), 0.5, 0.6)


@pytest.mark.parametrize("case", [pytest.param(LAYERED, marks=pytest.mark.slow), PINNED_LOW])
def test_layered_loaded_couette_pinned_band_against_reference(case):
    """Three layers under a load, the least-D band pinned where an interface meets the cylinder; the
    reference finds it by its own scan of the corner angle, and finds the same unpinned wall bands
    as eulag (none in the first cell: mu_w = 0.88 lies between the layers' 0.85 and 0.9)."""
    x, p, layers, rho, mu_w = case
    bands = eulag.extremals(x, surcharge=p, layers=layers, inner_radius=rho, wall_friction=mu_w)
    if case is LAYERED:        # (the other cell's wall bands are on the slow suite)
        _check_walls(bands, _reference_walls(x, p, layers, rho, mu_w, 8, 0))
    # (the quick cell at 16 digits, six beyond the 1e-10 asked; the slow one at 20)
    ref = reference.pinned_extremals(x, p, layers, rho, mu_w, grid=6, dps=20 if case is LAYERED else 16)
    pinned = [b for b in bands if b.kind == "wall" and b.morse_index is None and not b.deflected]
    assert len(pinned) == len(ref) == 1
    (h_k, c, D), band = ref[0], pinned[0]
    assert band.h_top == float(h_k)
    assert abs(math.cos(band.contact_angle) - float(c)) < 1e-10
    assert abs(band.dissipation - float(D)) < 1e-10
    assert eulag.solve(x, surcharge=p, layers=layers, inner_radius=rho, wall_friction=mu_w).dissipation == \
        pytest.approx(min(b.dissipation for b in bands), rel=1e-14)


def test_slip_cost_takes_the_smaller_friction_per_layer():
    """D_wall = R_i**2 integral min(mu_w, mu) w dh, in heads: check against quadrature by hand."""
    x, p, layers, rho, mu_w = LAYERED
    cell = Cell(x, surcharge=p, layers=layers, inner_radius=rho, wall_friction=mu_w)
    h = np.linspace(0.1, x, 200001)
    mu = np.array([min(mu_w, cell.mu(v)) for v in h])
    # the integrand jumps at the interfaces: the trapezoid rule is good to about 1e-6 there
    expected = rho**2 * np.trapezoid(mu * (x + p - h), h)
    assert cell.wall_cost(0.1) == pytest.approx(expected, rel=1e-5)


def test_small_inner_radius_gives_back_the_cupola():
    """R_i -> 0: the wall band tends to the plain cupola, D like R_i**2 and h_w like R_i."""
    cupola = [b for b in eulag.extremals(1.0) if b.kind == "closed"][0]
    gaps = []
    for rho in (1e-2, 1e-3):
        (band,) = [b for b in eulag.extremals(1.0, inner_radius=rho, wall_friction=0.6) if b.morse_index == 0]
        gaps.append((band.dissipation - cupola.dissipation, band.h_top - cupola.h_top))
    (dD2, dh2), (dD3, dh3) = gaps
    assert 0 < dD3 < 1e-6 and dD2 / dD3 > 50          # ~ R_i**2
    assert 0 < dh3 < 1e-3 and 8 < dh2 / dh3 < 12       # ~ R_i


def test_touching_height_against_reference():
    """H_touch: the open minimum with R_c = R_i, from the reference's own scale-free open band."""
    tr = couette.wall_transition(1.0, FENISTEIN, 0.6)
    sol = reference._solution("open")
    with mp.workdps(20):
        t = mp.findroot(lambda t: sol(t)[0] - 1 / mp.mpf(FENISTEIN), mp.log(mp.mpf("0.8")))
        H_ref = mp.mpf(FENISTEIN) * mp.exp(t)
    assert abs(tr.H_touch - float(H_ref)) < 1e-10
    assert tr.band_open_end.R_c == pytest.approx(FENISTEIN, abs=1e-10)


def test_transition_is_first_order_below_the_grains_friction_and_continuous_at_it():
    smooth = couette.wall_transition(1.0, FENISTEIN, 0.6)
    assert smooth.order == "first"
    assert smooth.H_fold < smooth.H_star < smooth.H_touch
    open_band, wall_band = smooth.bands_H_star
    assert open_band.kind == "open" and wall_band.kind == "wall"
    assert abs(open_band.dissipation - wall_band.dissipation) < 1e-12
    assert wall_band.H == pytest.approx(smooth.H_star, abs=1e-12)
    # on either side of H_star the other kind is the least-dissipation band
    below = eulag.solve(smooth.H_star - 1e-3, inner_radius=FENISTEIN, wall_friction=0.6)
    above = eulag.solve(smooth.H_star + 1e-3, inner_radius=FENISTEIN, wall_friction=0.6)
    assert (below.kind, above.kind) == ("open", "wall")
    # inside the window both minima exist; below the fold no wall band does
    mid = eulag.extremals(0.5 * (smooth.H_fold + smooth.H_touch), inner_radius=FENISTEIN, wall_friction=0.6)
    assert {b.kind for b in mid if b.morse_index == 0} == {"open", "wall"}
    assert not wall_bands(eulag.extremals(smooth.H_fold - 1e-3, inner_radius=FENISTEIN, wall_friction=0.6))
    assert smooth.open_ends == "touch" and smooth.H_open == smooth.H_touch
    rough = couette.wall_transition(1.0, FENISTEIN, 1.0)
    assert rough.order == "continuous" and rough.H_fold is None and rough.H_star == rough.H_touch


def test_under_a_load_the_wall_branch_starts_at_a_junction():
    """Under a load the wall band whose contact reaches the surface meets it at the junction angle and
    the open band meets it vertically: the stable wall bands start there (a junction), below H_touch,
    first order.  The head alone enters, so a small load only shifts the fold by h0 (its contact's
    head lies below the load's); mu_w = 1 stays continuous (both meet the surface vertically)."""
    loaded = couette.wall_transition(1.0, FENISTEIN, 0.6, 0.5)
    assert loaded.order == "first" and loaded.fold_kind == "junction"
    assert loaded.H_fold < loaded.H_star < loaded.H_open == loaded.H_touch
    o, w = loaded.bands_H_star
    assert abs(o.dissipation - w.dissipation) < 1e-12 and o.kind == "open" and w.kind == "wall"
    plain, shifted = couette.wall_transition(1.0, FENISTEIN, 0.6), couette.wall_transition(1.0, FENISTEIN, 0.6, 0.05)
    assert shifted.fold_kind == "fold" and abs(shifted.H_fold - (plain.H_fold - 0.05)) < 1e-11
    assert couette.wall_transition(1.0, FENISTEIN, 1.0, 0.5).order == "continuous"


def test_thin_cylinder_the_open_minimum_folds_before_it_touches():
    """R_i/R_s = 0.2: the open band with R_c = R_i lies beyond the open fold, so the open minimum ends
    at the disk geometry's H2; the wall branch's fold and H* lie near the plain cell's H1 and H*."""
    tr = couette.wall_transition(1.0, 0.2, 0.6)
    plain = eulag.transition()
    assert tr.open_ends == "fold"
    assert tr.H_open == pytest.approx(plain.H2, abs=1e-10)
    assert tr.H_touch < tr.H_open
    assert tr.H_fold < tr.H_star < tr.H_open
    assert abs(tr.H_star - plain.H_star) < 0.02 and abs(tr.H_fold - plain.H1) < 0.02


def test_scaled_couette_band():
    band = eulag.solve(0.8 * 85, 85.0, inner_radius=65.0, wall_friction=0.6)
    unit = eulag.solve(0.8, inner_radius=FENISTEIN, wall_friction=0.6)
    assert band.kind == unit.kind == "wall"
    assert band.R_c == pytest.approx(65.0, rel=1e-14)
    assert band.h_top == pytest.approx(unit.h_top * 85, rel=1e-12)
    assert band.dissipation == pytest.approx(unit.dissipation * 85**4, rel=1e-12)
    assert band.cell.inner_radius == 65.0 and band.summary()["inner_radius"] == 65.0


def test_only_reverse_handles_the_cylinder():
    with pytest.raises(ValueError, match="method 'forward' does not handle .*inner cylinder"):
        eulag.solve(0.5, inner_radius=0.5, wall_friction=0.5, method="forward")


# ----------------------------------------------------------------- a second method: the polygon
#
# The band as a polygon through n + 1 nodes, with D of each straight segment integrated exactly
# (eulag.methods.direct.discrete_dissipation, the direct method's discretisation, no Euler-Lagrange
# equation).  A wall band is the polygon from (R_s, 0) to (R_i, h_w) at heights i h_w / n plus the
# slip above h_w; an open band the polygon to the surface with r >= R_i.  Phi(h_w) = min over the
# interior nodes + slip is a function of the contact height alone, scanned and root-found here.

from scipy.optimize import brentq, minimize  # noqa: E402

from eulag.methods.direct import discrete_dissipation


def _polygon_min(cell, h, r_end, r0):
    """min over the interior radii (>= R_i) of the polygon D through heights h from R_s to r_end."""
    rho = cell.inner_radius

    def fun(x):
        r = np.concatenate([[1.0], x, [r_end]] if r_end is not None else [[1.0], x])
        D, g = discrete_dissipation(r, cell.H, True, cell.surcharge, h)
        return D, (g[1:-1] if r_end is not None else g[1:])
    res = minimize(fun, r0, jac=True, method="L-BFGS-B", bounds=[(rho, 2.0)] * r0.size,
                   options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 20000})
    return res.fun, res.x


def _phi(cell, h_w, n, r0=None):
    h = np.linspace(0.0, h_w, n + 1)
    r0 = np.linspace(1.0, cell.inner_radius, n + 1)[1:-1] if r0 is None else r0
    D, x = _polygon_min(cell, h, cell.inner_radius, r0)
    return D + cell.wall_cost(h_w), x


def _total(cell, x, h_w, n):
    """The polygon's D (+ slip) at interior radii x and contact height h_w, not minimised."""
    r = np.concatenate([[1.0], x, [cell.inner_radius]])
    return discrete_dissipation(r, cell.H, False, cell.surcharge, np.linspace(0.0, h_w, n + 1)) + cell.wall_cost(h_w)


def _polygon_wall_bands(cell, n, grid=40):
    """Stationary contact heights of Phi (its own scan of h_w, then brentq): [(h_w, Phi, 'min' or 'max')].
    dPhi/dh_w is the partial derivative of the polygon's D at its minimising radii (the envelope
    theorem), a central difference at fixed radii; each minimisation starts from the last one's."""
    hs = np.linspace(0.02, 0.995, grid) * cell.H
    step = 1e-6 * cell.H
    last = [None]

    def dphi(hw):
        _, x = _phi(cell, hw, n, last[0])
        last[0] = x
        return (_total(cell, x, hw + step, n) - _total(cell, x, hw - step, n)) / (2 * step)
    d = [dphi(hw) for hw in hs]
    out = []
    for a, b, da, db in zip(hs, hs[1:], d, d[1:]):
        if da * db < 0:
            last[0] = None
            hw = brentq(dphi, a, b, xtol=1e-12)
            out.append((hw, _phi(cell, hw, n)[0], "min" if da < 0 else "max"))
    return out


def _negative_eigenvalues(cell, h_w, n):
    """Negative eigenvalues of the Hessian of D_n(r_1..r_{n-1}, h_w) (+ slip) at its stationary point."""
    _, x = _phi(cell, h_w, n)
    z0 = np.concatenate([x, [h_w]])
    total = lambda z: _total(cell, z[:-1], z[-1], n)
    e = 1e-4
    m = z0.size
    hess = np.empty((m, m))
    for i in range(m):
        for j in range(i, m):
            def f(di, dj):
                z = z0.copy()
                z[i] += di
                z[j] += dj
                return total(z)
            hess[i, j] = hess[j, i] = (f(e, e) - f(e, -e) - f(-e, e) + f(-e, -e)) / (4 * e * e)
    return int(np.sum(np.linalg.eigvalsh(hess) < 0))


def test_wall_band_stability_against_the_polygon_hessian():
    """H/R_s = 0.5 in Fenistein's cell, mu_w = 0.6: the polygon's reduced cost has a minimum and a
    maximum in the contact height, found by its own scan; the Hessian of the whole discretised D
    (interior radii and the contact height) has 0 and 1 negative eigenvalues there, eulag's Morse
    indices; the contact heights agree to the polygon's O(1/n**2)."""
    cell = Cell(0.5, inner_radius=FENISTEIN, wall_friction=0.6)
    n = 24
    polygon = _polygon_wall_bands(cell, n)
    walls = sorted((b.h_top, b.morse_index) for b in wall_bands(eulag.extremals(cell)))
    assert [kind for _, _, kind in polygon] == ["min", "max"]
    for (hw, _, _), (h_top, index) in zip(polygon, walls):
        assert abs(hw - h_top) < 5e-3
        assert _negative_eigenvalues(cell, hw, n) == index


@pytest.mark.parametrize("H, mu_w", [(0.45, 0.3), (0.8, 0.6), (0.3, 0.9)])
def test_direct_minimisation_finds_the_same_global_minimum(H, mu_w):
    """Untold: the least of the polygon's open minimum (r >= R_i) and its wall minima is eulag's
    least-dissipation band, kind and D to the polygon's error (extrapolated in n)."""
    cell = Cell(H, surcharge=0.07, inner_radius=0.7, wall_friction=mu_w)
    best = eulag.solve(cell)
    found = {}
    for n in (20, 40):
        h = np.linspace(0.0, H, n + 1)
        r0 = np.clip(1.0 - (H * h - h**2 / 2), 0.7, None)[1:]
        D_open, x = _polygon_min(cell, h, None, r0)
        if x[-1] <= 0.7 + 1e-9:          # an "open" polygon that ran onto the cylinder is not open
            D_open = math.inf
        walls = [D for _, D, kind in _polygon_wall_bands(cell, n, grid=24) if kind == "min"]
        found[n] = min([("open", D_open)] + [("wall", D) for D in walls], key=lambda t: t[1])
    assert found[20][0] == found[40][0] == best.kind
    extrapolated = (4 * found[40][1] - found[20][1]) / 3
    assert abs(extrapolated - best.dissipation) < 2e-4 * best.dissipation


# ----------------------------------------------------------------- slow: more cells against the reference

@pytest.mark.slow
def test_near_surface_saddle_against_reference():
    """The saddle next to the touching height has its contact 0.018 below the surface: the reference
    scans contact depths down to 1e-4 H to find it."""
    x, rho, mu_w = 0.6, 0.7, 0.45
    _check_walls(eulag.extremals(x, inner_radius=rho, wall_friction=mu_w),
                 _reference_walls(x, 0.0, (), rho, mu_w, 12, 6))


@pytest.mark.slow
def test_pinned_low_cell_wall_bands_against_reference():
    x, p, layers, rho, mu_w = PINNED_LOW
    _check_walls(eulag.extremals(x, surcharge=p, layers=layers, inner_radius=rho, wall_friction=mu_w),
                 _reference_walls(x, p, layers, rho, mu_w, 12, 0))


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_random_couette_cells_against_reference(seed):
    """Random loaded, layered Couette cells: every unpinned wall band and every pinned band of eulag is
    one the reference finds by its own scans, and none of the reference's is missing."""
    rng = np.random.default_rng(1700 + seed)
    x = float(rng.uniform(0.35, 1.1))
    p = float(rng.choice([0.0, rng.uniform(0.05, 0.6)]))
    heights = np.sort(rng.uniform(0.12, 0.88, int(rng.integers(0, 3)))) * x
    layers = tuple((float(h), float(rng.uniform(0.6, 1.6))) for h in heights)
    rho, mu_w = float(rng.uniform(0.3, 0.85)), float(rng.uniform(0.2, 1.3))
    bands = eulag.extremals(x, surcharge=p, layers=layers, inner_radius=rho, wall_friction=mu_w)
    _check_walls(bands, reference.wall_extremals(x, p, layers, rho, mu_w, grid=16, near_surface=4 if p == 0 else 0))
    pinned = sorted((b.h_top, b.dissipation) for b in bands if b.kind == "wall" and b.morse_index is None
                    and not b.deflected)
    ref = sorted((float(h), float(D)) for h, _, D in reference.pinned_extremals(x, p, layers, rho, mu_w))
    assert len(pinned) == len(ref)
    for (h, D), (h_ref, D_ref) in zip(pinned, ref):
        assert h == h_ref and abs(D - D_ref) < 1e-10


def test_a_plain_open_band_narrows_all_the_way_up():
    """The Couette cell keeps a plain cell's open band where its top end R_c stays off the cylinder
    (eulag.methods.reverse._plain_couette_candidates): that needs r to fall as h rises along every
    such band, which holds along the whole scale-free open family they are segments of (r and the
    head w grow together): on its cached shot's dense output (dr/ds = cos phi > 0, dw/ds = -sin phi
    > 0) and on the series at the free end (r = 1 + delta(x), x = w, delta rising)."""
    from eulag.equations import _rhs
    from eulag.shots.free_ends import SERIES_HANDOVER
    from eulag.shots.scale_free import scale_free_shot
    shot = scale_free_shot("open")
    s = np.linspace(shot.s[0], shot.s[-1], 400_001)
    phi = shot.sol(s)[2]
    assert np.cos(phi).min() > 0.25 and (-np.sin(phi)).min() > 0.5
    delta = _rhs.open_series(np.linspace(0.0, SERIES_HANDOVER["open"], 100_001))[0]
    assert np.all(np.diff(delta) > 0)
    for H in (0.05, 0.2, 0.45, 0.7, 1.0):
        for band in eulag.extremals(H):
            if band.kind == "open":
                assert np.all(np.diff(band.r) < 0) and band.r.min() == band.R_c, H
