"""eulag: shear bands in split-bottom cells as a variational problem.

Public API::

    band  = eulag.solve(H, Rs=1.0, method=None, rtol=None)   # least dissipation
    bands = eulag.extremals(H, Rs=1.0, method=None)          # every extremal

Pipeline: model -> derivation (sympy) -> _rhs (generated) -> shooting ->
branches -> figures / cli.
"""
from .branches import METHODS, extremals, solve
from .model import RATIO_MAX, RATIO_MIN, Band, SolveError, SolverStats

__all__ = ["solve", "extremals", "Band", "SolverStats", "SolveError", "METHODS",
           "RATIO_MIN", "RATIO_MAX"]
__version__ = "0.1.0"
