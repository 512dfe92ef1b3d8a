"""The bench's solve_bvp baselines find the bands they stand for (else a ratio against them means
nothing), and the scene report judges the targets from the rows it is given."""
import math

import pytest

import eulag
from eulag.model import Cell
from eulag.tools import baselines, scene_bench


def _least(cell, kind, deflected=False):
    bands = [b for b in eulag.extremals(cell.H, surcharge=cell.surcharge, layers=cell.layers)
             if b.kind == kind and b.deflected == deflected and b.morse_index in (0, None)]
    return min(bands, key=lambda b: b.dissipation)


@pytest.mark.parametrize("cell,kind,deflected,apex", [
    (Cell(0.4, 1.0, 0.0, ((0.13, 0.7),)), "open", False, None),          # refracted, unloaded surface
    (Cell(0.35, 1.0, 0.5, ((0.1, 1.3),)), "open", False, None),          # refracted under a load
    (Cell(1.0, 1.0, 0.0, ((0.3, 0.5),)), "closed", False, "top"),        # the apex above the interface
    (Cell(0.9, 1.0, 0.0, ((0.45, 0.5),)), "closed", False, "bottom"),
    (Cell(0.7, 1.0, 0.0, ((0.35, 2.0),)), "closed", True, None),         # the lid
])
def test_each_two_layer_baseline_finds_the_band_of_its_kind(cell, kind, deflected, apex):
    band = _least(cell, kind, deflected)
    if apex is not None:
        assert (band.h_top > cell.layers[0][0]) == (apex == "top")
        got = baselines.layered_closed(cell, apex_layer=apex)
    else:
        got = baselines.LAYERED[(kind, deflected)](cell)
    q = band.segments[0].r_from if deflected else (band.R_c if kind == "open" else band.h_top)
    assert got is not None
    assert abs(got[0] - q) < 1e-9 and abs(got[1] - band.dissipation) < 1e-9


@pytest.mark.parametrize("x,p,kind", [(0.3, 0.5, "open"), (0.4, 2.0, "open"), (0.3, 0.5, "closed"),
                                      (0.7, 0.2, "closed")])
def test_each_loaded_baseline_finds_the_stable_band_of_its_kind(x, p, kind):
    band = _least(Cell(x, 1.0, p), kind)
    got = baselines.LOADED[kind](Cell(x, 1.0, p))
    q = band.R_c if kind == "open" else band.h_top
    assert got is not None and abs(got[0] - q) < 1e-9 and abs(got[1] - band.dissipation) < 1e-9


def test_a_weaker_top_layer_has_no_lid_baseline():
    assert baselines.deflected_lid(Cell(0.5, 1.0, 0.0, ((0.25, 0.5),))) is None
    with pytest.raises(ValueError, match="cell"):
        baselines.layered_open(Cell(0.5, 1.0, 0.0, ((0.1, 0.5), (0.3, 2.0))))


def test_the_scene_report_judges_each_target_from_its_rows():
    fast = [("a", "open", 0.004, 1e-14, 0.03, 1e-13, 7.5), ("b", "closed", 0.008, 1e-14, 0.02, 1e-13, 2.5)]
    slow = [("a", "open", 0.004, 1e-14, 0.03, 1e-13, 7.5), ("b", "closed", 0.06, 1e-14, 0.02, 1e-13, 0.3)]
    three = [("c", "open", 0.02, math.nan, math.nan, math.nan, math.nan)]
    loaded = [("d", "open", 0.001, 1e-13, 0.02, 1e-12, 20.0)]
    good = "\n".join(scene_bench.report(fast, three, loaded, (60.0, 10000, (100, 100), 2, 3e-14),
                                        couette=[0.001, 0.0015, 0.003], cold_map=70.0))
    assert "median 6.00 ms (target <= 10), largest 8.00 ms (<= 50): met" in good
    assert "median 5.0x, least 2.5x over 2 cells (target >= 3x): met" in good
    assert "continuing: 60.0 s (target <= 120 s for 100 x 100): met" in good
    assert "independent serial solves: largest difference 3.0e-14" in good
    # issue 33's rows: each judged from the same rows
    assert "every cell: least 2.5x: NOT met" in good
    assert "three-layer median <= 6 ms: 20.00 ms: NOT met" in good
    assert "log-head solve_bvp on every cell: least 20.0x: met" in good
    assert "Couette median <= 2 ms over 3 cells: 1.50 ms (largest 3.00): met" in good
    assert "layer map <= 10 s on 2 workers: 60.0 s, 70.0 s with every cell searched cold: NOT met" in good
    bad = "\n".join(scene_bench.report(slow, three, loaded, (130.0, 10000, (100, 100), 2, 0.0)))
    assert "largest 60.00 ms (<= 50): NOT met" in bad and "120 s for 100 x 100): NOT met" in bad
    fast_map = "\n".join(scene_bench.report(slow, three, loaded, (9.0, 10000, (100, 100), 2, 0.0)))
    assert "layer map <= 10 s on 2 workers: 9.0 s: met" in fast_map
