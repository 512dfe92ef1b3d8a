"""The measurement stage guarded as the search is: no input overwritten, a fit at a bound said to be
there, bounds checked before any work.  Each test fails on the code before these guards."""
import hashlib
import json
import os

import numpy as np
import pytest
from test_cli import run

import eulag

TWO_ROWS = "H,h,r,sigma\n20,20,93.2,0.5\n30,30,89.9,0.5\n"


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("command, flag", [(["compare"], "--csv"), (["compare"], "--plot"),
                                           (["fit", "--free", "surcharge"], "--plot")])
def test_no_output_overwrites_the_measurement_table(tmp_path, command, flag):
    data = tmp_path / "data.csv"
    data.write_text(TWO_ROWS)
    before = _digest(data)
    for target in (str(data), str(tmp_path / "." / "data.csv")):
        out = run(command[0], str(data), "--Rs", "95", *command[1:], flag, target)
        assert out.returncode == 2, out.stderr
        assert "would overwrite the input" in out.stderr and "Traceback" not in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1
    # a link to the table is the table
    link = tmp_path / "link.csv"
    os.symlink(data, link)
    out = run(command[0], str(data), "--Rs", "95", *command[1:], flag, str(link))
    assert out.returncode == 2 and "would overwrite the input" in out.stderr
    assert _digest(data) == before


def test_a_fit_on_its_bound_says_so_with_a_one_sided_interval(tmp_path):
    """R_c moves about 0.2 mm per mm of surcharge, so the surcharge is identified; its best value is
    the lower bound 0 (the radii are larger than the unloaded cell's)."""
    data = tmp_path / "two.csv"
    data.write_text(TWO_ROWS)
    result = eulag.fit(str(data), "surcharge", Rs=95)
    assert result.unidentified == []
    assert result.at_bound == {"surcharge": "lower"}
    assert result.params["surcharge"] == 0.0
    assert "surcharge" not in result.errors                       # no symmetric error on a bound
    lo, hi = result.profiles["surcharge"]["interval"]
    assert lo == 0.0 and result.profiles["surcharge"]["one_sided"]
    # the one-sided interval is where chi2 rises by 1 from the bound, found by independent solves
    chi2 = lambda h0: sum(((r - eulag.solve(H, Rs=95, surcharge=h0).R_c) / 0.5) ** 2
                          for H, r in ((20, 93.2), (30, 89.9)))
    assert chi2(0.0) == pytest.approx(result.chi2, rel=1e-9)
    assert chi2(hi * 0.97) < result.chi2 + 1 < chi2(hi * 1.03)
    out = run("fit", str(data), "--Rs", "95", "--free", "surcharge", "--quiet")
    assert out.returncode == 0
    assert "at its lower bound" in out.stdout and "not identified" not in out.stdout
    out = run("fit", str(data), "--Rs", "95", "--free", "surcharge", "--json")
    assert json.loads(out.stdout)["at_bound"] == {"surcharge": "lower"}


def test_unidentified_is_said_only_where_nothing_moves_over_the_bounds():
    """A cylinder far inside every band: the wall friction moves no modelled radius anywhere."""
    rows = [(H, H, float(eulag.solve(H, inner_radius=0.2, wall_friction=1.0).R_c), 1e-3) for H in (0.2, 0.3, 0.4)]
    result = eulag.fit({"H": [r[0] for r in rows], "h": [r[1] for r in rows], "r": [r[2] for r in rows],
                        "sigma": [r[3] for r in rows]}, "wall_friction", inner_radius=0.2)
    assert [u["name"] for u in result.unidentified] == ["wall_friction"]
    assert "no modelled radius changes" in result.unidentified[0]["reason"]


def test_bounds_that_cannot_reach_the_data_are_refused_before_any_solve(tmp_path, monkeypatch):
    data = tmp_path / "two.csv"
    data.write_text(TWO_ROWS)
    from eulag.methods import solvers
    monkeypatch.setattr(solvers, "solve", lambda *a, **k: pytest.fail("solved before the bounds were checked"))
    with pytest.raises(ValueError, match=r"bounds: split_radius up to 60 cannot reach the data.*row 1"):
        eulag.fit(str(data), "split_radius", Rs=95, bounds={"split_radius": (50, 60)})
    for bounds, message in (({"surcharge": (-5, 10)}, r"bounds: surcharge = -5 \.\. 10 reaches below"),
                            ({"surcharge": (0, 10, 20)}, r"bounds: surcharge needs two numbers"),
                            ({"surcharge": (3, 1)}, r"bounds: surcharge needs lo < hi"),
                            ({"split_radius": (90, 99)}, r"bounds: split_radius is not a free parameter")):
        with pytest.raises(ValueError, match=message):
            eulag.fit(str(data), "surcharge", Rs=95, bounds=bounds)
    with pytest.raises(ValueError, match=r"bounds: wall_friction = -1 \.\. 2 reaches below a wall friction"):
        eulag.fit(str(data), "wall_friction", Rs=95, inner_radius=50, bounds={"wall_friction": (-1, 2)})
    out = run("fit", str(data), "--Rs", "95", "--free", "surcharge", "--bounds", "surcharge:-5:10")
    assert out.returncode == 2 and "surcharge = -5 .. 10" in out.stderr and "-0.0015" not in out.stderr


def test_sensitivities_on_a_bound_are_one_sided_and_right():
    """At the lower bound the sensitivity is a one-sided Richardson difference into the box; it agrees
    with a plain central difference taken just inside."""
    from eulag.data import fit as fitting
    f = lambda t: np.array([np.exp(2.0 * t[0]), np.sin(t[0]) + t[0] ** 3])
    at_bound = fitting.sensitivities(f, np.array([0.0]), np.array([1.0]), [(0.0, 1.0)])[:, 0]
    np.testing.assert_allclose(at_bound, [2.0, 1.0], rtol=1e-7)
    inside = fitting.sensitivities(f, np.array([0.5]), np.array([1.0]), [(0.0, 1.0)])[:, 0]
    np.testing.assert_allclose(inside, [2 * np.exp(1.0), np.cos(0.5) + 0.75], rtol=1e-10)


def test_a_parameter_flat_at_its_optimum_but_moving_elsewhere_is_not_called_unidentified():
    """The check looks beyond the optimum: a model that does not move near theta = 0.1 but does near
    the middle of the bounds has a parameter the data can fix; one flat everywhere has not."""
    from eulag.data import fit as fitting
    from eulag.data.predict import CellSpec
    spec = CellSpec()
    box = [(0.0, 1.0)]
    moving = lambda t: np.array([max(0.0, t[0] - 0.3) ** 2, 1.0])
    flat = lambda t: np.array([0.5, 1.0])
    theta, scales = np.array([0.1]), np.array([1.0])
    assert not np.any(fitting.sensitivities(moving, theta, scales, box))        # flat at the optimum
    assert fitting._moves_elsewhere(moving, theta, 0, scales, box, spec)
    assert not fitting._moves_elsewhere(flat, theta, 0, scales, box, spec)
