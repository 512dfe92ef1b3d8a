"""Layered cells: refraction (Snell's law), the critical angle, deflection along an interface."""
import math

import numpy as np
import pytest

import eulag
from eulag.model import Cell
from eulag.shots.free_ends import FreeEndShot
from eulag.tools import reference

SLIPPERY_TOP = ((0.25, 0.5),)          # H = 0.5: an open band refracts, leaning out more above
ROUGH_TOP = ((0.25, 2.0),)             # H = 0.5: the least-dissipation band is a lid on the interface


#: Loaded, three layers whose friction grows upward at both interfaces (1 < 1.1238 < 2.5551): a lid
#: on the top interface reached through a stretch along the lower one (found by a random search).
TWO_STRETCHES = ((0.0426, 1.1238), (0.1564, 2.5551))


def _match(bands, kind, R_c, h_top, deflected=False):
    found = [b for b in bands if b.kind == kind and b.deflected == deflected
             and abs(b.R_c - float(R_c)) + abs(b.h_top - float(h_top)) < 1e-6]
    assert len(found) == 1, (kind, R_c, h_top, bands)
    return found[0]


def _check_lids_against_reference(x, p, layers, tol=1e-10, grid=24, dps=reference.LAYERED_DPS):
    bands = eulag.extremals(x, surcharge=p, layers=layers)
    rows = reference.deflected(x, p, layers, grid=grid, tops=False, dps=dps)
    assert rows
    for kind, R_c, h_top, D, r_a, r_b in rows:
        b = _match(bands, kind, R_c, h_top, deflected=True)
        assert abs(b.segments[0].r_from - float(r_a)) < tol and b.segments[0].r_to == 0.0
        assert abs(b.dissipation / float(D) - 1) < tol
    return rows


def _check_against_reference(x, p, layers, tol=1e-10, deflection=False, grid=24):
    bands = eulag.extremals(x, surcharge=p, layers=layers)
    rows = reference.layered_extremals(x, p, layers, grid=grid)
    assert rows
    for kind, R_c, h_top, D in rows:
        b = _match(bands, kind, R_c, h_top)
        assert abs(b.R_c - float(R_c)) < tol and abs(b.h_top - float(h_top)) < tol
        assert abs(b.dissipation / float(D) - 1) < tol
    if deflection:
        rows = reference.deflected(x, p, layers, grid=grid)
        assert rows
        for kind, R_c, h_top, D, r_a, r_b in rows:
            b = _match(bands, kind, R_c, h_top, deflected=True)
            (segment,) = b.segments
            assert abs(segment.r_from - float(r_a)) < tol and abs(segment.r_to - float(r_b)) < tol
            assert abs(b.dissipation / float(D) - 1) < tol
    # the least-dissipation band is the reference's
    best = eulag.solve(x, surcharge=p, layers=layers)
    kind, R_c, h_top, D, deflected = reference.layered_minimum(x, p, layers) if deflection else \
        min(((k, c, h, d, False) for k, c, h, d in rows), key=lambda row: row[3])
    assert (best.kind, best.deflected) == (kind, deflected)
    assert abs(best.dissipation / float(D) - 1) < tol


@pytest.mark.slow
def test_refracted_open_band_against_the_reference():
    # slow: the default run checks the layered path against the reference with the lid below
    # the quick version (open bands only) of the slow test below, which has this cell in full
    rows = reference.layered_extremals(0.5, 0.0, SLIPPERY_TOP, grid=10, kinds=("open",))
    (kind, R_c, h_top, D), = rows
    best = eulag.solve(0.5, layers=SLIPPERY_TOP)
    assert best.kind == "open" and not best.deflected
    assert abs(best.R_c - float(R_c)) < 1e-10 and abs(best.dissipation / float(D) - 1) < 1e-10


def test_deflected_lid_against_the_reference():
    # under a load, so that the head on the interface (0.5) is not its height (0.2): the stretch
    # costs mu w_k (r_a**3 - r_b**3)/3 with the head w_k
    # (16 digits, six beyond the 1e-10 asked, halve the reference's time; the slow suite has 20)
    (row,) = _check_lids_against_reference(0.4, 0.3, ((0.2, 1.5),), grid=5, dps=16)
    assert row[0] == "closed" and row[2] == 0.2


@pytest.mark.slow
@pytest.mark.parametrize("x, p, layers, deflection", [
    (1.0, 0.0, ((0.3, 0.5),), False),               # three cupolas: two minima and a saddle
    (0.4, 0.3, ((0.2, 1.5),), True),                # under a load
    (0.5, 0.0, ((0.45, 3.0),), True),               # a deflected open band as well
    (0.6, 0.0, ((0.2, 0.7), (0.4, 1.3)), False),    # two interfaces
    (0.5, 0.0, ROUGH_TOP, True),                    # the quick lid test's cell, in full
    (0.5, 0.0, SLIPPERY_TOP, False),                # the quick refraction test's cell, in full
])
def test_layered_bands_against_the_reference(x, p, layers, deflection):
    _check_against_reference(x, p, layers, deflection=deflection)


def test_unit_friction_through_the_layered_path_is_the_plain_cell():
    # mu = 1 + 1e-9 takes the layered code path (Snell, the Jacobi jump) yet must give today's band
    for k in (0.3, 1.2):
        plain = eulag.solve(k)
        layered = eulag.solve(k, layers=((0.4 * k, 1.0 - 1e-9),))
        assert layered.kind == plain.kind and not layered.deflected
        assert abs(layered.R_c - plain.R_c) < 1e-8 and abs(layered.h_top - plain.h_top) < 1e-8
        assert abs(layered.dissipation / plain.dissipation - 1) < 1e-8


def test_bands_obey_snell_and_report_their_crossings():
    for layers in (SLIPPERY_TOP, ((0.2, 0.7), (0.4, 1.3)), ((0.1, 3.0),)):
        for band in eulag.extremals(0.5, layers=layers):
            heights = [c.height for c in band.crossings]
            assert heights == sorted(heights)
            for c in band.crossings:
                assert abs(c.snell_residual) < 1e-12
                assert c.height in [h for h, _ in layers]
                if not band.deflected:
                    # the crossing is on the band, and its dense output is continuous there
                    assert abs(band.radius(c.height) - c.radius) < 1e-9
                    eps = 1e-7
                    assert abs(band.radius(c.height - eps) - band.radius(c.height + eps)) < 1e-5
                    slope_below = (band.radius(c.height - eps) - band.radius(c.height - 2 * eps)) / eps
                    slope_above = (band.radius(c.height + 2 * eps) - band.radius(c.height + eps)) / eps
                    assert abs(math.atan(slope_below) - c.angle_below) < 1e-5
                    assert abs(math.atan(slope_above) - c.angle_above) < 1e-5


def test_refraction_bends_the_band_towards_the_vertical_in_the_rougher_layer():
    (c,) = eulag.solve(0.5, layers=SLIPPERY_TOP).crossings
    assert abs(c.angle_above) > abs(c.angle_below)      # slippery above: leans out more
    (c,) = eulag.solve(0.5, layers=((0.45, 3.0),)).crossings
    assert abs(c.angle_above) < abs(c.angle_below)


@pytest.mark.parametrize("layers, kind, param", [
    (SLIPPERY_TOP, "open", 0.8), (SLIPPERY_TOP, "closed", 0.45), (ROUGH_TOP, "open", 0.8), (((0.1, 1.5), (0.3, 0.6)), "open", 0.8),
])
def test_jacobi_field_jumps_by_the_linearised_corner_condition(layers, kind, param):
    # the foot's slope d(residual)/d(param) from the variational equations, carried across the
    # interfaces by the saltation, against a central difference of two more shots
    cell = Cell(0.5, surcharge=0.3 if len(layers) == 2 else 0.0, layers=layers)
    shot = FreeEndShot(cell, kind, param, 1e-13)
    assert shot.ended == "foot" and shot.crossings
    e = 1e-6
    up, down = FreeEndShot(cell, kind, param + e, 1e-13), FreeEndShot(cell, kind, param - e, 1e-13)
    fd = (up.residual - down.residual) / (2 * e)
    assert abs(shot.slope - fd) < 1e-6 * max(1.0, abs(fd))


def _weight(H, layers):
    import sympy as sp

    from eulag.equations import derivation as d
    n = sp.lambdify((d.h, d.r_), d.weight(d.r_, d.h).subs({d.H: H, d.h0: 0, d.mu: 1}), "numpy")
    cell = Cell(H, layers=layers)
    return lambda h, r: np.vectorize(cell.mu)(h) * n(h, r)


def test_hessian_of_discretised_D_confirms_the_index_across_an_interface():
    # H = 0.6 with a rougher top half: an open minimum and an open saddle, both refracted; the
    # polygon has a node on the interface, so each segment lies in one layer
    from scipy.optimize import approx_fprime
    layers = ((0.3, 1.5),)
    bands = [b for b in eulag.extremals(0.6, layers=layers) if b.kind == "open" and not b.deflected]
    assert sorted(b.morse_index for b in bands) == [0, 1]
    weight = _weight(0.6, layers)
    x = np.linspace(0, 0.6, 61)

    def D(y):
        y = np.concatenate([[1.0], y])
        xm, ym = (x[1:] + x[:-1]) / 2, (y[1:] + y[:-1]) / 2
        return np.sum(weight(xm, ym) * np.hypot(np.diff(x), np.diff(y)))
    for band in bands:
        y = band.radius(x[1:])
        grad = lambda y: approx_fprime(y, D, 1e-7)
        hess = np.array([(grad(y + e) - grad(y - e)) / 2e-5 for e in 1e-5 * np.eye(y.size)])
        eig = np.linalg.eigvalsh((hess + hess.T) / 2)
        assert int(np.sum(eig < 0)) == band.morse_index, (band, eig[:3])


def _direct_extrapolated(cell, start, ns=(100, 200)):
    from eulag.methods.direct import DirectGradient
    method = DirectGradient()
    method.self_check = False
    a, b = (method._minimise(cell, n, start) for n in ns)
    return a, b, 2 * b.dissipation - a.dissipation          # D_n = D + c/n (deflected: O(1/n))


def test_direct_minimisation_finds_the_deflected_global_minimum_untold():
    # mu(h) in the discretised D, nodes on the interface; from both starts the lowest D is the
    # lid found by shooting only when told (deflection.py)
    cell = Cell(0.5, layers=ROUGH_TOP)
    best = eulag.solve(cell)
    assert best.deflected and best.kind == "closed" and best.h_top == 0.25
    results = [_direct_extrapolated(cell, start) for start in ("open", "closed")]
    a, b, D = min(results, key=lambda t: t[1].dissipation)
    assert b.kind == "closed" and abs(b.h_top - 0.25) <= 0.5 / 200 + 1e-12
    assert abs(b.dissipation - best.dissipation) > abs(D - best.dissipation)    # converging to it
    assert abs(D / best.dissipation - 1) < 2e-5
    # the refracted open band, the runner-up, has the larger D
    runner = min((x for x in eulag.extremals(cell) if not x.deflected), key=lambda x: x.dissipation)
    assert runner.dissipation - best.dissipation > 10 * abs(D - best.dissipation)


def test_direct_minimisation_agrees_on_a_refracted_band():
    cell = Cell(0.5, layers=SLIPPERY_TOP)
    best = eulag.solve(cell)
    _, b, D = _direct_extrapolated(cell, "open")
    assert b.kind == "open" and abs(b.R_c - best.R_c) < 1e-4
    assert abs(D / best.dissipation - 1) < 1e-6


def test_deflected_band_structure():
    bands = eulag.extremals(0.5, layers=((0.45, 3.0),))
    deflected = [b for b in bands if b.deflected]
    assert {b.kind for b in deflected} == {"open", "closed"}
    for b in deflected:
        (g,) = b.segments
        assert g.height == 0.45 and g.mu == 1.0 and 0 <= g.r_to < g.r_from
        assert b.morse_index == (0 if b.kind == "closed" else 1) and b.stable == (b.kind == "closed")
        assert b.radius(0.45) == pytest.approx(g.r_from, abs=1e-6)     # where it arrives from below
        r, h = b.point(np.linspace(0, 1, 2001))
        on = np.abs(h - 0.45) < 1e-12
        spacing = 2 * (g.r_from - g.r_to) / on.sum()          # the samples cover the flat stretch
        assert r[on].min() <= g.r_to + spacing and r[on].max() >= g.r_from - spacing
    leaving = [c for b in deflected for c in b.crossings if c.height == 0.45]
    for c in leaving:       # it leaves at the critical angle: mu_2 sin a = -mu_1
        assert c.angle_below == -math.pi / 2 and abs(3.0 * math.sin(c.angle_above) + 1.0) < 1e-11
    # scaled bands carry their crossings and segments
    b = deflected[0].scaled(2.0)
    assert b.segments[0].height == 0.9 and b.segments[0].r_from == 2 * deflected[0].segments[0].r_from


def test_no_band_runs_along_an_interface_under_a_weaker_layer():
    # a stretch on top of the interface would rise off it (the head falls upward)
    assert not any(b.deflected for b in eulag.extremals(0.5, layers=SLIPPERY_TOP))


def test_methods_that_cannot_carry_the_corner_refuse_the_cell_as_bad_input():
    with pytest.raises(ValueError, match="method 'bvp' does not handle .* one mesh cannot carry the corner"):
        eulag.solve(0.5, layers=SLIPPERY_TOP, method="bvp")
    with pytest.raises(ValueError, match="method 'forward' does not handle .* deflected along the interface"):
        eulag.solve(0.5, layers=ROUGH_TOP, method="forward")
    # forward shooting refracts like reverse shooting where it can
    forward = eulag.solve(0.5, layers=SLIPPERY_TOP, method="forward")
    reverse = eulag.solve(0.5, layers=SLIPPERY_TOP)
    assert abs(forward.R_c - reverse.R_c) < 1e-10
    assert abs(forward.dissipation / reverse.dissipation - 1) < 1e-10
    (f,), (r,) = forward.crossings, reverse.crossings
    assert abs(f.angle_below - r.angle_below) < 1e-9 and abs(f.angle_above - r.angle_above) < 1e-9


def test_forward_shooting_says_when_its_shots_pass_the_critical_angle():
    from eulag.methods.forward import ForwardShooting
    method = ForwardShooting()
    cell = Cell(0.5, layers=((0.05, 0.05),))
    result = method.extremals(cell, 1e-10)
    assert method.critical, "no shot met the critical angle"
    assert result.success or "past the critical angle" in result.message


@pytest.mark.slow
@pytest.mark.parametrize("m, f, behaviour", [
    (0.5, 0.1, "closed in the top layer"), (0.5, 0.3, "refracted"), (2.0, 0.2, "deflected"),
    (2.0, 0.6, "closed in the bottom layer"),
])
def test_layer_map_agrees_with_direct_minimisation(m, f, behaviour):
    # one cell of each kind of the layer map (H/Rs = 0.8): the lowest D that direct minimisation
    # reaches from either start, extrapolated in n, is the shooting's least-dissipation band
    from eulag.scenes.branches import band_behaviour
    cell = Cell(0.8, layers=((f * 0.8, m),))
    best = eulag.solve(cell)
    assert band_behaviour(best) == behaviour
    results = []
    for start in ("open", "closed"):
        try:
            results.append(_direct_extrapolated(cell, start, ns=(200, 400)))
        except eulag.SolveError:          # L-BFGS-B ran out of iterations from this start
            pass
    assert results
    _, b, D = min(results, key=lambda t: t[1].dissipation)
    assert b.kind == best.kind
    assert abs(D / best.dissipation - 1) < 2e-5


def test_morse_index_counts_the_jacobi_zeros_in_every_layer():
    # Weak contrasts (1.05, 0.97, 1.02 from h = 0.1, 0.3, 0.5) barely move the plain cell's extremals
    # at H/R_s = 0.72, so the refracted bands keep its Morse indices; the open saddle's Jacobi zero
    # lies above the lowest interface, so a count in the foot's layer alone would call it a minimum.
    plain = sorted((b.kind, b.morse_index, b.R_c) for b in eulag.extremals(0.72))
    layered = sorted((b.kind, b.morse_index, b.R_c) for b in
                     eulag.extremals(0.72, layers=((0.1, 1.05), (0.3, 0.97), (0.5, 1.02))) if not b.deflected)
    assert [x[:2] for x in layered] == [x[:2] for x in plain] == [("closed", 0), ("open", 0), ("open", 1)]
    assert all(abs(a[2] - b[2]) < 0.06 for a, b in zip(layered, plain))


# ---------------------------------------------------------------- stability of deflected bands

_GAUSS = np.polynomial.legendre.leggauss(4)


def _segment_cost(cell, a, b):
    """The integral of mu(h) r**2 (H + h0 - h) ds along the straight segment a -> b, split where it
    crosses an interface (Gauss-Legendre on each part)."""
    (ra, ha), (rb, hb) = a, b
    cuts = sorted([0.0, 1.0] + [(h_k - ha) / (hb - ha) for h_k, _ in cell.layers if (ha - h_k) * (hb - h_k) < 0])
    length, total = math.hypot(rb - ra, hb - ha), 0.0
    for t0, t1 in zip(cuts[:-1], cuts[1:]):
        mu = cell.mu(ha + 0.5 * (t0 + t1) * (hb - ha))
        t = t0 + (t1 - t0) * (_GAUSS[0] + 1) / 2
        r, h = ra + t * (rb - ra), ha + t * (hb - ha)
        total += mu * np.sum(_GAUSS[1] * r**2 * (cell.H + cell.surcharge - h)) * (t1 - t0) / 2 * length
    return total


def _polygon_of_deflected_band(band, n):
    """Nodes of a polygon along a deflected band and the direction each may move in (None: held):
    the foot and each stretch's arrival r_a are held (the stretch between r_b and r_a lies on its
    interface, where the weight holds it at first order), each r_b and every interface crossing
    move along the interface, the other nodes along their normals, the free end along the surface
    (open) or the axis (closed).  Also the index of each stretch's arrival node."""
    r, h = band.point(np.linspace(0, 1, 20001))
    ons = [np.nonzero(np.abs(h - g.height) < 1e-10)[0] for g in band.segments]
    crossings = [c.height for c in band.crossings if all(abs(c.height - g.height) > 1e-12 for g in band.segments)]
    length = np.sum(np.hypot(np.diff(r), np.diff(h)))
    along = np.array([1.0, 0.0])

    def piece(rr, hh, first_dir, last_dir):
        cuts = [hh[0]] + sorted((c for c in crossings if min(hh[0], hh[-1]) < c < max(hh[0], hh[-1])),
                                reverse=bool(hh[-1] < hh[0])) + [hh[-1]]
        nodes, dirs = [], []
        for k, (c0, c1) in enumerate(zip(cuts[:-1], cuts[1:])):
            i0 = 0 if k == 0 else int(np.argmin(np.abs(hh - c0)))
            i1 = len(hh) - 1 if k == len(cuts) - 2 else int(np.argmin(np.abs(hh - c1)))
            pts = np.vstack([rr[i0:i1 + 1], hh[i0:i1 + 1]])
            pts[1, 0], pts[1, -1] = c0, c1                     # crossings exactly on their interface
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=1)))])
            m = max(4, int(round(n * s[-1] / length)))
            u = np.linspace(0, s[-1], m + 1)
            sub = np.vstack([np.interp(u, s, pts[0]), np.interp(u, s, pts[1])])
            tangent = np.gradient(sub, axis=1)
            normals = np.vstack([-tangent[1], tangent[0]]) / np.hypot(*tangent)
            for i in range(0 if k == 0 else 1, m + 1):
                nodes.append(sub[:, i])
                dirs.append(first_dir if i == 0 else (last_dir if k == len(cuts) - 2 else along) if i == m
                            else normals[:, i])
        return nodes, dirs

    nodes, dirs = piece(r[:ons[0][0] + 1], h[:ons[0][0] + 1], None, None)
    arrivals = []
    for q, g in enumerate(band.segments):
        nodes[-1] = np.array([g.r_from, g.height])
        arrivals.append(len(nodes) - 1)
        start = ons[q][-1]
        if q + 1 < len(band.segments):                     # a middle piece, up to the next stretch
            end = ons[q + 1][0]
            up, up_dirs = piece(r[start:end + 1], h[start:end + 1], along, None)
        elif start < len(r) - 1:
            top = along if band.kind == "open" else np.array([0.0, 1.0])
            up, up_dirs = piece(r[start:], h[start:], along, top)
        else:
            break
        up[0] = np.array([g.r_to, g.height])
        nodes, dirs = nodes + up, dirs + up_dirs
    return np.array(nodes), dirs, arrivals


def _polygon_costs(band, n):
    """The polygon of a deflected band (:func:`_polygon_of_deflected_band`) and the cost of its
    k-th segment as a function of the nodes: a stretch from r_a in to r_b (or the axis) costs
    mu w (r_a**3 - r_b**3)/3 with the friction of the cell below it and the head there, any other
    segment the weight integrated along it (no code of eulag's but the cell's mu(h))."""
    cell = band.cell
    nodes, dirs, arrivals = _polygon_of_deflected_band(band, n)
    stretch = {k: g.height for k, g in zip(arrivals, band.segments)}
    lid = len(nodes) - 1 == arrivals[-1]

    def segment(X, k):
        if k in stretch:
            h = stretch[k]
            r_b = 0.0 if (lid and k == arrivals[-1]) else X[k + 1][0]
            return cell.mu(h - 1e-9) * (cell.H + cell.surcharge - h) * (X[k][0] ** 3 - r_b ** 3) / 3
        return _segment_cost(cell, X[k], X[k + 1])
    return nodes, dirs, segment, len(nodes) - 1 + (1 if lid else 0)


def _polygon_dissipation(band):
    """The polygon's D at n = 40 and 80, extrapolated (its error is O(1/n**2))."""
    D = []
    for n in (40, 80):
        nodes, _, segment, count = _polygon_costs(band, n)
        D.append(sum(segment(nodes, k) for k in range(count)))
    return (4 * D[1] - D[0]) / 3


def _held_stretch_hessian_eigenvalues(band, n=40, eps=1e-5):
    """The Hessian of the polygon's D in the moving nodes' displacements (tridiagonal: each
    segment couples its two nodes), by central differences of the segments that change."""
    nodes, dirs, segment, count = _polygon_costs(band, n)
    free = [i for i, d in enumerate(dirs) if d is not None]
    hess = np.zeros((len(free), len(free)))
    for a, i in enumerate(free):
        for b in range(a, min(len(free), a + 2)):
            j = free[b]
            touched = {k for k in (i - 1, i, j - 1, j) if 0 <= k < count}
            vals = []
            for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                X = nodes.copy()
                X[i] = X[i] + si * eps * dirs[i]
                X[j] = X[j] + sj * eps * dirs[j]
                vals.append(sum(segment(X, k) for k in touched))
            hess[a, b] = hess[b, a] = (vals[0] - vals[1] - vals[2] + vals[3]) / (4 * eps**2)
    return np.linalg.eigvalsh(hess)


@pytest.mark.parametrize("x, p, layers, indices", [
    (0.5, 0.0, ((0.25, 2.0),), [0, 1]),                                # a lid and a deflected open band
    (0.4, 0.3, ((0.2, 1.5),), [0]),                                    # under a load
    (0.6, 0.2, ((0.15, 0.8), (0.3, 2.0), (0.45, 1.2)), [0]),           # three layers, loaded: a lid
    (0.307, 0.19, TWO_STRETCHES, [0, 0, 1, 1]),                        # a lid with two stretches
])
def test_deflected_bands_morse_index_against_the_held_stretch_hessian(x, p, layers, indices):
    bands = [b for b in eulag.extremals(x, layers=layers, surcharge=p) if b.deflected]
    assert bands
    for band in bands:
        eig = _held_stretch_hessian_eigenvalues(band)
        negative = int(np.sum(eig < 0))
        assert negative == band.morse_index and band.stable == (negative == 0), (band.kind, eig[:3])
        assert np.min(np.abs(eig)) > 1e-4                   # no eigenvalue near zero: the count is clear
        # and its D is the polygon's, the stretches costed with the cell's friction and head
        assert abs(_polygon_dissipation(band) / band.dissipation - 1) < 1e-5
    assert sorted(b.morse_index for b in bands) == indices
    if layers == TWO_STRETCHES:
        assert sorted(len(b.segments) for b in bands) == [1, 1, 1, 2]


# ----------------------------------------------------------------- stretches along two interfaces

def _check_two_stretches(x, p, layers, grid, dps):
    rows = reference.two_stretch(x, p, layers, grid=grid, dps=dps)
    assert rows
    found = [b for b in eulag.extremals(x, surcharge=p, layers=layers) if len(b.segments) == 2]
    assert len(found) == len(rows)
    for kind, R_c, h_top, D, (r_a1, r_b1), (r_a2, r_b2) in rows:
        b = _match(found, kind, R_c, h_top, deflected=True)
        low, high = b.segments
        assert (low.height, high.height) == (layers[0][0], layers[1][0])
        for got, want in ((low.r_from, r_a1), (low.r_to, r_b1), (high.r_from, r_a2), (high.r_to, r_b2)):
            assert abs(got - float(want)) < 1e-10
        assert abs(b.dissipation / float(D) - 1) < 1e-10
        # the band leaves the lower stretch at its critical angle: mu_2 |sin a| = mu_1
        leave = next(c for c in b.crossings if c.height == low.height)
        assert abs(leave.mu_above * abs(math.sin(leave.angle_above)) - leave.mu_below) < 1e-9
    return found


def test_a_lid_with_two_stretches_is_a_saddle_above_the_one_stretch_lid():
    bands = eulag.extremals(0.307, surcharge=0.19, layers=TWO_STRETCHES)
    (band,) = [b for b in bands if len(b.segments) == 2]
    low, high = band.segments
    assert band.kind == "closed" and (low.height, high.height) == (0.0426, 0.1564) and high.r_to == 0.0
    # its top is the upper interface it runs along to the axis, in the record and on the curve
    assert band.h_top == 0.1564 and band.h[-1] == 0.1564 and band.r[-1] == 0.0
    r, h = band.point(np.linspace(0.0, 1.0, 401))
    assert abs(h.max() - 0.1564) < 1e-12 and abs(h[-1] - 0.1564) < 1e-12 and abs(r[-1]) < 1e-12
    assert 0 < high.r_from < low.r_to < low.r_from < 1                 # each stretch left inside its arrival
    leave = next(c for c in band.crossings if c.height == low.height)   # at the critical angle of h_1
    assert abs(leave.mu_above * abs(math.sin(leave.angle_above)) - leave.mu_below) < 1e-9
    least = bands[0]                                                    # the lid on h_1 alone
    assert band.morse_index == 1 and len(least.segments) == 1 and least.dissipation < band.dissipation
    from eulag.scenes.filling import band_type
    assert (band_type(band), band_type(least)) == ("lid on h=0.0426 and h=0.1564", "lid on h=0.0426")


@pytest.mark.slow
@pytest.mark.parametrize("x, p, layers", [(0.307, 0.19, TWO_STRETCHES),
                                          (0.3979, 0.0, ((0.1707, 1.879), (0.352, 3.6723)))])
def test_two_stretch_bands_against_the_reference(x, p, layers):
    # (the default run checks these bands' D against the polygon's, and their indices against its Hessian)
    found = _check_two_stretches(x, p, layers, grid=16, dps=20)
    assert all(b.morse_index >= 1 for b in found)          # saddles: never a local minimum here


def test_the_upper_pieces_boundary_term_is_the_derivative_of_its_end_condition():
    # E = -L_p + S'(r) at the interface (the critical-angle condition, = mu_a r**2 w G with the landing
    # residual G = cos phi - mu_b/mu_a) changes along the free-end family by dE/dc = -(P eta' - sigma eta):
    # the boundary term of the second variation, which the index reads, against the slope of G.
    from eulag.search import deflection
    from eulag.shots import refraction
    from eulag.shots.free_ends import FreeEndShot
    for x, p, layers in ((0.5, 0.0, ((0.25, 2.0),)), (0.4, 0.37, ((0.12, 0.9), (0.2, 1.6)))):
        cell = Cell(x, surcharge=p, layers=layers)
        h_k, mu_a = layers[-1]
        mu_b = cell.mu(h_k - 1e-9)
        w_k = x + p - h_k
        for R_c in (0.3, 0.45, 0.6):
            shot = FreeEndShot(cell, "open", R_c, 1e-12, dense=False, stop_at=w_k)
            assert shot.ended == "interface"
            y = shot.descent.y
            r, w, phi = y[0], y[1], y[2]
            eta = y[4] + math.cos(phi) / math.sin(phi) * y[5]
            slope = float(refraction.stop_cos_and_slope(y)[1])
            excess = deflection.upper_boundary_excess(y, w_k, mu_b, mu_a)
            G = math.cos(phi) - mu_b / mu_a
            dE = mu_a * (2 * r * w * eta * G + r * r * w * slope)
            assert abs(excess * eta + dE) < 1e-9 * max(1.0, abs(dE))


def test_a_middle_piece_that_meets_the_lower_interface_outside_its_stretch_makes_no_band():
    # here a middle piece exists (its critical-angle residual at h_1 changes sign between r_a2 = 0.12
    # and 0.2), but it meets h_1 outside where the band arrives there from below (r_b1 > r_a1)
    from eulag.search.deflection import LowerShot
    from eulag.shots import refraction
    cell = Cell(0.6, layers=((0.05, 1.2), (0.35, 2.5)))
    bands = eulag.extremals(cell)
    assert not any(len(b.segments) > 1 for b in bands)
    r_a1 = next(b for b in bands if b.deflected and b.segments[0].height == 0.05).segments[0].r_from
    (w2, _, mu_b2, _), (w1, _, _, _) = refraction.interfaces(cell)
    pieces = [LowerShot(cell, w2, mu_b2, r_a2, 1e-10, stop_at=w1) for r_a2 in (0.12, 0.2)]
    assert all(m.ended == "stopped" for m in pieces) and pieces[0].residual * pieces[1].residual < 0
    assert min(m.descent.y[0] for m in pieces) > r_a1 + 0.02


def test_a_piece_that_leaves_an_interface_upward_returns_to_it_steeper():
    # so a band never leaves a stretch into the stronger layer and comes back onto the same interface
    # at the critical angle (Borzsonyi's leave-and-re-enter): scanned over the scale-free start
    # x = r/w and the angle; as x grows the r**2 of the weight matters less and the return tends to
    # the departure's angle
    from eulag.search.deflection import bump_return
    returned = 0
    for x in np.geomspace(0.01, 100.0, 12):
        for c in np.linspace(0.02, 0.998, 12):
            back = bump_return(x, c)
            if back is not None:
                returned += 1
                assert back < c
    assert returned >= 30
    gaps = [0.5 - bump_return(x, 0.5) for x in (10.0, 100.0, 1000.0)]
    assert 0 < gaps[2] < gaps[1] < gaps[0] and gaps[2] < 2e-3


@pytest.mark.parametrize("x, p, layers", [(0.307, 0.19, TWO_STRETCHES),
                                          (0.4177, 0.0, ((0.3137, 1.2157), (0.3357, 2.0759))),
                                          (0.3615, 0.0, ((0.2101, 1.1061), (0.2291, 1.7396)))])
def test_every_two_stretch_band_sits_over_a_lid_on_its_upper_interface(x, p, layers):
    """Why the search through a middle piece never reaches a stretch that no lower piece reaches:
    the middle piece is the lower-piece shot from h_2 stopped at h_1 at its critical angle; a shot
    from h_2 a little further out crosses h_1 just short of it and runs on as the lower piece from
    h_1 at r_b1 < r_a1, below the floor's point (F < 0), while the shot from (R_s, h_2) lands
    outside (F > 0): between them one lands, the lid on h_2.  Checked here (the two-stretch bands,
    a lid and a deflected open band among them, each with its lid); in the 1,377 random cells of
    issue 29's audit and 1,184 more with friction growing upward at two interfaces (half with a
    middle layer under 0.06 H thick), the middle-piece route never found a stretch that the lower
    pieces had not (the route stays in the search: the argument needs every shot from r_a2 out to
    R_s to land)."""
    bands = eulag.extremals(x, surcharge=p, layers=layers)
    two = [b for b in bands if len(b.segments) == 2]
    assert two
    for band in two:
        upper = band.segments[1].height
        assert any(len(b.segments) == 1 and b.segments[0].height == upper and b.kind == "closed"
                   and b.segments[0].r_to == 0.0 for b in bands), band
    assert {b.kind for b in two} >= ({"closed"} if layers == TWO_STRETCHES else {"closed", "open"})
