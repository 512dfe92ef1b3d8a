"""The fold table of the loaded open branch (eulag.methods.open_fold): where it decides, it decides as the
cell's own walk would, and it is the accurate fold between its nodes."""

import numpy as np
import pytest

import eulag
from eulag.methods import open_fold
from eulag.methods.reverse import ReverseShooting
from eulag.model import Cell
from eulag.shots import loaded_branches


def accurate_fold(p):
    """H2(p) on accurate shots (loaded_branches.first_fold, checked against mpmath in test_transition)."""
    c = loaded_branches.first_fold(p, "open", 1e-12)
    return loaded_branches.branch_shot(p, "open", c, 1e-12).foot_head - p


def test_the_fold_table_is_the_accurate_fold_between_its_nodes():
    """At the midpoint (in log p) of every interval of the table, where interpolation is worst, the
    table is within a thousandth of its margin of the fold located on accurate shots."""
    open_fold.build_all()
    loads = open_fold.TABLE_LOADS
    errors = [abs(open_fold.fold_height(p)[0] - accurate_fold(p)) for p in np.sqrt(loads[1:] * loads[:-1])]
    assert max(errors) < open_fold.TABLE_MARGIN / 1000


@pytest.mark.parametrize("p", [0.0137, 0.37, 4.3])
def test_a_cell_past_the_fold_is_decided_on_the_table_as_its_walk_decides_it(p, monkeypatch):
    """Loads between nodes; cells on both sides of the fold, inside and outside the margin.  Only
    cells more than the margin above the fold are the table's; every answer is the walk's."""
    monkeypatch.setattr(open_fold, "_NODES", {})          # this process has computed no node
    H2 = accurate_fold(p)
    walk = ReverseShooting()
    walk.use_fold_table = False
    margin = open_fold.TABLE_MARGIN
    for dx, exists, by_table in ((-2 * margin, True, False), (-margin / 2, True, False),
                                 (margin / 2, False, False), (2 * margin, False, True), (0.1, False, True)):
        cell = Cell(H2 + dx, surcharge=p)
        got = ReverseShooting().minimum(cell, "open", 1e-12)
        assert got.success == exists == walk.minimum(cell, "open", 1e-12).success, (p, dx, got.describe())
        assert got.stats.method.endswith("(fold table)") == by_table, (p, dx, got.stats)


def test_a_solve_counts_the_nodes_it_computes_and_reads_them_later_as_cached(monkeypatch):
    monkeypatch.setattr(open_fold, "_NODES", {})
    cell = Cell(0.7, surcharge=0.2)                       # a cupola is the least band
    assert not open_fold.knows(0.2)
    first = ReverseShooting().minimum(cell, "open", 1e-12)
    assert not first.success and first.stats.method.endswith("(fold table)")
    node_shots = sum(shots for _, shots, _ in open_fold._NODES.values())
    assert len(open_fold._NODES) == open_fold.STENCIL and node_shots > 20 * open_fold.STENCIL
    # the failed Newton on the graph came first, its shots counted too
    assert first.stats.shots > node_shots and not first.stats.cached
    assert open_fold.knows(0.2)
    again = ReverseShooting().minimum(Cell(0.71, surcharge=0.2), "open", 1e-12)
    assert not again.success and (again.stats.shots, again.stats.cached) == (0, True)
    band = eulag.solve(0.72, surcharge=0.2)
    assert band.kind == "closed" and band.stats.shots > 0 and not band.stats.cached


def test_loads_outside_the_table_are_left_to_the_walk():
    p = open_fold.TABLE_LOADS[0] / 2
    assert open_fold.fold_height(p) is None
    got = ReverseShooting().minimum(Cell(0.75, surcharge=p), "open", 1e-12)
    assert not got.success and not got.stats.method.endswith("(fold table)")


def test_on_200_random_loaded_cells_near_the_fold_the_table_answers_as_the_walk():
    """Loads log-uniform over the table's range, H/R_s within 0.05 of the fold on either side: the
    open minimum with the table is the walk's (no band past the fold, the same band before it)."""
    rng = np.random.default_rng(17)
    walk = ReverseShooting()
    walk.use_fold_table = False
    by_table = 0
    for _ in range(200):
        p = float(10 ** rng.uniform(np.log10(open_fold.TABLE_LOADS[0]), np.log10(open_fold.TABLE_LOADS[-1])))
        cell = Cell(open_fold.fold_height(p)[0] + rng.uniform(-0.05, 0.05), surcharge=p)
        got, ref = ReverseShooting().minimum(cell, "open", 1e-12), walk.minimum(cell, "open", 1e-12)
        assert got.success == ref.success, (cell, got.describe(), ref.describe())
        if got.success:
            a, b = got.bands[0], ref.bands[0]
            assert abs(a.R_c - b.R_c) < 1e-12 and abs(a.dissipation - b.dissipation) < 1e-12
        by_table += got.stats.method.endswith("(fold table)")
    assert by_table > 50
