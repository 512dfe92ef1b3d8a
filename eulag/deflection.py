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
the axis (r_b = 0, a lid on the interface).  The two pieces decouple:

* the lower piece is the band of the layers below that is horizontal at
  (r_a, h_k): a regular start, shot down to the floor, r(0) = R_s fixes r_a;
* the upper piece is a free-end band of the layers above that meets the
  interface with mu_a cos(phi) = mu_b: a free-end shot stopped there.

A band is kept when r_b <= r_a.  Deflected bands are not extremals of D, so
they carry no Morse index (``morse_index`` None); the least dissipation of all
candidates is the global minimum, checked independently by direct
minimisation (:mod:`eulag.direct`), which needs no telling.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from . import refraction
from .model import Crossing, Segment, SolverStats
from .shooting import KINDS, FreeEndShot, PiecewiseCurve, bracketed_roots, make_band, normal_variation

SCAN = 44                 # shots per family scan (loose); every sign change is then refined
SCAN_RTOL = 1e-5
EDGES = 10                # bisections towards the edge of each range of shots that land


def _grid(lo, hi, n=SCAN):
    """Clustered (logistically) to both ends of (lo, hi), with as many more evenly spaced."""
    z = np.linspace(-12.0, 12.0, n // 2)
    frac = np.union1d(1.0 / (1.0 + np.exp(-z)), np.linspace(0.0, 1.0, n - n // 2 + 2)[1:-1])
    return lo + (hi - lo) * frac


class _LowerShot:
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
            self.slope = normal_variation(y) / math.sin(y[2])
        else:
            self.residual = self.slope = math.nan


class _Counted:
    """A shoot(param, loose) callable that counts its shots and RHS evaluations."""

    def __init__(self, shoot):
        self.shoot, self.shots, self.nfev = shoot, 0, 0

    def __call__(self, param, loose):
        shot = self.shoot(param, loose)
        self.shots += 1
        self.nfev += shot.nfev
        return shot


def deflected_bands(cell, rtol):
    """Every band of the unit ``cell`` deflected along an interface: (bands, shots, nfev)."""
    t0 = time.perf_counter()
    bands, shots, nfev = [], 0, 0
    top = cell.H + cell.surcharge
    for w_k, h_k, mu_b, mu_a in refraction.interfaces(cell):
        if not mu_a > mu_b:
            continue                       # a weak layer above: no stretch stays on the interface
        count = _Counted(lambda p, loose: _LowerShot(cell, w_k, mu_b, p, SCAN_RTOL if loose else rtol))
        lowers = bracketed_roots(count, _grid(0.0, 1.0), "foot", EDGES)
        shots, nfev = shots + count.shots, nfev + count.nfev
        lowers = [s for s in lowers if abs(s.residual) < 1e-9]
        if not lowers:
            continue
        target = mu_b / mu_a               # cos(phi) above the interface at the critical angle
        uppers = []
        for kind in KINDS:
            lo, hi = (0.0, 1.0) if kind == "open" else (h_k, cell.H)

            def shoot(p, loose, kind=kind):
                s = FreeEndShot(cell, kind, float(p), SCAN_RTOL if loose else rtol, dense=False, stop_at=w_k)
                s.residual -= target
                return s
            count = _Counted(shoot)
            found = bracketed_roots(count, _grid(lo, hi), "interface", EDGES)
            shots, nfev = shots + count.shots, nfev + count.nfev
            uppers += [s for s in found if abs(s.residual) < 1e-11]
        # the profiles: each piece shot once more with dense output
        uppers = [dataclasses.replace(u, dense=True) for u in uppers]
        for u in uppers:
            u.residual -= target
        for lower in lowers:
            dense_lower = _LowerShot(cell, w_k, mu_b, lower.param, rtol, dense=True)
            for upper in uppers + [None]:
                band = _assemble(cell, w_k, h_k, mu_b, mu_a, dense_lower, upper, top)
                if band is not None:
                    bands.append(band)
    # every deflected band of the cell carries what the search for them cost
    stats = SolverStats("reverse (deflected)", shots, nfev, time.perf_counter() - t0)
    return [dataclasses.replace(b, stats=stats) for b in bands], shots, nfev


def _assemble(cell, w_k, h_k, mu_b, mu_a, lower, upper, top):
    r_a = lower.param
    r_b = upper.descent.y[0] if upper is not None else 0.0
    if r_b > r_a:
        return None
    stretch = mu_b * w_k * (r_a**3 - r_b**3) / 3.0
    D = lower.descent.dissipation + stretch + (upper.dissipation if upper is not None else 0.0)
    pieces = refraction.stage_pieces(lower.descent, top)
    pieces.append((max(r_a - r_b, 1e-300), lambda tau: (r_a - (r_a - r_b) * np.asarray(tau),
                                                        h_k + 0.0 * np.asarray(tau))))
    crossings = list(reversed(lower.descent.crossings))
    if upper is not None:
        pieces += refraction.stage_pieces(upper.descent, top) + list(upper.pieces_top)
        a_above = refraction.angle_from_vertical(upper.descent.y[2])
        crossings.append(Crossing(height=h_k, radius=float(r_b), angle_below=-math.pi / 2,
                                             angle_above=a_above, mu_below=mu_b, mu_above=mu_a))
        crossings += list(upper.crossings)
        kind = upper.kind
    else:
        kind = "closed"
    if kind == "open":
        R_c, h_top, deficit = upper.param, cell.H, 1.0 - upper.param
    else:
        R_c, h_top, deficit = 0.0, (upper.param if upper is not None else h_k), 1.0
    stats = SolverStats("reverse (deflected)", 0, 0, 0.0)
    band = make_band(cell, kind, R_c, h_top, D, deficit, None, PiecewiseCurve(pieces), stats)
    segment = Segment(height=h_k, r_from=float(r_a), r_to=float(r_b), mu=mu_b)
    return dataclasses.replace(band, crossings=tuple(crossings), segments=(segment,))
