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
:func:`eulag.equations.derivation.wall_contact_condition`), so the wall branch starts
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
import functools
import math
from typing import Optional

import numpy as np

from eulag.methods import solvers
from eulag.model import Band, Cell, SolveError, SolverStats, check_Rs, check_rtol, check_surcharge, check_wall
from eulag.scenes import parallel
from eulag.shots.common import brentq
from eulag.shots.free_ends import FreeEndShot
from eulag.shots.loaded_branches import BRANCH_H, branch_shot, first_fold

#: Shots of the wall branch: regular ends, as for a loaded cell's branches.
WALL_RTOL = 1e-12
#: Contact depths (units of R_s) of the scan along the wall branch, from just below the surface.
BRANCH_DEPTHS = np.geomspace(1e-7, 20.0, 48)


@dataclasses.dataclass(frozen=True)
class WallTransition:
    """How the least-dissipation band of a Couette cell changes from open to wall as H grows.

    ``H_touch``: the height at which the open band with R_c = R_i lands on the disk's edge.
    ``H_open``: the highest H with an open minimum: H_touch when that band is stable
    (``open_ends`` 'touch'), else the open branch's fold, reached before the open band can touch
    a thin cylinder (``open_ends`` 'fold'; as in the disk geometry).  ``order``: 'first' (stable
    wall bands start at the fold ``H_fold`` of the wall branch below H_open: open and wall minima
    coexist on [H_fold, H_open], with equal dissipation at ``H_star``) or 'continuous' (the
    stable wall branch starts at H_touch itself; H_fold is None and H_star == H_touch).
    ``fold_kind`` says where the stable wall bands start: 'fold' (of the wall branch, whose bands
    nearer the surface are saddles) or 'junction' (under a load: the stable wall band whose contact
    reaches the surface, which meets it at the junction angle while the open band meets it
    vertically, so the two kinds do not join there).
    ``band_open_end`` is the open band at H_open, ``band_fold`` the marginal wall band at the
    fold, ``bands_H_star`` the open and wall minima at H_star.  Lengths in units of Rs.
    """
    Rs: float
    inner_radius: float
    wall_friction: float
    surcharge: float
    H_touch: float
    H_open: float
    open_ends: str
    H_fold: Optional[float]
    fold_kind: Optional[str]
    H_star: float
    order: str
    band_open_end: Band
    band_fold: Optional[Band]
    bands_H_star: tuple

    def __post_init__(self):
        # plain floats, as every other result (the root finders hand back numpy floats)
        for name in ("Rs", "inner_radius", "wall_friction", "surcharge", "H_touch", "H_open", "H_fold", "H_star"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, float(value))

    @property
    def window(self):
        """(H_fold, H_open), where an open and a wall minimum coexist (None when continuous)."""
        return None if self.H_fold is None else (self.H_fold, self.H_open)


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
    when that band is not stable the open minimum ends at the open branch's fold instead.  The
    wall branch is scanned over :data:`BRANCH_DEPTHS`; its stable bands (Morse index 0) start at
    a fold, the root of dH/d(depth) (brentq), or at the surface (continuous).  H_star is the root
    of D_wall - D_open along the stable wall branch between the fold and H_open.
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
    if touch.morse_index == 0:
        H_open, open_ends = H_touch, "touch"
    else:                                  # the open minimum folds back before it reaches the cylinder
        c = first_fold(p, "open", rtol)
        H_open, open_ends = branch_shot(p, "open", c, rtol).foot_head - p, "fold"
    band_open_end = _open_minimum(H_open * (1 - 1e-12), p, 1e-12)
    shots = [wall_branch_shot(p, rho, mu_w, d, 1e-9) for d in BRANCH_DEPTHS]
    stable = [i for i, s in enumerate(shots) if s.ended == "foot" and s.morse_index == 0]
    if not stable:
        raise SolveError(f"no stable wall band of R_i/Rs = {rho:.12g}, mu_w = {mu_w:.12g} over contact "
                         f"depths up to {BRANCH_DEPTHS[-1]:g} Rs")
    first = stable[0]
    if first == 0:
        # stable from the surface on: the wall branch starts where its contact leaves the surface,
        # at H(d -> 0) (extrapolated from the first depth with the branch's slope, error O(d**2))
        d0 = BRANCH_DEPTHS[0]
        H_start = shots[0].foot_head - p - shots[0].slope * d0
    if first == 0 and open_ends == "touch" and abs(H_start - H_touch) <= 1e-9:
        # it starts at the open band itself (unloaded, mu_w >= mu): the open band turns into it
        unit = dict(H_fold=None, fold_kind=None, H_star=H_touch, order="continuous", band_fold=None,
                    bands_H_star=(band_open_end,))
    else:
        if first == 0:            # a junction: the wall kind starts with its contact at the surface
            d_fold, fold_kind = d0, "junction"
            H_fold = H_start
        else:
            a, b = BRANCH_DEPTHS[first - 1], BRANCH_DEPTHS[first]
            d_fold = brentq(lambda d: wall_branch_shot(p, rho, mu_w, d).slope, a, b, xtol=1e-14, rtol=1e-14)
            H_fold, fold_kind = _height(p, rho, mu_w, d_fold), "fold"
        band_fold = dataclasses.replace(_wall_band(p, rho, mu_w, d_fold), morse_index=0, stable=True)
        # the stable branch rises from the fold through H_open at d_top; D_wall - D_open changes sign between
        past = [i for i in stable if shots[i].foot_head - p > H_open]
        if not past:
            raise SolveError(f"the stable wall branch of R_i/Rs = {rho:.12g}, mu_w = {mu_w:.12g} does not reach "
                             f"H_open = {H_open:.12g} Rs")
        d_top = brentq(lambda d: _height(p, rho, mu_w, d) - H_open, d_fold, BRANCH_DEPTHS[past[0]],
                       xtol=1e-14, rtol=1e-14)

        def gap(d):
            shot = wall_branch_shot(p, rho, mu_w, d)
            return shot.dissipation - _open_minimum(shot.foot_head - p, p, 1e-12).dissipation
        d_star = brentq(gap, d_fold * (1 + 1e-9), d_top * (1 - 1e-9), xtol=1e-14, rtol=1e-14)
        H_star = _height(p, rho, mu_w, d_star)
        unit = dict(H_fold=H_fold, fold_kind=fold_kind, H_star=H_star, order="first", band_fold=band_fold,
                    bands_H_star=(_open_minimum(H_star, p, 1e-12), _wall_band(p, rho, mu_w, d_star)))
    scale = lambda b: b.scaled(Rs) if b is not None and Rs != 1.0 else b
    return WallTransition(
        Rs=Rs, inner_radius=R_i, wall_friction=mu_w, surcharge=h0, H_touch=H_touch * Rs, H_open=H_open * Rs,
        open_ends=open_ends, H_fold=None if unit["H_fold"] is None else unit["H_fold"] * Rs,
        fold_kind=unit["fold_kind"],
        H_star=unit["H_star"] * Rs, order=unit["order"], band_open_end=scale(band_open_end),
        band_fold=scale(unit["band_fold"]), bands_H_star=tuple(scale(b) for b in unit["bands_H_star"]))


#: What a Couette phase diagram can vary, with the range swept by default (mu_w >= 1 acts as 1).
DIAGRAM_RANGES = {"wall-friction": (0.05, 1.0), "inner-radius": (0.05, 0.95), "load": (0.0, 2.0)}


def diagram_values(vary, num):
    """The values of a Couette diagram: clustered towards mu_w = 1, where the fold meets H_touch."""
    lo, hi = DIAGRAM_RANGES[vary]
    if vary == "wall-friction":
        return hi - (hi - lo) * np.linspace(1.0, 0.0, num) ** 2
    return np.linspace(lo, hi, num)


#: The columns of a Couette diagram's row after the varied value (:func:`diagram_row`).
DIAGRAM_COLUMNS = ("H_fold", "H_star", "H_open", "H_touch", "open_ends", "order", "fold_kind")


def diagram_row(t):
    """A WallTransition as the row of a diagram: (H_fold or None, H_star, H_open, H_touch, open_ends,
    order, fold_kind or None)."""
    return (t.H_fold, t.H_star, t.H_open, t.H_touch, t.open_ends, t.order, t.fold_kind)


def wall_diagram(vary, values, inner_radius=None, wall_friction=None, surcharge=0.0, progress=None,
                 executor=None):
    """The Couette transition (R_s = 1) at each value of ``vary`` ('wall-friction', 'inner-radius' or
    'load', the surcharge h0/R_s), the others held at the given values: a list of WallTransition, in the order of ``values`` (on
    ``executor`` if given, with the same numbers).  Its curves H_fold, H_star and H_touch are each
    found by root finding at every value (none is read off a grid)."""
    if vary not in DIAGRAM_RANGES:
        raise ValueError(f"vary must be one of {sorted(DIAGRAM_RANGES)}, not {vary!r}")
    work = functools.partial(_diagram_point, vary=vary, inner_radius=inner_radius, wall_friction=wall_friction,
                             surcharge=surcharge, portable=executor is not None)
    return parallel.map_in_order(work, [float(v) for v in values], executor, progress)


def _diagram_point(v, vary, inner_radius, wall_friction, surcharge, portable):
    rho, mu_w, p = {"wall-friction": (inner_radius, v, surcharge), "inner-radius": (v, wall_friction, surcharge),
                    "load": (inner_radius, wall_friction, v)}[vary]
    t = wall_transition(1.0, rho, mu_w, p)
    return parallel.portable_fields(t) if portable else t
