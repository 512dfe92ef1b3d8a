"""Bad input gets a ValueError naming the argument; failed solves a SolveError."""
import math

import pytest

import eulag
import eulag.methods.solvers
from eulag.methods.forward import ForwardShooting


@pytest.mark.parametrize("H, Rs, name", [
    (0.0, 1.0, "H"), (-1.0, 1.0, "H"), (math.nan, 1.0, "H"), (math.inf, 1.0, "H"), ("0.3", 1.0, "H"),
    (True, 1.0, "H"), (0.3, 0.0, "Rs"), (0.3, -2.0, "Rs"), (0.3, math.nan, "Rs"), (0.3, None, "Rs"),
    (1e-4, 1.0, "H/Rs"), (200.0, 1.0, "H/Rs"),
])
def test_bad_cell_raises_value_error_naming_argument(H, Rs, name):
    with pytest.raises(ValueError, match=name.replace("/", "/")):
        eulag.solve(H, Rs)


def test_bad_method_and_rtol():
    with pytest.raises(ValueError, match="method"):
        eulag.solve(0.3, method="euler")
    with pytest.raises(ValueError, match="rtol"):
        eulag.solve(0.3, rtol=-1)
    with pytest.raises(ValueError, match="rtol"):
        eulag.solve(0.3, rtol=0.5)
    with pytest.raises(ValueError, match="rtol"):
        eulag.solve(0.3, rtol=1e-14)


def test_failed_solve_raises_solve_error_saying_what_was_tried():
    # A forward scan too coarse to bracket any root must report, not return a band.
    class Blind(ForwardShooting):
        def _shoot(self, cell, phi0, target, rtol, dense=False):
            self.shots += 1
            return 1.0, None, "turn"        # every shot turns back: no bracket anywhere
    result = Blind().extremals(eulag.Cell(0.3), 1e-10)
    assert result.status is eulag.Status.NOT_CONVERGED and "angles scanned" in result.message
    eulag.methods.solvers.METHODS["blind"] = Blind
    try:
        with pytest.raises(eulag.SolveError, match="forward shooting .*angles scanned"):
            eulag.solve(0.3, method="blind")
    finally:
        del eulag.methods.solvers.METHODS["blind"]
    assert issubclass(eulag.SolveError, RuntimeError)


@pytest.mark.parametrize("kwargs, name", [
    (dict(surcharge=-1.0), "surcharge"), (dict(surcharge=math.nan), "surcharge"),
    (dict(surcharge=math.inf), "surcharge"), (dict(surcharge="1"), "surcharge"),
    (dict(layers=((0.5, 1.0),)), "layers"), (dict(layers=((0.1, 0.0),)), "mu"),
    (dict(layers=((0.1, 2.0), (0.05, 1.0))), "increase"), (dict(layers=((0.1, math.inf),)), "mu"),
    (dict(layers=((0.1,),)), "layers"), (dict(layers=3), "layers"),
])
def test_bad_cell_parameters_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        eulag.Cell(0.3, **kwargs)
    with pytest.raises(ValueError, match=name):
        eulag.solve(0.3, **kwargs)


def test_extreme_slip_radius_is_rejected_not_overflowed():
    for Rs in (1e300, 1e-300):
        with pytest.raises(ValueError, match="Rs"):
            eulag.solve(0.3 * Rs, Rs)
    band = eulag.solve(0.3)
    for Rs in (0.0, math.nan, -1.0, 1e300):
        with pytest.raises(ValueError, match="Rs"):
            band.scaled(Rs)


def test_layered_cell_is_solved_by_the_default_method():
    band = eulag.solve(0.3, layers=((0.1, 2.0),))
    assert band.stats.method.startswith("reverse") and band.cell.layers == ((0.1, 2.0),)


TINY_LOADS_SCRIPT = r"""
import time, warnings, json
import eulag
warnings.simplefilter("error")           # no numpy or scipy warning may reach a user
out = {}
for p in (5e-324, 1e-200, 1e-9, 2e-8):
    t0 = time.perf_counter()
    open_band = eulag.solve(0.3, surcharge=p)
    cupola = eulag.solve(0.9, surcharge=p)
    out[repr(p)] = (open_band.R_c, open_band.dissipation, cupola.h_top, cupola.dissipation,
                    time.perf_counter() - t0)
print(json.dumps(out))
"""


def test_tiny_surcharges_answer_fast_and_tend_to_the_plain_cell():
    """Every load down to the smallest subnormal answers in the time of its neighbours, warns about
    nothing, and is continuous in h0: R_c and h_top move by about h0 (the load adds head), D too."""
    import json
    import subprocess
    import sys
    run = subprocess.run([sys.executable, "-c", TINY_LOADS_SCRIPT], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    got = json.loads(run.stdout)
    plain_open, plain_cupola = eulag.solve(0.3), eulag.solve(0.9)
    for p, (R_c, D, h_top, D_c, seconds) in got.items():
        p = float(p)
        assert seconds < 10
        # the loaded solves run at rtol 1e-12 (the plain family at 1e-13): 1e-12 apart at h0 -> 0
        assert abs(R_c - plain_open.R_c) < 1e-12 + 2 * p
        assert abs(D - plain_open.dissipation) < 1e-12 + 2 * p
        assert abs(h_top - plain_cupola.h_top) < 1e-12 + 2 * p
        assert abs(D_c - plain_cupola.dissipation) < 1e-12 + 2 * p


def test_too_many_layers_is_a_value_error_naming_layers():
    layers = tuple((0.5 * (i + 1) / 102, 1.0 + 0.1 * (i % 2)) for i in range(101))
    with pytest.raises(ValueError, match="layers: at most 100"):
        eulag.Cell(0.6, layers=layers)


def test_input_checks_that_a_mutation_audit_found_unguarded():
    # the surcharge range is on h0/Rs, not on h0
    with pytest.raises(ValueError, match="surcharge/Rs = 50"):
        eulag.Cell(0.5e-3, Rs=1e-3, surcharge=0.05)
    assert eulag.Cell(500.0, Rs=100.0, surcharge=500.0).load == 5.0
    # layer heights must increase strictly
    for layers in (((0.3, 2.0), (0.3, 0.5)), ((0.3, 2.0), (0.2, 0.5))):
        with pytest.raises(ValueError, match="increase strictly"):
            eulag.Cell(0.6, layers=layers)


def test_cli_checks_that_a_mutation_audit_found_unguarded(tmp_path):
    import contextlib
    import io

    from eulag.tools import cli

    def run(*args):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli.main(list(args))
        return code, err.getvalue()
    code, err = run("phase-diagram", "--num", "0")
    assert code == 2 and "--num" in err
    # the plot suffix is checked before any computing, and the write probe leaves no empty file behind
    target = tmp_path / "table.csv"
    import time
    t0 = time.perf_counter()
    code, err = run("phase-diagram", "--num", "30", "--csv", str(target), "--plot", str(tmp_path / "x.txt"))
    assert code == 2 and "plot" in err and not target.exists()
    assert time.perf_counter() - t0 < 5          # 30 loads would take half a minute
