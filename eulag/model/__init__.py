"""Stage 1, the model: the problem as data.

A :class:`Cell` is the problem (filling height, split radius, surcharge, friction layers, an inner
cylinder), checked once on construction; a :class:`Band` is an answer.  Every other stage takes a
Cell and returns Bands; this stage imports no other part of eulag.

- :mod:`eulag.model.cell`: the cell, its limits and the input checks (each a ``ValueError`` naming
  the argument);
- :mod:`eulag.model.results`: the band, its crossings and segments, a method's status and stats;
- :mod:`eulag.model.profile`: a band's dense profile, built once from its pieces and read by array
  lookups (``Band.radius``, ``Band.point``, the samples).

Units: lengths in the units of R_s (a cell built with ``Rs=95`` in millimetres answers in
millimetres), the dissipation D in units of R_s**4 (times rho g mu for a physical value), angles
in radians.
"""
from eulag.model.cell import (
                              CORNER_RATIO,
                              LAYERS_MAX,
                              PROFILE_POINTS,
                              RATIO_MAX,
                              RATIO_MIN,
                              RS_MAX,
                              RS_MIN,
                              SURCHARGE_MAX,
                              Cell,
                              IncompleteSearchWarning,
                              SolveError,
                              as_cell,
                              check_cell,
                              check_layers,
                              check_positive,
                              check_Rs,
                              check_rtol,
                              check_surcharge,
                              check_wall,
                              real_number,
)
from eulag.model.results import Band, Crossing, MethodResult, Segment, SolverStats, Status

__all__ = ["CORNER_RATIO", "LAYERS_MAX", "PROFILE_POINTS", "RATIO_MAX", "RATIO_MIN", "RS_MAX", "RS_MIN",
           "SURCHARGE_MAX", "Cell", "IncompleteSearchWarning", "SolveError", "as_cell", "check_cell",
           "check_layers", "check_positive", "real_number", "check_Rs", "check_rtol", "check_surcharge", "check_wall",
           "Band", "Crossing", "MethodResult", "Segment", "SolverStats", "Status"]
