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
import importlib

from .model import (RATIO_MAX, RATIO_MIN, Band, Cell, IncompleteSearchWarning, MethodResult, SolveError, SolverStats,
                    Status)

__all__ = ["solve", "extremals", "transition", "Cell", "Band", "Transition", "SolverStats", "SolveError",
           "IncompleteSearchWarning",
           "MethodResult", "Status", "METHODS", "RATIO_MIN", "RATIO_MAX"]
__version__ = "0.2.0"

# The solvers are imported on first use (PEP 562): scipy.integrate alone costs most of a second,
# which a command that only checks its input or prints its help should not pay.
_LAZY = {"solve": "solvers", "extremals": "solvers", "METHODS": "solvers",
         "transition": "branches", "Transition": "branches"}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
