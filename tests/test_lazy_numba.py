"""numba is paid for only where it pays: a plain solve, --help, --version, bad input and derive
never import it; a layered solve does, and gives the numpy path's bands."""
import os
import subprocess
import sys

import pytest

from eulag.shots import compiled

SCRIPT = r"""
import contextlib, io, sys
from eulag.tools import cli
def run(*argv):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        try:
            return cli.main(list(argv))
        except SystemExit as exc:
            return exc.code
codes = [run("--help"), run("--version"), run("solve", "--H", "-1"), run("derive"), run("solve", "--H", "0.3")]
import eulag
eulag.solve(0.72); eulag.extremals(0.5)
print(codes, "numba" in sys.modules)
eulag.solve(0.5, layers=((0.25, 2.0),))
print("numba" in sys.modules)
"""


@pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed")
def test_plain_paths_never_import_numba_and_a_layered_solve_does():
    env = {k: v for k, v in os.environ.items() if k != "EULAG_COMPILED"}      # the default, as users run it
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True, env=env)
    first, second = out.stdout.strip().splitlines()
    assert first == "[0, 0, 2, 0, 0] False"
    assert second == "True"


def _own_process_imports_numba(*argv):
    code = ("import sys; sys.argv = ['eulag', *sys.argv[1:]]; from eulag.tools.cli import main; main(); "
            "print('numba' in sys.modules, file=sys.stderr)")
    env = {k: v for k, v in __import__("os").environ.items() if k != "EULAG_COMPILED"}
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True, env=env)
    return out.stderr.strip().splitlines()[-1] == "True", out.stdout


def test_a_single_cell_on_the_command_line_takes_the_numpy_path():
    """Measured (benchmarks/cold_calls.py): numba's load does not repay itself in one loaded,
    two-layer or Couette solve; the bands are those of the API (compiled) either way."""
    import eulag

    def least_D(out):
        return float(out.split("least dissipation:")[1].split("D = ")[1].split()[0])
    used, out = _own_process_imports_numba("solve", "--H", "0.5", "--layer", "0.25:2")
    assert not used and abs(least_D(out) - eulag.solve(0.5, layers=((0.25, 2.0),)).dissipation) < 1e-11
    used, out = _own_process_imports_numba("solve", "--H", "0.5", "--surcharge", "0.1")
    assert not used and abs(least_D(out) - eulag.solve(0.5, surcharge=0.1).dissipation) < 1e-11


def test_without_numba_the_numpy_path_runs_and_says_so_once(monkeypatch, capsys):
    from eulag.shots import compiled
    monkeypatch.setattr(compiled, "AVAILABLE", False)
    monkeypatch.setattr(compiled, "ENABLED", False)
    monkeypatch.setattr(compiled, "_told", False)
    monkeypatch.delenv("EULAG_COMPILED", raising=False)
    assert compiled.enabled() is False and compiled.enabled() is False
    err = capsys.readouterr().err
    assert err.count("numba is not installed here, so the numpy path runs") == 1
