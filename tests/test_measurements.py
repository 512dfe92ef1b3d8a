"""Measurements against the model (issue 28): tables checked row by row, compare's chi2, the
surface-bulk relation on a user's points, and fits that recover known parameters with honest errors.

The synthetic tables are the model's own bands at known parameters (found by eulag.solve and
extremals, independently of the fit) plus seeded Gaussian noise; a fit must find the parameters it
was not given.
"""
import csv
import importlib.util
import pathlib

import numpy as np
import pytest

import eulag
from eulag.data import fit as fitting
from eulag.data.predict import CellSpec, predict
from test_cli import run

ROOT = pathlib.Path(__file__).resolve().parents[1]

# ----------------------------------------------------------------- tables


def _write(tmp_path, text, name="t.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("text, words", [
    ("", "empty"),
    ("0.3,0.3,0.95\n", "header"),
    ("H,x,r\n", "no rows"),
    ("H,h,q\n0.3,0.3,0.9\n", "no column r"),
    ("H,h,r\n0.3,0.3,nan\n", "line 2, column r"),
    ("H,h,r\n0.3,0.3,0.9\n0.3,0.2,inf\n", "line 3, column r"),
    ("H,h,r\n0.3,-0.1,0.9\n", "line 2, column h: -0.1 is negative"),
    ("H,h,r\n0.3,0.4,0.9\n", "line 2, column h: h = 0.4 lies above"),
    ("H,h,r\n0.3,0.2,1.2\n", "line 2, column r: r = 1.2 exceeds Rs"),
    ("# a comment\n\nH,h,r\n# another\n0.3,0.2,1.2\n", "line 5, column r: r = 1.2 exceeds Rs"),
    ("H,h,r\n500,0.2,0.9\n", "line 2, column H: H/Rs = 500"),
    ("H,h,r,sigma\n0.3,0.2,0.9,0.01\n0.3,0.1,0.95,\n", "line 3, column sigma: missing"),
    ("H,h,r\n0.3,0.2,abc\n", "line 2, column r: not a number"),
    ("# only a comment\n\n# and another\n", "no header"),
    ("H,torque,r\n0.3,0.2,0.9\n", "line 2: a row is one kind"),
    ("H,torque,sigma_torque\n0.3,0.2,0.01\n0.4,0.3,\n", "line 3, column sigma_torque: missing"),
])
def test_a_bad_table_is_one_error_naming_its_row_and_column(tmp_path, text, words):
    path = _write(tmp_path, text)
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
        eulag.compare(path, density=1500, friction=0.6, length_unit=1e-3)
    out = run("compare", path, "--density", "1500", "--friction", "0.6", "--length-unit", "mm")
    errors = [line for line in out.stderr.splitlines() if not line.startswith("eulag: warning: ")]
    assert out.returncode == 2 and len(errors) == 1 and errors[0].startswith("eulag: error: ")
    assert "Traceback" not in out.stderr


def test_fewer_rows_than_free_parameters_and_extra_columns(tmp_path):
    path = _write(tmp_path, "H,h,r,note\n0.3,0.3,0.95,a\n")
    with pytest.warns(UserWarning, match="columns ignored: note"):
        with pytest.raises(ValueError, match="not more than the 1 free parameters"):
            eulag.fit(path, ["split_radius"])
    out = run("fit", path, "--free", "split_radius")
    assert out.returncode == 2 and "free parameters" in out.stderr


def test_a_table_comes_from_a_path_columns_or_rows_alike(tmp_path):
    rows = [(0.3, 0.3, 0.95), (0.3, 0.15, 0.97), (0.5, None, 0.8)]
    path = _write(tmp_path, "H,h,r\n0.3,0.3,0.95\n0.3,0.15,0.97\n0.5,,0.8\n")
    a = eulag.compare(path)
    b = eulag.compare({"H": [0.3, 0.3, 0.5], "h": [0.3, 0.15, 0.5], "r": [0.95, 0.97, 0.8]})
    c = eulag.compare(rows)
    assert a.rows == b.rows == c.rows and a.rows[2].h == 0.5


# ----------------------------------------------------------------- compare


def _model_rows(spec, heights, fractions):
    H = np.repeat(heights, len(fractions))
    h = np.array([f * x for x in heights for f in fractions])
    r, kinds, _ = predict(spec, H, h)
    return H, h, r, kinds


def test_compare_on_the_models_own_bands_has_no_residual_and_the_right_kinds():
    # the bands found here by eulag.solve directly, not by compare's own path
    H = [0.3, 0.72, 1.2]
    rows = []
    for x in H:
        band = eulag.solve(2 * x, Rs=2.0)
        rows += [(2 * x, 2 * x, band.R_c if band.kind == "open" else 0.0),
                 (2 * x, 0.2 * x, float(band.radius(0.2 * x)))]
    result = eulag.compare(rows, Rs=2.0)
    assert max(abs(r.residual) for r in result.rows) < 1e-12
    assert [r.kind for r in result.rows] == ["open", "open", "open", "open", "closed", "closed"]   # H* = 0.7256


def test_compare_chi2_is_distributed_with_its_degrees_of_freedom():
    """Data drawn from the model with noise sigma: over 60 seeds the mean chi2 is the number of rows
    (15) within 4 standard errors of the mean (sd of chi2 with 15 dof: sqrt(30))."""
    heights, fractions = [0.2, 0.35, 0.5, 0.6, 0.65], (1.0, 0.6, 0.3)
    H, h, r, _ = _model_rows(CellSpec(), heights, fractions)
    chis = []
    for seed in range(60):
        noisy = r + np.random.default_rng(seed).normal(0.0, 0.004, r.size)
        chis.append(eulag.compare({"H": H, "h": h, "r": noisy, "sigma": np.full(r.size, 0.004)}).chi2)
    assert abs(np.mean(chis) - 15) < 4 * np.sqrt(30 / 60)


def test_filling_and_emptying_follow_their_branches_through_the_hysteresis_window():
    """Inside H1 < H < H2 (0.6968, 0.7427) filling keeps the open band, emptying the cupola; the
    least-dissipation band changes at H* = 0.7256."""
    rows = [(x, x, 0.5) for x in (0.60, 0.70, 0.71, 0.73, 0.74, 0.80)]
    kinds = {br: [r.kind for r in eulag.compare(rows, branch=br).rows] for br in ("global", "filling", "emptying")}
    assert kinds["global"] == ["open", "open", "open", "closed", "closed", "closed"]
    assert kinds["filling"] == ["open", "open", "open", "open", "open", "closed"]
    assert kinds["emptying"] == ["open", "closed", "closed", "closed", "closed", "closed"]


def test_compare_command_writes_what_it_computes(tmp_path):
    path = _write(tmp_path, "H,h,r,sigma\n0.3,0.3,0.95,0.01\n0.3,0.15,0.97,0.01\n0.5,0.5,0.8,0.01\n")
    out_csv = tmp_path / "rows.csv"
    out = run("compare", path, "--csv", str(out_csv), "--plot", str(tmp_path / "c.png"))
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(out_csv.open()))
    api = eulag.compare(path)
    assert [float(r["model_r"]) for r in rows] == [r.model_r for r in api.rows]
    assert [float(r["h"]) for r in rows] == [0.3, 0.15, 0.5] and rows[0]["kind"] == "open"
    assert f"chi2 = {api.chi2:.6g} for 3 degrees of freedom" in out.stdout
    assert (tmp_path / "c.png").stat().st_size > 10000


# ----------------------------------------------------------------- the surface-bulk relation


def test_the_models_own_surface_positions_give_back_its_bulk_band():
    """The relation holds exactly for the model; 25 surface points 0.025 apart in H/R_s leave the
    interpolation error, below 2e-5 R_s (measured 7e-6 at H = 0.3 and 0.5)."""
    heights = np.linspace(0.05, 0.65, 25)
    rows = [(x, x, eulag.solve(x).R_c) for x in heights]
    for H in (0.3, 0.5):
        profile = eulag.bulk_from_surface(rows, H, 1.0)
        band = eulag.solve(H)
        assert profile.h.size > 40 and np.max(np.abs(profile.r - band.radius(profile.h))) < 2e-5


def test_the_surface_bulk_errors_scale_with_the_points_sigma():
    heights = np.linspace(0.05, 0.65, 13)
    rc = [eulag.solve(x).R_c for x in heights]
    one = eulag.bulk_from_surface({"H": heights, "r": rc, "sigma": np.full(13, 1e-3)}, 0.5, 1.0)
    two = eulag.bulk_from_surface({"H": heights, "r": rc, "sigma": np.full(13, 2e-3)}, 0.5, 1.0)
    assert one.r_err[0] == 0.0 and np.all(one.r_err[1:] > 0)
    assert np.allclose(two.r_err, 2 * one.r_err)


def test_the_papers_fig2_cell_from_its_fit_function():
    """The surface positions of the fit R_c = R_s (1 - (H/R_s)**2.5) (R_s = 95 mm, H = 5 ... 65 mm)
    give a bulk band at H = 49 mm up to within 5 mm of the surface (the data's range allows it),
    which lies inward of the model's band, as the fit's R_c lies inward of the model's."""
    profile = eulag.bulk_from_surface(ROOT / "examples" / "fenistein_fig2_surface.csv", 49.0, 95.0)
    band = eulag.solve(49.0, Rs=95.0)
    assert profile.h[-1] > 44.0
    assert np.all(profile.r[1:] < band.radius(profile.h[1:]))


def test_the_surface_bulk_relation_refuses_what_it_cannot_use():
    with pytest.raises(ValueError, match="not monotone"):
        eulag.bulk_from_surface([(0.1, 0.1, 0.99), (0.2, 0.2, 0.97), (0.3, 0.3, 0.98), (0.4, 0.4, 0.9)], 0.25, 1.0)
    with pytest.raises(ValueError, match="row 2, column h: bulk_from_surface takes surface points"):
        eulag.bulk_from_surface([(0.1, 0.1, 0.99), (0.2, 0.1, 0.97), (0.3, 0.3, 0.9)], 0.25, 1.0)
    with pytest.raises(ValueError, match="outside the surface data's range"):
        eulag.bulk_from_surface([(0.1, 0.1, 0.99), (0.2, 0.2, 0.97), (0.3, 0.3, 0.9)], 0.5, 1.0)


# ----------------------------------------------------------------- fits

#: scene -> (the cell given to the fit, the free parameter, its true value, the true cell, heights,
#: fractions of H measured, sigma)
SCENES = {
    "Couette mu_w": (dict(Rs=85.0, inner_radius=65.0), "wall_friction", 0.6,
                     CellSpec(85.0, 0.0, (), 65.0, 0.6), (35.0, 50.0, 65.0, 80.0), (1.0, 0.25, 0.15, 0.08), 0.4),
    "two-layer mu_2": (dict(layers=((0.2, 1.0),)), "layer_mu_1", 0.7, CellSpec(1.0, 0.0, ((0.2, 0.7),)),
                       (0.3, 0.45, 0.6), (1.0, 0.8, 0.6, 0.4), 0.004),
    "loaded split radius": (dict(surcharge=0.3), "split_radius", 0.97, CellSpec(0.97, 0.3),
                            (0.2, 0.35, 0.5), (1.0, 0.75, 0.5), 0.003),
}


def _synthetic(scene, seed=None):
    _, _, _, truth, heights, fractions, sigma = SCENES[scene]
    H, h, r, _ = _model_rows(truth, heights, fractions)
    if seed is not None:
        r = r + np.random.default_rng(seed).normal(0.0, sigma, r.size)
    return {"H": H, "h": h, "r": r, "sigma": np.full(r.size, sigma)}


@pytest.mark.parametrize("scene", list(SCENES))
def test_noise_free_data_recover_the_parameter_to_1e_8(scene):
    cell, name, true, *_ = SCENES[scene]
    result = eulag.fit(_synthetic(scene), [name], profile_points=3, **cell)
    assert abs(result.params[name] - true) < 1e-8 * max(1.0, true)
    assert result.chi2 < 1e-12 and result.unidentified == []


@pytest.mark.parametrize("scene", list(SCENES))
def test_the_fit_recovers_the_parameter_within_its_error_on_three_seeds(scene):
    """The quick version of the slow 50-seed check below."""
    cell, name, true, *_ = SCENES[scene]
    for seed in range(3):
        result = eulag.fit(_synthetic(scene, seed), [name], profile_points=3, **cell)
        assert abs(result.params[name] - true) < 3 * result.errors[name], (scene, seed)
        assert result.dof == len(result.rows) - 1 and result.p_value is not None


@pytest.mark.slow
@pytest.mark.parametrize("scene", list(SCENES))
def test_over_50_seeds_the_errors_are_honest(scene):
    """Within 2 sigma in at least 90% of 50 seeds, and the reported sigma within 30% of the spread."""
    cell, name, true, *_ = SCENES[scene]
    values, errors = [], []
    for seed in range(50):
        result = eulag.fit(_synthetic(scene, 100 + seed), [name], profile_points=3, **cell)
        values.append(result.params[name])
        errors.append(result.errors[name])
    values, errors = np.array(values), np.array(errors)
    assert np.mean(np.abs(values - true) < 2 * errors) >= 0.9
    assert abs(np.median(errors) / np.std(values, ddof=1) - 1) < 0.3


def test_sensitivities_agree_with_plain_differences_on_fresh_cells():
    """Richardson's sensitivities against a central difference at another step, to 1e-6 relative."""
    cases = [(CellSpec(85.0, 0.0, (), 65.0, 0.55), ("wall_friction",), [0.55], (42.0, 57.0), (0.2, 0.1)),
             (CellSpec(1.0, 0.15, ((0.17, 0.8), (0.33, 1.6), (0.41, 0.6))), ("layer_height_2", "surcharge"),
              [0.33, 0.15], (0.45,), (1.0, 0.3, 0.1))]
    for spec, names, theta, heights, fractions in cases:
        H = np.repeat(heights, len(fractions))
        h = np.array([f * x for x in heights for f in fractions])

        def radii(values):
            return predict(fitting.with_values(spec, names, values), H, h)[0]
        scales = [max(abs(v), 0.1) for v in theta]
        ours = fitting.sensitivities(radii, theta, scales, [(0.0, 10.0)] * len(theta))
        for j in range(len(theta)):
            step = 3e-5 * scales[j]
            up, down = np.array(theta, float), np.array(theta, float)
            up[j] += step
            down[j] -= step
            plain = (radii(up) - radii(down)) / (2 * step)
            scale = np.max(np.abs(plain))
            assert scale > 1e-3 and np.max(np.abs(ours[:, j] - plain)) < 1e-6 * scale, (names[j], ours[:, j], plain)


def test_a_parameter_the_data_cannot_fix_is_reported_not_given_a_number():
    """Every wall band's point above its contact sits at R_i: mu_w moves none of them."""
    spec = CellSpec(85.0, 0.0, (), 65.0, 0.6)
    H, h, r, kinds = _model_rows(spec, (50.0, 65.0, 80.0), (1.0, 0.5, 0.35))
    assert set(kinds) == {"wall"}
    result = eulag.fit({"H": H, "h": h, "r": r, "sigma": np.full(r.size, 0.4)}, ["wall_friction"],
                       Rs=85.0, inner_radius=65.0, profile_points=3)
    assert "wall_friction" not in result.params and result.unidentified[0]["name"] == "wall_friction"
    assert "no modelled radius changes with it" in result.unidentified[0]["reason"]
    layered = eulag.fit({"H": [0.3, 0.3, 0.35], "h": [0.3, 0.1, 0.35], "r": [0.95, 0.97, 0.94]},
                        ["layer_mu_1", "split_radius"], layers=((0.4, 2.0),), profile_points=3)
    assert [u["name"] for u in layered.unidentified] == ["layer_mu_1"]
    assert "above every measured filling height" in layered.unidentified[0]["reason"]


def test_fit_command_json_has_the_fields_of_the_issue(tmp_path):
    import json
    path = ROOT / "examples" / "loaded_split_radius.csv"
    out = run("fit", str(path), "--surcharge", "0.3", "--free", "split_radius", "--json", "--quiet")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"params", "errors", "correlation", "chi2", "dof", "rows", "unidentified"} <= set(data)
    assert abs(data["params"]["split_radius"] - 0.97) < 3 * data["errors"]["split_radius"]
    assert data["dof"] == 8 and len(data["rows"]) == 9


def test_the_example_tables_are_what_their_script_writes():
    """The committed tables are the script's output, to the character where the compiled kernels run
    (they were written so); the numpy path's integrator rounds the model's radii differently in
    their 12th digit, so there every number must agree to 1e-10 relative and every other
    character exactly."""
    from eulag.shots import compiled
    spec = importlib.util.spec_from_file_location("make_examples", ROOT / "examples" / "make_examples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name, text in module.tables().items():
        committed = (ROOT / "examples" / name).read_text()
        if compiled.enabled():
            assert committed == text, name
            continue
        lines, made = committed.splitlines(), text.splitlines()
        assert len(lines) == len(made) and lines[:2] == made[:2], name          # the header, the columns
        for a, b in zip(lines[2:], made[2:]):
            x, y = a.split(","), b.split(",")
            assert len(x) == len(y) and [v == "" for v in x] == [v == "" for v in y], name
            assert np.allclose([float(v) for v in x if v], [float(v) for v in y if v], rtol=1e-10, atol=0), name
