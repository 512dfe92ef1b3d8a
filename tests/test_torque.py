"""The torque a rheometer measures: T = 2 pi g rho mu D in N m, its small-H law derived by SymPy,
T(H) with both branches, and the jump of dT/dH at H*; each against an independent computation."""
import math

import numpy as np
import pytest
from test_cli import run

import eulag
from eulag.equations import derivation
from eulag.scenes import torque

G, RHO, MU, MM = 9.80665, 1500.0, 0.6, 1e-3


def _t_at_height(band, height, past=False):
    """The curve parameter where the band (rising) reaches ``height`` (``past``: where it leaves it
    upward, the end of a stretch along it), by bisection on its points."""
    a, b = 0.0, 1.0
    for _ in range(80):
        m = 0.5 * (a + b)
        h = band.point(m)[1]
        if h < height or (past and h == height):
            a = m
        else:
            b = m
    return b if past else a


def quadrature_dissipation(band, n=200001):
    """int mu r**2 w ds over the band's points by Simpson's rule on each layer's part (stretches on
    their weak side): an integral of the profile, not the shots' accumulated D."""
    from scipy.integrate import simpson
    cell = band.cell
    cuts = sorted({_t_at_height(band, c.height) for c in band.crossings}
                  | {_t_at_height(band, g.height) for g in band.segments}
                  | {_t_at_height(band, g.height, past=True) for g in band.segments} - {1.0})
    edges = [0.0] + cuts + [1.0]
    total = 0.0
    for a, b in zip(edges, edges[1:]):
        t = np.linspace(a, b, n)
        r, h = band.point(t)
        if band.segments and np.all(np.abs(h - h[n // 2]) <= 1e-12 * band.Rs):   # a stretch: mu r**2 w dr
            seg = next(g for g in band.segments if abs(g.height - h[n // 2]) <= 1e-12 * band.Rs)
            w = cell.H + cell.surcharge - seg.height
            total += seg.mu * w * abs(r[0] ** 3 - r[-1] ** 3) / 3
            continue
        mu = cell.mu(0.5 * (h[0] + h[-1]))
        speed = np.hypot(np.gradient(r, t), np.gradient(h, t))
        total += mu * simpson(r**2 * (cell.H + cell.surcharge - h) * speed, x=t)
    if band.kind == "wall":
        total += cell.wall_cost(band.h_top)
    return total


@pytest.mark.parametrize("H, kwargs", [(0.43, {}), (1.3, {}), (0.31, dict(surcharge=0.5)),
                                       (0.52, dict(layers=((0.25, 0.5),))), (0.5, dict(layers=((0.25, 2.0),))),
                                       (0.8, dict(inner_radius=65 / 85, wall_friction=0.6))])
def test_the_torque_is_2_pi_g_rho_mu_times_the_functional_on_the_band(H, kwargs):
    for unit_band in eulag.extremals(H, **kwargs):
        band = unit_band.scaled(95.0)
        T = band.torque(RHO, MU, MM)
        expected = 2 * math.pi * G * RHO * MU * quadrature_dissipation(band) * MM**4
        assert T == pytest.approx(expected, rel=2e-8), (H, kwargs, band.kind)


def test_the_torque_checks_its_arguments():
    band = eulag.solve(0.3)
    for name, args in (("density", (-1.0, 0.6, 1e-3)), ("friction", (1500.0, 0.0, 1e-3)),
                       ("length_unit", (1500.0, 0.6, float("nan"))), ("density", (True, 0.6, 1e-3))):
        with pytest.raises(ValueError, match=name):
            band.torque(*args)


def test_small_fillings_follow_the_derived_law():
    """T = pi g rho mu R_s**2 H**2 (1 - x**2/4 - x**4/24 - 5 x**6/192 ...), x = H/R_s, from SymPy: the
    computed torque's distance from the law through x**8 falls as the next order, x**10."""
    law = derivation.small_height_dissipation(3)
    x = law.free_symbols.pop()
    assert law.coeff(x, 2) == pytest.approx(0.5) and law.coeff(x, 4) == pytest.approx(-1 / 8)
    Rs = 95.0
    errors = []
    for ratio in (0.05, 0.1):
        band = eulag.solve(ratio * Rs, Rs=Rs)
        T = band.torque(RHO, MU, MM)
        leading = math.pi * G * RHO * MU * (Rs * MM) ** 2 * (ratio * Rs * MM) ** 2
        assert T == pytest.approx(leading, rel=ratio**2 / 2)
        predicted = 2 * math.pi * G * RHO * MU * (Rs * MM) ** 4 * float(law.subs(x, ratio))
        errors.append(abs(T / predicted - 1))
    assert errors[1] < 5e-9 and errors[0] < errors[1] / 2**8


def branch_slope(H, kind, kwargs, step=1e-5):
    """dD/dH of the stable band of ``kind`` by central differences of independent solves."""
    def D(x):
        minima = [b for b in eulag.extremals(x, **kwargs) if b.kind == kind and b.stable]
        return min(minima, key=lambda b: b.dissipation).dissipation
    return (D(H + step) - D(H - step)) / (2 * step)


@pytest.mark.parametrize("H, kind, kwargs", [(0.43, "open", {}), (1.2, "closed", {}), (0.31, "open", dict(surcharge=0.5)),
                                             (1.0, "closed", dict(surcharge=0.3)),
                                             (0.52, "open", dict(layers=((0.25, 0.5),))),
                                             (0.5, "closed", dict(layers=((0.25, 2.0),))),
                                             (0.8, "wall", dict(inner_radius=65 / 85, wall_friction=0.6)),
                                             (0.7, "wall", dict(inner_radius=65 / 85, wall_friction=0.6, surcharge=0.2)),
                                             # Janssen's pressure: P'(z) in the bulk, the stretch and the slip
                                             (0.43, "open", dict(janssen_length=0.5)),
                                             (1.0, "closed", dict(janssen_length=0.7)),
                                             (0.35, "open", dict(janssen_length=0.5, surcharge=0.3)),
                                             (0.52, "open", dict(janssen_length=0.6, layers=((0.25, 0.5),))),
                                             (0.5, "closed", dict(janssen_length=0.6, layers=((0.25, 2.0),))),
                                             (0.8, "wall", dict(janssen_length=0.6, inner_radius=65 / 85,
                                                                wall_friction=0.6))])
def test_the_slope_read_from_a_band_is_the_slope_of_its_branch(H, kind, kwargs):
    band = min([b for b in eulag.extremals(H, **kwargs) if b.kind == kind and b.stable], key=lambda b: b.dissipation)
    assert torque.dissipation_slope(band) == pytest.approx(branch_slope(H, kind, kwargs), rel=1e-7)


def test_T_of_H_rows_marks_and_the_slope_jump_at_H_star():
    Rs = 95.0
    heights = np.array([20.0, 50.0, 67.5, 69.5, 80.0])
    curve = torque.torque_curve(heights, Rs, density=RHO, friction=MU, length_unit="mm")
    tr = eulag.transition(Rs)
    assert curve.marks == {"H1": tr.H1, "H_star": tr.H_star, "H2": tr.H2}
    for row in curve.rows:
        least = eulag.solve(row.H, Rs=Rs)
        assert row.kind == least.kind
        assert row.torque == pytest.approx(least.torque(RHO, MU, MM), rel=1e-12)
        window = tr.H1 < row.H < tr.H2
        assert sorted(k for k, _, _ in row.minima) == (["closed", "open"] if window else [least.kind])
    # T is continuous at H*: both minima there have the torque the curve reports
    open_star, closed_star = sorted(tr.bands_H_star, key=lambda b: b.kind != "open")
    assert curve.torque_at_H_star == pytest.approx(open_star.torque(RHO, MU, MM), rel=1e-10)
    assert curve.torque_at_H_star == pytest.approx(closed_star.torque(RHO, MU, MM), rel=1e-10)
    # the slopes on either side, against differences of independent solves (in N m per m)
    per_m = 2 * math.pi * G * RHO * MU * MM**3
    below = branch_slope(tr.H_star / Rs, "open", {}) * Rs**3 * per_m
    above = branch_slope(tr.H_star / Rs, "closed", {}) * Rs**3 * per_m
    assert curve.kinds_at_H_star == ("open", "closed")
    assert curve.slope_below == pytest.approx(below, rel=1e-6)
    assert curve.slope_above == pytest.approx(above, rel=1e-6)
    assert curve.slope_jump == pytest.approx(above - below, rel=1e-5) and curve.slope_jump < 0


def test_the_torque_command_and_the_solve_column(tmp_path):
    out_csv = tmp_path / "t.csv"
    out = run("torque", "--H", "20:80:4", "--Rs", "95", "--length-unit", "mm", "--density", "1500",
              "--friction", "0.6", "--csv", str(out_csv), "--quiet")
    assert out.returncode == 0, out.stderr
    lines = out_csv.read_text().splitlines()
    assert lines[0] == "H,kind,torque_Nm,open_Nm,closed_Nm,wall_Nm"
    H, kind, T = lines[2].split(",")[:3]
    assert float(H) == 40.0 and kind == "open"
    assert float(T) == pytest.approx(eulag.solve(40.0, Rs=95).torque(RHO, MU, MM), rel=1e-12)
    assert "jump of" in out.stdout and "H_star" in out.stdout
    profile = tmp_path / "p.csv"
    out = run("solve", "--H", "40", "--Rs", "95", "--density", "1500", "--friction", "0.6", "--length-unit", "mm",
              "--csv", str(profile))
    assert out.returncode == 0 and "torque T = " in out.stdout
    head, first = profile.read_text().splitlines()[:2]
    assert head == "h,r,torque_Nm" and float(first.split(",")[2]) == pytest.approx(float(T), rel=1e-12)
    for args, message in ((["--density", "1500"], "needs --friction, --length-unit"),
                          (["--density", "1500", "--friction", "0.6", "--length-unit", "parsec"], "length_unit")):
        out = run("solve", "--H", "40", "--Rs", "95", *args)
        assert out.returncode == 2 and message in out.stderr and len(out.stderr.splitlines()) == 1
    out = run("torque", "--H", "80:20:4", "--Rs", "95", "--length-unit", "mm", "--density", "1500", "--friction", "0.6")
    assert out.returncode == 2 and "--H" in out.stderr
