"""Maps in parallel: any concurrent.futures.Executor gives the serial numbers, in the serial order."""
import concurrent.futures
import pickle

import numpy as np
import pytest

from eulag.scenes import branches, couette, parallel


def scalars(bands):
    return [(b.kind, b.R_c, b.h_top, b.dissipation, b.morse_index, b.deflected) for b in bands]


@pytest.fixture(scope="module")
def pool():
    with concurrent.futures.ProcessPoolExecutor(max_workers=2) as executor:
        yield executor


def test_sweep_layer_map_and_diagrams_on_a_process_pool_equal_the_serial_run(pool):
    ks = np.linspace(0.2, 1.6, 9)
    serial, pooled = branches.sweep(ks), branches.sweep(ks, executor=pool)
    assert [scalars(a) for a in serial] == [scalars(b) for b in pooled]
    rows = branches.layer_map(0.6, [2.0], [0.3, 0.55], surcharge=0.1)
    pooled_rows = branches.layer_map(0.6, [2.0], [0.3, 0.55], surcharge=0.1, executor=pool)
    assert [(m, f, w, scalars([b])) for m, f, w, b in rows] == [(m, f, w, scalars([b])) for m, f, w, b in pooled_rows]
    # a band that came back from a worker draws the same profile (made again on demand)
    assert np.array_equal(pooled_rows[1][3].r, rows[1][3].r)
    assert np.array_equal(pooled[4][0].h, serial[4][0].h)


@pytest.mark.slow
def test_phase_and_wall_diagrams_on_a_process_pool_equal_the_serial_run(pool):
    """(The quick version above runs the same map on the same pool.)"""
    assert [t.H_star for t in branches.phase_diagram([0.0, 0.4])] == \
        [t.H_star for t in branches.phase_diagram([0.0, 0.4], executor=pool)]
    walls = couette.wall_diagram("wall-friction", [0.4, 1.0], inner_radius=0.7)
    assert [couette.diagram_row(t) for t in walls] == \
        [couette.diagram_row(t) for t in couette.wall_diagram("wall-friction", [0.4, 1.0], inner_radius=0.7,
                                                             executor=pool)]


def test_portable_bands_pickle_and_draw():
    band = branches.extremals_at(0.72)[1]
    again = pickle.loads(pickle.dumps(parallel.portable(band)))
    assert scalars([again]) == scalars([band])
    assert np.allclose(again.r, band.r, rtol=0, atol=1e-12)


def test_a_bad_executor_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="executor"):
        branches.sweep([0.3], executor="four cores")
    with pytest.raises(ValueError, match="workers"):
        parallel.workers_executor(0)


def test_dask_cluster_as_the_executor():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        rows = branches.layer_map(0.5, [2.0], [0.25, 0.5], executor=client.get_executor())
    serial = branches.layer_map(0.5, [2.0], [0.25, 0.5])
    assert [(m, f, w, scalars([b])) for m, f, w, b in rows] == [(m, f, w, scalars([b])) for m, f, w, b in serial]


@pytest.mark.parametrize("make", [lambda: branches.transition(), lambda: couette.wall_transition(inner_radius=0.3, wall_friction=0.6)],
                         ids=["plain", "Couette"])
def test_transitions_sent_back_by_a_worker_carry_every_band(make):
    """What a phase diagram's worker sends back: the transition made portable pickles, and every band
    in it, those in its tuple field (the bands at H*) too, comes back with its numbers and draws the
    same profile (the quick version of the slow pool test above: the pool only pickles).  To 1e-9:
    the Couette transition's bands lie at its folds, where a re-solve places the marginal wall band
    1e-12 from the shot that made it, and where the open minimum's saddle lies 2.2e-6 away.  The
    numpy path's re-solve (its own integrator's rounding, a residual of 1e-15) moves the band at the
    fold by the square root of that: measured 3.7e-8 in h, so 1e-7 there."""
    from eulag.model import Band
    from eulag.shots import compiled
    t = make()
    again = pickle.loads(pickle.dumps(parallel.portable_fields(t)))
    assert len(t.bands_H_star) >= 2
    for name in [f for f in vars(t) if isinstance(getattr(t, f), Band)] + ["bands_H_star"]:
        old, new = getattr(t, name), getattr(again, name)
        old, new = (old, new) if isinstance(old, tuple) else ((old,), (new,))
        assert scalars(new) == scalars(old), name
        atol = 1e-9 if compiled.enabled() or name != "band_fold" else 1e-7
        for a, b in zip(old, new):
            assert np.allclose(b.r, a.r, rtol=0, atol=atol) and np.allclose(b.h, a.h, rtol=0, atol=atol), name
