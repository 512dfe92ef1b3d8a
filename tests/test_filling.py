"""The transition as a layered cell is filled (eulag.scenes.filling): interfaces fixed, H rising."""
import json

import pytest

import eulag
from eulag.model import Cell
from eulag.scenes import filling


def _plain_limit_check(tr, plain, H1=True):
    (event,) = [e for e in tr.events if e.type_before.startswith("open")]
    assert event.what == "equal dissipation" and abs(event.H - plain.H_star) < 1e-10
    assert abs(event.before.dissipation - event.after.dissipation) < 1e-12
    (open_range,) = [r for r in tr.ranges if r.type == "open, crossing 1"]
    assert open_range.end_is == "fold" and abs(open_range.end - plain.H2) < 1e-10
    if H1:
        (closed,) = [r for r in tr.ranges if r.type == "closed, crossing 1"]
        assert closed.start_is == "fold" and abs(closed.start - plain.H1) < 1e-10
        assert tr.window("open, crossing 1", "closed, crossing 1") == (closed.start, open_range.end)


def test_a_vanishing_contrast_gives_the_plain_cells_H_star_and_H2(tmp_path, monkeypatch):
    # quick version of the slow test below: a window around H* and H2 only.  (The lid on the
    # interface is a constrained minimum for any contrast > 0; it never dissipates least here.)
    # The same transition then serves `eulag phase --layer` and `phase-diagram --layer`, in process:
    # the CLI's calls read it instead of computing it again.
    tr = eulag.transition(layers=((0.2, 1 + 1e-12),), H_range=(0.72, 0.745), num=3)
    _plain_limit_check(tr, eulag.transition(), H1=False)
    assert {r.type for r in tr.ranges} == {"open, crossing 1", "closed, crossing 1", "lid on h=0.2"}
    calls = []

    def computed(Rs, layers, surcharge, H_range=None, num=40, progress=None):
        calls.append((Rs, layers, surcharge, H_range, num))
        return tr
    monkeypatch.setattr(filling, "layered_transition", computed)
    from test_cli import run
    f = tmp_path / "changes.csv"
    out = run("phase", "--layer", "0.2:1.000000000001", "--from", "0.72", "--to", "0.745", "--scan", "3",
              "--json", "--csv", str(f))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    (event,) = data["events"]
    assert event["what"] == "equal dissipation" and event["H"] == tr.events[0].H
    header, row = f.read_text().splitlines()
    assert header == "H,what,band_before,band_after,D_before,D_after" and "equal dissipation" in row
    assert any(r["end_is"] == "fold" and r["end"] == tr.ranges[-1].end for r in data["ranges"])
    text = run("phase", "--layer", "0.2:1.000000000001", "--from", "0.72", "--to", "0.745", "--scan", "3")
    assert "mu = 1.000000000001 from h = 0.2" in text.stdout and "equal dissipation" in text.stdout
    diagram = run("phase-diagram", "--layer", "0.2:1.000000000001", "--from", "0.72", "--to", "0.745",
                  "--scan", "3", "--num", "1", "--max-load", "0", "--json")
    assert diagram.returncode == 0, diagram.stderr
    (row,) = json.loads(diagram.stdout)
    assert row["h0_over_Rs"] == 0 and row["H"] == event["H"] and row["what"] == "equal dissipation"
    # every call asked for this cell and scan
    assert {c[1:] for c in calls} == {(((0.2, 1.000000000001),), 0.0, (0.72, 0.745), 3)}
    for args, word in ((["phase", "--scan", "5"], "--scan"), (["phase", "--layer", "0.2:2", "--from", "0.1"], "--from"),
                       (["phase", "--layer", "0.2:2", "--scan", "2"], "--scan"),
                       (["phase", "--layer", "0.2:2", "--plot", "x.png"], "--plot"),
                       (["phase-diagram", "--scan", "4"], "--scan"),
                       (["phase-diagram", "--layer", "0.2:2", "--vary", "wall-friction"], "--layer"),
                       (["phase-diagram", "--layer", "0.2:2", "--plot", "d.png"], "--plot")):
        bad = run(*args)
        assert bad.returncode == 2 and word in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_vanishing_contrast_gives_the_plain_cells_H1_H_star_and_H2():
    tr = eulag.transition(layers=((0.2, 1 - 1e-12),), H_range=(0.6, 0.8), num=9)
    _plain_limit_check(tr, eulag.transition())
    assert not any(r.type.startswith("lid") for r in tr.ranges)     # no lid under a weaker top


def test_layered_transition_rejects_bad_input():
    with pytest.raises(ValueError, match="layers"):
        filling.layered_transition(1.0, ())
    with pytest.raises(ValueError, match="H_range"):
        filling.layered_transition(1.0, ((0.3, 2.0),), H_range=(0.2, 0.5))
    with pytest.raises(ValueError, match="num"):
        filling.layered_transition(1.0, ((0.3, 2.0),), num=2)
    with pytest.raises(ValueError, match="layers"):
        eulag.transition(layers=((0.3, 2.0),), inner_radius=0.5, wall_friction=0.5)


def _direct_type(x, layers):
    """The global minimum's type by direct minimisation of a discretised D, untold (both starts)."""
    from eulag.methods.direct import DirectGradient
    method = DirectGradient()
    method.self_check = False
    cell = Cell(x, layers=layers)
    found = []
    for start in ("open", "closed"):
        try:
            found.append(method._minimise(cell, 200, start))
        except eulag.SolveError:        # this start did not converge: the other one decides
            pass
    return min(found, key=lambda b: b.dissipation)


@pytest.mark.slow
@pytest.mark.parametrize("h1, m", [(0.2, 0.5), (0.2, 2.0), (0.4, 0.5), (0.4, 2.0)])
def test_each_change_of_the_band_against_direct_minimisation(h1, m):
    layers = ((h1, m),)
    tr = eulag.transition(layers=layers)
    assert tr.events
    for e in tr.events:
        for x, band in ((e.H - 0.02, e.before), (e.H + 0.02, e.after)):
            if not tr.H_range[0] < x < tr.H_range[1]:
                continue
            mine = eulag.solve(x, layers=layers)
            direct = _direct_type(x, layers)
            assert direct.kind == mine.kind, (h1, m, e.H, x)
            if mine.deflected:          # a lid: the polygon's apex lies on the interface (to a node)
                assert mine.kind == "closed" and abs(direct.h_top - h1) < 3 * x / 200, (h1, m, x, direct.h_top)
            elif mine.kind == "closed":         # to the polygon's node spacing (its apex may sit on a node)
                assert abs(direct.h_top - mine.h_top) < 3 * x / 200
            else:
                assert abs(direct.R_c - mine.R_c) < 0.01
            assert abs(direct.dissipation / mine.dissipation - 1) < 1e-3


# ---------------------------------------------------------------- exact boundaries of a layer map

def test_a_layer_map_boundary_is_root_found_on_its_grid_line():
    # H/R_s = 0.8 with a slippery top (mu_2/mu_1 = 0.25): a cupola closed in the top layer at
    # h_1/H = 0.1, a refracted band at 0.2; the boundary between is an equal-dissipation point
    from eulag.scenes import boundaries, branches
    H, m = 0.8, 0.25
    cell_at = lambda t: Cell(H, layers=(((0.1 + 0.1 * t) * H, m),))
    t, what, gap, beyond = boundaries.locate(cell_at, "closed in the top layer", "refracted")
    assert what == "equal dissipation" and beyond == "refracted" and gap < 1e-13
    f = 0.1 + 0.1 * t
    assert abs(f - 0.1178177013) < 1e-9
    below, above = (eulag.solve(H, layers=((x * H, m),)) for x in (f - 1e-6, f + 1e-6))
    assert branches.band_behaviour(below) == "closed in the top layer"
    assert branches.band_behaviour(above) == "refracted"
    # the curve machinery chains points of one pair and splits far ones
    pts = [boundaries.BoundaryPoint(x, y, ("a", "b"), what, 0.0) for x, y in ((1, 0.1), (1.2, 0.2), (4, 0.9))]
    (chains,) = boundaries.curves(pts, (0.23, 0.1), log_x=True).values()
    assert [len(c) for c in chains] == [2, 1]


def test_a_boundary_on_a_line_of_fixed_contrast_keeps_that_contrast_exactly(monkeypatch):
    # along log x, exp(0.59 log 0.25 + 0.41 log 0.25) is 0.24999999999999994: a boundary found on the grid line of
    # contrast 0.25 must lie on it, so that its cells are that column's and a point is known by it
    import numpy as np

    from eulag.scenes import boundaries
    monkeypatch.setattr(boundaries, "locate", lambda f, A, B: (0.41, "equal dissipation", 0.0, B))
    xs, ys = list(np.geomspace(0.25, 4.0, 3)), [0.1, 0.5]
    labels = [["a", "b"], ["a", "a"], ["b", "b"]]          # labels[i][j] at (xs[i], ys[j])
    points = boundaries.map_boundaries(xs, ys, labels, cell_of=lambda x, y: None, log_x=True)
    on_columns = [p for p in points if p.y not in ys]
    on_rows = [p for p in points if p.y in ys]
    assert len(on_columns) == 1 and on_columns[0].x == xs[0] and 0.1 < on_columns[0].y < 0.5
    assert len(on_rows) == 3 and all(p.x not in xs for p in on_rows)


@pytest.mark.slow
def test_layer_map_boundaries_against_direct_minimisation():
    # H/R_s = 0.8, 7 contrasts x 5 heights: every boundary point root-found, and on either side of it
    # eulag says which behaviour dissipates least; direct minimisation (untold) finds nothing lower
    import numpy as np

    from eulag.scenes import branches
    H = 0.8
    rows = branches.layer_map(H, np.geomspace(0.25, 4.0, 7), np.linspace(0.1, 0.9, 5))
    points = branches.layer_map_boundaries(H, rows)
    assert len(points) >= 8 and all(p.D_gap < 1e-10 for p in points)
    from eulag.scenes.boundaries import _behaviours
    for p in points:
        for side, expected in ((-1, p.between[0]), (1, p.between[1])):
            vertical = p.x in {r[0] for r in rows}            # on a line of fixed contrast: along h_1/H
            m, f = (p.x, p.y + side * 0.03) if vertical else (p.x * (1 + side * 0.06), p.y)
            layers = ((f * H, m),)
            mine = eulag.solve(H, layers=layers)
            assert branches.band_behaviour(mine) == expected, (p, side)
            # direct minimisation (a local method, from an open and a closed start) finds nothing lower
            # than eulag's least band, and what it finds is one of eulag's minima there
            direct = _direct_type(H, layers)
            assert direct.dissipation > mine.dissipation * (1 - 1e-4), (p, side)
            minima = _behaviours(Cell(H, layers=layers))[0].values()
            assert any(b.kind == direct.kind and abs(direct.dissipation / b.dissipation - 1) < 1e-3
                       for b in minima), (p, side, direct)


def test_phase_map_of_a_layered_cell_labels_every_cell():
    from eulag.scenes import boundaries, branches
    rows = boundaries.phase_map(0.3, [0.6, 1.0], [0.5, 2.0])
    assert [(x, m) for x, m, _, _ in rows] == [(0.6, 0.5), (0.6, 2.0), (1.0, 0.5), (1.0, 2.0)]
    for x, m, what, band in rows:
        assert what == branches.band_behaviour(band) and band.H == x and band.cell.layers == ((0.3, m),)
    assert [r[2] for r in rows] == ["refracted", "deflected", "closed in the top layer", "closed in the bottom layer"]
    with pytest.raises(ValueError, match="ratios"):
        boundaries.phase_map(0.3, [0.2, 0.5], [2.0])
