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

A band is kept when r_b <= r_a.  The least dissipation of all candidates is
the global minimum, checked independently by direct minimisation
(:mod:`eulag.direct`), which needs no telling.

Stability (:func:`morse_index`).  A deflected band is a minimiser under the
obstacle h <= h_k of its weak layer, not an extremal of D, so its second
variation lives on the critical cone: the weight's push on the stretch is
first order (d(weight)/dh = -mu r**2 != 0), so a perturbation that moves the
stretch off the interface costs at first order and the stretch is held; what
remains are the two pieces with their ends on the interface, and they decouple:

* the lower piece has its end held at (r_a, h_k) (as a graph h(r) it is C1 there,
  h' = 0, and the perturbation vanishes on the contact set): its index is the
  number of zeros, between r_a and the foot, of the Jacobi field that vanishes
  at r_a -- the variation of the lower family's start along the interface,
  which :class:`LowerShot` integrates;
* the upper piece's end r_b slides along the interface with the end cost
  S(r_b) = -mu_b w_k r_b**3 / 3: a natural boundary condition P eta' = sigma eta
  at h_k with P = L_pp, sigma = S'' - L_rp.  With u the free-end family's Jacobi
  field (it meets the free end's condition) and n its zeros above the
  interface, Sturm's oscillation argument (the Riccati quotient rho = P u'/u at
  h_k grows with the eigenvalue and passes sigma once per negative eigenvalue)
  gives the index n + [rho > sigma].

A lid (r_b on the axis or on a Couette cell's cylinder) has the lower piece's
index.  The count is checked against the Hessian of a discretised D whose
stretch is held by the interface (tests/test_layers.py).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _rhs, refraction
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


def upper_boundary_excess(y, w_k, mu_b, mu_a):
    """rho - sigma at the interface for the upper piece's end state ``y`` (its Jacobi field in
    columns 4-6): > 0 adds one to the upper piece's index (see the module docstring)."""
    r, w, phi, _, dr, dw, dphi = (float(v) for v in y[:7])
    p = math.cos(phi) / math.sin(phi)                       # r' = dr/dh of the graph r(h)
    q = 1.0 + p * p
    r_pp = _rhs.open_graph_regular(w, r, -p) + p / w         # r'' = r_ww, with r_w = -p (generated)
    eta = dr + p * dw                                      # the variation of r at fixed h
    eta_h = -dphi / math.sin(phi) ** 2 + r_pp * dw          # and of r'
    P = mu_a * r * r * w / q ** 1.5
    sigma = -2.0 * mu_b * w_k * r - 2.0 * mu_a * r * w * p / math.sqrt(q)    # S'' - L_rp
    return P * eta_h / eta - sigma


def morse_index(w_k, mu_b, mu_a, lower, upper):
    """The index of a deflected band's second variation on the critical cone (module docstring):
    the lower piece's conjugate count plus, with an upper piece, its free-end count and one more
    if the Riccati quotient at the interface exceeds the end condition's sigma."""
    index = lower.descent.morse_sign_changes()
    if upper is not None:
        index += upper.descent.morse_sign_changes()
        index += int(upper_boundary_excess(upper.descent.y, w_k, mu_b, mu_a) > 0)
    return index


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
    band = make_band(cell, kind, R_c, h_top, D, deficit, morse_index(w_k, mu_b, mu_a, lower, upper),
                     _LazyCurve(profile), stats)
    if kind == "wall":
        # a lid meets the cylinder along the interface (horizontally); an upper piece at its junction angle
        angle = contact_angle(cell, h_top) if upper is not None else -math.pi / 2
        band = dataclasses.replace(band, contact_angle=angle)
    segment = Segment(height=h_k, r_from=float(r_a), r_to=float(r_b), mu=mu_b)
    return dataclasses.replace(band, crossings=tuple(crossings), segments=(segment,))
