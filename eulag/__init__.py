"""eulag: shear bands in split-bottom cells as a variational problem.

Public API::

    band  = eulag.solve(H, Rs=1.0, surcharge=0.0, method=None, rtol=None)   # least dissipation
    bands = eulag.extremals(H, Rs=1.0, surcharge=0.0)                      # every extremal
    band  = eulag.solve(eulag.Cell(H, Rs, surcharge))                      # the same from a Cell
    tr    = eulag.transition(Rs=1.0, surcharge=0.0)                        # H1, H_star, H2
    run   = eulag.Continuation()                                           # a run of nearby cells:
    band  = eulag.solve(cell, continuation=run)                            # each search from the last

The pipeline, one subpackage a stage (lower stages never import higher ones):

1. :mod:`eulag.model`: the cell and the band (the problem as data, the input checks);
2. :mod:`eulag.equations`: the symbolic derivation (SymPy) and the right-hand sides generated from it;
3. :mod:`eulag.shots`: pieces and their shots (free ends, refraction, the scale-free family, loaded
   branches, graph shots, the compiled kernels) and the root finding beside them;
4. :mod:`eulag.search`: candidates assembled from pieces (refracted, deflected, wall bands);
5. :mod:`eulag.methods`: the methods behind one protocol (family, reverse, forward, bvp, direct)
   and the driver (:func:`solve`, :func:`extremals`);
6. :mod:`eulag.scenes`: studies of many cells (branches and transitions, filling, Couette,
   boundaries, the experimental fit);
7. :mod:`eulag.data`: measurements against the model (compare, the surface-bulk relation, fits);
8. :mod:`eulag.tools`: figures, the CLI, the bench, the baselines and the mpmath reference.

``eulag.branches``, ``eulag.couette`` and ``eulag.experiment`` are the scene modules under their
short public names.
"""
import importlib as _importlib

from eulag.model import (
    RATIO_MAX,
    RATIO_MIN,
    Band,
    Cell,
    IncompleteSearchWarning,
    MethodResult,
    SolveError,
    SolverStats,
    Status,
)

__all__ = ["solve", "extremals", "Continuation", "transition", "compare", "fit", "bulk_from_surface", "read_measurements", "Pressure", "Cell", "Band", "Transition", "SolverStats", "SolveError",
           "IncompleteSearchWarning",
           "MethodResult", "Status", "METHODS", "RATIO_MIN", "RATIO_MAX"]
__version__ = "0.3.0"

# The solvers are imported on first use (PEP 562): scipy.integrate alone costs most of a second,
# which a command that only checks its input or prints its help should not pay.
_LAZY = {"solve": "methods.solvers", "extremals": "methods.solvers", "METHODS": "methods.solvers",
         "Continuation": "methods.continuation",
         "transition": "scenes.branches", "Transition": "scenes.branches",
         "compare": "data.compare", "fit": "data.fit", "bulk_from_surface": "data.surface_bulk",
         "read_measurements": "data.measurements", "Pressure": "equations.user_pressure"}


#: Scene modules importable under a short name (``import eulag.branches``): see their shims.
_PUBLIC_MODULES = ("branches", "couette", "experiment")


def __getattr__(name):
    if name in _LAZY:
        value = getattr(_importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    if name in _PUBLIC_MODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | set(_PUBLIC_MODULES))
