"""No band called least that is not, and no output that lies (issue 29).

Each test fails on the code it was written against: a method that cannot see a lid labelled its
refracted band the least; a derived output path was not checked against the others; a CSV header
named a column its rows lacked.
"""
import csv
import io
import warnings

import pytest
from test_cli import run

import eulag

LID_CELL = dict(H=0.5, layers=((0.25, 2.0),))


def test_forward_does_not_call_its_refracted_band_the_least_where_a_lid_is():
    """The least band of this cell is the lid (D = 0.1387888731, found by the complete default
    method); forward shooting cannot see it, so its answer must not be labelled the least."""
    least = eulag.solve(LID_CELL["H"], layers=LID_CELL["layers"])
    assert least.deflected and least.stats.not_searched == ""
    out = run("solve", "--H", "0.5", "--layer", "0.25:2", "--method", "forward")
    assert out.returncode == 0
    assert "least dissipation:" not in out.stdout
    assert "least of the bands found:" in out.stdout
    assert "did not search bands deflected along an interface" in out.stderr
    first = out.stdout.splitlines()[1]
    assert "D = 0.139043667" in first and least.dissipation < 0.13904


def test_direct_gradient_says_its_band_is_local():
    with pytest.warns(eulag.IncompleteSearchWarning, match="local minimum"):
        band = eulag.solve(LID_CELL["H"], layers=LID_CELL["layers"], method="direct-gradient")
    assert band.stats.not_searched and not band.deflected
    out = run("solve", "--H", "0.5", "--layer", "0.25:2", "--method", "direct-gradient")
    assert out.returncode == 0 and "least dissipation:" not in out.stdout
    assert "local minimum" in out.stderr


def test_complete_methods_warn_of_nothing():
    with warnings.catch_warnings():
        warnings.simplefilter("error", eulag.IncompleteSearchWarning)
        assert eulag.solve(0.3).stats.not_searched == ""
        assert all(b.stats.not_searched == "" for b in eulag.extremals(**LID_CELL))


def test_phase_checks_the_derived_profiles_path_against_the_csv(tmp_path):
    plot, clash = tmp_path / "p.png", tmp_path / "p-profiles.png"
    clash.write_text("keep me")
    out = run("phase", "--plot", str(plot), "--csv", str(clash))
    assert out.returncode == 2 and "-profiles" in out.stderr
    assert clash.read_text() == "keep me" and not plot.exists()


def test_layer_map_boundaries_table_has_one_column_per_header_name(tmp_path):
    path = tmp_path / "map.csv"
    out = run("layer-map", "--H", "0.8", "--num-mu", "1", "--num-height", "1", "--boundaries",
              "--csv", str(path))
    assert out.returncode == 0, out.stderr
    rows = list(csv.reader(io.StringIO(path.read_text())))
    assert all(len(r) == len(rows[0]) for r in rows)
    screen = [line.split() for line in out.stdout.splitlines()]
    assert screen[0][:2] == ["mu_ratio", "height_fraction"]
    # the one cell's row: mu_ratio 0.25 then height_fraction 0.1 under their own names
    assert screen[1][:2] == ["0.25", "0.1"]
    table = dict(zip(rows[0], rows[1]))
    assert table["row"] == "cell" and float(table["mu_ratio"]) == 0.25 and float(table["height_fraction"]) == 0.1


def test_json_names_the_unit_of_every_angle():
    """Angles go out in radians with the unit in the key; the screen prints the same in degrees."""
    import json
    import math
    out = run("solve", "--H", "0.5", "--layer", "0.25:0.5", "--json")
    crossing = json.loads(out.stdout)["best"]["crossings"][0]
    assert "angle_below" not in crossing and {"angle_below_rad", "angle_above_rad"} <= set(crossing)
    screen = run("solve", "--H", "0.5", "--layer", "0.25:0.5").stdout
    degrees = float(screen.split("angle from the vertical ")[1].split(" deg below")[0])
    assert math.isclose(math.degrees(crossing["angle_below_rad"]), degrees, abs_tol=1e-6)
    assert "contact_angle_rad" in json.loads(out.stdout)["best"]


def test_every_real_scalar_is_accepted_and_strings_and_sets_are_not():
    import numpy as np
    band = eulag.solve(0.3)
    assert eulag.solve(np.array(0.3)) == band and eulag.solve(np.float64(0.3)) == band
    assert band.radius(np.array(0.1)) == band.radius(0.1)
    for call, name in [(lambda: eulag.solve("0.3"), "H"), (lambda: band.radius("0.1"), "h"),
                       (lambda: band.point("0.5"), "t"), (lambda: eulag.solve(True), "H"),
                       (lambda: eulag.solve(0.5, layers={(0.25, 2.0)}), "layers"),
                       (lambda: eulag.solve(0.5, surcharge="0.1"), "surcharge")]:
        with pytest.raises(ValueError, match=name):
            call()


def test_bands_compare_by_their_physics_not_their_timing():
    a, b = eulag.solve(0.3), eulag.solve(0.3)       # two solves never take the same seconds
    assert a == b and eulag.solve(0.31) != a


def test_a_couette_transition_returns_plain_floats():
    tr = eulag.transition(inner_radius=0.5, wall_friction=0.5)
    for name in ("Rs", "inner_radius", "wall_friction", "surcharge", "H_touch", "H_open", "H_star"):
        assert type(getattr(tr, name)) is float, name


@pytest.mark.parametrize("args, words", [
    (["solve", "--H", "0.5", "--layer", "0.25:2", "--method", "bvp"], "method 'bvp' does not handle"),
    (["phase-diagram", "--vary", "inner-radius", "--wall-friction", "0.5", "--max-load", "3"], "--max-load"),
    (["--H", "0.3"], "--H comes after a command; give a command first, one of solve"),
    (["slove", "--H", "0.3"], "unknown command 'slove'"),
    ([], "give a command first, one of solve, derive"),
])
def test_bad_input_and_ignored_flags_are_one_line_and_status_2(args, words):
    out = run(*args)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert words in out.stderr and "Traceback" not in out.stderr


def test_help_states_the_limits_of_numeric_flags():
    assert "[1e-13, 1e-2]" in run("solve", "--help").stdout
    text = " ".join(run("phase-diagram", "--help").stdout.split())
    assert "1 to 400" in text and "0 to 10" in text and "0.05 to 0.95" in text
    assert "1 to 100000" in " ".join(run("sweep", "--help").stdout.split())


@pytest.mark.parametrize("inner", [0.96, 0.999999999])
def test_an_inner_cylinder_beyond_the_supported_range_is_refused_everywhere(inner):
    """R_i/R_s > 0.95: the transition failed there (the touching open band lies on its series);
    solve, transition and the CLI refuse it alike, in one line."""
    for call in (lambda: eulag.solve(0.5, inner_radius=inner, wall_friction=0.6),
                 lambda: eulag.transition(inner_radius=inner, wall_friction=0.6)):
        with pytest.raises(ValueError, match=r"inner_radius/Rs = .* outside the supported range \[0, 0.95\]"):
            call()
    out = run("phase", "--inner-radius", str(inner), "--wall-friction", "0.6")
    assert out.returncode == 2 and "supported range" in out.stderr


def test_the_largest_supported_cylinder_has_its_transition():
    tr = eulag.transition(inner_radius=0.95, wall_friction=0.6)
    assert 0.30 < tr.H_touch < 0.32 and tr.order == "first"


def test_a_frictionless_wall_is_refused_with_its_reason():
    with pytest.raises(ValueError, match="wall_friction must be a finite mu_w > 0 .*frictionless wall"):
        eulag.solve(0.5, inner_radius=0.5, wall_friction=0.0)


def test_one_format_for_every_number_and_exact_grid_values(tmp_path):
    path = tmp_path / "m.csv"
    out = run("layer-map", "--H", "0.8", "--num-mu", "5", "--num-height", "3", "--csv", str(path))
    mus = sorted({row.split(",")[0] for row in path.read_text().splitlines()[1:]}, key=float)
    assert mus == ["0.25", "0.5", "1.0", "2.0", "4.0"]
    assert sorted({line.split()[0] for line in out.stdout.splitlines()[1:]}, key=float) == ["0.25", "0.5", "1", "2", "4"]
    sweep = run("sweep", "--from", "0.5", "--to", "0.6", "--num", "4").stdout.splitlines()
    assert sweep[2].split()[0] == "0.533333333333"          # 12 significant digits


def test_map_boundary_curves_come_in_one_order_whatever_the_hash_seed():
    """The layered figures' PDFs differed between runs: the curves were drawn in set order."""
    import os
    import subprocess
    import sys
    code = ("from eulag.scenes.boundaries import curves\n"
            "from types import SimpleNamespace as P\n"
            "pts = [P(x=0.1 * i, y=0.2, between=(a, b)) for i, (a, b) in enumerate(\n"
            "    [('open', 'closed'), ('lid', 'open'), ('refracted', 'lid'), ('closed', 'wall')] * 2)]\n"
            "print([sorted(k) for k in curves(pts, (0.1, 0.1))])")
    runs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env=dict(os.environ, PYTHONHASHSEED=seed)).stdout for seed in ("1", "2", "3")}
    assert len(runs) == 1
