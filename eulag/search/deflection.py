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

A band may run along several interfaces, each under a stronger layer: between
two stretches a middle piece arrives tangentially at (r_a, h_k) from below and
leaves the stretch below at that interface's critical angle (the same two end
conditions), so it is the piece below h_k shot down and stopped at h_j.
Its index counts like an upper piece's: its zeros and the Riccati test at its
sliding end.  A band never leaves a stretch and comes back down onto the same
interface (:func:`bump_return`): a piece that leaves an interface upward at
any angle returns to it steeper than it left, so never at the critical angle.

A band is kept when r_b <= r_a at every stretch.  The least dissipation of all candidates is
the global minimum, checked independently by direct minimisation
(:mod:`eulag.methods.direct`), which needs no telling.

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
from scipy.integrate import solve_ivp

from eulag.equations import _rhs
from eulag.model import Crossing, Segment, heads
from eulag.shots import refraction
from eulag.shots.common import PiecewiseCurve, _LazyCurve, make_band
from eulag.shots.free_ends import contact_angle


class LowerShot:
    """The band of the layers below h_k that is horizontal at (r_a, h_k), shot to the floor, or (a
    middle piece, ``stop_at`` = w_j of an interface below) to interface j, where it must meet it at
    the critical angle of j: its ``residual`` is then cos(phi) - mu_below_j / mu_above_j."""

    def __init__(self, cell, w_k, mu_below, r_a, rtol, dense=False, stop_at=None):
        y0 = [r_a, w_k, 0.0, 0.0, 1.0, 0.0, 0.0]
        self.param, self.w_start, self.mu_start, self.stop_at = r_a, w_k, mu_below, stop_at
        self.descent = d = refraction.descend(cell, y0, rtol, dense=dense, stop_at=stop_at, mu_start=mu_below)
        self.nfev = d.nfev
        self.ended = d.ended
        self.residual = self.slope = math.nan
        if d.ended == "foot" and stop_at is None:
            y = d.y
            self.residual = y[0] - 1.0
            self.slope = float(refraction.foot_slope(y))
        elif d.ended == "stopped" and stop_at is not None:
            _, _, mu_b, mu_a = next(c for c in refraction.interfaces(cell) if c[0] == stop_at)
            c, slope = refraction.stop_cos_and_slope(d.y, cell.pressure)
            self.residual, self.slope = float(c) - mu_b / mu_a, float(slope)

    @property
    def landed(self):
        """The piece meets its end condition (the foot, or the critical angle at interface j)."""
        return self.ended == ("foot" if self.stop_at is None else "stopped") and abs(self.residual) < 1e-9

    def redo(self, cell, rtol, dense=True):
        return LowerShot(cell, self.w_start, self.mu_start, self.param, rtol, dense=dense, stop_at=self.stop_at)


def upper_boundary_excess(y, w_k, mu_b, mu_a, pressure=heads.HYDROSTATIC):
    """rho - sigma at the interface for the end state ``y`` (its Jacobi field in columns 4-6) of a
    piece whose lower end slides along the interface: > 0 adds one to that piece's index (see the
    module docstring).  ``pressure``: the cell's (kappa, h0) (:mod:`eulag.model.heads`)."""
    r, w, phi, _, dr, dw, dphi = (float(v) for v in y[:7])
    p = math.cos(phi) / math.sin(phi)                       # r' = dr/dh of the graph r(h)
    q = 1.0 + p * p
    if heads.is_hydrostatic(pressure):
        r_pp = _rhs.open_graph_regular(w, r, -p) + p / w     # r'' = r_ww, with r_w = -p (generated)
        head, head_k = w, w_k
    else:                                                  # r'' = (1 + p**2)(2/r + g p), g = P'/P
        head, g, _ = heads.terms(w, pressure)
        head_k = heads.head(w_k, pressure)
        r_pp = q * (2.0 / r + g * p)
    eta = dr + p * dw                                      # the variation of r at fixed h
    eta_h = -dphi / math.sin(phi) ** 2 + r_pp * dw          # and of r'
    P = mu_a * r * r * head / q ** 1.5
    sigma = -2.0 * mu_b * head_k * r - 2.0 * mu_a * r * head * p / math.sqrt(q)    # S'' - L_rp
    return P * eta_h / eta - sigma


def morse_index(stretches, lower, middles, upper, pressure=heads.HYDROSTATIC):
    """The index of a deflected band's second variation on the critical cone (module docstring):
    the lower piece's conjugate count; for every piece whose lower end slides along a stretch (a
    middle piece, the upper piece) its own count and one more if the Riccati quotient at that end
    exceeds the end condition's sigma."""
    index = lower.descent.morse_sign_changes()
    for (w_k, _, mu_b, mu_a), piece in zip(stretches, list(middles) + [upper]):
        if piece is not None:
            index += piece.descent.morse_sign_changes()
            index += int(upper_boundary_excess(piece.descent.y, w_k, mu_b, mu_a, pressure) > 0)
    return index


def assemble(cell, stretches, lower, middles, upper, rtol, stats):
    """The deflected band of the chain: the lower piece ``lower`` (a :class:`LowerShot` to the
    floor), a stretch along each interface of ``stretches`` [(w_k, h_k, mu_below, mu_above)],
    bottom first, joined by the middle pieces ``middles`` (:class:`LowerShot` s from each stretch
    down to the one below), and the upper piece ``upper`` (a free-end shot stopped at the top
    stretch, or None: a lid to the axis, or to a Couette cell's cylinder).  None when the band
    would leave a stretch outside where it arrives (r_b > r_a).  The profile is laid out when
    first drawn, from the pieces' stored steps (shot again, densely, on the numpy path)."""
    top = cell.H + cell.surcharge
    above_pieces = list(middles) + [upper]
    r_a = [lower.param] + [m.param for m in middles]
    r_b = [m.descent.y[0] for m in middles] + [upper.descent.y[0] if upper is not None else cell.inner_radius]
    if any(b > a for a, b in zip(r_a, r_b)):
        return None
    D = lower.descent.dissipation + sum(m.descent.dissipation for m in middles)
    # a stretch costs mu_b P_k (r_a**3 - r_b**3)/3, P_k the pressure head on its interface (w_k if hydrostatic)
    D += sum(mu_b * heads.head(w_k, cell.pressure) * (a**3 - b**3) / 3.0
             for (w_k, _, mu_b, _), a, b in zip(stretches, r_a, r_b))
    # a lid to the cylinder: the grains above it slip along the cylinder from its height up
    h_last = stretches[-1][1]
    D += upper.dissipation if upper is not None else (cell.wall_cost(h_last) if cell.has_wall else 0.0)

    def profile():
        # a compiled shot kept its steps: each piece is read from them; the numpy path's shots
        # without dense output are shot again, densely
        pieces = []
        for piece, (_, h_k, _, _), a, b in zip([lower] + list(middles), stretches, r_a, r_b):
            kept = piece if piece.descent.trace is not None else piece.redo(cell, rtol, dense=True)
            pieces += refraction.stage_pieces(kept.descent, top)
            pieces.append((max(a - b, 1e-300), lambda tau, a=a, b=b, h_k=h_k: (a - (a - b) * np.asarray(tau),
                                                                               h_k + 0.0 * np.asarray(tau))))
        if upper is not None:
            up = upper if upper.descent.trace is not None else dataclasses.replace(upper, dense=True)
            pieces += refraction.stage_pieces(up.descent, top) + list(up.pieces_top)
        return PiecewiseCurve(pieces)
    crossings = list(reversed(lower.descent.crossings))
    for (_, h_k, mu_b, mu_a), b, piece in zip(stretches, r_b, above_pieces):
        if piece is None:
            continue
        a_above = refraction.angle_from_vertical(piece.descent.y[2])
        crossings.append(Crossing(height=h_k, radius=float(b), angle_below=-math.pi / 2,
                                  angle_above=a_above, mu_below=mu_b, mu_above=mu_a))
        crossings += list(reversed(piece.descent.crossings)) if piece is not upper else list(upper.crossings)
    if upper is not None:
        kind = upper.kind
    else:
        kind = "wall" if cell.has_wall else "closed"
    h_top = upper.param if upper is not None and kind != "open" else h_last
    if kind == "open":
        R_c, h_top, deficit = upper.param, cell.H, 1.0 - upper.param
    elif kind == "wall":
        R_c, deficit = cell.inner_radius, 1.0 - cell.inner_radius
    else:
        R_c, deficit = 0.0, 1.0
    band = make_band(cell, kind, R_c, h_top, D, deficit, morse_index(stretches, lower, middles, upper, cell.pressure),
                     _LazyCurve(profile), stats)
    if kind == "wall":
        # a lid meets the cylinder along the interface (horizontally); an upper piece at its junction angle
        angle = contact_angle(cell, h_top) if upper is not None else -math.pi / 2
        band = dataclasses.replace(band, contact_angle=angle)
    segments = tuple(Segment(height=h_k, r_from=float(a), r_to=float(b), mu=mu_b)
                     for (_, h_k, mu_b, _), a, b in zip(stretches, r_a, r_b))
    return dataclasses.replace(band, crossings=tuple(crossings), segments=segments)


def bump_return(x, cos_departure, rtol=1e-10):
    """cos of the angle to the horizontal at which a piece that leaves an interface upward and
    inward, at (r, w) = (x, 1) in units of the head there (the equation is scale-free), with
    cos(angle) = ``cos_departure``, comes back down to it still moving inward; None if it reaches
    the axis, turns outward or does not come back.  Always less than ``cos_departure`` (tested over
    x and the angle): the r**2 of the weight turns the piece outward on both its way up and down
    (d(dr/ds) = 2 sin(phi)**2 / r ds), while the head alone would return it at its own angle."""
    back = lambda s, y: y[1] - 1.0
    back.terminal, back.direction = True, 1
    axis = lambda s, y: y[0] - 1e-9 * x
    axis.terminal = True
    phi0 = math.pi - math.acos(cos_departure)
    # start a step up the piece, where w < 1, so that the return is the first event
    ds = 1e-9 * min(1.0, x)
    y0 = [x + ds * math.cos(phi0), 1.0 - ds * math.sin(phi0), phi0, 0.0]
    sol = solve_ivp(_rhs.arc_rhs, (0.0, 100.0 * (1.0 + x)), y0, method="DOP853", rtol=rtol, atol=rtol * 1e-3,
                    events=[back, axis])
    if not sol.t_events[0].size:
        return None
    c = -math.cos(sol.y_events[0][0][2])              # dr/ds = cos(phi) < 0 moving inward
    return c if c > 0 else None
