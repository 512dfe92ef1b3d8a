"""Behaviours of the measurement stage a user sees, each pinned by a test that fails when it breaks
(each was seen to fail with the behaviour made wrong in a scratch copy)."""
import json
import math

import numpy as np
import pytest
from test_cli import run

import eulag
from eulag.data import fit as fitting
from eulag.data.compare import chi2_p_value

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def _surface_rows(heights, Rs=1.0, shift=0.0, sigma=0.01, **cell):
    """Surface points of the model's least bands, shifted by ``shift`` (alternating in sign)."""
    rows = []
    for i, H in enumerate(heights):
        rows.append((H, H, eulag.solve(H, Rs=Rs, **cell).R_c + shift * (-1) ** i, sigma))
    return rows


def test_with_sigmas_the_errors_are_not_rescaled_by_the_residuals():
    """The same cell with residuals several times the sigmas gives the same errors (they follow
    from the sigmas and the sensitivities alone)."""
    heights = (0.2, 0.3, 0.4, 0.5)
    close = eulag.fit(_surface_rows(heights, surcharge=0.2, shift=0.001), "surcharge")
    far = eulag.fit(_surface_rows(heights, surcharge=0.2, shift=0.05), "surcharge")
    assert far.chi2 / far.dof > 20 and close.chi2 / close.dof < 1
    for result in (close, far):
        sens = np.array(result.sensitivities["surcharge"]) / 0.01
        assert result.errors["surcharge"] == pytest.approx(1 / math.sqrt(np.sum(sens**2)), rel=1e-6)


def test_a_layer_is_fitted_where_some_filling_heights_lie_above_its_interface():
    truth = 0.7
    rows = [(H, H, eulag.solve(H, layers=((0.35, truth),) if H > 0.35 else ()).R_c, 0.002) for H in (0.3, 0.45, 0.55)]
    result = eulag.fit(rows, "layer_mu_1", layers=((0.35, 1.0),))
    assert result.unidentified == [] and result.params["layer_mu_1"] == pytest.approx(truth, rel=1e-4)
    below = [r for r in rows if r[0] < 0.35] + [(0.32, 0.32, eulag.solve(0.32).R_c, 0.002)]
    result = eulag.fit(below, "layer_mu_1", layers=((0.35, 1.0),))
    assert [u["name"] for u in result.unidentified] == ["layer_mu_1"]
    assert "above every measured filling height" in result.unidentified[0]["reason"]


def test_compare_without_sigmas_scales_to_chi2_equal_to_the_rows():
    rows = [(H, H, eulag.solve(H).R_c + 0.01 * (i % 3 - 1) + 0.002) for i, H in enumerate((0.2, 0.3, 0.4, 0.5, 0.6))]
    result = eulag.compare(rows)
    assert result.chi2 == pytest.approx(len(rows), rel=1e-12)
    assert math.sqrt(np.mean([r.normalised ** 2 for r in result.rows])) == pytest.approx(1.0, rel=1e-12)
    assert result.p_value is None


def test_the_p_value_is_the_upper_tail():
    assert chi2_p_value(0.04, 4) == pytest.approx(0.99980, abs=2e-5)
    assert chi2_p_value(40.0, 4) < 1e-7


def test_filling_starts_from_an_empty_cell_not_from_the_lowest_row():
    """Rows at 0.73 and 0.74 R_s lie between H* and H2: a cell filled from empty is still on its open
    branch there (the least band is the cupola)."""
    tr = eulag.transition()
    assert tr.H_star < 0.73 < 0.74 < tr.H2
    rows = [(0.73, 0.73, 0.5, 0.01), (0.74, 0.74, 0.5, 0.01)]
    filling = eulag.compare(rows, branch="filling")
    assert [r.kind for r in filling.rows] == ["open", "open"]
    assert eulag.compare(rows).rows[0].kind == "closed"


def test_a_radius_up_to_3_sigma_above_Rs_is_noise_and_beyond_is_refused():
    ok = [(0.2, 0.2, 0.95, 0.01), (0.3, 0.1, 1.0 + 2.9 * 0.01, 0.01)]
    eulag.compare(ok)
    bad = [(0.2, 0.2, 0.95, 0.01), (0.3, 0.1, 1.0 + 3.1 * 0.01, 0.01)]
    with pytest.raises(ValueError, match="row 2, column r: .* exceeds Rs = 1 by more than 3 sigma"):
        eulag.compare(bad)


def test_bulk_from_surface_errors_are_the_propagated_sigmas_at_Rs_95():
    """r_err against a Monte Carlo of the points' sigmas (1000 draws), in a cell of R_s = 95 mm."""
    Rs = 95.0
    heights = np.arange(20.0, 66.0, 5.0)
    sigma = np.full(heights.size, 0.1)
    r = np.array([eulag.solve(H, Rs=Rs).R_c for H in heights])
    points = {"H": heights, "r": r, "sigma": sigma}
    profile = eulag.bulk_from_surface(points, 40.0, Rs)
    rng = np.random.default_rng(11)
    draws = []
    for _ in range(1000):
        noisy = {"H": heights, "r": r + rng.normal(0.0, sigma)}
        draws.append(np.interp(profile.h, *(lambda p: (p.h, p.r))(eulag.bulk_from_surface(noisy, 40.0, Rs))))
    spread = np.std(draws, axis=0)
    inside = profile.h < 0.9 * profile.h[-1]
    np.testing.assert_allclose(profile.r_err[inside][1:], spread[inside][1:], rtol=0.12)


def test_solve_json_lists_every_extremal_the_best_among_them():
    out = run("solve", "--H", "0.72", "--json")
    data = json.loads(out.stdout)
    bands = eulag.extremals(0.72)
    assert len(data["extremals"]) == len(bands) == 3
    assert data["best"] in data["extremals"]
    assert [b["kind"] for b in data["extremals"]] == [b.kind for b in bands]


def test_the_transition_scales_with_Rs():
    one, two = eulag.transition(), eulag.transition(Rs=2.0)
    for name in ("H1", "H_star", "H2"):
        assert getattr(two, name) == pytest.approx(2 * getattr(one, name), rel=1e-12)
    out = run("phase", "--Rs", "2")
    for name, value in (("H1", one.H1), ("H2", one.H2)):
        line = next(x for x in out.stdout.splitlines() if x.startswith(f"{name} = "))
        assert float(line.split()[2]) == pytest.approx(2 * value, rel=1e-11)


def _captured(monkeypatch, method):
    from matplotlib.axes import Axes
    calls = []
    original = getattr(Axes, method)

    def spy(self, *args, **kwargs):
        calls.append((args, kwargs))
        return original(self, *args, **kwargs)
    monkeypatch.setattr(Axes, method, spy)
    return calls


def test_the_bulk_panel_draws_sigma_as_an_error_in_r(tmp_path, monkeypatch):
    calls = _captured(monkeypatch, "errorbar")
    rows = [(0.4, 0.4, eulag.solve(0.4).R_c, 0.01), (0.4, 0.2, float(eulag.solve(0.4).radius(0.2)), 0.02)]
    from eulag.tools.figures.measurements import plot_comparison
    plot_comparison(eulag.compare(rows), tmp_path / "c.png")
    bulk = [kw for args, kw in calls if "xerr" in kw]
    assert bulk and bulk[0]["xerr"] == [0.02] and "yerr" not in bulk[0]


def test_fig5_puts_H1_at_the_lower_fold_and_H2_at_the_upper(tmp_path, monkeypatch):
    calls = _captured(monkeypatch, "text")
    from eulag.tools.figures import plot_phase
    tr = eulag.transition()
    plot_phase(tr, tmp_path / "f5.png")
    where = {}
    for args, _ in calls:
        if len(args) >= 3 and args[2] in ("$H_1$", "$H_2$"):
            where.setdefault(args[2], args[0])
    assert where["$H_1$"] == pytest.approx(0.6968031, abs=1e-6) and where["$H_2$"] == pytest.approx(0.7426792, abs=1e-6)


def test_the_cli_chi2_is_the_sum_over_the_model_radii(tmp_path):
    path = ROOT / "examples" / "fenistein_fig2_surface.csv"
    out = run("compare", str(path), "--Rs", "95", "--json")
    chi2 = json.loads(out.stdout)["chi2"]
    table = eulag.read_measurements(path)
    expected = sum(((r - eulag.solve(H, Rs=95.0).R_c) / s) ** 2 for H, r, s in zip(table.H, table.r, table.sigma))
    assert chi2 == pytest.approx(expected, rel=1e-10)
