"""The torque a rheometer measures: T(H) of the least band and of every stable branch.

The functional the bands make stationary is, up to a constant, the torque the rotating and the
resting part of the cell exert on each other (the paper's remark): T = 2 pi g rho mu_1 D with D the
band's dissipation (:meth:`eulag.Band.torque`), so T(H) is mu_1 T_f(H) with a universal shape for a
plain cell.  :func:`torque_curve` gives it over a range of filling heights: at each H the least
band's torque and the torque of every stable band (both branches in the hysteresis window), with
the transition's heights marked and, at H*, where the least band changes kind, the jump of
dT/dH: T is continuous there (the two minima dissipate equally) and its slope jumps.

Each branch's slope at H* is read from its band without differentiating solves: at fixed R_s the
envelope theorem (the band is stationary, its free end transversal) gives::

    dD/dH = int mu/mu_1 r^2 sqrt(1 + r'^2) dh  +  [mu r^2 sqrt(1 + r'^2) w] at h = H,

the second term the band's end on a loaded surface (w = h0 there; zero without a load, where the
weight vanishes at the surface, and for a cupola, which does not reach it); in a Couette cell the
slip along the cylinder adds ``R_i^2 (int mu_w dh + mu_w h0)`` above the contact.  :func:`dissipation_slope` evaluates it on the
band's dense profile; a test checks it against differences of solves.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from eulag.methods import solvers
from eulag.model import Cell, SolveError, heads
from eulag.model.results import LENGTH_UNITS, STANDARD_GRAVITY, _positive, length_unit  # noqa: F401  (re-exported)
from eulag.model.results import length_unit as length_unit_value

@dataclasses.dataclass(frozen=True)
class TorqueRow:
    """One filling height: ``H`` (the cell's unit), the least band's ``kind`` and ``torque`` (N m),
    and ``minima``: (kind, deflected, torque in N m) of every stable band, least first."""
    H: float
    kind: str
    torque: float
    minima: tuple


@dataclasses.dataclass(frozen=True)
class TorqueCurve:
    """T(H) of a cell: ``rows`` (:class:`TorqueRow`), the transition's heights ``marks`` ({name: H},
    the cell's unit), and at H* the slopes dT/dH of the branch below and above (N m per metre of
    filling, i.e. N) with their ``slope_jump``; None where the cell has no such transition.  The
    cell (``Rs`` in its unit, the load, layers, cylinder) and the material (``density`` kg/m^3,
    ``friction`` mu_1, ``length_unit`` m per unit, ``gravity`` m/s^2) are recorded."""
    rows: tuple
    marks: dict
    torque_at_H_star: Optional[float]
    slope_below: Optional[float]
    slope_above: Optional[float]
    kinds_at_H_star: Optional[tuple]
    Rs: float
    surcharge: float
    layers: tuple
    inner_radius: float
    wall_friction: Optional[float]
    density: float
    friction: float
    length_unit: float
    gravity: float
    janssen_length: Optional[float] = None

    @property
    def slope_jump(self) -> Optional[float]:
        """dT/dH just above H* minus just below (N m per metre of filling: N)."""
        if self.slope_below is None or self.slope_above is None:
            return None
        return self.slope_above - self.slope_below

    def as_dict(self) -> dict:
        return {"units": {"H": "the unit of Rs", "torque": "N m", "slope": "N m per m of filling (N)",
                          "Rs": f"{self.length_unit:g} m", "density": "kg/m^3", "gravity": "m/s^2",
                          "length_unit": "m per unit of Rs"},
                "cell": {"Rs": self.Rs, "surcharge": self.surcharge, "layers": [list(x) for x in self.layers],
                         "inner_radius": self.inner_radius, "wall_friction": self.wall_friction,
                         "janssen_length": self.janssen_length},
                "material": {"density": self.density, "friction": self.friction, "length_unit": self.length_unit,
                             "gravity": self.gravity},
                "marks": self.marks, "torque_at_H_star": self.torque_at_H_star, "kinds_at_H_star": self.kinds_at_H_star, "slope_below_H_star": self.slope_below,
                "slope_above_H_star": self.slope_above, "slope_jump": self.slope_jump,
                "rows": [{"H": r.H, "kind": r.kind, "torque": r.torque,
                          "minima": [{"kind": k, "deflected": d, "torque": t} for k, d, t in r.minima]}
                         for r in self.rows]}


def dissipation_slope(band) -> float:
    """dD/dH of the band's branch at fixed R_s (module docstring), in the cell's units cubed: read
    from the band's dense profile (a Gauss-Legendre rule on each of its intervals)."""
    cell = band.cell
    dense = band._dense()
    x, weights = np.polynomial.legendre.leggauss(8)
    v = 0.5 * (x + 1.0)
    left, dt = dense._t, dense._dt
    t = left[:, None] + dt[:, None] * v[None, :]
    r, h = (a * band.Rs for a in dense.point(t.ravel()))
    r_t, h_t = (a * band.Rs for a in dense.slope(t.ravel()))
    mu = _friction_at(cell, h)
    # d/dH of the head P(H + h0 - h) at fixed h: P'(z), 1 when hydrostatic
    rate = heads.slope(cell.head(h), cell.pressure)
    integrand = (mu * r * r * np.hypot(r_t, h_t) * rate).reshape(t.shape)
    bulk = dense._h_hi != dense._h_lo                 # a stretch is added below, with its own friction
    slope = float(np.sum(integrand[bulk] * (0.5 * dt[bulk])[:, None] * weights[None, :]))
    for seg in band.segments:                # a stretch along an interface: mu r**2 dr on its weak side
        slope += seg.mu * (seg.r_from**3 - seg.r_to**3) / 3.0 * heads.slope(cell.head(seg.height), cell.pressure)
    if band.kind == "open" and cell.surcharge > 0:
        slope += cell.mu(band.H * (1 - 1e-15)) * band.R_c**2 * cell.surcharge
    if band.kind == "wall":
        slope += _wall_slip_slope(cell, band.h_top)
    return slope


def _friction_at(cell, h):
    """mu(h)/mu_1 at heights h (an array)."""
    if not cell.layers:
        return np.ones_like(h)
    return np.vectorize(cell.mu)(h)


def _wall_slip_slope(cell, h_w):
    """d/dH at fixed contact h_w of the slip along the cylinder above it, R_i^2 int_{h_w}^{H}
    mu_wall(h) P(H - h) dh: R_i^2 (int_{h_w}^{H} mu_wall P'(H - h) dh + mu_wall(H) h0); the
    integral of P' over a layer is the rise of P across it (b - a when hydrostatic)."""
    edges = [h_w] + [h for h, _ in cell.layers if h_w < h < cell.H] + [cell.H]
    total = sum(cell.wall_mu(0.5 * (a + b)) * (cell.pressure_head(a) - cell.pressure_head(b))
                for a, b in zip(edges, edges[1:]))
    total += cell.wall_mu(cell.H) * cell.surcharge
    return cell.inner_radius ** 2 * total


def torque_curve(H, Rs: float = 1.0, *, surcharge: float = 0.0, layers=(), inner_radius: float = 0.0,
                 wall_friction: Optional[float] = None, density: float, friction: float, length_unit,
                 gravity: float = STANDARD_GRAVITY, progress=None,
                 janssen_length: Optional[float] = None) -> TorqueCurve:
    """T(H) over the filling heights ``H`` (the unit of Rs) of the cell, in N m.

    Parameters
    ----------
    H : sequence of float
        Filling heights, in the unit of Rs.
    Rs, surcharge, layers, inner_radius, wall_friction, janssen_length
        The cell, as for :func:`eulag.solve`.
    density, friction, length_unit, gravity
        As for :meth:`eulag.Band.torque`; ``length_unit`` may name a unit ('mm', 'cm', 'm', 'in', 'um').
    progress : callable, optional
        ``progress(done, total)`` after each height.
    """
    rho, mu = _positive("density", density), _positive("friction", friction)
    unit, g = length_unit_value(length_unit), _positive("gravity", gravity)
    heights = np.atleast_1d(np.asarray(H, dtype=float))
    if heights.size == 0 or not np.all(np.isfinite(heights)):
        raise ValueError("H must hold at least one finite filling height")
    layers = tuple(tuple(x) for x in layers)
    to_torque = 2.0 * math.pi * g * rho * mu * unit**4
    rows = []
    for i, height in enumerate(heights):
        cell = Cell(float(height), Rs, surcharge, tuple(x for x in layers if x[0] < height), inner_radius,
                    wall_friction, janssen_length)
        minima = [b for b in solvers.extremals(cell) if b.stable]
        if not minima:
            raise SolveError(f"no stable band in the cell {cell.describe()}")
        least = min(minima, key=lambda b: b.dissipation)
        rows.append(TorqueRow(float(height), least.kind, least.dissipation * to_torque,
                              tuple((b.kind, b.deflected, b.dissipation * to_torque) for b in minima)))
        if progress is not None:
            progress(i + 1, heights.size)
    marks, at_star, below, above, kinds = _transition(Rs, surcharge, layers, inner_radius, wall_friction, to_torque,
                                                      unit, cell.janssen_length)
    return TorqueCurve(tuple(rows), marks, at_star, below, above, kinds, float(Rs), float(surcharge), layers,
                       float(inner_radius), wall_friction, rho, mu, unit, g, cell.janssen_length)



def _transition(Rs, surcharge, layers, inner_radius, wall_friction, to_torque, unit, janssen_length=None):
    """The transition's heights, T at H* (N m), and the slopes dT/dH (N m per m) of the branches
    below and above H*, with their kinds; Nones where the cell has no such transition
    (``janssen_length`` as a cell holds it: None for the hydrostatic head)."""
    if layers:
        return {}, None, None, None, None           # a layered filling has its own events (eulag.transition)
    if janssen_length is not None and inner_radius:
        return {}, None, None, None, None           # no Janssen transition of a Couette cell (eulag.transition)
    from eulag.scenes import branches
    tr = branches.transition(Rs, surcharge, inner_radius=inner_radius, wall_friction=wall_friction,
                             janssen_length=janssen_length)
    if inner_radius:
        marks = {"H_star": tr.H_star, "H_open": tr.H_open}
        if tr.H_fold is not None:
            marks["H_fold"] = tr.H_fold
    else:
        marks = {"H1": tr.H1, "H_star": tr.H_star, "H2": tr.H2}
    pair = tuple(tr.bands_H_star)
    if len(pair) != 2:
        return marks, None, None, None, None
    lower = next(b for b in pair if b.kind == "open")          # the open band is the least below H*
    upper = next(b for b in pair if b is not lower)
    per_metre = to_torque / unit                                # dD/dH in unit**3 -> N m per m
    return (marks, 0.5 * (lower.dissipation + upper.dissipation) * to_torque,
            dissipation_slope(lower) * per_metre, dissipation_slope(upper) * per_metre, (lower.kind, upper.kind))
