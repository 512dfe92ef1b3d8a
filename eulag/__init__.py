"""eulag: shear bands in split-bottom cells as a variational problem.

Public API::

    band  = eulag.solve(H, Rs=1.0, surcharge=0.0, method=None, rtol=None)   # least dissipation
    bands = eulag.extremals(H, Rs=1.0, surcharge=0.0)                      # every extremal
    band  = eulag.solve(eulag.Cell(H, Rs, surcharge))                      # the same from a Cell
    tr    = eulag.transition(Rs=1.0, surcharge=0.0)                        # H1, H_star, H2

Pipeline: model -> derivation (sympy) -> _rhs (generated) -> pieces and shots
(refraction, batch, quickshot, shooting, deflection) -> candidates -> methods
(family, reverse, forward, collocation, direct) -> solvers -> branches ->
figures / cli / bench.
"""
from .branches import Transition, transition
from .model import RATIO_MAX, RATIO_MIN, Band, Cell, MethodResult, SolveError, SolverStats, Status
from .solvers import METHODS, extremals, solve

__all__ = ["solve", "extremals", "transition", "Cell", "Band", "Transition", "SolverStats", "SolveError",
           "MethodResult", "Status", "METHODS", "RATIO_MIN", "RATIO_MAX"]
__version__ = "0.2.0"
