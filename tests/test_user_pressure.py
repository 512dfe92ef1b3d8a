"""A pressure of the user's own (eulag.Pressure): derived and generated at run time; the
hydrostatic and Janssen heads are two instances of it, and a pressure of another shape is checked
against the independent direct minimiser of tests/test_janssen.py."""
import numpy as np
import pytest
import sympy as sp

import eulag
from test_janssen import GRIDS, _aitken, _minimise, _richardson

z, lam, a = sp.symbols("z lam a", positive=True)


def _janssen(length, load=0.0):
    return eulag.Pressure(lam + (load - lam) * sp.exp(-z / lam), lam=length)


@pytest.mark.parametrize("H, length, kw", [(0.3, 0.5, {}), (1.0, 0.5, {}), (0.6, 1.0, {}),
                                           (0.5, 0.5, dict(layers=((0.25, 0.6),))),
                                           (0.8, 0.6, dict(inner_radius=0.5, wall_friction=0.5))])
def test_the_run_time_path_reproduces_janssens_bands(H, length, kw):
    mine = eulag.solve(H, pressure=_janssen(length), **kw)
    built_in = eulag.solve(H, janssen_length=length, **kw)
    assert mine.kind == built_in.kind
    assert abs(mine.R_c - built_in.R_c) < 1e-12 and abs(mine.h_top - built_in.h_top) < 1e-12
    # D to the shots' tolerance: the two free-end series hand over at different depths
    assert mine.dissipation == pytest.approx(built_in.dissipation, rel=1e-11)


def test_the_run_time_path_reproduces_a_loaded_janssen_band_and_takes_its_load_from_P0():
    mine = eulag.solve(0.4, pressure=_janssen(0.5, load=0.3))
    built_in = eulag.solve(0.4, surcharge=0.3, janssen_length=0.5)
    assert mine.surcharge == pytest.approx(0.3, rel=1e-15)
    assert abs(mine.R_c - built_in.R_c) < 1e-12
    assert mine.dissipation == pytest.approx(built_in.dissipation, rel=1e-11)


@pytest.mark.parametrize("H", [0.3, 1.0])
def test_the_run_time_path_reproduces_the_hydrostatic_bands(H):
    mine, plain = eulag.solve(H, pressure=z), eulag.solve(H)
    assert mine.kind == plain.kind
    assert abs(mine.R_c - plain.R_c) < 1e-12 and abs(mine.h_top - plain.h_top) < 1e-12
    assert mine.dissipation == pytest.approx(plain.dissipation, rel=1e-11)


def test_a_scaled_cell_has_the_unit_cells_band():
    unit = eulag.solve(0.6, pressure=_janssen(0.5))
    scaled = eulag.solve(57.0, Rs=95.0, pressure=_janssen(47.5))
    assert scaled.R_c == pytest.approx(95 * unit.R_c, rel=1e-12)
    assert scaled.dissipation == pytest.approx(95**4 * unit.dissipation, rel=1e-11)


def test_a_saturating_pressure_band_is_the_direct_minimiser():
    """P = z/(1 + z/a), a = 0.4: a rational head (neither hydrostatic nor Janssen)."""
    H, scale = 0.35, 0.4
    band = eulag.solve(H, pressure=eulag.Pressure(z / (1 + z / a), a=scale))
    weight = lambda h, _: (H - h) / (1 + (H - h) / scale)
    heights = [np.arange(1, n + 1) * H / n for n in GRIDS]
    out = [_minimise(weight, n, H, 1.0, band.radius(h) + 0.02 * np.sin(np.pi * h / H)) for n, h in zip(GRIDS, heights)]
    assert abs(band.R_c - _aitken([y[-1] for y, _ in out])) < 5e-8
    assert band.dissipation == pytest.approx(_richardson([D for _, D in out]), rel=2e-11)
    assert abs(eulag.solve(H).R_c - band.R_c) > 1e-3


@pytest.mark.parametrize("pressure, kw, words", [
    (z - 0.5, {}, "must be positive"),
    (sp.Integer(3), {}, "does not depend on the depth z"),
    (a * z, {}, "give a value for a"),
    (eulag.Pressure(a * z, a=1.0, b=2.0), {}, "b is not a symbol"),
    ("z", {}, "must be a SymPy expression"),
    (z**2, {}, "P'(0) > 0"),
    (z, dict(janssen_length=0.5), "not both"),
    (eulag.Pressure(a * z, a=float("nan")), {}, "finite real number")])
def test_a_bad_pressure_is_refused_naming_it(pressure, kw, words):
    with pytest.raises(ValueError, match="pressure") as info:
        eulag.solve(0.5, pressure=pressure, **kw)
    assert words in str(info.value)


def test_a_surcharge_beside_a_pressure_and_another_method_are_refused():
    with pytest.raises(ValueError, match="surcharge"):
        eulag.solve(0.5, pressure=z + 0.2, surcharge=0.1)
    with pytest.raises(ValueError, match="bvp.*pressure"):
        eulag.solve(0.5, pressure=z, method="bvp")
