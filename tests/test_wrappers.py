"""The scene wrappers and the CLI's tables say what they compute (issue 29's mutation survivors):
each test compares a wrapper's rows with an independent call or a physical ordering, not with
themselves."""
import csv

import pytest

import eulag
from eulag.model import Cell
from eulag.scenes import couette
from test_cli import run


def test_the_friction_at_an_interface_is_the_upper_layers():
    """From ``height`` upward the friction is ``mu``: at the interface itself, the upper one."""
    cell = Cell(0.5, 1.0, 0.0, ((0.2, 2.0), (0.35, 0.5)))
    assert [cell.mu(h) for h in (0.0, 0.1999999, 0.2, 0.3, 0.35, 0.5)] == [1.0, 1.0, 2.0, 2.0, 0.5, 0.5]


def test_a_boolean_surcharge_is_refused():
    with pytest.raises(ValueError, match="surcharge"):
        eulag.solve(0.3, surcharge=True)


def test_solve_csv_puts_h_under_h_and_r_under_r(tmp_path):
    path = tmp_path / "band.csv"
    assert run("solve", "--H", "0.3", "--Rs", "2", "--csv", str(path)).returncode == 0
    rows = list(csv.DictReader(path.open()))
    band = eulag.solve(0.3, Rs=2.0)
    assert float(rows[0]["h"]) == 0.0 and float(rows[0]["r"]) == 2.0          # the foot (R_s, 0)
    assert abs(float(rows[-1]["h"]) - 0.3) < 1e-12 and abs(float(rows[-1]["r"]) - band.R_c) < 1e-12


def test_a_couette_diagram_row_names_its_heights_in_order():
    """A thin cylinder: the open band that touches it is already a saddle, so the open minimum ends
    at the plain cell's fold H2 (found here by eulag.transition, independently), above H_touch; a
    wide one: the open minimum ends where it touches, H_open == H_touch.  The row holds each under
    its own name."""
    thin, wide = couette.wall_diagram("inner-radius", [0.1, 0.7], wall_friction=0.6)
    H2 = eulag.transition().H2
    rows = [dict(zip(couette.DIAGRAM_COLUMNS, couette.diagram_row(t))) for t in (thin, wide)]
    assert thin.open_ends == "fold" and abs(rows[0]["H_open"] - H2) < 1e-9 and rows[0]["H_touch"] < H2 - 0.02
    assert wide.open_ends == "touch" and rows[1]["H_open"] == rows[1]["H_touch"] < H2
    assert rows[0]["H_star"] < rows[0]["H_open"] and rows[1]["H_star"] <= rows[1]["H_open"]


def test_a_couette_diagram_over_the_load_puts_the_load_into_the_cell():
    rows = couette.wall_diagram("load", [0.0, 0.4], inner_radius=0.6, wall_friction=0.6)
    alone = eulag.transition(inner_radius=0.6, wall_friction=0.6, surcharge=0.4)
    assert rows[1].surcharge == 0.4 and abs(rows[1].H_touch - alone.H_touch) < 1e-12
    assert abs(rows[0].H_touch - rows[1].H_touch) > 1e-3


def _types_with_a_minimum(H, layers):
    from eulag.scenes.filling import band_type
    return {band_type(b) for b in eulag.extremals(H, layers=layers) if b.stable}


def test_layered_filling_events_and_windows_against_solves_on_either_side():
    """Each change of the least band's type: `before` is the least band just below it, `after`
    just above (independent solves); each coexistence window: both types have a minimum just
    inside both of its ends."""
    from eulag.scenes.filling import band_type
    layers = ((0.2, 2.0),)
    tr = eulag.transition(layers=layers, num=24)
    assert tr.events and tr.windows
    for e in tr.events:
        below, above = eulag.solve(e.H - 2e-4, layers=layers), eulag.solve(e.H + 2e-4, layers=layers)
        assert (band_type(below), band_type(above)) == (e.type_before, e.type_after), e
        assert band_type(e.before) == e.type_before and band_type(e.after) == e.type_after
    for a, b, start, end in tr.windows:
        for H in (start + 2e-4, end - 2e-4):
            assert {a, b} <= _types_with_a_minimum(H, layers), (a, b, start, end, H)


def test_a_plain_couette_solve_counts_the_familys_evaluations_too():
    """In a fresh process: the solve's shots and evaluations are those of the plain cell's open
    family (computed, not yet cached; its cupolas would cross the cylinder, so that family is not
    shot) and of the wall family's scan, each counted in a process of its own."""
    import subprocess
    import sys
    solve = ("import eulag; s = eulag.solve(0.5, inner_radius=0.5, wall_friction=0.5).stats; "
             "print(s.shots, s.nfev)")
    parts = ("from eulag.search import candidates; from eulag.methods.family import FamilyMethod; "
             "from eulag.model import Cell; c = Cell(0.5, 1.0, 0.0, (), 0.5, 0.5); "
             "f = FamilyMethod().extremals(c.without_wall(), 1e-13, kinds=('open',)).stats; "
             "w = candidates.layered_candidates(c, 1e-12, kinds=('wall',)).stats; print(f.shots + w.shots, f.nfev + w.nfev)")
    got = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
           for code in (solve, parts)]
    assert got[0] == got[1] and int(got[0][1]) > 0


def test_the_benchs_error_counts_the_dissipation_as_well_as_the_position():
    """References whose D alone is off by 1e-3 must show as an error of 1e-3 in the work-precision
    run (the references here are eulag's own bands: the test is of the error's formula)."""
    from eulag.tools import bench
    bands = [eulag.solve(p[1]) for p in bench.PROBLEMS]
    off = [((b.R_c if p[0] == "open" else b.h_top), b.dissipation + 1e-3) for p, b in zip(bench.PROBLEMS, bands)]
    run_ = bench.work_precision({"family": [1e-13]}, 1, off)[0]
    assert abs(run_.error - 1e-3) < 1e-9


def test_a_loaded_thin_cylinders_open_minimum_ends_at_the_loaded_fold():
    """A thin cylinder under a load: the open minimum ends at the loaded open branch's fold H2(h0),
    as `eulag.transition(surcharge=h0)` finds it without a cylinder (the head h0 lowers it from the
    plain cell's 0.7427)."""
    loaded = eulag.transition(inner_radius=0.1, wall_friction=0.6, surcharge=0.3)
    H2 = eulag.transition(surcharge=0.3).H2
    assert loaded.open_ends == "fold" and abs(loaded.H_open - H2) < 1e-9 and H2 < 0.7
    assert loaded.H_touch < loaded.H_open


def test_map_boundaries_name_the_behaviours_on_their_own_sides():
    """Each root-found boundary of a 2 x 2 layer map (H = 0.8): just below it along its grid line
    the least band does what `between[0]` says, just above what `between[1]` says (independent
    solves of the cells on either side)."""
    from eulag.scenes import branches
    from eulag.scenes.boundaries import band_behaviour
    contrasts, fractions = [0.25, 4.0], [0.1, 0.9]
    rows = branches.layer_map(0.8, contrasts, fractions)
    points = branches.layer_map_boundaries(0.8, rows, 1.0, 0.0)
    assert len(points) >= 2
    for q in points:
        step = 1e-3
        if q.x in contrasts:                       # on a line of fixed contrast: the height moves
            sides = [(q.x, q.y - step), (q.x, q.y + step)]
        else:                                      # on a line of fixed height: the contrast moves
            sides = [(q.x * (1 - step), q.y), (q.x * (1 + step), q.y)]
        seen = [band_behaviour(eulag.solve(0.8, layers=((f * 0.8, m),))) for m, f in sides]
        assert tuple(seen) == tuple(q.between), (q, seen)


def test_an_equal_dissipation_boundary_uses_each_behaviours_least_minimum():
    """Two deflected minima (a lid on each interface) and a refracted one: the map's boundary along
    H lies where the least band changes (independent solves 1e-7 on either side), which it does
    only if the deflected side is the least of its two minima."""
    from eulag.scenes.boundaries import band_behaviour, least_minima, locate
    layers = ((0.0426, 1.1238), (0.1564, 2.5551))
    bands = eulag.extremals(0.307, surcharge=0.19, layers=layers)
    deflected = sorted(b.dissipation for b in bands if b.deflected and b.morse_index == 0)
    assert len(deflected) == 2 and deflected[0] < deflected[1]
    assert least_minima(bands, band_behaviour)["deflected"].dissipation == deflected[0]
    lo, hi = 0.30, 0.325
    at = lambda t: Cell(lo + (hi - lo) * t, 1.0, 0.19, layers)
    t, what, gap, beyond = locate(at, "refracted", "deflected")
    assert what == "equal dissipation" and beyond == "deflected" and gap < 1e-12
    H = lo + (hi - lo) * t
    seen = [band_behaviour(eulag.solve(H + d, surcharge=0.19, layers=layers)) for d in (-1e-7, 1e-7)]
    assert seen == ["refracted", "deflected"], (H, seen)
