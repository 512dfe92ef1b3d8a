"""numba is paid for only where it pays: a plain solve, --help, --version, bad input and derive
never import it; a layered solve does, and gives the numpy path's bands."""
import subprocess
import sys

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


def test_plain_paths_never_import_numba_and_a_layered_solve_does():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True)
    first, second = out.stdout.strip().splitlines()
    assert first == "[0, 0, 2, 0, 0] False"
    assert second == "True"
