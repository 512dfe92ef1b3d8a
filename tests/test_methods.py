"""Every method behind the one protocol, on the same problems, and how each reports failure."""
import math

import numpy as np
import pytest

import eulag
from eulag.methods import solvers
from eulag.methods.collocation import Collocation
from eulag.model import Cell

# (method, setting, tolerance it must meet) on the open band at 0.3 and the closed one at 1.2;
# the reference is the general scan of free-end shots (eulag.search.candidates), which is none
# of the methods and is itself checked against mpmath in the layered tests.
CASES = [
    ("reverse", 1e-13, 1e-11), ("family", 1e-13, 1e-11), ("forward", 1e-12, 1e-9),
    ("forward-RK45", 1e-10, 1e-7), ("forward-LSODA", 1e-11, 1e-8), ("bvp", 1e-10, 1e-10),
    ("direct-gradient", 1e-4, 1e-3),
]


PROBLEMS = [("open", 0.3), ("closed", 1.2)]


# direct-gradient is left out on the cupola: it reports failure there (test below).
@pytest.mark.parametrize("method, setting, tol, kind, k", [
    (*case, *problem) for case in CASES for problem in PROBLEMS
    if not (case[0] == "direct-gradient" and problem[0] == "closed")])
def test_methods_agree_on_the_minimum(method, setting, tol, kind, k):
    """Each method's minimum against the general scan of free-end shots (eulag.search.candidates:
    not the cached family, which is one of the methods tested)."""
    from eulag.search import candidates
    ref = next(b for b in sorted(candidates.layered_candidates(Cell(k), 1e-12).bands, key=lambda b: b.dissipation)
               if b.kind == kind and b.stable)
    result = solvers.get_method(method).minimum(Cell(k), kind, setting)
    assert result.success, result.describe()
    band = result.bands[0]
    assert band.kind == kind and band.stable
    assert abs(band.R_c - ref.R_c) < tol and abs(band.h_top - ref.h_top) < tol
    assert abs(band.dissipation - ref.dissipation) < tol


def test_radau_forward_shooting_agrees_at_loose_tolerance():
    band = eulag.solve(0.3, method="forward-Radau", rtol=1e-6)
    assert abs(band.R_c - eulag.solve(0.3).R_c) < 1e-5


@pytest.mark.parametrize("method, k", [("direct-gradient", 3.0), ("direct-random", 3.0)])
def test_direct_minimisation_reports_an_untrustworthy_answer(method, k):
    # A cupola's apex can only sit on a node and the random search is too coarse: the error
    # estimate (two non-nested grids, and the node spacing for an apex) exceeds 10 x rtol,
    # and the method raises instead of returning the band.
    with pytest.raises(eulag.SolveError, match="estimated error"):
        eulag.solve(k, method=method, rtol=1e-4 if method == "direct-gradient" else 2.5e-3)


def test_direct_minimisation_estimates_its_error_where_it_works():
    band = eulag.solve(0.3, method="direct-gradient", rtol=1e-4)
    ref = eulag.solve(0.3)
    assert band.stats.error_estimate >= abs(band.R_c - ref.R_c)
    assert band.stats.error_estimate < 1e-3


def test_collocation_reports_when_neither_guess_converges():
    class Starved(Collocation):
        max_nodes = 45
    result = Starved().extremals(Cell(0.3), 1e-12)
    assert result.status is eulag.Status.NOT_CONVERGED
    assert "converged for neither guess" in result.message
    assert not Starved().minimum(Cell(0.3), "open", 1e-12).success


def test_forward_shooting_near_the_transition_returns_true_extremals_only():
    # Forward shooting can miss a bracket near H/Rs ~ 0.7 (see the stability map); what it
    # returns is still an extremal, with its stability, never an unconverged shot.
    fwd = eulag.extremals(0.70, method="forward")
    ref = eulag.extremals(0.70)
    for f in fwd:
        assert any(abs(f.R_c - r.R_c) < 1e-8 and abs(f.h_top - r.h_top) < 1e-8
                   and f.morse_index == r.morse_index for r in ref)


def test_every_registered_method_answers_the_protocol_with_a_status():
    from eulag.tools.cli import METHOD_NAMES
    assert set(solvers.METHODS) == set(METHOD_NAMES)
    for name in solvers.METHODS:
        m = solvers.get_method(name)
        assert isinstance(m, solvers.Method)
        assert math.isfinite(m.default_rtol)
    # a plain-only method says so instead of returning nothing
    result = solvers.get_method("family").minimum(Cell(0.3, surcharge=0.5), "open", 1e-10)
    assert result.status is eulag.Status.UNSUPPORTED and "plain" in result.message


def test_collocation_classifies_the_bands_it_finds():
    """At H/Rs = 0.7 both guesses of solve_bvp converge, to the open and the closed minimum (its
    guesses never reach the closed saddle there); each band's Morse index, from its own Jacobi
    field, is the one eulag.extremals finds for it.  (It used to pass with no band at all.)"""
    result = solvers.get_method("bvp").extremals(Cell(0.7), 1e-9)
    ref = {(b.kind, round(b.h_top, 6)): b.morse_index for b in eulag.extremals(0.7)}
    assert sorted(b.kind for b in result.bands) == ["closed", "open"]
    for b in result.bands:
        assert ref[(b.kind, round(b.h_top, 6))] == b.morse_index


@pytest.mark.parametrize("x, p", [(0.3, 0.5), pytest.param(1.0, 0.5, marks=pytest.mark.slow)])
def test_loaded_cell_methods_agree(x, p):
    # reverse (default), forward shooting at r'(H) = 0 and solve_bvp on the regular BVP
    ref = eulag.solve(x, surcharge=p)
    for method, tol in (("forward", 1e-9), ("bvp", 1e-9)):
        band = eulag.solve(x, surcharge=p, method=method, rtol=1e-10)
        assert band.kind == ref.kind and band.stable
        assert abs(band.R_c - ref.R_c) < tol and abs(band.h_top - ref.h_top) < tol
        assert abs(band.dissipation - ref.dissipation) < tol


def test_direct_segment_weight_is_the_exact_integral_of_the_weight():
    # D of a polygon against quadrature of the weight from eulag.equations.derivation along each segment.
    import numpy as np
    import sympy as sp
    from scipy.integrate import quad

    from eulag.equations import derivation as d
    from eulag.methods.direct import discrete_dissipation
    H, h0 = 0.7, 0.3
    n_of = sp.lambdify((d.r_, d.h), d.weight(d.r_, d.h).subs({d.H: H, d.h0: h0, d.mu: 1}))
    rng = np.random.default_rng(1)
    r = np.concatenate([[1.0], rng.uniform(0.2, 1.0, 6)])
    h = np.linspace(0.0, H, r.size)
    exact = 0.0
    for i in range(r.size - 1):
        length = np.hypot(h[i + 1] - h[i], r[i + 1] - r[i])
        seg = lambda t: n_of(r[i] + t * (r[i + 1] - r[i]), h[i] + t * (h[i + 1] - h[i]))
        exact += quad(seg, 0.0, 1.0, epsabs=0.0, epsrel=1e-12)[0] * length
    D, grad = discrete_dissipation(r, H, with_gradient=True, surcharge=h0)
    assert abs(D - exact) < 1e-14 * max(1.0, exact)
    # and the analytic gradient against central differences
    e = 1e-6
    fd = [(discrete_dissipation(r + e * np.eye(r.size)[j], H, surcharge=h0)
           - discrete_dissipation(r - e * np.eye(r.size)[j], H, surcharge=h0)) / (2 * e) for j in range(r.size)]
    assert np.allclose(grad, fd, atol=1e-8)


@pytest.mark.parametrize("kind, x, p, param", [("open", 0.3, 0.5, 0.9), ("closed", 1.0, 0.5, 0.12)])
def test_graph_fast_path_slope_is_the_jacobi_field_and_is_taken(kind, x, p, param):
    # d residual / d param from the variational equations against a central difference
    from eulag.shots.graph_shots import graph_shot
    cell = Cell(x, surcharge=p)
    residual, slope, D, index, nfev = graph_shot(cell, kind, param, 1e-12)
    e = 1e-6
    fd = (graph_shot(cell, kind, param + e, 1e-12)[0] - graph_shot(cell, kind, param - e, 1e-12)[0]) / (2 * e)
    assert abs(slope - fd) < 1e-6 * max(1.0, abs(fd))
    # and eulag.solve takes it (the slower shots are only the fallback)
    band = solvers.get_method("reverse").minimum(cell, kind, 1e-13).bands[0]
    assert band.stats.method == "reverse (graph)" and band.kind == kind


def test_the_loaded_fast_path_never_returns_a_saddle():
    """Newton on the graph shots from a guess next to the open saddle converges to the saddle, which
    the fast path must refuse (the minimum comes from the branch walk instead)."""
    from eulag.model import Cell
    from eulag.shots.graph_shots import fast_minimum
    cell = Cell(0.45, surcharge=1.0)                 # an open minimum, an open saddle and a cupola
    opens = sorted((b for b in eulag.extremals(cell) if b.kind == "open"), key=lambda b: b.morse_index)
    minimum, saddle = opens[0], opens[1]
    assert (minimum.morse_index, saddle.morse_index) == (0, 1)
    assert fast_minimum(cell, "open", 1e-10, saddle.R_c) is None
    c, D, _, _ = fast_minimum(cell, "open", 1e-10, minimum.R_c)
    assert abs(c - minimum.R_c) < 1e-9 and abs(D - minimum.dissipation) < 1e-9


def test_a_cupola_with_its_apex_on_the_loaded_surface_is_shot():
    """(H + h0) - H rounds below h0 for H = 0.7, h0 = 0.1: the apex at the surface (the junction of a
    loaded cell's branches) must still be shot, not taken for an apex above the surface."""
    from eulag.model import Cell
    from eulag.shots.free_ends import FreeEndShot
    assert (0.7 + 0.1) - 0.7 < 0.1
    shot = FreeEndShot(Cell(0.7, surcharge=0.1), "closed", 0.7, 1e-11)
    assert shot.ended == "foot"
    above = FreeEndShot(Cell(0.7, surcharge=0.1), "closed", 0.7 * (1 + 1e-9), 1e-11)
    assert above.ended == "surface"


def test_collocation_refuses_a_cupola_whose_apex_lies_above_the_loaded_surface():
    # H = 0.1 under h0 = 1: the cupola of the plain cell of height 1.1 has its apex near 1/(6.6) > H,
    # so solve_bvp's closed guess converges to a curve that is no band of this cell
    from eulag.methods.collocation import Collocation
    from eulag.model import Cell
    cell = Cell(0.1, surcharge=1.0)
    result = Collocation().minimum(cell, "closed", 1e-8)
    assert not result.success and "apex above the surface" in result.message
    bands = Collocation().extremals(cell, 1e-8).bands
    assert [b.kind for b in bands] == ["open"] and all(b.h_top <= cell.H for b in bands)


@pytest.mark.parametrize("p", [0.3, 2.0])
def test_the_loaded_open_minimum_exists_exactly_up_to_the_fold(p):
    """Under a load the stable open band is found by walking its branch to the first fold; the fold
    is located on loose shots and decides where the cell lies farther than FOLD_MARGIN from it,
    on accurate ones where nearer.  Both sides of the fold, near and far, against the fold located
    on accurate shots (loaded_branches.first_fold, itself checked against mpmath in test_transition)."""
    from eulag.methods.reverse import ReverseShooting
    from eulag.model import Cell
    from eulag.shots import loaded_branches
    c = loaded_branches.first_fold(p, "open", 1e-12)
    H2 = loaded_branches.branch_shot(p, "open", c, 1e-12).foot_head - p
    method = ReverseShooting()
    method.graph_fast_path = False                   # the walk itself, not Newton on the graph
    method.use_fold_table = False                    # nor the fold table (tests/test_open_fold.py)
    for dx, exists in ((-0.05, True), (-1e-10, True), (1e-10, False), (0.05, False)):
        got = method.minimum(Cell(H2 + dx, 1.0, p), "open", 1e-12)
        assert got.success == exists, (p, dx, got.describe())
        if exists:
            assert got.bands[0].morse_index == 0


@pytest.mark.parametrize("kind, ks", [("open", np.linspace(0.002, 0.76, 1500)),
                                      ("closed", np.geomspace(0.6, 50.0, 1500))])
def test_the_stable_crossing_is_the_first_of_all_crossings_below_the_fold(kind, ks):
    """The plain minimum's one bisection of the nodes before the first fold finds, to the bit, the
    first crossing below that fold of the search for every crossing (and none where it has none)."""
    from eulag.shots.scale_free import scale_free_shot
    shot = scale_free_shot(kind)
    fold = shot.folds[0]
    r, w = shot.sol(fold)[:2]
    sign = 1.0 if kind == "open" else -1.0               # the branch reaches H2 from below, H1 from above
    found = 0
    for k in np.concatenate([ks, w / r - sign * np.geomspace(1e-13, 1e-3, 11)]):   # and just short of the fold
        every = [s for s in shot.crossings(k) if s < fold]
        got = shot.first_crossing(k)
        assert got == (every[0] if every else None), k
        found += got is not None
    assert found > 100                                   # the grid crosses the stable branch


def test_the_plain_cells_stable_cupola_top_is_the_family_bands():
    """A loaded cupola's guess, scale_free.stable_cupola_top(k), is the h_top of the plain cell's
    stable cupola (FamilyMethod.minimum) to the bit, on the series and on the shot, and None where
    the cupola branch folds back before k; the default tolerance and the one given name one cached
    shot."""
    from eulag.methods.family import FamilyMethod
    from eulag.shots import scale_free
    answered = 0
    for k in np.concatenate([np.geomspace(0.05, 150.0, 400), [0.69, 0.7, 0.75]]):
        band = FamilyMethod().minimum(Cell(k) if k <= 100 else Cell._beyond_range(k), "closed", 1e-13)
        got = scale_free.stable_cupola_top(float(k))
        assert got == (band.bands[0].h_top if band.success else None), k
        answered += got is not None
    assert 100 < answered < 400
    assert scale_free.scale_free_shot("closed") is scale_free.scale_free_shot("closed", 1e-13)
