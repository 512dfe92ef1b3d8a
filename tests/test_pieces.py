"""A layered cell's band as a chain of pieces: the batched scan, the accurate Newton shot, the
free-end piece taken off the cached family, the scan's completeness and honest stats.

Test cells avoid symmetry: three layers, a load with layers, no head equal to a height."""
import numpy as np
import pytest

import eulag
from eulag.methods import reverse
from eulag.model import Cell
from eulag.search import candidates
from eulag.shots import batch, common, compiled, free_ends, quickshot, refraction, scale_free

#: Three layers under a load, heights and frictions with no simple ratios.
LOADED_THREE = Cell(0.61, 1.0, 0.17, ((0.13, 0.7), (0.29, 1.9), (0.41, 0.8)))
#: Three layers, no load: the free-end piece comes from the cached scale-free family.
PLAIN_THREE = Cell(0.57, 1.0, 0.0, ((0.11, 1.6), (0.23, 0.55), (0.37, 1.3)))


def _starts(cell, kind, params):
    shots = [free_ends.FreeEndShot(cell, kind, float(p), 1e-6, dense=False, integrate=False) for p in params]
    keep = [s for s in shots if s.y0 is not None]
    y0 = np.array([s.y0 for s in keep]).T
    top = cell.H + cell.surcharge
    return keep, y0, np.array([cell.mu(top - y0[1, j]) for j in range(y0.shape[1])])


def _batch_against_single_shots(cell, kind, params):
    """How many shots of a batch landed, each checked to end as the single accurate shot
    (solve_ivp, its own events) does, and to land within the scan's stated accuracy
    (eulag.shots.batch.SCAN_ACCURACY: it needs signs and slopes)."""
    keep, y0, mu = _starts(cell, kind, params)
    b = batch.descend_many(cell, y0, mu, rtol=1e-6)
    res, slope = b.foot_residual(), b.foot_slope()
    landed = 0
    for j, s in enumerate(keep):
        single = free_ends.FreeEndShot(cell, kind, s.param, 1e-12, dense=False)
        assert batch.ENDED[int(b.ended[j])] == single.ended, s.param
        if single.ended == "foot":
            landed += 1
            assert abs(res[j] - single.residual) < batch.SCAN_ACCURACY, s.param
            assert abs(slope[j] - single.slope) < 1e-2 * max(1.0, abs(single.slope)), s.param
            assert abs(b.dissipation[j] - single.dissipation) < batch.SCAN_ACCURACY, s.param
    return landed


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_batched_scan_shots_agree_with_single_shots(kind):
    """Every shot of a batch ends as the single accurate shot does, landing within its tolerance."""
    params = np.linspace(0.05, 0.97, 19) if kind == "open" else np.linspace(0.02, 0.6, 19)
    assert _batch_against_single_shots(LOADED_THREE, kind, params) >= 5


def test_quick_newton_shot_agrees_with_the_profile_shot():
    """The Fortran DOP853 shot that Newton uses ends as the solve_ivp shot does and lands where it
    does (1e-11)."""
    landed = 0
    for cell, kind, params in ((LOADED_THREE, "open", (0.55, 0.7, 0.83, 0.95)), (LOADED_THREE, "closed", (0.2, 0.35, 0.5)),
                               (PLAIN_THREE, "open", (0.5, 0.71, 0.9))):
        for p in params:
            single = free_ends.FreeEndShot(cell, kind, p, 1e-12, dense=False)
            start = free_ends.FreeEndShot(cell, kind, p, 1e-12, dense=False, integrate=False)
            top = cell.H + cell.surcharge
            landing = quickshot.land(cell, start.y0, 1e-12, cell.mu(top - start.y0[1]))
            assert landing.ended == single.ended, (cell, kind, p)
            if single.ended != "foot":
                continue
            landed += 1
            residual, slope = quickshot.foot_residual_and_slope(landing)
            assert abs(residual - single.residual) < 1e-11
            assert abs(slope - single.slope) < 1e-9 * max(1.0, abs(single.slope))
            assert abs(landing.y[3] - single.dissipation) < 1e-11
    assert landed >= 5


CLOSE_INTERFACES = Cell(0.0747, 1.0, 0.0, ((0.00974, 0.3756), (0.02202, 1.4174)))


@pytest.mark.parametrize("compiled_on", [False, True], ids=["numpy path", "compiled"])
def test_quick_shot_takes_close_interfaces_in_order(compiled_on, monkeypatch):
    """Two interfaces closer than one step: each refracts in turn (a regression: the floor was
    once taken first when one step passed both), on the numpy path as on the compiled one."""
    from eulag.shots import compiled
    if compiled_on and not compiled.AVAILABLE:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(compiled, "ENABLED", compiled_on)
    cell = CLOSE_INTERFACES
    single = free_ends.FreeEndShot(cell, "open", 0.9955, 1e-12, dense=False)
    start = free_ends.FreeEndShot(cell, "open", 0.9955, 1e-12, dense=False, integrate=False)
    landing = quickshot.land(cell, start.y0, 1e-12, cell.mu(cell.H - start.y0[1]))
    assert abs(quickshot.foot_residual_and_slope(landing)[0] - single.residual) < 1e-11


def test_the_numpy_path_keeps_the_close_interfaces_cells_least_band(monkeypatch):
    """The numpy path (forced, as on a platform without numba) finds the compiled path's least band
    of the close-interfaces cell."""
    from eulag.methods import reverse
    from eulag.shots import compiled
    monkeypatch.setattr(compiled, "ENABLED", True)
    reverse.layered_candidates.cache_clear()
    fast = eulag.solve(CLOSE_INTERFACES)
    monkeypatch.setattr(compiled, "ENABLED", False)
    reverse.layered_candidates.cache_clear()
    slow = eulag.solve(CLOSE_INTERFACES)
    reverse.layered_candidates.cache_clear()
    assert slow.kind == fast.kind == "open" and abs(slow.R_c - fast.R_c) < 1e-10
    assert abs(slow.dissipation - fast.dissipation) < 1e-12


#: Three interfaces closer than one scan step (2e-3 apart): a step passes several events at once.
THREE_CLOSE = Cell(0.3, 1.0, 0.0, ((0.01, 0.5), (0.012, 2.0), (0.014, 0.7)))


@pytest.mark.parametrize("compiled_on", [False, True], ids=["numpy path", "compiled"])
@pytest.mark.parametrize("kind", ["open", "closed"])
def test_the_batched_scan_takes_the_first_of_several_events_in_one_step(kind, compiled_on, monkeypatch):
    """When one step of the loose scan passes three interfaces, each refracts in turn: every batched
    shot ends where the accurate single shot (solve_ivp, its own events) ends, on the numpy path
    (forced, as without numba) as on the compiled one."""
    from eulag.shots import compiled
    if compiled_on and not compiled.AVAILABLE:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(compiled, "ENABLED", compiled_on)
    params = np.linspace(0.05, 0.99, 25) if kind == "open" else np.linspace(0.01, 0.28, 15)
    assert _batch_against_single_shots(THREE_CLOSE, kind, params) >= (15 if kind == "open" else 0)


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_the_cached_family_descends_monotonically(kind):
    """The head w grows along both cached scale-free shots (the band always descends), so the first
    interface below a free end is met once, where family_starts looks for it."""
    shot = scale_free.scale_free_shot(kind)
    assert np.all(np.diff(shot.y[1]) > 0)
    s = np.linspace(shot.s[0], shot.s[-1], 20001)
    assert np.all(np.sin(shot.sol(s)[2]) < 0)          # dw/ds = -sin(phi) > 0 between the nodes too


@pytest.mark.parametrize("kind", ["open", "closed"])
def test_the_cached_familys_point_evaluation_is_its_dense_output_to_the_last_bit(kind):
    """ScaleFreeShot.state_at (a crossing's Newton, a band's end) is sol(t), bit for bit, at the
    step nodes, between them and at random arc lengths."""
    shot = scale_free.scale_free_shot(kind)
    s = np.concatenate([shot.s, 0.5 * (shot.s[1:] + shot.s[:-1]),
                        np.random.default_rng(3).uniform(shot.s[0], shot.s[-1], 400)])
    assert all(list(shot.state_at(float(t))) == list(shot.sol(float(t))) for t in s)


def test_free_end_piece_off_the_cached_family():
    """Without a load the free-end piece is the cached scale-free band: its state on the first
    interface is the free-end shot's there (r, phi, D), and its variation the dilation."""
    cell = PLAIN_THREE
    corners = refraction.interfaces(cell)
    for kind, params in (("open", [0.2, 0.6, 0.93]), ("closed", [0.3, 0.45])):
        (read, states), rest = candidates.family_starts(cell, kind, np.array(params), corners)
        assert not rest and list(read) == params
        for p, y in zip(read.tolist(), states):
            stop = free_ends.FreeEndShot(cell, kind, p, 1e-12, dense=False, stop_at=y[1])
            ref = stop.descent.y
            for i in (0, 2):
                assert abs(y[i] - ref[i]) < 1e-9
            assert abs(y[3] * cell.mu(cell.H - y[1] + 1e-9) - stop.dissipation) < 1e-9
            # the normal parts of the two Jacobi fields agree (d/dR_c, or d/dh_top = -d/du_0)
            n_fam = y[4] * np.sin(y[2]) + y[5] * np.cos(y[2])
            n_ref = refraction.normal_variation(ref)
            assert abs(n_fam - n_ref) < 1e-6 * max(1.0, abs(n_ref))


@pytest.mark.parametrize("cell", [PLAIN_THREE, Cell(0.5, 1.0, 0.0, ((0.46, 0.7),)), Cell(0.9, 1.0, 0.0, ((0.3, 2.0),))])
def test_a_cupola_below_every_interface_is_read_off_the_cached_family_at_the_floor(cell, monkeypatch):
    """A cupola whose apex lies below every interface is the plain cell's: its landing residual and
    slope, read off the cached shot at the floor, are the accurate FreeEndShot's to 1e-9 (measured
    4.4e-11); apexes above an interface, or all series to the floor, are left to the shots; the
    numpy path reads the same bits."""
    scan = candidates._Scan(cell)
    # (and apexes on the lowest interface and a rounding error beside it, where a margin decides)
    lowest_w = scan._w_ifaces[-1]
    params = np.concatenate([np.linspace(0.001, 0.999 * cell.H, 120),
                             [cell.H - lowest_w * (1 + e) for e in (-1e-13, -4e-16, 0.0, 4e-16, 1e-13)]])
    (read, F, slope), rest = candidates.family_floor_ends(cell, params, scan._w_ifaces)
    lowest = min(h for _, h, _, _ in scan.corners)
    assert read.size >= 5 and np.all(read < lowest) and sorted(read.tolist() + rest) == sorted(params.tolist())
    for q, f, d in zip(read.tolist(), F, slope):
        shot = free_ends.FreeEndShot(cell, "closed", q, 1e-12, dense=False)
        assert shot.ended == "foot" and abs(f - shot.residual) < 1e-9 and abs(d - shot.slope) < 1e-8 * max(1.0, abs(shot.slope))
    for q in rest:                                     # left: above an interface, or all series
        assert q > lowest * (1 - 1e-9) or free_ends.cupola_on_series(cell, q) is not None
    if compiled.AVAILABLE:
        monkeypatch.setattr(compiled, "ENABLED", not compiled.ENABLED)
        other = candidates.family_floor_ends(cell, params, scan._w_ifaces)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(other[0], (read, F, slope))) and other[1] == rest


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loop needs numba")
@pytest.mark.parametrize("cell", [PLAIN_THREE, Cell(0.5, 1.0, 0.0, ((0.46, 0.7),)), Cell(0.9, 1.0, 0.0, ((0.05, 2.0),))])
def test_the_compiled_family_starts_are_the_numpy_paths_to_the_bit(cell, monkeypatch):
    """family_starts reads the cached shot at each interface's head by Newton on its dense output:
    the compiled loop (compiled.family_at_heads) does the numpy path's operations in its order, so
    every start is the same to the last bit, open bands and cupolas, first interface near the
    surface and near the floor, parameters up to the family's end, and apexes on an interface and
    a rounding error beside it (where the first interface below is taken with a margin)."""
    corners = refraction.interfaces(cell)
    read = 0
    on_interfaces = [h_k * (1 + e) for _, h_k, _, _ in corners for e in (-1e-13, -4e-16, 0.0, 4e-16, 1e-13)]
    for kind, params in (("open", np.linspace(0.01, 0.999, 97)),
                         ("closed", np.concatenate([np.linspace(0.001, 0.999 * cell.H, 89), on_interfaces]))):
        got = {}
        for on in (True, False):
            monkeypatch.setattr(compiled, "ENABLED", on)
            got[on] = candidates.family_starts(cell, kind, np.array(params), corners)
        assert got[True][1] == got[False][1]
        read += got[True][0][0].size
        assert np.array_equal(got[True][0][0], got[False][0][0])
        assert got[True][0][1].tobytes() == got[False][0][1].tobytes()
    assert read > 60


@pytest.mark.parametrize("cell", [LOADED_THREE, PLAIN_THREE, Cell(0.35, 1.0, 0.5, ((0.1, 1.3),)),
                                  Cell(0.45, 1.0, 0.41, ((0.09, 1.7), (0.21, 0.8), (0.33, 1.25))),
                                  Cell(0.6, inner_radius=0.55, wall_friction=0.4),
                                  Cell(0.5, 1.0, 0.2, ((0.25, 1.5),), inner_radius=0.5, wall_friction=0.7)])
def test_the_scans_start_states_are_the_free_end_shots(cell):
    """free_ends.start_states sets a scan's free ends without a shot object each: where it sets one
    it is FreeEndShot's, bit for bit, over every free end a scan can ask for (junction, interfaces,
    floor and surface included); it leaves the rest to FreeEndShot."""
    top = cell.H + cell.surcharge
    heads = [c[0] for c in refraction.interfaces(cell)]
    near = [top - w + d for w in heads + [top, cell.surcharge] for d in (-1e-9, 0.0, 1e-9, -0.01, 0.01)]
    tops = np.concatenate([np.linspace(-0.01, cell.H + 0.01, 80), near])
    for kind, params in (("open", np.linspace(0.01, 0.999, 60)), ("wall" if cell.has_wall else "closed", tops)):
        got = free_ends.start_states(cell, kind, params)
        assert [p for p, _ in got] == [float(p) for p in params]
        set_here = 0
        for p, y0 in got:
            if y0 is not None:
                ref = free_ends.FreeEndShot(cell, kind, p, 1e-6, dense=False, integrate=False).y0
                assert ref is not None and list(y0) == list(ref), (kind, p)
                set_here += 1
        assert set_here > len(params) / 2 or (kind == "open" and cell.surcharge == 0 and not cell.is_hydrostatic)
    # and a cupola that is all series to the floor is FreeEndShot's answer, bit for bit, wherever it is one
    answered = 0
    for p in tops:
        ref = free_ends.FreeEndShot(cell, "closed", float(p), 1e-6, dense=False, integrate=False)
        got = free_ends.cupola_on_series(cell, float(p))
        all_series = ref.y0 is None and getattr(ref, "ended", None) == "foot"
        if got is not None:
            assert all_series and got == (ref.residual, ref.slope), p
            answered += 1
        elif all_series:                                # only the junction with the load is left to it
            assert abs(top - p - cell.surcharge) <= 1e-11 * top, p
    assert answered > 0 or cell.has_wall


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loop needs numba")
def test_the_compiled_cupola_starts_are_pythons_to_the_bit(monkeypatch):
    """compiled.cupola_starts sets start_states' cupolas in its operations, the C library's pow
    taken as Python's ``**`` takes it (numba's own powers differ in the last bit): over dense apexes
    next to every interface of layered and loaded cells, every state is the one-by-one Python
    path's, bit for bit, and so is every None; where the kernel leaves an apex to Python (brentq),
    start_states takes Python's answer."""
    compared = 0
    for cell in (PLAIN_THREE, LOADED_THREE, Cell(0.5, layers=((0.25, 0.5),)), Cell(0.6, surcharge=0.3)):
        top = cell.H + cell.surcharge
        heads = [c[0] for c in refraction.interfaces(cell)]
        near = [top - w + s * d for w in heads for d in np.geomspace(1e-12, 0.05, 40) for s in (1, -1)]
        params = np.concatenate([np.linspace(-0.01, cell.H + 0.01, 300), near])
        got = free_ends.start_states(cell, "closed", params)
        one = [free_ends._cupola_start(float(p), top, cell.surcharge, heads, free_ends.CUPOLA_HANDOVER)
               for p in params]
        assert [(p, None if y is None else list(y)) for p, y in got] == one
        compared += sum(y is not None for _, y in one)
    assert compared > 1000
    # the apexes the kernel leaves to Python
    original = compiled.cupola_starts

    def leaves_every_other(*args):
        states, decided = original(*args)
        decided[::2] = 2
        return states, decided
    monkeypatch.setattr(compiled, "cupola_starts", leaves_every_other)
    cell = PLAIN_THREE
    params = np.linspace(0.01, 0.99 * cell.H, 50)
    top, heads = cell.H, [c[0] for c in refraction.interfaces(cell)]
    assert free_ends.start_states(cell, "closed", params) == [
        free_ends._cupola_start(float(p), top, 0.0, heads, free_ends.CUPOLA_HANDOVER) for p in params] != []


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loop needs numba")
def test_the_compiled_cupolas_on_series_are_pythons_to_the_bit(monkeypatch):
    """compiled.cupolas_on_series answers the cupolas that are all series to the floor in
    cupola_on_series' operations: over dense apexes next to the floor, the load's junction and
    every interface of layered and loaded cells, each (residual, slope) is the one-by-one Python
    path's, bit for bit, and so is every None; where the kernel leaves an apex to Python (brentq),
    Python's answer is taken."""
    monkeypatch.setattr(compiled, "ENABLED", True)        # the kernel (under EULAG_COMPILED=0 too)
    answered = 0
    for cell in (PLAIN_THREE, LOADED_THREE, Cell(0.5, layers=((0.25, 0.5),)), Cell(0.6, surcharge=0.3),
                 Cell(1.2, layers=((0.01, 2.0),)), Cell(0.01, surcharge=0.5)):
        top = cell.H + cell.surcharge
        heads = [c[0] for c in refraction.interfaces(cell)] + [top, cell.surcharge]
        near = [top - w + s * d for w in heads for d in np.geomspace(1e-12, 0.05, 40) for s in (1, -1)]
        params = np.concatenate([np.linspace(-0.01, cell.H + 0.01, 300), near])
        one = [(float(p), free_ends.cupola_on_series(cell, float(p))) for p in params]
        assert free_ends.cupolas_on_series(cell, params) == one
        answered += sum(got is not None for _, got in one)
    assert answered > 200
    original = compiled.cupolas_on_series

    def leaves_every_other(*args):
        rows, decided = original(*args)
        decided[::2] = np.where(decided[::2] == 0, 2, decided[::2])
        return rows, decided
    monkeypatch.setattr(compiled, "cupolas_on_series", leaves_every_other)
    cell = Cell(1.2, layers=((0.05, 2.0),))
    params = np.linspace(0.01, 0.99 * cell.H, 80)
    one = [(float(p), free_ends.cupola_on_series(cell, float(p))) for p in params]
    assert free_ends.cupolas_on_series(cell, params) == one and any(got is not None for _, got in one)


def _closed_scan_starts(cell, params, kind="closed"):
    """free_end_starts(kind) of a scan of ``cell`` as comparable rows: the shots to integrate
    (param, state bytes, on an interface?, the friction they start in) and the answered ones
    (param, ended, residual, slope), each sorted."""
    scan = candidates._Scan(cell)
    p, states, on, direct, mus = scan.free_end_starts(kind, params)
    if mus is None:                                    # as _Scan.run sets them
        mus = scan._layer_mus[np.searchsorted(scan._layer_heights, cell.H - states[~on, 1], side="right")]
        mus = np.concatenate([scan._mu_above[np.searchsorted(scan._w_ifaces, states[on, 1])], mus])
    shots = sorted((float(q), y.tobytes(), bool(o), float(mu)) for q, y, o, mu in zip(p, states, on, mus))
    answered = sorted((float(d.param), d.ended, float(d.residual), float(d.slope)) for d in direct)
    return shots, answered


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loop needs numba")
def test_the_compiled_cupola_stages_are_the_staged_paths_to_the_bit(monkeypatch):
    """compiled.closed_starts runs a scan's cupola stages in one call (read to an interface, read at
    the floor, all series, started on the series): over dense apexes next to every interface, the
    floor and outside the cell, its shots, their starting frictions and its answers are those of
    the stages one after another (the numpy path's), bit for bit; so they are where the kernel
    leaves apexes to Python (brentq's cases)."""
    cells = (PLAIN_THREE, Cell(0.5, layers=((0.25, 0.5),)), Cell(0.5, layers=((0.2, 2.0),)),
             Cell(1.2, layers=((0.01, 2.0),)), Cell(0.45, layers=((0.09, 1.7), (0.21, 0.8), (0.33, 1.25))))
    counted = [0, 0]
    for cell in cells:
        heads = [c[0] for c in refraction.interfaces(cell)] + [cell.H]
        near = [cell.H - w + s * d for w in heads for d in np.geomspace(1e-12, 0.05, 25) for s in (1, -1)]
        params = np.unique(np.concatenate([np.linspace(-0.01, cell.H + 0.01, 200), near]))
        got = {}
        for on in (True, False):
            monkeypatch.setattr(compiled, "ENABLED", on)
            got[on] = _closed_scan_starts(cell, params)
        assert got[True] == got[False]
        counted[0] += len(got[True][0])
        counted[1] += len(got[True][1])
    assert counted[0] > 500 and counted[1] > 500
    original = compiled.closed_starts
    moved_count = [0]

    def leaves_some(*args):
        p, states, on, mus, floor_p, floor_y, series, left = original(*args)
        keep = np.arange(p.size) % 3 != 0             # every third start left to Python, as brentq's
        moved = [(q, 2) for q in p[~keep & ~on].tolist()]
        keep |= on
        series_keep = np.arange(series.shape[1]) % 2 == 0
        moved += [(q, 3) for q in series[0, ~series_keep].tolist()]
        moved_count[0] += len(moved)
        return (p[keep], states[keep], on[keep], mus[keep], floor_p, floor_y, series[:, series_keep],
                left + moved)
    cell = PLAIN_THREE
    near = [cell.H - c[0] + s * d for c in refraction.interfaces(cell) for d in np.geomspace(1e-9, 0.05, 30)
            for s in (1, -1)]
    params = np.unique(np.concatenate([np.linspace(0.001, 0.999 * cell.H, 150), near]))
    monkeypatch.setattr(compiled, "ENABLED", False)
    staged = _closed_scan_starts(cell, params)
    monkeypatch.setattr(compiled, "ENABLED", True)
    monkeypatch.setattr(compiled, "closed_starts", leaves_some)
    assert _closed_scan_starts(cell, params) == staged and staged[0] and staged[1]
    assert moved_count[0] > 20


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loop needs numba")
def test_the_compiled_open_starts_are_the_staged_paths_to_the_bit(monkeypatch):
    """compiled.open_starts reads a scan's open bands off the cached shot to their first interface
    (or on the series to it) with the frictions they start in: over dense top radii (the edge of
    the series' reach included) its shots are those of the numpy path, bit for bit, and so are the
    ends it leaves to Python (outside the range)."""
    cells = (PLAIN_THREE, Cell(0.5, layers=((0.25, 0.5),)), Cell(0.5, layers=((0.2, 2.0),)),
             Cell(1.2, layers=((0.01, 2.0),)), Cell(0.3, layers=((0.29, 1.5),)))
    shots = left = 0
    for cell in cells:
        w = refraction.interfaces(cell)[0][0]
        reach = w / candidates._SERIES_REACH["open"]           # where the series meets the interface
        params = np.unique(np.concatenate([np.linspace(-0.01, 1.01, 300),
                                           [reach * (1 + s * d) for d in np.geomspace(1e-12, 1e-3, 10) for s in (1, -1)]]))
        got = {}
        for on in (True, False):
            monkeypatch.setattr(compiled, "ENABLED", on)
            got[on] = _closed_scan_starts(cell, params, "open")
        assert got[True] == got[False]
        shots += len(got[True][0])
        left += sum(not on for _, _, on, _ in got[True][0]) + len(got[True][1])
    assert shots > 1400 and left >= 5


def _bands(cell):
    reverse.layered_candidates.cache_clear()
    return [(b.kind, b.deflected, b.morse_index, b.R_c, b.h_top, b.dissipation) for b in eulag.extremals(cell)]


def _same(a, b):
    return len(a) == len(b) and all(x[:3] == y[:3] and np.allclose(x[3:], y[3:], rtol=0, atol=1e-9)
                                    for x, y in zip(a, b))


def _denser(monkeypatch, factor):
    grid, ends = candidates._param_grid, candidates._grid_ends
    monkeypatch.setattr(candidates, "_param_grid",
                        lambda kind, c, n, uniform=0: grid(kind, c, factor * n, factor * uniform))
    monkeypatch.setattr(candidates, "_grid_ends", lambda lo, hi, n=44: ends(lo, hi, factor * n))


def _sign_changes(params, F):
    """(index, param, fraction) where F changes sign between neighbours (linear interpolation)."""
    ok = np.isfinite(F[:-1]) & np.isfinite(F[1:]) & (np.sign(F[:-1]) * np.sign(F[1:]) < 0)
    i = np.nonzero(ok)[0]
    t = F[i] / (F[i] - F[i + 1])
    return i, params[i] + t * (params[i + 1] - params[i]), t


def _free_end_shots(cell, kind, params, corners, rtol=1e-9):
    """Free-end shots at ``params``: {'F': foot residual (NaN where not landed), ('cos', k): cos(phi)
    above interface k minus its critical value, ('r', k): r there}, batched where they have a start,
    shot alone where the band lies on its free end's series (a small cupola)."""
    top = cell.H + cell.surcharge
    shots = [free_ends.FreeEndShot(cell, kind, float(p), rtol, dense=False, integrate=False) for p in params]
    out = {"F": np.full(len(shots), np.nan)}
    for k in range(len(corners)):
        out["cos", k], out["r", k] = np.full(len(shots), np.nan), np.full(len(shots), np.nan)
    started = [i for i, s in enumerate(shots) if s.y0 is not None]
    if started:
        y0 = np.array([shots[i].y0 for i in started]).T
        b = batch.descend_many(cell, y0, np.array([cell.mu(top - w) for w in y0[1]]), rtol=rtol)
        out["F"][started] = b.foot_residual()
        for k, (_, _, mu_b, mu_a) in enumerate(corners):
            out["cos", k][started] = b.interface_cos(k)[0] - mu_b / mu_a
            out["r", k][started] = b.above[k][0]
    for i, s in enumerate(shots):
        if s.y0 is None:
            alone = free_ends.FreeEndShot(cell, kind, s.param, rtol, dense=False)
            out["F"][i] = alone.residual if alone.ended == "foot" else np.nan
    return out


def _lower_shots(cell, k, r_a, rtol=1e-9):
    """The pieces leaving interface k horizontally at r_a: {'F': foot residual}."""
    w_k, _, mu_b, _ = refraction.interfaces(cell)[k]
    starts = np.array([[r, w_k, 0.0, 0.0, 1.0, 0.0, 0.0] for r in r_a]).T
    return {"F": batch.descend_many(cell, starts, np.full(len(r_a), mu_b), rtol=rtol).foot_residual()}


def _scan_with_edges(params, shoot, levels=4, points=64):
    """shoot(params) -> {name: values} on ``params``, refined where a landed shot neighbours one that
    did not land (a root may lie within 1e-5 of that edge): ``points`` more shots between such
    neighbours, ``levels`` times."""
    params = np.asarray(params, dtype=float)
    values = shoot(params)
    for _ in range(levels):
        F = values["F"]
        edge = np.nonzero(np.isfinite(F[:-1]) != np.isfinite(F[1:]))[0]
        if not edge.size:
            break
        new = np.concatenate([np.linspace(params[i], params[i + 1], points + 2)[1:-1] for i in edge])
        more = shoot(new)
        params = np.concatenate([params, new])
        order = np.argsort(params)
        params = params[order]
        values = {key: np.concatenate([values[key], more[key]])[order] for key in values}
    return params, values


def _roots(params, values, key, accurate):
    """The roots of values[key] between neighbours of opposite signs, each polished by brentq on
    ``accurate(p)`` (the same quantity shot at rtol 1e-11); [(index, root, fraction)]."""
    from scipy.optimize import brentq
    out = []
    for i, p, t in zip(*_sign_changes(params, values[key])):
        g = lambda q: float(accurate(q)[key][0])
        a, b = params[i], params[i + 1]
        try:
            p = brentq(g, a, b, xtol=1e-14, rtol=1e-14)
            t = (p - a) / (b - a)
        except ValueError:              # the accurate signs differ from the scan's: keep its estimate
            pass
        out.append((i, p, t))
    return out


def independent_enumeration(cell, n=3000):
    """Every band with at most one stretch, by this test's own dense uniform scans of single shots
    (no search, grid, refinement or certificate of eulag.search), refined only towards the edges of
    the landed ranges, roots polished by brentq: refracted bands (free-end shots landing on
    (R_s, 0)); lids (a piece leaving an interface horizontally at r_a that lands); and deflected
    bands (a free-end piece meeting an interface at its critical angle at r_b, over a landing piece
    that leaves it at r_a > r_b).  [(kind, deflected, R_c, h_top, stretch)], stretch (h_k, r_a, r_b)
    or None."""
    corners = refraction.interfaces(cell)
    found, free = [], {}
    grids = {"open": np.linspace(1e-3, 1 - 1e-4, n), "closed": np.linspace(1e-4, cell.H * (1 - 1e-5), n)}
    for kind, params in grids.items():
        shoot = lambda q, kind=kind, rtol=1e-9: _free_end_shots(cell, kind, q, corners, rtol)
        ps, values = _scan_with_edges(params, shoot)
        accurate = lambda q, kind=kind: _free_end_shots(cell, kind, [q], corners, 1e-11)
        free[kind] = (ps, values, accurate)
        for _, p, _ in _roots(ps, values, "F", accurate):
            found.append((kind, False, p if kind == "open" else 0.0, cell.H if kind == "open" else p, None))
    for k, (w_k, h_k, mu_b, mu_a) in enumerate(corners):
        if not mu_a > mu_b:                        # a stretch needs the stronger layer above
            continue
        r_a, values = _scan_with_edges(np.linspace(1e-3, 1 - 1e-4, n), lambda q, k=k: _lower_shots(cell, k, q))
        lows = [a for _, a, _ in _roots(r_a, values, "F", lambda q, k=k: _lower_shots(cell, k, [q], 1e-11))]
        found += [("closed", True, 0.0, h_k, (h_k, a, 0.0)) for a in lows]
        for kind, (ps, values, accurate) in free.items():
            for i, p, t in _roots(ps, values, ("cos", k), accurate):
                r_b = float(accurate(p)["r", k][0])
                found += [(kind, True, p if kind == "open" else 0.0, cell.H if kind == "open" else p, (h_k, a, r_b))
                          for a in lows if r_b < a]
    return found


def _enumeration_agrees(cell, tol=1e-7):
    reverse.layered_candidates.cache_clear()
    bands = [b for b in eulag.extremals(cell) if len(b.segments) <= 1]
    rows = independent_enumeration(cell)
    assert len(rows) == len(bands), (cell, rows, bands)
    for kind, deflected, R_c, h_top, stretch in rows:
        match = [b for b in bands if b.kind == kind and b.deflected == deflected and abs(b.R_c - R_c) < tol
                 and abs(b.h_top - h_top) < tol and (stretch is None or (
                     b.segments[0].height == stretch[0] and abs(b.segments[0].r_from - stretch[1]) < tol
                     and abs(b.segments[0].r_to - stretch[2]) < tol))]
        assert len(match) == 1, (cell, kind, deflected, R_c, h_top, stretch, bands)
    return len(rows)


#: A closed saddle 1.4e-5 inside the edge of its landed range (it grazes the lower interface at
#: -89.5 degrees): one refinement round fewer at the edges loses it.
EDGE_SADDLE = Cell(0.7859, layers=((0.049, 1.6976), (0.1831, 0.5977)))
#: An open saddle 1.4e-6 inside its landed range's edge, where F runs as a square root of the
#: distance to the critical angle (found by the enumeration on 300 random cells; the search lost it).
SQRT_EDGE_SADDLE = Cell(0.2225, 1.0, 1.199, ((0.0139, 2.8576), (0.0378, 1.9254)))


@pytest.mark.parametrize("cell", [LOADED_THREE, PLAIN_THREE, Cell(0.7, layers=((0.35, 1.2),)),
                                  Cell(0.307, 1.0, 0.19, ((0.0426, 1.1238), (0.1564, 2.5551))), EDGE_SADDLE,
                                  SQRT_EDGE_SADDLE])
def test_the_search_finds_what_an_independent_dense_enumeration_finds(cell):
    """Every band with at most one stretch that this test's own scans of 3000 shots a family find
    (refracted, lids, deflected open and closed), and no other, is in eulag.extremals, to 1e-7 in
    its ends and stretch (the enumeration's roots polished by brentq at rtol 1e-11); two-stretch
    bands are checked against the mpmath reference (test_layers).  The slow suite: 60 random cells."""
    assert _enumeration_agrees(cell) >= 1


@pytest.mark.slow
def test_the_search_finds_what_an_independent_enumeration_finds_on_60_random_cells():
    cells = [c for c in _random_cells(80, seed=23) if not c.has_wall][:60]
    assert len(cells) == 60
    assert sum(_enumeration_agrees(c) for c in cells) >= 60


@pytest.mark.slow
@pytest.mark.parametrize("cell", [LOADED_THREE, PLAIN_THREE, Cell(0.7, layers=((0.35, 1.2),))])
def test_a_denser_scan_finds_nothing_more(cell, monkeypatch):
    """Three times the scan points find the same bands (the slow suite: ten times, 300 random cells)."""
    coarse = _bands(cell)
    _denser(monkeypatch, 3)
    dense = _bands(cell)
    assert _same(coarse, dense), (coarse, dense)


def _random_cells(n, seed):
    """Cells of every layered kind: one to three layers (frictions 0.4-3 relative to the bottom's,
    some growing upward at two interfaces), half under a load up to h0/R_s = 5, some with a cylinder."""
    rng = np.random.default_rng(seed)
    cells = []
    for i in range(n):
        H = float(np.round(rng.uniform(0.2, 2.0), 4))
        k = 1 + i % 3
        heights = np.sort(np.round(rng.uniform(0.05, 0.95, k) * H, 4))
        if np.any(np.diff(heights) <= 0):
            continue
        mus = np.round(np.cumprod(rng.uniform(1.05, 2.0, k)) if i % 5 == 0 else rng.uniform(0.4, 3.0, k), 4)
        p = float(np.round(rng.choice([0.0, rng.uniform(0.0, 5.0)]), 3))
        wall = {} if i % 7 else {"inner_radius": 0.4, "wall_friction": 0.5}
        cells.append(Cell(H, surcharge=p, layers=tuple(zip(heights.tolist(), mus.tolist())), **wall))
    return cells


@pytest.mark.slow
def test_a_ten_times_denser_scan_finds_nothing_more_on_300_random_cells(monkeypatch):
    cells = _random_cells(310, seed=16)[:300]
    assert len(cells) == 300
    coarse = [_bands(cell) for cell in cells]
    _denser(monkeypatch, 10)
    for cell, bands in zip(cells, coarse):
        dense = _bands(cell)
        assert _same(bands, dense), (cell, bands, dense)


def test_the_search_finds_a_close_minimum_saddle_pair():
    """At H/Rs = 0.7 under a stronger layer from h = 0.35 an open minimum and an open saddle lie
    2.4e-2 apart in R_c, next to the critical angle; the scan before the chain of pieces missed both."""
    bands = [b for b in eulag.extremals(0.7, layers=((0.35, 1.2),)) if b.kind == "open" and not b.deflected]
    assert sorted(b.morse_index for b in bands) == [0, 1]
    for b in bands:
        shot = free_ends.FreeEndShot(b.cell, "open", b.R_c, 1e-12, dense=False)
        assert abs(shot.residual) < 1e-10


def test_stats_count_every_shot_of_a_layered_solve():
    """A layered solve's stats count the batched scan's shots and every accurate shot, with the
    right-hand-side evaluations of all of them and the seconds of the whole search."""
    reverse.layered_candidates.cache_clear()
    counted = []
    original = batch.descend_many

    def spy(cell, y0, *args, **kwargs):
        out = original(cell, y0, *args, **kwargs)
        counted.append((y0.shape[1], out.nfev))
        return out
    try:
        batch.descend_many = spy
        bands = eulag.extremals(LOADED_THREE)
    finally:
        batch.descend_many = original
    members = sum(n for n, _ in counted)
    stats = bands[0].stats
    assert stats.shots > members                 # the scan plus the accurate shots
    assert stats.nfev > sum(f for _, f in counted)
    assert stats.seconds > 0 and not stats.cached
    assert all(b.stats == stats for b in bands)  # every candidate carries the cost of the search


def test_a_solves_stats_count_the_search_of_every_kind_once():
    """eulag.solve computes the stable band of each kind: its stats count both searches (a loaded
    cell: two), or the one search that both kinds read (a layered cell), and the seconds of both."""
    from eulag.methods import open_fold
    from eulag.methods.reverse import ReverseShooting
    from eulag.methods.solvers import possible_minima
    cell = Cell(0.6, 1.0, 1.0)        # loaded: the cupola is least, the open fold's table nodes computed
    method = ReverseShooting()
    open_fold.forget()
    parts = [method.minimum(cell, kind, 1e-12).stats for kind in possible_minima(cell)]
    assert len(parts) == 2 and all(p.shots > 0 for p in parts)
    open_fold.forget()
    band = eulag.solve(0.6, surcharge=1.0)
    assert band.kind == "closed"
    assert (band.stats.shots, band.stats.nfev) == (sum(p.shots for p in parts), sum(p.nfev for p in parts))
    reverse.layered_candidates.cache_clear()
    band = eulag.solve(LOADED_THREE.H, surcharge=LOADED_THREE.surcharge, layers=LOADED_THREE.layers)
    search = reverse.layered_candidates(LOADED_THREE, 1e-12).stats
    assert (band.stats.shots, band.stats.nfev) == (search.shots, search.nfev) and not band.stats.cached
    assert band.stats.seconds >= search.seconds


def test_polish_finds_a_root_that_the_scans_error_put_outside_its_bracket():
    # a ten-times-denser scan of a three-layer Couette cell bracketed the upper piece of a deflected
    # band in a 5e-7-wide interval 7e-7 short of its root (the scan's signs carry its error, ~1e-6
    # here): Newton must be allowed that far out, not just the bracket's width
    calls = []

    def quick(p):
        calls.append(p)
        return -0.78 * (p - 0.41238307833646737), -0.78
    root = candidates._polish(quick, 0.4123817976328455, 0.4123823396631998, 2.986450006736696e-07,
                              -1.1930957544148413e-07)
    assert root == pytest.approx(0.41238307833646737, abs=1e-15) and len(calls) <= 4
    # but Newton does not wander off to a root far outside the scan's error
    far = lambda p: (p - 0.45, 1.0)
    assert candidates._polish(far, 0.41, 0.4100001, 1e-8, -1e-8) is None


@pytest.mark.parametrize("seed", range(4))
def test_polish_stops_where_newton_has_converged_and_the_root_is_within_1e_14(seed):
    """Newton stops one shot early where its steps contract quadratically (or, on its first step,
    where the scan's slopes bound F''): on 200 random smooth F (roots of every size of F''/F',
    up to 1e3, brackets from 0.1 to 1e-9 wide; the first shot from a wide bracket loose, off by
    1e-9) the root is brentq's on the exact F to 1e-14 (relative), and the polish takes no more
    accurate shots than running Newton on until a step falls below 1e-14, and fewer in all."""
    rng = np.random.default_rng(seed)
    saved = 0
    for _ in range(50):
        r, c, k = rng.uniform(0.2, 0.8), rng.choice([-1, 1]) * 10.0 ** rng.uniform(-2, 3), rng.uniform(0.3, 3)
        F = lambda q: k * (q - r) + c * (q - r) ** 2 + 0.3 * c * (q - r) ** 3
        dF = lambda q: k + 2 * c * (q - r) + 0.9 * c * (q - r) ** 2
        width = 10.0 ** rng.uniform(-9, -1)
        a = r - width * rng.uniform(0.05, 0.95)
        b = a + width
        if not F(a) * F(b) < 0 or dF(a) * dF(b) <= 0:
            continue                                       # a bracket of one simple root only
        calls, loose_calls = [], []

        def quick(q, loose=False):
            calls.append(q)
            if loose:                                  # a loose shot's error, of its tolerance's size
                loose_calls.append(q)
                return F(q) + 1e-9 * rng.uniform(-1, 1), dF(q) * (1 + 1e-9 * rng.uniform(-1, 1))
            return F(q), dF(q)
        root = candidates._polish(quick, a, b, F(a), F(b), dF(a), dF(b))
        # only Newton's first shot is loose, and only from a wide bracket
        assert loose_calls == ([calls[0]] if width > 1e-4 else [])
        exact = common.brentq(F, a, b, xtol=1e-300, rtol=1e-15)
        assert abs(root - exact) <= 1e-14 * max(1.0, abs(exact)), (r, c, k, width)
        # Newton run on until its step is below 1e-14, from the same secant
        t, steps = a - F(a) * (b - a) / (F(b) - F(a)), 0
        while True:
            steps += 1
            new = t - F(t) / dF(t)
            if abs(new - t) <= 1e-14 * max(1.0, abs(t)):
                break
            t = new
        # accurate shots: never more than Newton's own (a loose one costs about a third of one)
        assert len(calls) - len(loose_calls) <= steps
        saved += steps - (len(calls) - len(loose_calls)) - len(loose_calls) / 3
    assert saved >= 20


def test_the_turning_test_reads_the_hermite_interpolant_as_hermite_crossing_does():
    """_may_turn_through_zero's shared basis gives hermite_crossing's values to the bit."""
    from eulag.search.polish import _HERMITE_BASIS
    rng = np.random.default_rng(5)
    theta = np.linspace(0.0, 1.0, 33)
    h00, h10, h01, h11 = _HERMITE_BASIS
    for _ in range(500):
        fa, fb, da, db = rng.normal(size=4) * 10.0 ** rng.uniform(-8, 3, size=4)
        width = 10.0 ** rng.uniform(-9, 0)
        value, _ = compiled.hermite_crossing(theta, fa, fb, da, db, width)
        assert np.array_equal(value, h00 * fa + h10 * width * da + h01 * fb + h11 * width * db)


def _near_zero_scan(F, dF, p, error=None):
    """A scan of (F, dF) at ``p`` (scan values off by ``error``), and an accurate quick that counts."""
    calls = []

    def quick(q, loose=False):
        calls.append(q)
        return F(q), dF(q)
    value = F(p) + (0.0 if error is None else error)
    return quick, calls, value, dF(p), np.ones(p.size, dtype=bool)


def test_a_loose_shot_lands_within_its_stated_accuracy_of_the_accurate_one():
    """polish.LOOSE_ACCURACY (1e-8) bounds a loose shot's error in F (measured: 9.2e-11 over the
    bench's cells), on every family of a loaded three-layer cell, a deflecting two-layer one and a
    Couette one; its slope agrees to 1e-6."""
    from eulag.search.polish import LOOSE_ACCURACY
    compared = 0
    for cell in (LOADED_THREE, Cell(0.5, layers=((0.25, 2.0),)), Cell(0.5, inner_radius=0.6, wall_friction=0.5)):
        scan = candidates._Scan(cell)
        grid, _ = candidates._cold_grid(cell, scan, scan.kinds)
        for key in candidates._families(scan, scan.kinds):
            source = candidates._source(key)
            quick = candidates._quick(cell, key, scan, 1e-12, lambda n: None)
            for q in grid.get(source, [])[::2]:
                accurate, loose = quick(q), quick(q, loose=True)
                if accurate is None or loose is None:
                    continue
                compared += 1
                assert abs(loose[0] - accurate[0]) < 0.1 * LOOSE_ACCURACY, (cell, key, q)
                assert abs(loose[1] - accurate[1]) < 1e-6 * max(1.0, abs(accurate[1])), (cell, key, q)
    assert compared >= 100


def test_a_point_near_zero_is_shot_accurately_only_within_the_loose_shots_error():
    """accurate_near_zero shoots each point loose, and again accurately only where the loose F lies
    within LOOSE_ACCURACY of zero (or the loose shot went astray); the accurate values are kept."""
    from eulag.search.polish import LOOSE_ACCURACY, accurate_near_zero
    p = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    F = np.array([0.3, 2e-5, -3e-9, 4e-5, 0.2])
    slope = np.ones(5)
    asked = []

    def quick(q, loose=False):
        asked.append((q, loose))
        i = int(np.argmin(np.abs(p - q)))
        if loose and i == 3:
            return None                               # astray at the loose tolerance
        return (F[i] * (1 + 1e-6) if loose else F[i] - 1e-12), 1.0
    value = F.copy()
    assert accurate_near_zero(quick, p, value, slope, np.ones(5, dtype=bool)) == 5
    assert asked == [(0.2, True), (0.3, True), (0.3, False), (0.4, True), (0.4, False)]
    assert value[1] == 2e-5 * (1 + 1e-6) and value[2] == -3e-9 - 1e-12 and value[3] == 4e-5 - 1e-12
    assert abs(F[2]) < LOOSE_ACCURACY < abs(F[1])


def _shoot_every_near_zero(quick, p, F, slope, ok):
    """The rule accurate_near_zero refines: every point within the scan's error of zero shot."""
    for i in np.nonzero(ok & (np.abs(F) < batch.SCAN_ACCURACY))[0]:
        F[i], slope[i] = quick(p[i])


@pytest.mark.parametrize("r, shots", [(0.30001, 2), (0.2999, 2), (0.29985, 1), (0.30011, 2), (0.30013, 1)])
def test_a_dense_run_next_to_a_simple_root_is_shot_at_its_sign_change_only(r, shots):
    """Refinement clustered scan points within the scan's error of a simple root (F monotone):
    only those of the two around the sign change that are in the run are shot (the root inside
    the run, between its first or last two points, just before or after it), and the brackets and their accurate
    values are those of shooting every point."""
    from eulag.search.polish import accurate_near_zero
    p = np.concatenate([[0.1, 0.2], 0.3 + 2.9e-5 * np.arange(-4, 5), [0.4, 0.5]])
    F, dF = (lambda q: 0.96 * (q - r) + 0.3 * (q - r) ** 2), (lambda q: 0.96 + 0.6 * (q - r))
    quick, calls, value, slope, ok = _near_zero_scan(F, dF, p, error=1e-8)
    ref_v, ref_s = value.copy(), slope.copy()
    _shoot_every_near_zero(_near_zero_scan(F, dF, p)[0], p, ref_v, ref_s, ok)
    assert np.count_nonzero(np.abs(value) < batch.SCAN_ACCURACY) >= 3
    assert accurate_near_zero(quick, p, value, slope, ok) == shots == len(calls)
    assert np.array_equal(np.sign(value), np.sign(ref_v))
    k = int(np.nonzero(np.sign(value[:-1]) != np.sign(value[1:]))[0][0])
    assert value[k] == ref_v[k] and value[k + 1] == ref_v[k + 1]     # the polish's bracket, the same


@pytest.mark.parametrize("case", ["close pair", "wrong sign", "misread twice", "kink", "at an edge"])
def test_a_dense_run_is_shot_whole_where_one_sign_change_is_not_certain(case):
    """Every point of the run is shot where F may turn inside it (a close pair: F' changes sign),
    where a shot's accurate sign at the change is not the scan's, where the scan's signs change
    more than once, across a kink of F, and where
    the run has no landed neighbour; the signs are then the accurate ones everywhere."""
    from eulag.search.polish import accurate_near_zero
    p = np.concatenate([[0.1, 0.2], 0.3 + 2.9e-5 * np.arange(-4, 5), [0.4, 0.5]])
    r = 0.30001
    F, dF = (lambda q: 0.96 * (q - r)), (lambda q: 0.96 + 0.0 * q)
    error, breaks = None, ()
    if case == "close pair":                          # two roots 2e-5 apart: F' changes sign between
        F, dF = (lambda q: 1e4 * (q - r) ** 2 - 1e-6), (lambda q: 2e4 * (q - r))
    elif case == "wrong sign":                        # the scan misreads the point after the root
        error = np.where(np.abs(p - 0.300029) < 1e-6, -3e-5, 0.0)
    elif case == "misread twice":                     # and the one after it: three sign changes
        error = np.where(np.abs(p - 0.300058) < 1e-6, -6e-5, 0.0)
    elif case == "kink":
        breaks = (0.30004,)
    quick, calls, value, slope, ok = _near_zero_scan(F, dF, p, error)
    if case == "at an edge":
        ok[:3] = False                                 # the run begins next to a shot astray
    near = p[ok & (np.abs(value) < batch.SCAN_ACCURACY)]
    # every point of the run shot (a second time, accurately, where the loose F is within its error of zero)
    assert accurate_near_zero(quick, p, value, slope, ok, breaks) == len(calls) and near.size >= 7
    assert sorted(set(calls)) == sorted(near)
    assert np.array_equal(value[ok], F(p)[ok])


def test_the_apex_series_is_handed_over_where_it_reaches_the_gap_asked_for():
    """A cupola's series must end above the first interface below its apex (or at the floor): the
    x where (u - u_0)/u_0 reaches a gap, by Newton, is brentq's root of the same series to 4e-16,
    over gaps from 1e-12 to the series' end, and Newton's start beyond the range falls back."""
    from eulag.equations import _rhs
    x_max = free_ends.SERIES_HANDOVER["closed"]
    for gap in np.geomspace(1e-12, 0.999 * _rhs.closed_series(x_max)[0], 60):
        x = free_ends._series_reaching(gap, x_max)
        assert 0 < x <= x_max
        root = common.brentq(lambda t: _rhs.closed_series(t)[0] - gap, 0.0, x_max, xtol=1e-300, rtol=1e-15)
        assert abs(x - root) <= 4e-16 * root
        assert abs(_rhs.closed_series(x)[0] - gap) <= 1e-15 * gap


def test_the_certificate_sends_a_hidden_pair_to_bisection():
    """F = x**3 - 0.015 x + 0.00054833 (x = p - 1/2) on a scan of step 0.24: two roots inside
    (0.38, 0.62) with F of one sign and F' of one sign at both ends and no dip of the ends' Hermite
    cubic, so neither a sign change nor the turning-point test sees them.  Only the slope bound does:
    the interval must come back for bisection (with the bound ten times weaker it was cleared)."""
    from eulag.search.polish import _may_turn_through_zero
    x = np.array([-0.34, -0.1, 0.14, 0.38, 0.62, 0.86, 1.1]) - 0.5
    F, dF = x**3 - 0.015 * x + 0.00054833, 3 * x**2 - 0.015
    fine = np.linspace(-0.12, 0.12, 240001)
    assert np.count_nonzero(np.diff(np.sign(fine**3 - 0.015 * fine + 0.00054833))) == 2     # the hidden pair
    assert F[3] > 0 and F[4] > 0 and dF[3] > 0 and dF[4] > 0
    assert not _may_turn_through_zero(F[3], F[4], dF[3], dF[4], 0.24)
    family = candidates.Family("open")
    family.params, family.value, family.slope = x + 0.5, F, dF
    assert 0.5 in candidates._uncertain(family)


@pytest.mark.parametrize("compiled_path", [False, True])
def test_the_jump_of_the_slope_at_a_kink_is_not_read_as_curvature(compiled_path, monkeypatch):
    """A cupola family's F has a kink at an interface: here F = c + a |p - 1/2|, straight on both
    sides, no root, scanned with points clustered at the kink.  The intervals next to it are
    cleared (their curvature is zero on their side); read as curvature, the jump of F' across the
    kink (2a over the short interval across it) would keep them unclear, and it grows as that
    interval shrinks, so bisection never ended.  Without the kink declared it is read so, and they
    are flagged: the kink is what clears them, nothing else does."""
    if compiled_path and not compiled.AVAILABLE:
        pytest.skip("the compiled loop needs numba")
    monkeypatch.setattr(compiled, "ENABLED", compiled_path)
    a, c = 1.0, 0.005
    p = np.array([0.3, 0.45, 0.49, 0.51, 0.55, 0.7])
    family = candidates.Family("closed")
    family.params, family.value, family.slope = p, c + a * np.abs(p - 0.5), a * np.sign(p - 0.5)
    assert candidates._uncertain(family, (0.5,)) == []
    flagged = candidates._uncertain(family, ())
    assert 0.47 in [round(x, 12) for x in flagged] and 0.53 in [round(x, 12) for x in flagged]


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loop needs numba")
def test_the_compiled_slope_bound_flags_the_numpy_forms_intervals(monkeypatch):
    """eulag.search.slope_bound runs _uncertain's operations interval by interval: on random scans
    (F of both signs, near zero and NaN where a shot went astray, slopes NaN, repeated points),
    with and without kinks and a nearby cell's curvature, it flags exactly the numpy form's
    intervals, and both flag some and clear most; the nearby cell's bound alone is the numpy
    form's to the bit too."""
    rng = np.random.default_rng(7)
    flagged = cleared = 0
    for trial in range(300):
        n = int(rng.integers(2, 60))
        q = np.linspace(0.0, 1.0, 200)                          # a nearby cell's denser grid
        # a warm grid shares points with it, and may stop short of its end
        p = np.sort(np.where(rng.random(n) < 0.3, q[rng.integers(0, 200, n)],
                             rng.uniform(0.0, 1.0 if trial % 3 else 0.7, n)))
        if trial % 7 == 0:
            p[n // 2] = p[n // 2 - 1] if n > 2 else p[0]          # a repeated point: zero width
        x = p - rng.uniform(0.2, 0.8)
        F = rng.choice([1.0, -1.0]) * (x**2 - rng.uniform(-0.01, 0.02)) + rng.normal(0, 1e-3, n) * (trial % 3 == 0)
        d = 2 * x * np.sign(F[0]) + rng.normal(0, 0.05, n)
        if trial % 5 == 0:
            F[rng.integers(0, n)] = np.nan
        if trial % 11 == 0:
            d[rng.integers(0, n)] = np.nan
        family = candidates.Family("closed" if trial % 2 else "open")
        family.params, family.value, family.slope = p, F, d
        breaks = tuple(rng.uniform(0.0, 1.0, int(rng.integers(0, 3))))
        dense = candidates.Family("closed")
        dense.params, dense.value = q, q**2 + 0.1
        dense.slope = 2 * q + rng.normal(0, 0.05, q.size) * (trial % 4 == 1) + 40 * (q - 0.8) ** 2 * (q > 0.8)
        floor = candidates._near_curvature(dense, breaks, ()) if trial % 2 else None
        got = {}
        for on in (True, False):
            monkeypatch.setattr(compiled, "ENABLED", on)
            got[on] = candidates._uncertain(family, breaks, floor)
        assert got[True] == got[False], trial
        if floor is not None and p.size > 1:
            from eulag.search import slope_bound
            K = np.empty(p.size - 1)
            slope_bound._kernel()
            slope_bound._curvature_floor(floor[0], floor[1], p, K)
            assert K.tobytes() == candidates._curvature_floor(floor, p).tobytes(), trial
        flagged += len(got[True])
        cleared += n - 1 - len(got[True])
    assert flagged > 300 and cleared > 2 * flagged


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled loop needs numba")
def test_a_compiled_round_merges_and_asks_for_what_the_numpy_steps_do(monkeypatch):
    """eulag.search.scan_round does a cold round's three steps of a family in one call: on random
    scans and new points (F of both signs and NaN where a shot went astray, so that landed ranges
    have edges; repeated points; kinks), the merged scan is Family.add's bit for bit and the points
    asked for are _uncertain's and _edges' (the slope bound's midpoints and the edge points), with
    each step on and off, a warm search's nearby curvature and cold grid too; and a whole cold
    search makes the same scan both ways."""
    from eulag.search import scan_round
    monkeypatch.setattr(compiled, "ENABLED", True)        # the compiled round (under EULAG_COMPILED=0 too)
    rng = np.random.default_rng(11)
    asked = edges = narrowed = 0
    for trial in range(300):
        old_n, new_n = int(rng.integers(0, 40)), int(rng.integers(1, 30))
        p_old = np.sort(rng.uniform(0.0, 1.0, old_n))
        p_new = rng.uniform(0.0, 1.0, new_n)
        if trial % 3 == 1:          # an edge already bracketed narrowly (three quarters of the bound)
            half = 0.5 * 0.75 * candidates._NARROW_EDGE / 39 if trial % 2 else 1e-7
            p_new = np.concatenate([p_new, [0.75 - half, 0.75 + half]])
        if trial % 6 == 0 and old_n:
            p_new[0] = p_old[old_n // 2]                          # a point shot twice
        values = []
        for p in (p_old, p_new):
            x = p - 0.4
            F = np.sign(np.cos(7 * trial)) * (x**2 - 0.01) + rng.normal(0, 1e-3, p.size) * (trial % 3 == 0)
            F[(p > 0.75) & (p < 0.78 + 0.1 * (trial % 2))] = np.nan     # astray: a landed range ends
            values.append((F, 2 * x + rng.normal(0, 0.05, p.size) * (trial % 4 == 1)))
        breaks = tuple(rng.uniform(0.0, 1.0, int(rng.integers(0, 3)))) if trial % 2 else ()
        unclear_too, edges_too = trial % 5 != 1, trial % 7 != 2
        fam = candidates.Family("closed" if breaks else "open")
        if old_n:
            fam.params, fam.value, fam.slope = p_old, values[0][0], values[0][1]
        # a warm search's: a nearby cell's denser scan, and the cold grid an edge's interval is measured by
        near = spacing = None
        if trial % 3 == 1:
            dense = candidates.Family("open")
            q = np.linspace(0.0, 1.0, 200)
            dense.params, dense.value, dense.slope = q, (q - 0.41) ** 2 - 0.01, 2 * (q - 0.41) + 40 * (q > 0.8) * (q - 0.8)
            near = candidates._near_curvature(dense, breaks, ())
            spacing = candidates._Spacing(np.linspace(0.0, 1.0, 40) if trial % 2 else
                                          np.linspace(0.0, 1.0, int(rng.integers(3, 40))) ** 1.5)
        got = scan_round.family_round(fam, p_new, values[1][0], values[1][1], breaks, unclear_too, edges_too,
                                      candidates.EDGE_POINTS, candidates._FRACTIONS_FLAT, near,
                                      None if spacing is None else spacing.grid, candidates._NARROW_EDGE)
        fam.add(p_new, values[1][0], values[1][1])
        assert all(a.tobytes() == b.tobytes() for a, b in zip(got[:3], (fam.params, fam.value, fam.slope))), trial
        monkeypatch.setattr(compiled, "ENABLED", False)
        unclear = candidates._uncertain(fam, breaks, near) if unclear_too else []
        want = unclear + (candidates._edges(fam, spacing) if edges_too else [])
        monkeypatch.setattr(compiled, "ENABLED", True)
        assert sorted(got[3]) == sorted(want) and sorted(got[4]) == sorted(unclear), trial
        asked += len(want)
        edges += len(candidates._edges(fam, spacing)) if edges_too else 0
        narrowed += spacing is not None and edges_too and len(candidates._edges(fam, spacing)) < len(candidates._edges(fam))
    assert asked > 1000 and edges > 300 and narrowed > 5
    # a whole cold search: the same families, to the bit
    cell = Cell(0.6, layers=((0.3, 1.7),))
    scans = {}
    for on in (True, False):
        monkeypatch.setattr(compiled, "ENABLED", True)
        monkeypatch.setattr(scan_round, "family_round", scan_round.family_round if on else lambda *args: None)
        scan = candidates._Scan(cell)
        scans[on] = candidates._scanned(cell, scan, scan.kinds, None)
        monkeypatch.undo()
    assert scans[True].keys() == scans[False].keys() and len(scans[True]) >= 5
    for key, fam in scans[True].items():
        other = scans[False][key]
        assert fam.params.tobytes() == other.params.tobytes() and fam.value.tobytes() == other.value.tobytes(), key


def test_the_refinement_rounds_bring_a_hidden_pair_to_light():
    """The search's own refinement loop (eulag.search.candidates._refine) on a synthetic family,
    F = x**3 - s x + c with x = p - 0.4 and s = 3.42e-4 on a scan of step 0.24: its two roots in
    (0.38, 0.62) lie between two turning points 0.021 apart, so the slope bound's bisection must
    halve the interval three times before a sign change or a turn of F' between scan points shows
    them (with one certification round fewer they stay hidden)."""
    from eulag.search.polish import _may_turn_through_zero
    s_ = 3.42e-4
    c = -0.5 * ((s_ / 3) ** 1.5 - s_ * (s_ / 3) ** 0.5)          # halfway down to the local minimum
    F = lambda p: (p - 0.4) ** 3 - s_ * (p - 0.4) + c
    dF = lambda p: 3 * (p - 0.4) ** 2 - s_
    fine = np.linspace(0.38, 0.62, 240001)
    assert np.count_nonzero(np.diff(np.sign(F(fine)))) == 2
    family = {"open": candidates.Family("open")}
    run = lambda requests: {key: (np.asarray(params), F(np.asarray(params)), dF(np.asarray(params)))
                            for key, params in requests.items()}
    candidates._refine(family, {"open": np.array([-0.34, -0.1, 0.14, 0.38, 0.62, 0.86, 1.1])}, run)
    p, v, d = family["open"].params, family["open"].value, family["open"].slope
    inside = [i for i in range(p.size - 1) if 0.38 <= p[i] and p[i + 1] <= 0.62]
    assert any(v[i] * v[i + 1] < 0 or _may_turn_through_zero(v[i], v[i + 1], d[i], d[i + 1], p[i + 1] - p[i])
               for i in inside), p


def test_a_root_next_to_a_square_root_edge_is_found():
    """F = 0.002 - 2 sqrt(p) where shots land (p > 0), as at a critical angle: its root, 1e-6 inside
    the edge, lies between the edge and the last landed scan point (2e-5), where F and F' seen
    linearly do not change sign; the square-root extrapolation flags it, and the edge's bisection
    brackets it.  With the edge's value of the other sign there is none."""
    for F_edge, want in ((0.002, [1e-6]), (-0.002, [])):
        quick = lambda p, F_edge=F_edge: (F_edge - 2 * np.sqrt(p), -1 / np.sqrt(p)) if p > 0 else None
        F, slope = quick(2e-5)
        assert (F + (-3e-5) * slope) * F > 0                       # the linear extrapolation keeps the sign
        got = candidates._root_at_edge(quick, 2e-5, -1e-5, F, slope)
        assert len(got) == len(want) and all(abs(g - w) < 1e-14 for g, w in zip(got, want)), got   # (the polish: 1e-14)
