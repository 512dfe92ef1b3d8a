"""The free ends: the series at a regular singular point, the shot from a free end to the floor.

Both free ends of a band lie where the weight vanishes (the surface of a plain cell, the axis),
so the end condition is regularity, and the band leaves the end on a power series
(:func:`regular_start`, :func:`series_point`, handed over to the ODE at :data:`SERIES_HANDOVER`).
:class:`FreeEndShot` shoots from one end (an open band's surface radius, a cupola's apex, a wall
band's contact height) down to the floor through every interface (Snell's law, the critical
angle); :func:`start_states` sets a scan's start states at once where the end needs no case of
its own.  The contact and corner angles are the junction conditions derived in
:mod:`eulag.equations.derivation`.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from eulag.equations import _rhs
from eulag.model import profile
from eulag.shots import compiled, refraction
from eulag.shots import pressure_ends
from eulag.shots.pressure_ends import PressureEnd
from eulag.shots.common import PiecewiseCurve, _LazyCurve, _StoredSteps, brentq, make_band
from eulag.shots.refraction import TINY_LOAD, foot_slope, stop_cos_and_slope
from eulag.shots.root_finding import _param_grid, bracketed_roots

#: x = w/R_c (open) or rho/u_0 (closed) where the series hands over to the ODE.
#: The 12-term series' last terms there are 5e-19 (open, radius of convergence
#: about 1.7) and 2e-19 (closed, about 3); the test suite checks the hand-over.
SERIES_HANDOVER = {"open": 0.3, "closed": 0.5}


# ----------------------------------------------------------------- series helpers

def regular_start(kind, x):
    """State (r, w, phi, D) of the scale-free regular band at series parameter x.

    open: R_c = 1, w = x, tangent pointing down.  closed: u_0 = 1 (the head
    at the apex), radius r = x, tangent pointing outward and down.
    """
    if kind == "open":
        delta, slope, diss = _rhs.open_series(x)
        return np.array([1.0 + delta, x, math.atan2(-1.0, slope), diss])
    delta, slope, diss = _rhs.closed_series(x)
    return np.array([x, 1.0 + delta, math.atan2(-slope, 1.0), diss])


def series_point(kind, x):
    """Scale-free (r, w) of the regular band at series parameter x (vectorised)."""
    x = np.asarray(x, dtype=float)
    delta = (_rhs.open_series_shape if kind == "open" else _rhs.closed_series_shape)(x)
    return (1.0 + delta, x) if kind == "open" else (x, 1.0 + delta)


#: A shared series piece serves bands scaled by at most this: its quintics, made to a tenth of the
#: profile's tolerance, then stay within the tolerance (a larger scale samples its own piece).
SHARED_SERIES_SCALE = 10.0
#: Its grid: twice a band's own, so that a band whose series is only the part next to its end
#: (handed over nearer the end) still reads it finely: the apex of a cupola, where r(h) turns,
#: amplifies every error in h (at H = 3 r within 1.1e-12 of the series up to 1e-5 h_top below the
#: apex; 1.0e-11 on a band's own 64, 1.05e-12 on 256).
SHARED_SERIES_INTERVALS = 128


class _SeriesPiece:
    """tau -> (r, h) along the scale-free series from x_from to x_to, scaled by lam, h = top - w.

    The series from the hand-over to the free end is the same piece of every band of a kind, up to
    its scale and height, so its dense profile is made once per process (:func:`_unit_series`) and
    each band reads it scaled (``intervals``): no band samples it again."""

    def __init__(self, kind, x_from, x_to, lam, top):
        self.kind, self.x_from, self.x_to, self.lam, self.top = kind, x_from, x_to, lam, top

    def __call__(self, tau):
        r_u, w_u = series_point(self.kind, self.x_from + (self.x_to - self.x_from) * np.asarray(tau))
        return self.lam * r_u, self.top - self.lam * w_u

    @property
    def intervals(self):
        """(start, length, coefficients (2, 6, intervals): r's and h's) of the shared piece's quintics,
        scaled to this band (:class:`eulag.model.profile.Profile` reads them), or None where the piece
        is not the shared one (it is then sampled)."""
        handover = SERIES_HANDOVER[self.kind]
        if not (self.x_to == 0.0 and 0.0 < self.x_from <= handover and 0.0 < self.lam <= SHARED_SERIES_SCALE):
            return None
        left, step, rows = _unit_series(self.kind)
        if self.x_from < handover:                    # a hand-over nearer the end: the shared piece's part
            left, step, rows = profile.tail(left, step, rows, 1.0 - self.x_from / handover)
            rows *= self.lam                          # (the tail's own copy)
        else:
            rows = self.lam * rows
        rows[1, 0] += self.top
        return left, step, rows


@functools.lru_cache(maxsize=None)
def _unit_series(kind):
    """The quintics of the series piece from the hand-over to the free end at lam = 1, top = 0, to a
    tenth of the profile's tolerance (read-only): starts, lengths, coefficients (2, 6, intervals)."""
    left, step, rows, _, _, _ = profile.sampled_intervals(
        _SeriesPiece(kind, SERIES_HANDOVER[kind], 0.0, 1.0, 0.0), 1.0 / SHARED_SERIES_SCALE,
        SHARED_SERIES_INTERVALS)
    for a in (left, step, rows):
        a.flags.writeable = False
    return left, step, rows


def _series_piece(kind, x_from, x_to, lam, top):
    """(r, h) along the scale-free series from x_from to x_to, scaled by lam, h = top - w."""
    return _SeriesPiece(kind, x_from, x_to, lam, top)


# ----------------------------------------------------------------- free-end shots (any cell)

@dataclasses.dataclass
class FreeEndShot:
    """The band of ``cell`` that leaves its free end with ``param``, down to the floor.

    ``param`` is R_c (open), h_top (closed) or the contact height h_w on a Couette cell's
    cylinder (wall: the band leaves (R_i, h_w) at the junction angle, and its D includes the
    slip along the cylinder above), at R_s = 1.  ``ended`` is
    'foot' when the band reached h = 0, otherwise where it went astray
    ('axis', 'surface', 'lost', in a layered cell 'critical'; 'interface' when
    stopped at ``stop_at``, where ``residual`` is cos(phi) and ``slope`` its
    derivative).  In a layered cell the shot refracts at every interface
    (:func:`eulag.shots.refraction.descend`) and ``crossings`` lists them.  At the foot: ``residual`` = r - 1,
    ``slope`` = d residual / d param, ``morse_index`` = zeros of the Jacobi
    field's normal part strictly between the free end and the foot.
    """
    cell: object
    kind: str
    param: float
    rtol: float
    to_radius: bool = False       # stop where r = R_s instead of at the floor (branches at fixed load)
    dense: bool = True            # keep the dense output (the band's profile); Newton iterates need not
    ended: str = "lost"
    residual: float = math.nan
    slope: float = math.nan
    morse_index: int = -1
    dissipation: float = math.nan
    foot_head: float = math.nan
    nfev: int = 0
    descent: object = None        # the refraction.Descent of the shot (None when it is all series)
    s_foot: float = 0.0
    pieces_top: tuple = ()

    crossings: tuple = ()         # interfaces crossed, from the bottom up (layered cells)
    stop_at: object = None        # w of an interface to stop at: the top piece of a deflected band
    integrate: bool = True        # False: only set ``y0``, the start below the free end (a batched scan)
    y0: object = None
    # a wall band pinned where an interface meets the cylinder (param = the interface's height):
    # the descending tangent angle there, the shot starting in the layer below (of mu ``mu_start``)
    contact_phi: object = None
    mu_start: object = None

    def __post_init__(self):
        cell, kind, param = self.cell, self.kind, self.param
        corners = refraction.interfaces(cell)
        h0 = cell.surcharge
        top, bottom = cell.H + h0, cell.H + h0           # w at h = 0 is H + h0
        self.bottom = bottom
        if kind == "wall":                                 # the contact (R_i, h_w) on the cylinder
            if not 0.0 < param < cell.H:
                self.ended = "surface"
                return
            # the junction angle (derivation.wall_contact_condition): the descending tangent has
            # vertical component mu_wall/mu; d/d(h_w) moves the start up the wall (dw = -1)
            if self.contact_phi is None:
                y0 = [cell.inner_radius, top - param, -math.asin(contact_cos(cell, param)), 0.0, 0.0, -1.0, 0.0]
            else:                                          # pinned at a corner: the family is in the angle
                y0 = [cell.inner_radius, top - param, self.contact_phi, 0.0, 0.0, 0.0, 1.0]
            self.pieces_top = ()
        elif kind == "open":
            if h0 > TINY_LOAD:                             # regular end: r = R_c, r'(H) = 0
                y0 = surface_start(param, h0)
                self.pieces_top = ()
            elif not cell.is_hydrostatic:                      # singular end: this cell's own series
                try:
                    end = PressureEnd(cell, "open", param, limit_w=0.5 * corners[0][0] if corners else bottom)
                except ArithmeticError:
                    self.ended = "lost"
                    return
                y0 = end.state
                self.pieces_top = ((end.length, end.piece),)
            else:                                          # singular end: the regular series
                x0 = SERIES_HANDOVER["open"]
                if corners:                                # hand over above the first interface
                    x0 = min(x0, 0.5 * corners[0][0] / param)
                if x0 * param >= bottom:                   # the whole band is series
                    return self._series_only(bottom / param)
                st = regular_start("open", x0)
                y0 = [param * st[0], param * st[1], st[2], param**4 * st[3], st[0], st[1], 0.0]
                self.pieces_top = ((x0 * param, _series_piece("open", x0, 0.0, param, top)),)
        else:
            u0 = top - param                               # head at the apex
            if h0 * (1 - 1e-12) <= u0 < h0:
                u0 = h0                                    # the junction, up to rounding in H + h0 - h_top
            if u0 < h0 or u0 <= 0 or param <= 0:
                self.ended = "surface"                     # apex above the surface or below the floor
                return
            below = [iface[0] for iface in corners if iface[0] > u0]
            if not cell.is_hydrostatic:                    # the apex series of this cell's pressure
                try:
                    end = PressureEnd(cell, "closed", param, limit_w=below[0] if below else bottom,
                                     limit_r=1.0 if self.to_radius else math.inf)
                except ArithmeticError:                    # the apex lies on the floor or an interface
                    self.ended = "lost"
                    return
                self.y0 = y0 = end.state
                self.pieces_top = ((end.length, end.piece),)
                if self.integrate:
                    self._integrate(y0)
                return
            x0 = SERIES_HANDOVER["closed"]
            if below and u0 * (1 + _rhs.closed_series(x0)[0]) >= below[0]:
                # the series must end above the first interface below the apex
                gap = 0.5 * (below[0] / u0 - 1.0)
                x0 = _series_reaching(gap, x0)
            st = regular_start("closed", x0)
            if self.to_radius and x0 * u0 >= 1.0:          # r = R_s on the series
                return self._series_only(1.0 / u0)
            if not self.to_radius and not below and u0 * st[1] >= bottom:   # the foot lies on the series
                # the floor is where (u - u_0)/u_0 = h_top/u_0 (no cancellation in bottom/u_0 - 1)
                return self._series_only(_series_reaching(param / u0, x0))
            # d/d(h_top) = -d/d(u0); the family is the dilation of the scale-free cupola
            y0 = apex_start(u0, st)
            self.pieces_top = ((x0 * u0, _series_piece("closed", x0, 0.0, u0, top)),)
        self.y0 = y0
        if self.integrate:
            self._integrate(y0)

    def _series_only(self, x):
        """A band that is all series (tiny H over a large R_c, or a cupola reaching the floor on it)."""
        cell, kind = self.cell, self.kind
        if kind == "open":
            delta, slope, diss = _rhs.open_series(x)
            r_foot = self.param * (1 + delta)
            self.residual, self.ended = r_foot - 1.0, "foot"
            # dilation: d r_foot / d R_c at fixed w = r_foot/R_c - slope * w / R_c
            self.slope = (1 + delta) - slope * x
            self.dissipation = diss * self.param**4
            self.morse_index = 0
            self.pieces_top = ((1.0, _series_piece("open", x, 0.0, self.param, cell.H + cell.surcharge)),)
        else:
            u0 = cell.H + cell.surcharge - self.param
            delta, slope, diss = _rhs.closed_series(x)
            self.residual, self.ended = u0 * x - 1.0, "foot"
            self.foot_head = u0 * (1.0 + delta)
            if self.to_radius:     # d(head at r = 1)/d(h_top) = -d/du0 [u0 (1 + delta(1/u0))]
                self.slope = -((1.0 + delta) - slope * x)
            else:                  # at fixed w = u0 (1 + delta(x)): dx/du0 = -(1 + delta)/(u0 slope)
                self.slope = -(x - (1.0 + delta) / slope) if slope else math.nan
            self.dissipation = diss * u0**4
            self.morse_index = 0
            self.pieces_top = ((1.0, _series_piece("closed", x, 0.0, u0, cell.H + cell.surcharge)),)
        return None

    def _integrate(self, y0):
        """Shoot down to the floor (or to r = R_s), refracting at any interface on the way."""
        descent = refraction.descend(self.cell, y0, self.rtol, dense=self.dense, to_radius=self.to_radius,
                                     stop_at=self.stop_at, mu_start=self.mu_start)
        self.nfev, self.descent = descent.nfev, descent
        self.crossings = tuple(reversed(descent.crossings))
        slip = self.cell.wall_cost(self.param) if self.kind == "wall" else 0.0
        if descent.ended == "stopped":
            # residual: cos(phi) on the interface (the deflection sets it); slope along the family
            self.ended, self.s_foot = "interface", descent.s_end
            self.residual, self.slope = (float(v) for v in stop_cos_and_slope(descent.y, self.cell.pressure))
            self.morse_index = descent.morse_sign_changes()
            self.dissipation = descent.dissipation + slip
            return
        if descent.ended != "foot":
            self.ended = descent.ended
            return
        y = descent.y
        self.ended, self.s_foot = "foot", descent.s_end
        self.residual, self.foot_head = y[0] - 1.0, y[1]
        # d(foot)/d(param): of the radius at fixed head, or of the head at fixed radius
        self.slope = float(foot_slope(y, self.to_radius))
        self.morse_index = descent.morse_sign_changes()
        self.dissipation = descent.dissipation + slip

    def band(self, stats):
        """The Band (valid only when ended == 'foot' with residual ~ 0)."""
        cell, kind = self.cell, self.kind
        top_h = cell.H + cell.surcharge
        if self.descent is not None and not self.dense and self.descent.trace is None:
            # shot again, densely, when first drawn (a compiled shot kept its steps: read from them)
            curve = _LazyCurve(lambda: dataclasses.replace(self, dense=True).band(stats)._curve)
        else:
            descent, pieces_top = self.descent, list(self.pieces_top)
            curve = _StoredSteps(lambda: PiecewiseCurve(
                (refraction.stage_pieces(descent, top_h) if descent is not None else []) + pieces_top))
        if kind == "open":
            R_c, h_top, deficit = self.param, cell.H, 1.0 - self.param
        elif kind == "wall":
            R_c, h_top, deficit = cell.inner_radius, self.param, 1.0 - cell.inner_radius
        else:
            R_c, h_top, deficit = 0.0, self.param, 1.0
        band = make_band(cell, kind, R_c, h_top, self.dissipation, deficit, self.morse_index, curve, stats)
        if kind == "wall":
            angle = (contact_angle(cell, self.param) if self.contact_phi is None
                     else refraction.angle_from_vertical(self.contact_phi))
            band = dataclasses.replace(band, contact_angle=angle)
            if self.contact_phi is not None:       # a minimiser at a kink of the slip cost, not an extremal
                band = dataclasses.replace(band, morse_index=None, stable=None)
        return dataclasses.replace(band, crossings=self.crossings) if self.crossings else band


#: The scale-free cupola's state where its series hands over (read-only: shared by every scan).
CUPOLA_HANDOVER = regular_start("closed", SERIES_HANDOVER["closed"])
CUPOLA_HANDOVER.flags.writeable = False


def surface_start(R_c, h0):
    """The regular open end on a loaded surface: (R_c, w = h0), vertical (r' = 0, phi = -pi/2), D = 0,
    with the family's Jacobi field d/dR_c = (1, 0, 0) and its normal part 0."""
    return [R_c, h0, -math.pi / 2, 0.0, 1.0, 0.0, 0.0]


def apex_start(u0, st):
    """A cupola's start on the apex series at head u0, ``st`` = regular_start('closed', x0): the
    dilation of the scale-free cupola, and d/dh_top = -d/du0 its Jacobi field."""
    return [u0 * st[0], u0 * st[1], st[2], u0**4 * st[3], -st[0], -st[1], 0.0]


def start_states(cell, kind, params):
    """The start states ``FreeEndShot(cell, kind, p, integrate=False).y0`` of a scan's free ends,
    without a shot object each, where the end needs no case of its own: a loaded surface's regular
    open end, an unloaded one on the regular series, a wall band's contact inside the cell's
    height, and a cupola whose series hands over above the floor (at :data:`SERIES_HANDOVER`, or
    shortened to end above the first interface below its apex).  [(param, y0 or None where
    FreeEndShot must decide)], in the params' order."""
    h0, top = cell.surcharge, cell.H + cell.surcharge
    if kind == "open" and h0 > TINY_LOAD:
        return [(float(p), surface_start(float(p), h0)) for p in params]
    if kind == "open" and cell.is_hydrostatic:     # the regular series, handed over above the first interface
        heads = [iface[0] for iface in refraction.interfaces(cell)]
        out = []
        for p in params:
            p = float(p)
            x0 = min(SERIES_HANDOVER["open"], 0.5 * heads[0] / p) if heads else SERIES_HANDOVER["open"]
            if x0 * p >= top:                      # all series: FreeEndShot answers it
                out.append((p, None))
                continue
            st = regular_start("open", x0)
            out.append((p, [p * st[0], p * st[1], st[2], p**4 * st[3], st[0], st[1], 0.0]))
        return out
    if kind == "wall":                     # FreeEndShot's contact on the cylinder at the junction angle
        return [(float(p), [cell.inner_radius, top - float(p), -math.asin(contact_cos(cell, float(p))), 0.0, 0.0,
                            -1.0, 0.0] if 0.0 < p < cell.H else None) for p in params]
    if cell.has_janssen and cell.pressure_law is None and kind in ("open", "closed"):
        return _janssen_starts(cell, kind, params)
    if kind != "closed" or not cell.is_hydrostatic:   # a law's series: FreeEndShot's, end by end
        return [(float(p), None) for p in params]
    st = CUPOLA_HANDOVER
    heads = [iface[0] for iface in refraction.interfaces(cell)]
    if len(params) >= COMPILED_CUPOLAS and compiled.enabled():     # the same operations, compiled
        states, decided = compiled.cupola_starts(params, heads, top, h0, SERIES_HANDOVER["closed"], st)
        return [(float(p), states[j].tolist() if decided[j] == 0 else None) if decided[j] != 2
                else _cupola_start(float(p), top, h0, heads, st) for j, p in enumerate(params)]
    return [_cupola_start(float(p), top, h0, heads, st) for p in params]


#: From this many cupolas on, start_states sets them in compiled code (fewer: a kernel call costs more).
COMPILED_CUPOLAS = 4


def _cupola_start(p, top, h0, heads, st):
    """(p, y0 or None) of one cupola in start_states, apex h_top = p."""
    u0 = top - p
    below = next((w for w in heads if w > u0), None)
    if not (u0 >= h0 and u0 > 0 and p > 0) or (below is None and u0 * st[1] >= top):
        return p, None                       # the junction, astray, all series
    if below is not None and u0 * st[1] >= below:
        # the series ends above the first interface below the apex, as FreeEndShot ends it
        x0 = _series_reaching(0.5 * (below / u0 - 1.0), SERIES_HANDOVER["closed"])
        return p, apex_start(u0, regular_start("closed", x0))
    return p, apex_start(u0, st)


def _janssen_starts(cell, kind, params):
    """start_states under Janssen's head: each end's series (:class:`PressureEnd`), all of a scan's
    at once (:func:`eulag.shots.pressure_ends.janssen_scan_states`; the same to rounding); None
    where FreeEndShot decides (an apex above the load or next to it, no handover)."""
    h0, top = cell.surcharge, cell.H + cell.surcharge
    params = np.asarray(params, dtype=float).ravel()
    heads_w = np.array([iface[0] for iface in refraction.interfaces(cell)] + [top])
    if kind == "open":                              # FreeEndShot's limit: half the first interface's head
        use = np.full(params.size, True)
        limits = np.full(params.size, 0.5 * heads_w[0] if heads_w.size > 1 else top)
    else:
        u0 = top - params
        use = (u0 >= h0) & (u0 > 0) & (params > 0)      # FreeEndShot's own cases left to it
        # the series ends above the first interface below the apex (the floor's head if none)
        limits = heads_w[np.minimum(np.searchsorted(heads_w, u0, side="right"), heads_w.size - 1)]
    out = [(p, None) for p in params.tolist()]
    idx = np.nonzero(use)[0]
    if idx.size:
        states, ok = pressure_ends.janssen_scan_states(cell, kind, params[idx], limits[idx])
        for j, row, good in zip(idx.tolist(), states.tolist(), ok.tolist()):
            if good:
                out[j] = (out[j][0], row)
    return out


def cupola_on_series(cell, h_top):
    """(residual, slope) of ``FreeEndShot(cell, 'closed', h_top)`` where the whole cupola is series
    down to the floor (its apex below every interface, within the series' reach of the floor), at
    once and without the object; None where it is not (or the cell's pressure is not hydrostatic)."""
    h0, top = cell.surcharge, cell.H + cell.surcharge
    u0 = top - h_top
    if not cell.is_hydrostatic or not (u0 >= h0 and u0 > 0 and h_top > 0):
        return None
    if any(iface[0] > u0 for iface in refraction.interfaces(cell)):
        return None
    x0 = SERIES_HANDOVER["closed"]
    if not u0 * CUPOLA_HANDOVER[1] >= top:
        return None
    # as FreeEndShot._series_only: the floor is where (u - u_0)/u_0 = h_top/u_0
    x = _series_reaching(h_top / u0, x0)
    delta, slope, _ = _rhs.closed_series(x)
    return u0 * x - 1.0, (-(x - (1.0 + delta) / slope) if slope else math.nan)


def cupolas_on_series(cell, params):
    """[(h_top, (residual, slope) or None)]: :func:`cupola_on_series` of each apex in ``params``, in
    their order, compiled from :data:`COMPILED_CUPOLAS` apexes on (the same bits; where the series'
    end needs brentq, Python's answer)."""
    params = [float(p) for p in params]
    if len(params) < COMPILED_CUPOLAS or not compiled.enabled() or not cell.is_hydrostatic:
        return [(p, cupola_on_series(cell, p)) for p in params]
    h0, top = cell.surcharge, cell.H + cell.surcharge
    rows, decided = compiled.cupolas_on_series(params, [iface[0] for iface in refraction.interfaces(cell)], top, h0,
                                               SERIES_HANDOVER["closed"], CUPOLA_HANDOVER[1])
    return [(p, (float(rows[j, 0]), float(rows[j, 1])) if decided[j] == 0 else
             (cupola_on_series(cell, p) if decided[j] == 2 else None)) for j, p in enumerate(params)]


def contact_cos(cell, h_w):
    """The vertical component of a wall band's tangent at a contact at height h_w: mu_wall/mu
    (:func:`eulag.equations.derivation.wall_contact_condition`), 1 where the wall is as rough as the layer."""
    return cell.wall_mu(h_w) / cell.mu(h_w)


def contact_angle(cell, h_w):
    """A wall band's angle from the vertical at its contact, negative (it leans inward)."""
    return -math.acos(contact_cos(cell, h_w))


def corner_angles(cell, h_k, mu_below, mu_above):
    """The descending tangent angles phi (an interval, or None) of a wall band pinned where the
    interface h_k meets the cylinder, arriving from the layer below.

    The contact height's reduced cost Phi(h_w) (the best band to (R_i, h_w) plus the slip) has a
    kink there; it is a local minimum when Phi' <= 0 below and >= 0 above, i.e. when the
    tangent's vertical component c below satisfies mu_b c <= mu_wall_below (the junction of the
    layer below, c1) and, refracted into the layer above by Snell's law, mu_a c_a >= mu_wall_above
    (c >= c2).  The interval is (c2, c1) when c2 < c1, as angles phi = -asin(c)."""
    c1 = min(cell.wall_friction, mu_below) / mu_below
    c_a = min(cell.wall_friction, mu_above) / mu_above
    s2 = min(1.0, mu_above * math.sqrt(max(0.0, 1.0 - c_a * c_a)) / mu_below)
    c2 = math.sqrt(max(0.0, 1.0 - s2 * s2))
    if not c2 < c1:
        return None
    return -math.asin(c1), -math.asin(c2)


def _series_reaching(gap, x_max):
    """The x in (0, x_max] where the apex series' (u - u_0)/u_0 reaches ``gap``: Newton from its
    leading order x**2/6 (delta is increasing there, and du/drho its derivative), brentq where
    Newton does not settle inside the range."""
    x = min(math.sqrt(6.0 * gap), x_max)
    for _ in range(8):
        delta, slope, _ = _rhs.closed_series(x)
        new = x - (delta - gap) / slope if slope > 0 else math.nan
        if not 0.0 < new <= x_max:
            break
        if abs(new - x) <= 4e-16 * new:
            return new
        x = new
    return brentq(lambda x: _rhs.closed_series(x)[0] - gap, 0.0, x_max, xtol=1e-300, rtol=1e-15)


def free_end_index(cell, kind, param, rtol=1e-11):
    """Morse index of the band of ``kind`` with free-end parameter ``param`` (the Jacobi field's zeros)."""
    shot = FreeEndShot(cell, kind, param, rtol)
    return shot.morse_index if shot.ended == "foot" else None


class _RootFinder:
    """Roots of the foot residual F(param) = r_foot - R_s along one kind's free-end family."""

    scan_rtol = 1e-7           # brackets need only signs

    def __init__(self, cell, kind, rtol):
        self.cell, self.kind, self.rtol = cell, kind, rtol
        self.shots = self.nfev = 0

    def shoot(self, param, loose=False):
        # no dense output: a band's profile is shot again, densely, when first drawn
        shot = FreeEndShot(self.cell, self.kind, float(param), self.scan_rtol if loose else self.rtol,
                           dense=False)
        return self.count(shot)

    def count(self, shot):
        """Count a shot made for this search (in the band's stats)."""
        self.shots += 1
        self.nfev += shot.nfev
        return shot

    def count_many(self, shots, nfev):
        """Count ``shots`` shots made together, with their ``nfev`` evaluations."""
        self.shots += shots
        self.nfev += nfev

    def newton(self, guess, iterations=8):
        """Plain Newton from a guess (shots without dense output); the converged shot, or None."""
        t = guess
        for _ in range(iterations):
            shot = FreeEndShot(self.cell, self.kind, float(t), self.rtol, dense=False)
            self.shots += 1
            self.nfev += shot.nfev
            if shot.ended != "foot" or not shot.slope:
                return None
            new = t - shot.residual / shot.slope
            if not 0 < new < (1.0 if self.kind == "open" else self.cell.H):
                return None
            if abs(new - t) <= 1e-13 * max(1.0, abs(t)):     # the band is then good to ~1e-13
                return shot
            t = new
        return None

    def scan(self, n=80, uniform=0, edges=0):
        """Every root the scan brackets (:func:`bracketed_roots` over the free-end parameter)."""
        return bracketed_roots(self.shoot, _param_grid(self.kind, self.cell, n, uniform), edges=edges)
