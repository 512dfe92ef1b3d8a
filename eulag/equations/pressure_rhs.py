"""The right-hand sides for a cell's pressure: the hydrostatic ones as generated, or the
generated head-term forms (:func:`eulag.equations._rhs.arc_rhs_heads` and its variants) with
Janssen's head terms (:mod:`eulag.model.heads`)."""
from __future__ import annotations

import numpy as np

from eulag.equations import _rhs
from eulag.model.heads import HYDROSTATIC, janssen_terms

__all__ = ["HYDROSTATIC", "rhs", "rhs_variational", "rhs_variational_many"]


def rhs(pk):
    """d/ds of (r, w, phi, D) for solve_ivp in a cell of pressure ``pk``."""
    kappa, h0 = pk
    if kappa == 0.0:
        return _rhs.arc_rhs

    def f(s, y):
        return _rhs.arc_rhs_heads(s, y, *janssen_terms(y[1], kappa, h0))
    return f


def rhs_variational(pk):
    """d/ds of (r, w, phi, D, dr, dw, dphi) for solve_ivp in a cell of pressure ``pk``."""
    kappa, h0 = pk
    if kappa == 0.0:
        return _rhs.arc_rhs_variational

    def f(s, y):
        return _rhs.arc_rhs_heads_variational(s, y, *janssen_terms(y[1], kappa, h0))
    return f


def rhs_variational_many(y, pk):
    """The variational system for the columns of ``y`` (7, m) in a cell of pressure ``pk``."""
    kappa, h0 = pk
    if kappa == 0.0:
        return _rhs.arc_rhs_variational_many(y)
    return _rhs.arc_rhs_heads_variational_many(y, *janssen_terms(np.asarray(y[1], dtype=float), kappa, h0))
