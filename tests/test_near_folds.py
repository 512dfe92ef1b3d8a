"""Every extremal near a loaded cell's folds (issue 29): below the open branch's fold H2(h0) the
open minimum and its saddle coexist, and eulag.extremals lists both down to 1e-5 below it; above
the fold neither is there.  The same for the closed pair just above the closed fold H1(h0).

H2 and H1 come from eulag.transition, which walks each branch at its load and locates the fold on
accurate shots (checked against mpmath in test_transition); the open minimum listed is checked
against the stable band found by its own Newton solve (reverse's ``minimum``).
"""
import pytest

import eulag
from eulag.methods.reverse import ReverseShooting
from eulag.model import Cell


def _open_pair(H, load):
    opens = [b for b in eulag.extremals(H, surcharge=load) if b.kind == "open"]
    return [b for b in opens if b.morse_index == 0], [b for b in opens if b.morse_index == 1]


def _check_open_fold(load, offsets):
    H2 = eulag.transition(surcharge=load).H2
    for d in offsets:
        minima, saddles = _open_pair(H2 - d, load)
        assert len(minima) == 1 and len(saddles) == 1, (load, d)
        assert saddles[0].R_c < minima[0].R_c          # the saddle lies inward of the minimum
        newton = ReverseShooting().minimum(Cell(H2 - d, 1.0, load), "open", 1e-12).bands[0]
        assert abs(newton.R_c - minima[0].R_c) < 1e-9 and abs(newton.dissipation - minima[0].dissipation) < 1e-11
    minima, saddles = _open_pair(H2 + 1e-5, load)
    assert not minima and not saddles


@pytest.mark.parametrize("load", [1e-5, 0.003, 0.010327, 0.6, 1.5, 5.0])
def test_the_open_pair_is_listed_down_to_1e_8_below_the_loaded_fold(load):
    """1e-5 as the plain cell; 1e-8, where the pair lies inside one scan interval (the turning-point
    step finds it: without it 20 of 24 such cells lose the pair)."""
    _check_open_fold(load, (3e-3, 1e-4, 1e-5, 1e-8))


def test_the_example_of_the_issue():
    """h0/R_s = 0.010327, H/R_s = 0.731207 (1.34e-3 below H2): the open minimum R_c = 0.4363055,
    D = 0.230750592477 and the saddle near R_c = 0.34866 (the issue's independent numbers)."""
    minima, saddles = _open_pair(0.731207, 0.010327)
    assert abs(minima[0].R_c - 0.4363055) < 1e-6 and abs(minima[0].dissipation - 0.230750592477) < 1e-11
    assert abs(saddles[0].R_c - 0.34866) < 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("load", [1e-6, 1e-4, 0.003, 0.05, 0.2, 1.5, 3.0])
def test_the_open_pair_at_five_distances_below_the_fold(load):
    _check_open_fold(load, (3e-3, 1e-3, 3e-4, 1e-4, 1e-5))


@pytest.mark.parametrize("load", [1e-4, 0.03])
def test_the_closed_pair_is_listed_just_above_the_closed_fold(load):
    tr = eulag.transition(surcharge=load)
    assert tr.H1_kind == "fold"
    for d in (1e-3, 1e-5):
        closed = [b for b in eulag.extremals(tr.H1 + d, surcharge=load) if b.kind == "closed"]
        assert sorted(b.morse_index for b in closed) == [0, 1], (load, d)
    assert not [b for b in eulag.extremals(tr.H1 - 1e-5, surcharge=load) if b.kind == "closed"
                and b.morse_index == 0]


#: The two-layer cell (interface at 0.35 R_s, mu_2/mu_1 = 1.2) whose open pair folds at
#: H/R_s = 0.70011666817511 (bisection on the independent enumeration of tests/test_pieces.py,
#: 1e-15 apart).
FOLDING_LAYERS = ((0.35, 1.2),)
LAYERED_FOLD = 0.70011666817511


@pytest.mark.parametrize("below", [1e-5, 1e-6, 2.5166e-7, 1e-7])
def test_a_layered_open_pair_is_found_down_to_1e_7_below_its_fold(below):
    """The open minimum and its saddle near the fold of a two-layer cell, against the independent
    enumeration (to 2e-6: near the fold its brentq on rtol 1e-11 shots is that accurate).  At 2.5e-7
    below the fold a scan point between the two roots read F = +1.5e-7 where F is -1e-7 and the
    pair was lost: scan values within the scan's error of zero are now shot accurately."""
    from test_pieces import independent_enumeration
    from eulag.methods import reverse
    cell = Cell(LAYERED_FOLD - below, layers=FOLDING_LAYERS)
    reverse.layered_candidates.cache_clear()
    found = sorted((b for b in eulag.extremals(cell) if b.kind == "open" and not b.deflected), key=lambda b: b.R_c)
    want = sorted(float(r[2]) for r in independent_enumeration(cell) if r[0] == "open" and not r[1])
    assert len(want) == 2 and len(found) == 2, (found, want)
    assert [b.morse_index for b in found] == [1, 0]               # the saddle lies inside the minimum
    assert all(abs(b.R_c - w) < 2e-6 for b, w in zip(found, want))
