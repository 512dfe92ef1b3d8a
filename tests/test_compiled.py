"""The compiled paths (numba, optional) against the numpy and scipy paths they stand in for.

Without numba these tests are skipped and the other tests run the numpy and scipy paths; with it
(the test extra installs it) the other tests run the compiled paths and these compare the two."""
import numpy as np
import pytest

from eulag.model import Cell
from eulag.search import candidates
from eulag.shots import batch, common, compiled, free_ends, graph_shots, loaded_branches, quickshot, refraction

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed")

#: Three layers under a load, heights and frictions with no simple ratios.
LOADED_THREE = Cell(0.61, 1.0, 0.17, ((0.13, 0.7), (0.29, 1.9), (0.41, 0.8)))
#: Three layers, no load (free-end pieces start on an interface, off the cached family).
PLAIN_THREE = Cell(0.57, 1.0, 0.0, ((0.11, 1.6), (0.23, 0.55), (0.37, 1.3)))
#: A Couette cell with a layer and a load: wall bands, an inner cylinder to go astray on.
COUETTE = Cell(0.47, 1.0, 0.09, ((0.21, 1.35),), inner_radius=0.31, wall_friction=0.6)


@pytest.fixture
def numpy_paths(monkeypatch):
    """Run the numpy and scipy paths inside the test (the compiled ones are the default here)."""
    def switch(on):
        monkeypatch.setattr(compiled, "ENABLED", on)
    return switch


def _scan_columns(cell):
    """A scan's columns as the search makes them: free-end starts (on an interface where the piece
    comes off the cached family), pieces below stretches, wall contacts."""
    scan = candidates._Scan(cell)
    requests = {kind: (np.linspace(0.04, 0.98, 23) if kind == "open" else np.linspace(0.02, 0.95 * cell.H, 23))
                for kind in scan.kinds}
    for k in scan.deflecting:
        requests[("lower", k)] = np.linspace(0.05, 0.97, 11)
    columns, mus, flags = [], [], []
    top = cell.H + cell.surcharge
    for key, params in requests.items():
        if key in scan.kinds:
            _, states, on_interface, _, _ = scan.free_end_starts(key, params)
            for y0, on in zip(states.tolist(), on_interface.tolist()):
                columns.append(y0)
                mus.append(next(c[3] for c in scan.corners if c[0] == y0[1]) if on else cell.mu(top - y0[1]))
                flags.append(on)
        else:
            w_k, _, mu_b, _ = scan.corners[key[1]]
            for p in params:
                columns.append([p, w_k, 0.0, 0.0, 1.0, 0.0, 0.0])
                mus.append(mu_b)
                flags.append(False)
    return np.array(columns).T, np.array(mus), np.array(flags)


def test_the_codes_of_how_a_shot_ended_are_the_batchs():
    assert {code: name for code, name in compiled.ENDED.items() if name != "stopped"} == batch.ENDED
    assert batch.RUNNING == compiled._RUNNING


@pytest.mark.parametrize("cell", [LOADED_THREE, PLAIN_THREE, COUETTE], ids=["loaded-three", "plain-three", "couette"])
def test_the_compiled_scan_is_the_numpy_scan(cell, numpy_paths):
    """The same algorithm shot by shot: every end, state, D, interface record and count equal to rounding."""
    y0, mus, flags = _scan_columns(cell)
    fast = batch.descend_many(cell, y0, mus, 1e-6, start_on_interface=flags)
    numpy_paths(False)
    slow = batch.descend_many(cell, y0, mus, 1e-6, start_on_interface=flags)
    assert batch.FOOT in slow.ended and len(set(slow.ended)) >= 2      # landed and astray shots
    assert flags.any() == (cell is PLAIN_THREE)                         # pieces off the cached family
    np.testing.assert_array_equal(fast.ended, slow.ended)
    np.testing.assert_array_equal(fast.critical_at, slow.critical_at)
    assert (fast.nfev, fast.steps) == (slow.nfev, slow.steps)
    for a, b in ((fast.y, slow.y), (fast.dissipation, slow.dissipation), (fast.above, slow.above)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13, equal_nan=True)


def _numpy_trig_is_the_c_librarys():
    """Whether numpy's sin and cos of float64 arrays give the C library's bits here (numpy may take
    SIMD versions of its own on some machines, a last bit apart)."""
    import math
    x = np.random.default_rng(7).uniform(-4.0, 4.0, 20000)
    return (np.array_equal(np.sin(x), [math.sin(v) for v in x])
            and np.array_equal(np.cos(x), [math.cos(v) for v in x]))


@pytest.mark.parametrize("cell", [LOADED_THREE, PLAIN_THREE, COUETTE], ids=["loaded-three", "plain-three", "couette"])
def test_the_compiled_landings_are_what_the_search_read_of_the_batch(cell, numpy_paths):
    """compiled.scan_landings shoots a hydrostatic scan and reads it in the kernel: the foot's
    residual and slope and, at every interface, cos(phi) above it and its slope along the family
    are what eulag.shots.batch.Batch gives of the same compiled shots, bit for bit where numpy's
    sine and cosine are the C library's (to the last bits elsewhere), NaN where Batch's are NaN."""
    numpy_paths(True)                     # the batch's compiled shots (under EULAG_COMPILED=0 too)
    y0, mus, flags = _scan_columns(cell)
    b = batch.descend_many(cell, y0, mus, 1e-6, start_on_interface=flags)
    crossed = list(range(len(cell.interfaces)))
    res, slope, cos_above, cos_slope, nfev = compiled.scan_landings(
        y0, mus, 1e-6, flags, np.array([c[0] for c in cell.interfaces] + [np.inf]),
        np.array([c[2] for c in cell.interfaces] + [1.0]), np.array([c[3] for c in cell.interfaces] + [1.0]),
        cell.H + cell.surcharge, refraction.surface_head(cell), refraction.wall_radius(cell), batch.MAX_STEPS, crossed)
    assert nfev == b.nfev and np.isfinite(res).sum() > 5 and np.isnan(res).sum() > 0
    expected = [b.foot_residual(), b.foot_slope()]
    for k in crossed:
        expected += list(b.interface_cos(k))
    got = [res, slope] + [row for k in range(len(crossed)) for row in (cos_above[k], cos_slope[k])]
    assert sum(np.isfinite(row).sum() for row in got[2:]) > 20
    for a, e in zip(got, expected):
        np.testing.assert_array_equal(np.isnan(a), np.isnan(e))
        if _numpy_trig_is_the_c_librarys():              # (a NaN's sign bit may differ: no number)
            assert a[~np.isnan(a)].tobytes() == e[~np.isnan(e)].tobytes()
        else:
            np.testing.assert_allclose(a, e, rtol=1e-14, atol=1e-14, equal_nan=True)


def _accurate_starts():
    """(cell, start state, mu at the start) of free-end shots, in layered cells and in a deep plain
    cell (H/R_s = 3.1, whose shots from small R_c have two and three Jacobi zeros in one layer)."""
    out = []
    for cell in (LOADED_THREE, PLAIN_THREE, COUETTE, Cell(3.1)):
        top = cell.H + cell.surcharge
        kinds = [k for k in common.cell_kinds(cell)]
        for kind in kinds:
            params = np.linspace(0.05, 0.97, 9) if kind == "open" else np.linspace(0.03, 0.93 * cell.H, 9)
            if cell.H > 3:
                params = np.linspace(0.01, 0.2, 5) if kind == "open" else np.linspace(2.5, 3.05, 5)
            for p in params:
                st = free_ends.FreeEndShot(cell, kind, float(p), 1e-12, dense=False, integrate=False)
                if st.y0 is not None:
                    out.append((cell, st.y0, cell.mu(top - st.y0[1])))
    return out


def test_the_compiled_accurate_shot_lands_where_dop853_does(numpy_paths):
    """Stepping onto each event (no interpolant) makes the compiled shot as accurate as its tolerance:
    the same end, foot, D, crossings and Jacobi zeros as solve_ivp's DOP853 at 3e-14."""
    numpy_paths(False)
    references = [refraction.descend(cell, y0, 3e-14, dense=False, mu_start=mu) for cell, y0, mu in _accurate_starts()]
    numpy_paths(True)
    landed = zeros = 0
    for (cell, y0, mu), ref in zip(_accurate_starts(), references):
        got = refraction.descend(cell, y0, 1e-12, dense=False, mu_start=mu)
        assert got.ended == ref.ended, (cell, y0)
        if ref.ended != "foot":
            continue
        landed += 1
        zeros += got.morse_sign_changes() >= 2
        assert got.morse_sign_changes() == ref.morse_sign_changes()
        assert abs(got.y[0] - ref.y[0]) < 1e-12 * max(1.0, ref.y[0])
        assert abs(got.dissipation - ref.dissipation) < 1e-12 * max(1.0, ref.dissipation)
        assert abs(float(refraction.foot_slope(got.y)) - float(refraction.foot_slope(ref.y))) < 1e-9
        assert len(got.crossings) == len(ref.crossings)
        for a, b in zip(got.crossings, ref.crossings):
            assert a.height == b.height and abs(a.radius - b.radius) < 1e-12
            assert abs(a.angle_below - b.angle_below) < 1e-11 and abs(a.angle_above - b.angle_above) < 1e-11
    assert landed >= 15 and zeros >= 1


def test_the_compiled_accurate_shot_stops_on_an_interface_as_dop853_does(numpy_paths):
    """An upper piece stopped on an interface: cos(phi) there and its slope, as the Fortran DOP853 shot."""
    cell = LOADED_THREE
    corners = refraction.interfaces(cell)
    top = cell.H + cell.surcharge
    compared = 0
    for k in range(len(corners)):
        for p in np.linspace(0.3, 0.95, 6):
            st = free_ends.FreeEndShot(cell, "open", float(p), 1e-12, dense=False, integrate=False)
            args = (cell, st.y0, 1e-12, cell.mu(top - st.y0[1]))
            numpy_paths(False)
            ref = quickshot.land(*args, stop_at=corners[k][0])
            numpy_paths(True)
            got = quickshot.land(*args, stop_at=corners[k][0])
            assert got.ended == ref.ended
            if ref.ended == "stopped":
                compared += 1
                for a, b in zip(refraction.stop_cos_and_slope(got.y), refraction.stop_cos_and_slope(ref.y)):
                    assert abs(float(a) - float(b)) < 1e-10 * max(1.0, abs(float(b)))
                assert abs(got.y[3] - ref.y[3]) < 1e-11
    assert compared >= 6


@pytest.mark.parametrize("cell", [Cell(0.307, 1.0, 0.19, ((0.0426, 1.1238), (0.1564, 2.5551))), PLAIN_THREE, COUETTE,
                                  Cell(0.43, 1.0, 0.0, ((0.17, 2.3),))],
                         ids=["two-stretch-loaded", "plain-three", "couette", "deflecting"])
def test_a_cells_bands_are_the_same_both_ways(cell, numpy_paths):
    """Every extremal and deflected band of the search, compiled and not: kind, index, R_c, h_top, D."""
    fast = candidates.layered_candidates(cell, 1e-12)
    numpy_paths(False)
    slow = candidates.layered_candidates(cell, 1e-12)
    assert fast.success and slow.success
    assert len(fast.bands) == len(slow.bands) >= 1
    for a, b in zip(fast.bands, slow.bands):
        assert (a.kind, a.deflected, a.morse_index) == (b.kind, b.deflected, b.morse_index)
        for name in ("R_c", "h_top", "dissipation"):
            assert abs(getattr(a, name) - getattr(b, name)) < 1e-11, (name, a, b)
    if cell.layers[-1][1] > 2:                  # bands along interfaces (two stretches in the loaded cell)
        assert sum(b.deflected for b in fast.bands) >= 2


@pytest.mark.parametrize("kind,cells", [("open", [(0.3, 0.5), (0.4, 2.0), (0.25, 0.05)]),
                                         ("closed", [(0.3, 0.5), (0.6, 1.0), (0.7, 0.2)])])
def test_the_compiled_graph_shot_finds_the_loaded_minimum_that_dop853_does(kind, cells, numpy_paths):
    """The loaded cell's fast path (Newton on graph shots): the compiled Dormand-Prince 5(4) at a
    hundredth of the tolerance gives the band of the Fortran DOP853 at 1e-13, to 1e-12, and so
    does each shot's Jacobi-field zero count (its stability)."""
    for x, p in cells:
        cell = Cell(x, 1.0, p)
        guess = 1.0 - graph_shots.small_height_deficit(x, p) if kind == "open" else 0.3 * x
        numpy_paths(False)
        ref = graph_shots.fast_minimum(cell, kind, 1e-13, guess)
        numpy_paths(True)
        got = graph_shots.fast_minimum(cell, kind, 1e-10 if kind == "open" else 1e-12, guess)
        assert ref is not None and got is not None
        assert abs(got[0] - ref[0]) < 1e-12 and abs(got[1] - ref[1]) < 1e-12 * max(1.0, ref[1])
        for c in np.linspace(0.5 * ref[0], min(0.999 * (1.0 if kind == "open" else x), 1.5 * ref[0]), 7):
            numpy_paths(False)
            a = graph_shots.graph_shot(cell, kind, c, 1e-12)
            numpy_paths(True)
            b = graph_shots.graph_shot(cell, kind, c, 1e-12)
            assert (a is None) == (b is None)
            if a is not None:
                assert a[3] == b[3] and abs(a[0] - b[0]) < 1e-11 and abs(a[1] - b[1]) < 1e-9 * max(1.0, abs(a[1]))


@pytest.mark.parametrize("p", [0.2, 1.0, 3.0])
def test_the_open_branch_walk_in_one_call_is_the_walk_shot_by_shot(p):
    """Under a load the stability walk of the open branch shoots its grid in one compiled call:
    every sample (landed, head at R_s, slope) is the single shot's, so the walk decides the same."""
    together = list(loaded_branches.branch_walk(p, "open"))
    one_by_one = []
    for q in loaded_branches.branch_grid("open"):
        shot = loaded_branches.branch_shot(p, "open", q, 1e-7, loose=True)
        one_by_one.append(loaded_branches.BranchSample(float(q), shot.ended == "foot", shot.foot_head, shot.slope))
    assert together == one_by_one
    assert sum(s.landed for s in together) > 40 and any(s.slope > 0 for s in together if s.landed)


def test_kernels_cached_before_a_callee_changed_are_dropped(tmp_path, monkeypatch):
    """numba keys its cache by compiled.py alone; the kernels compile in the generated right-hand
    sides and the head terms, so a cache folder stamped for other callee sources loses its kernels."""
    monkeypatch.setattr(compiled, "_cache_folders", lambda: [str(tmp_path / "a"), str(tmp_path / "b")])
    stale, fresh = tmp_path / "a", tmp_path / "b"
    stale.mkdir()
    fresh.mkdir()
    (stale / "compiled._descend-1.py311.nbi").write_text("old")
    (stale / "compiled.callees.sha256").write_text("not the sources of now\n")
    (fresh / "compiled._descend-1.py311.nbi").write_text("current")
    (fresh / "compiled.callees.sha256").write_text(compiled._callee_stamp() + "\n")
    (stale / "pressure_ends._open_coefficients-1.py311.nbi").write_text("not a kernel of compiled.py")
    compiled._drop_stale_kernels()
    assert not (stale / "compiled._descend-1.py311.nbi").exists()
    assert (stale / "pressure_ends._open_coefficients-1.py311.nbi").exists()
    assert (stale / "compiled.callees.sha256").read_text().strip() == compiled._callee_stamp()
    assert (fresh / "compiled._descend-1.py311.nbi").read_text() == "current"


def test_the_callee_stamp_follows_the_callee_sources(tmp_path, monkeypatch):
    import types
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    monkeypatch.setattr(compiled, "CALLEE_MODULES", (types.SimpleNamespace(__file__=str(a)),
                                                     types.SimpleNamespace(__file__=str(b))))
    before = compiled._callee_stamp()
    b.write_text("y = 3\n")
    assert compiled._callee_stamp() != before
