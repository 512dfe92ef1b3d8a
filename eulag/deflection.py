"""Bands deflected along an interface: constrained minimisers that shooting finds when told where.

A band can run along an interface h = h_k on its lower-friction side, where
the dissipation per length is mu_low r**2 w.  Only a weak layer *below* a
stronger one holds such a stretch: the head w grows downward, so a
horizontal stretch just under the interface would rise if it could, and the
stronger layer above stops it; a stretch on top of the interface (weak layer
above) rises off it.  The first variation with respect to the ends of the
stretch, r_a (where the band arrives) and r_b (where it leaves), with the
stretch's cost mu_b w_k (r_a**3 - r_b**3) / 3, gives

    at r_a:  mu_b sin a = -mu_b   -> the band from below arrives tangentially;
    at r_b:  mu_a sin a = -mu_b   -> it leaves into the layer above at the critical angle

(a from the vertical; mu_b below, mu_a above the interface), or it runs on to
the axis (r_b = 0, a lid on the interface) or, in a Couette cell, to the inner
cylinder (r_b = R_i; the grains above slip along the cylinder from h_k up: a
wall band).  The two pieces decouple:

* the lower piece is the band of the layers below that is horizontal at
  (r_a, h_k): a regular start, shot down to the floor, r(0) = R_s fixes r_a;
* the upper piece is a free-end band of the layers above that meets the
  interface with mu_a cos(phi) = mu_b: a free-end shot stopped there
  (in a Couette cell also a wall band's shot from its contact).

A band is kept when r_b <= r_a.  Deflected bands are not extremals of D, so
they carry no Morse index (``morse_index`` None); the least dissipation of all
candidates is the global minimum, checked independently by direct
minimisation (:mod:`eulag.direct`), which needs no telling.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import refraction
from .model import Crossing, Segment
from .shooting import PiecewiseCurve, _LazyCurve, contact_angle, make_band

class LowerShot:
    """The band of the layers below h_k that is horizontal at (r_a, h_k), shot to the floor."""

    def __init__(self, cell, w_k, mu_below, r_a, rtol, dense=False):
        y0 = [r_a, w_k, 0.0, 0.0, 1.0, 0.0, 0.0]
        self.param = r_a
        self.descent = d = refraction.descend(cell, y0, rtol, dense=dense, mu_start=mu_below)
        self.nfev = d.nfev
        self.ended = d.ended
        if d.ended == "foot":
            y = d.y
            self.residual = y[0] - 1.0
            self.slope = float(refraction.foot_slope(y))
        else:
            self.residual = self.slope = math.nan


def assemble(cell, w_k, h_k, mu_b, mu_a, lower, upper, rtol, stats):
    """The deflected band of the lower piece ``lower`` (a :class:`LowerShot`), the stretch along h_k and
    the upper piece ``upper`` (a free-end shot stopped at h_k, or None: a lid to the axis, or to a
    Couette cell's cylinder); None when the band would leave the stretch outside where it arrives
    (r_b > r_a).  The profile is shot again, densely, when first drawn."""
    top = cell.H + cell.surcharge
    r_a = lower.param
    r_b = upper.descent.y[0] if upper is not None else cell.inner_radius
    if r_b > r_a:
        return None
    stretch = mu_b * w_k * (r_a**3 - r_b**3) / 3.0
    # a lid to the cylinder: the grains above it slip along the cylinder from h_k up
    above = upper.dissipation if upper is not None else (cell.wall_cost(h_k) if cell.has_wall else 0.0)
    D = lower.descent.dissipation + stretch + above

    def profile():
        low = LowerShot(cell, w_k, mu_b, r_a, rtol, dense=True)
        pieces = refraction.stage_pieces(low.descent, top)
        pieces.append((max(r_a - r_b, 1e-300), lambda tau: (r_a - (r_a - r_b) * np.asarray(tau),
                                                            h_k + 0.0 * np.asarray(tau))))
        if upper is not None:
            up = dataclasses.replace(upper, dense=True)
            pieces += refraction.stage_pieces(up.descent, top) + list(up.pieces_top)
        return PiecewiseCurve(pieces)
    crossings = list(reversed(lower.descent.crossings))
    if upper is not None:
        a_above = refraction.angle_from_vertical(upper.descent.y[2])
        crossings.append(Crossing(height=h_k, radius=float(r_b), angle_below=-math.pi / 2,
                                             angle_above=a_above, mu_below=mu_b, mu_above=mu_a))
        crossings += list(upper.crossings)
        kind = upper.kind
    else:
        kind = "wall" if cell.has_wall else "closed"
    h_top = upper.param if upper is not None and kind != "open" else h_k
    if kind == "open":
        R_c, h_top, deficit = upper.param, cell.H, 1.0 - upper.param
    elif kind == "wall":
        R_c, deficit = cell.inner_radius, 1.0 - cell.inner_radius
    else:
        R_c, deficit = 0.0, 1.0
    band = make_band(cell, kind, R_c, h_top, D, deficit, None, _LazyCurve(profile), stats)
    if kind == "wall":
        # a lid meets the cylinder along the interface (horizontally); an upper piece at its junction angle
        angle = contact_angle(cell, h_top) if upper is not None else -math.pi / 2
        band = dataclasses.replace(band, contact_angle=angle)
    segment = Segment(height=h_k, r_from=float(r_a), r_to=float(r_b), mu=mu_b)
    return dataclasses.replace(band, crossings=tuple(crossings), segments=(segment,))
