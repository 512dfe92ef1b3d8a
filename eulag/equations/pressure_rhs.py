"""The right-hand sides for a cell's pressure: the hydrostatic ones as generated, or the
generated head-term forms (:func:`eulag.equations._rhs.arc_rhs_heads` and its variants) with
Janssen's head terms (:mod:`eulag.model.heads`)."""
from __future__ import annotations

import numpy as np

from eulag.equations import _rhs
from eulag.model.heads import HYDROSTATIC, is_hydrostatic, terms

__all__ = ["HYDROSTATIC", "rhs", "rhs_variational", "rhs_variational_many"]


def _for(pk, hydrostatic, with_heads):
    """``hydrostatic`` itself in a hydrostatic cell, else f(s, y) = with_heads(s, y, P, g, dg)."""
    if is_hydrostatic(pk):
        return hydrostatic

    def f(s, y):
        return with_heads(s, y, *terms(y[1], pk))
    return f


def rhs(pk):
    """d/ds of (r, w, phi, D) for solve_ivp in a cell of pressure ``pk`` ((kappa, h0) or a law)."""
    return _for(pk, _rhs.arc_rhs, _rhs.arc_rhs_heads)


def rhs_variational(pk):
    """d/ds of (r, w, phi, D, dr, dw, dphi) for solve_ivp in a cell of pressure ``pk``."""
    return _for(pk, _rhs.arc_rhs_variational, _rhs.arc_rhs_heads_variational)


def rhs_variational_many(y, pk):
    """The variational system for the columns of ``y`` (7, m) in a cell of pressure ``pk``."""
    if is_hydrostatic(pk):
        return _rhs.arc_rhs_variational_many(y)
    return _rhs.arc_rhs_heads_variational_many(y, *terms(np.asarray(y[1], dtype=float), pk))
