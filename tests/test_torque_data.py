"""Torque rows in compare and fit: a torque-only fit of the friction is linear and matches its closed
form; positions and torques together separate the bulk friction from the wall's."""
import sys

import numpy as np
import pytest
from test_cli import run

import eulag

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
import make_examples  # noqa: E402

COUETTE = dict(Rs=85.0, inner_radius=65.0, wall_friction=0.6)
RHO, MM = 1500.0, 1e-3


def _seen(band, h):
    """What a measurement at height h sees: the band's radius, R_c at the surface, the cylinder above a
    wall band's contact (the grains slip along it there)."""
    if h >= band.H:
        return band.R_c
    if band.kind == "wall" and h > band.h_top:
        return band.cell.inner_radius
    return float(band.radius(h))


def _torque_table(seed):
    _, rows = make_examples.torque_rows(seed)
    return rows


def test_a_torque_only_fit_of_the_friction_is_its_closed_form():
    """T = mu T_f(H): the weighted least-squares mu = sum(T f / s^2) / sum(f^2 / s^2), error
    1/sqrt(sum(f^2 / s^2)), with f the torque at mu = 1 of independent solves."""
    rows = [r for r in _torque_table(3) if r[4] is not None]
    data = {"H": [r[0] for r in rows], "torque": [r[4] for r in rows], "sigma_torque": [r[5] for r in rows]}
    result = eulag.fit(data, "friction", density=RHO, length_unit=MM, **COUETTE)
    f = np.array([eulag.solve(r[0], **COUETTE).torque(RHO, 1.0, MM) for r in rows])
    T, s = np.array(data["torque"]), np.array(data["sigma_torque"])
    mu = np.sum(T * f / s**2) / np.sum(f * f / s**2)
    assert result.params["friction"] == pytest.approx(mu, rel=1e-9)
    assert result.errors["friction"] == pytest.approx(1 / np.sqrt(np.sum(f * f / s**2)), rel=1e-6)
    assert result.chi2 == pytest.approx(float(np.sum(((T - mu * f) / s) ** 2)), rel=1e-8)
    assert len(result.torque_rows) == len(rows) and result.rows == ()
    assert result.torque_rows[0].model_torque == pytest.approx(mu * f[0], rel=1e-9)


def test_compare_with_torque_rows_is_an_independent_chi2():
    rows = _torque_table(5)
    data = [dict(zip(("H", "h", "r", "sigma", "torque", "sigma_torque"), ["" if v is None else v for v in row]))
            for row in rows]
    result = eulag.compare(data, density=RHO, friction=0.55, length_unit="mm", **COUETTE)
    chi2 = 0.0
    for row in rows:
        band = eulag.solve(row[0], **COUETTE)
        if row[4] is None:
            chi2 += ((row[2] - _seen(band, row[1])) / row[3]) ** 2
        else:
            chi2 += ((row[4] - band.torque(RHO, 0.55, MM)) / row[5]) ** 2
    assert result.chi2 == pytest.approx(chi2, rel=1e-9)
    assert result.dof == len(rows) and len(result.torque_rows) == 12 and len(result.rows) == 16
    saved = result.as_dict()
    assert saved["cell"] == {"Rs": 85.0, "surcharge": 0.0, "layers": [], "inner_radius": 65.0, "wall_friction": 0.6,
                             "janssen_length": None}
    assert saved["material"]["density"] == RHO and saved["material"]["length_unit"] == MM
    assert saved["eulag"] == eulag.__version__ and saved["units"]["torque"] == "N m"


def _independent_correlation(theta):
    """The correlation of (friction, wall_friction) from the Jacobian of independent solves at theta
    (central differences, 1e-5), weighted by the table's sigmas."""
    rows = [r for r in _torque_table(None)]
    mu, mu_w = theta

    def model(m, w):
        out = []
        for row in rows:
            band = eulag.solve(row[0], Rs=85.0, inner_radius=65.0, wall_friction=w)
            if row[4] is None:
                out.append(_seen(band, row[1]))
            else:
                out.append(band.torque(RHO, m, MM))
        return np.array(out)
    sigma = np.array([r[3] if r[4] is None else r[5] for r in rows])
    step = 1e-5
    J = np.column_stack([(model(mu + step, mu_w) - model(mu - step, mu_w)) / (2 * step),
                         (model(mu, mu_w + step) - model(mu, mu_w - step)) / (2 * step)]) / sigma[:, None]
    cov = np.linalg.inv(J.T @ J)
    err = np.sqrt(np.diag(cov))
    return cov / np.outer(err, err), err


def test_positions_and_torques_fit_both_frictions_with_an_honest_correlation():
    """The example table (examples/couette_torque.csv): both recovered within 3 sigma; the
    correlation matrix is symmetric with ones on its diagonal and equals the one of an independent
    Jacobian; the positions alone fix mu_w, the torques then fix mu."""
    result = eulag.fit(ROOT / "examples" / "couette_torque.csv", ["friction", "wall_friction"], Rs=85.0,
                       inner_radius=65.0, density=RHO, length_unit="mm")
    truth = make_examples.TORQUE[2]
    for name in ("friction", "wall_friction"):
        assert abs(result.params[name] - truth[name]) < 3 * result.errors[name]
    c = result.correlation
    assert c["friction"]["friction"] == 1.0 and c["wall_friction"]["wall_friction"] == 1.0
    assert c["friction"]["wall_friction"] == c["wall_friction"]["friction"]
    rho, err = _independent_correlation((result.params["friction"], result.params["wall_friction"]))
    assert c["friction"]["wall_friction"] == pytest.approx(rho[0, 1], abs=1e-5)
    assert result.errors["friction"] == pytest.approx(err[0], rel=1e-4)
    assert result.errors["wall_friction"] == pytest.approx(err[1], rel=1e-4)
    assert -0.9 < c["friction"]["wall_friction"] < 0      # separated: each kind of data fixes its own


@pytest.mark.slow
def test_the_torque_example_is_recovered_over_50_noise_seeds():
    pulls = []
    for seed in range(50):
        rows = _torque_table(1000 + seed)
        data = [dict(zip(("H", "h", "r", "sigma", "torque", "sigma_torque"), ["" if v is None else v for v in row]))
                for row in rows]
        result = eulag.fit(data, ["friction", "wall_friction"], Rs=85.0, inner_radius=65.0, density=RHO,
                           length_unit="mm")
        truth = make_examples.TORQUE[2]
        pulls.append([(result.params[n] - truth[n]) / result.errors[n] for n in ("friction", "wall_friction")])
    pulls = np.array(pulls)
    assert np.all(np.abs(pulls) < 4.5)
    assert np.all(np.abs(pulls.mean(axis=0)) < 3 / np.sqrt(50))          # unbiased
    assert np.all((np.std(pulls, axis=0) > 0.7) & (np.std(pulls, axis=0) < 1.35))   # errors that mean what they say


def test_torque_rows_need_the_material_and_friction_needs_torque_rows(tmp_path):
    path = ROOT / "examples" / "couette_torque.csv"
    with pytest.raises(ValueError, match="torque rows: give density, length_unit"):
        eulag.compare(path, friction=0.6, **COUETTE)
    out = run("compare", str(path), "--Rs", "85", "--inner-radius", "65", "--wall-friction", "0.6", "--friction", "0.6")
    assert out.returncode == 2 and "give --density, --length-unit" in out.stderr
    with pytest.raises(ValueError, match="free: friction is fixed by torque rows"):
        eulag.fit(ROOT / "examples" / "couette_wall_friction.csv", "friction", **COUETTE)
    mixed = tmp_path / "mixed.csv"
    mixed.write_text("H,h,r,sigma,torque,sigma_torque\n30,30,80,0.5,,\n40,,,,0.3,\n")
    with pytest.raises(ValueError, match="sigma for both kinds or for neither"):
        eulag.compare(mixed, density=RHO, friction=0.6, length_unit="mm", **COUETTE)
