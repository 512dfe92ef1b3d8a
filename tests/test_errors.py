"""Bad input gets a ValueError naming the argument; failed solves a SolveError."""
import math

import pytest

import eulag
from eulag.shooting import ForwardShooting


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


def test_failed_solve_raises_solve_error_saying_what_was_tried():
    # A forward scan too coarse to bracket any root must report, not return a band.
    class Blind(ForwardShooting):
        def _shoot(self, k, phi0, target, rtol, dense=False):
            self.shots += 1
            return 1.0, None, "turn"        # every shot turns back: no bracket anywhere
    with pytest.raises(eulag.SolveError, match="forward shooting .*angles scanned"):
        Blind().extremals(0.3, 1e-10)
    assert issubclass(eulag.SolveError, RuntimeError)
