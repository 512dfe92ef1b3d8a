"""The split-bottom Couette cell as it is filled: from open bands to bands on the inner cylinder.

In a cell with a still inner cylinder r = R_i (and no layers) two branches
of bands meet:

* the **open** bands, untouched by the cylinder while their top radius R_c
  exceeds R_i; the open band of least dissipation reaches the cylinder at
  H_touch, where R_c = R_i;
* the **wall** bands, one family in the contact depth d = H - h_w below the
  surface.  With the shots stopped where r = R_s (an auxiliary deep cell,
  as for the branches of a loaded cell) each contact depth gives the
  cell's height H(d), its D and its Morse index.

As d -> 0 the wall band tends to the open band with R_c = R_i (the band
turns vertical within a depth of order d below the contact,
:func:`eulag.derivation.wall_contact_condition`), so the wall branch starts
at H_touch.  Where the wall is smoother than the grains (mu_w < mu) it
starts *backwards*: H(d) falls from H_touch (saddles, index 1) to a fold
H_fold, and the stable wall bands come back up from there: a first-order
transition, with open and wall minima coexisting on [H_fold, H_touch] and
equal dissipation at H_star.  Where mu_w >= mu (the grains shear beside the
wall) H(d) rises from H_touch: the open band turns continuously into the
wall band, with no hysteresis.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from . import shooting, solvers
from .model import Band, Cell, SolveError, SolverStats, check_Rs, check_rtol, check_surcharge, check_wall
from .shooting import BRANCH_H, FreeEndShot, branch_shot, brentq

#: Shots of the wall branch: regular ends, as for a loaded cell's branches.
WALL_RTOL = 1e-12
#: Contact depths (units of R_s) of the scan along the wall branch, from just below the surface.
BRANCH_DEPTHS = np.geomspace(1e-7, 20.0, 48)


@dataclasses.dataclass(frozen=True)
class WallTransition:
    """How the least-dissipation band of a Couette cell changes from open to wall as H grows.

    ``H_touch``: the open minimum reaches the cylinder (R_c = R_i); above it there is no open
    band.  ``order``: 'first' (the wall branch starts backwards from H_touch and folds at
    ``H_fold``: open and wall minima coexist on [H_fold, H_touch], with equal dissipation at
    ``H_star``) or 'continuous' (H_fold is None and H_star == H_touch).  ``band_touch`` is the
    open band at H_touch, ``band_fold`` the marginal wall band at the fold, ``bands_H_star`` the
    open and wall minima at H_star.  Lengths in units of Rs.
    """
    Rs: float
    inner_radius: float
    wall_friction: float
    surcharge: float
    H_touch: float
    H_fold: Optional[float]
    H_star: float
    order: str
    band_touch: Band
    band_fold: Optional[Band]
    bands_H_star: tuple

    @property
    def window(self):
        """(H_fold, H_touch), where an open and a wall minimum coexist (None when continuous)."""
        return None if self.H_fold is None else (self.H_fold, self.H_touch)


def _aux_cell(p, rho, mu_w):
    return Cell(BRANCH_H, surcharge=p, inner_radius=rho, wall_friction=mu_w)


def wall_branch_shot(p, rho, mu_w, depth, rtol=WALL_RTOL):
    """The wall band with its contact ``depth`` below the surface, at load p, stopped at r = R_s:
    ``foot_head - p`` is the H/R_s of its cell, ``slope`` d(H/R_s)/d(depth)."""
    shot = FreeEndShot(_aux_cell(p, rho, mu_w), "wall", BRANCH_H - float(depth), rtol, to_radius=True, dense=False)
    if math.isfinite(shot.slope):
        shot.slope = -shot.slope          # d/d(depth) = -d/d(h_w)
    return shot


def _height(p, rho, mu_w, depth):
    return wall_branch_shot(p, rho, mu_w, depth).foot_head - p


def _open_minimum(H, p, rtol):
    cell = Cell(H, surcharge=p)
    result = solvers.get_method(None, cell).minimum(cell, "open", rtol)
    if not result.success:
        raise SolveError(f"no open minimum at H/Rs = {H:.12g}, h0/Rs = {p:.12g}: {result.describe()}")
    return result.bands[0]


def _wall_band(p, rho, mu_w, depth):
    """The wall band of the branch at ``depth`` in its own cell (a Band)."""
    H = _height(p, rho, mu_w, depth)
    cell = Cell(H, surcharge=p, inner_radius=rho, wall_friction=mu_w)
    shot = FreeEndShot(cell, "wall", H - depth, WALL_RTOL)
    return shot.band(SolverStats("reverse", 1, shot.nfev, 0.0))


def wall_transition(Rs=1.0, inner_radius=None, wall_friction=None, surcharge=0.0, rtol=None):
    """The open-to-wall transition of a Couette cell of slip radius Rs (see the module docstring).

    The touching height is the H of the open band with R_c = R_i (one shot stopped at r = R_s);
    the fold is the root of dH/d(depth) along the wall branch (bracketed by a scan of
    :data:`BRANCH_DEPTHS`, then brentq); H_star the root of D_wall - D_open along the stable wall
    branch between the fold and H_touch.
    """
    Rs = check_Rs(Rs)
    if inner_radius is None:
        raise ValueError("inner_radius is required for the transition of a Couette cell")
    R_i, mu_w = check_wall(inner_radius, wall_friction, Rs)
    if R_i == 0.0:
        raise ValueError("inner_radius must be > 0 for the transition of a Couette cell")
    h0 = check_surcharge(surcharge, Rs)
    rtol = max(check_rtol(rtol, WALL_RTOL), WALL_RTOL)
    p, rho = h0 / Rs, R_i / Rs
    touch = branch_shot(p, "open", rho, rtol)
    if touch.ended != "foot":
        raise SolveError(f"the open band with R_c = R_i = {rho:.12g} Rs does not reach the floor (h0/Rs = {p:.12g})")
    H_touch = touch.foot_head - p
    band_touch = _open_minimum(H_touch, p, 1e-12)
    shots = [wall_branch_shot(p, rho, mu_w, d, 1e-9) for d in BRANCH_DEPTHS]
    slopes = np.array([s.slope if s.ended == "foot" else math.nan for s in shots])
    if slopes[0] >= 0:
        # the branch rises from H_touch: the open band turns into the wall band continuously
        unit = dict(H_touch=H_touch, H_fold=None, H_star=H_touch, order="continuous", band_fold=None,
                    bands_H_star=(band_touch,))
    else:
        turn = np.nonzero((slopes[:-1] < 0) & (slopes[1:] > 0))[0]
        if not turn.size:
            raise SolveError(f"the wall branch of R_i/Rs = {rho:.12g}, mu_w = {mu_w:.12g} falls from H_touch "
                             f"without a fold over contact depths up to {BRANCH_DEPTHS[-1]:g} Rs")
        a, b = BRANCH_DEPTHS[turn[0]], BRANCH_DEPTHS[turn[0] + 1]
        d_fold = brentq(lambda d: wall_branch_shot(p, rho, mu_w, d).slope, a, b, xtol=1e-14, rtol=1e-14)
        H_fold = _height(p, rho, mu_w, d_fold)
        band_fold = dataclasses.replace(_wall_band(p, rho, mu_w, d_fold), morse_index=0, stable=True)
        # the stable branch reaches H_touch at d_top; D_wall - D_open changes sign in between
        above = np.nonzero((BRANCH_DEPTHS > d_fold) & (np.array([s.foot_head - p for s in shots]) > H_touch))[0]
        d_top = brentq(lambda d: _height(p, rho, mu_w, d) - H_touch, d_fold, BRANCH_DEPTHS[above[0]],
                       xtol=1e-14, rtol=1e-14)

        def gap(d):
            shot = wall_branch_shot(p, rho, mu_w, d)
            return shot.dissipation - _open_minimum(shot.foot_head - p, p, 1e-12).dissipation
        d_star = brentq(gap, d_fold * (1 + 1e-9), d_top * (1 - 1e-9), xtol=1e-14, rtol=1e-14)
        H_star = _height(p, rho, mu_w, d_star)
        unit = dict(H_touch=H_touch, H_fold=H_fold, H_star=H_star, order="first", band_fold=band_fold,
                    bands_H_star=(_open_minimum(H_star, p, 1e-12), _wall_band(p, rho, mu_w, d_star)))
    scale = lambda b: b.scaled(Rs) if b is not None and Rs != 1.0 else b
    return WallTransition(
        Rs=Rs, inner_radius=R_i, wall_friction=mu_w, surcharge=h0,
        H_touch=unit["H_touch"] * Rs, H_fold=None if unit["H_fold"] is None else unit["H_fold"] * Rs,
        H_star=unit["H_star"] * Rs, order=unit["order"], band_touch=scale(band_touch),
        band_fold=scale(unit["band_fold"]), bands_H_star=tuple(scale(b) for b in unit["bands_H_star"]))
