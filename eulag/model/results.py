"""What a solve returns: a band (:class:`Band`, with its crossings and segments), the
method's status (:class:`Status`, :class:`MethodResult`) and what it cost (:class:`SolverStats`).

Lengths are in the units of the cell's R_s; angles in radians (the CLI prints degrees).
"""
from __future__ import annotations

import dataclasses
import enum
import math
from typing import Callable, Optional, Union

import numpy as np
from numpy.typing import ArrayLike

from eulag.model.cell import PROFILE_POINTS, Cell, check_Rs

#: The curve parameters of a band's samples (read-only: every band reads the same array).
_SAMPLE_T = np.linspace(0.0, 1.0, PROFILE_POINTS)
_SAMPLE_T.flags.writeable = False
from eulag.model.profile import Profile, read_profile


#: Standard gravity, m/s**2.
STANDARD_GRAVITY = 9.80665


def _positive(name, value):
    """A positive finite real number, or a ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a positive number, not {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, not {value!r}")
    return value


#: Metres in one unit of length, by name (the CLI's --length-unit).
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254}


def length_unit(value) -> float:
    """Metres per unit: a name of :data:`LENGTH_UNITS` or a positive number; ValueError naming ``length_unit``."""
    if isinstance(value, str):
        if value.strip() in LENGTH_UNITS:
            return LENGTH_UNITS[value.strip()]
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f"length_unit must be one of {', '.join(LENGTH_UNITS)} or metres per unit, "
                             f"not {value!r}") from None
    return _positive("length_unit", value)


def _real_array(name, x):
    """x as a float array if it holds real numbers (not strings or bools); ValueError naming ``name``."""
    arr = np.asarray(x)
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be a real number or an array of them, not {x!r}")
    return arr.astype(float, copy=False)


@dataclasses.dataclass(frozen=True)
class SolverStats:
    """What a solve cost: the method, shots (IVP integrations), RHS evaluations, wall time."""
    method: str
    shots: int
    nfev: int
    seconds: float
    cached: bool = False   # True when a stored scale-free trajectory was reused
    error_estimate: Optional[float] = None   # methods that estimate their own error say it here
    #: What the method did not search in this cell ("" when it searched every kind of band): a
    #: band it returns is then the least of those it found, a local minimum, not the least one.
    not_searched: str = ""


class Status(enum.Enum):
    """How a method call ended; each member carries its message."""
    SUCCESS = "converged"
    NO_BRANCH = "no band of this kind exists in this cell"
    NOT_CONVERGED = "did not converge"
    UNSUPPORTED = "this method does not handle this cell"


@dataclasses.dataclass(frozen=True)
class MethodResult:
    """What a method returns: a status, the bands it found (least dissipation first), what it did."""
    status: Status
    bands: tuple = ()
    message: str = ""
    stats: Optional[SolverStats] = None
    #: what a search leaves for a nearby cell's (eulag.search.candidates.SearchRecord), or None
    search: Optional[object] = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def success(self) -> bool:
        return self.status is Status.SUCCESS

    def describe(self) -> str:
        return f"{self.status.value}" + (f": {self.message}" if self.message else "")


@dataclasses.dataclass(frozen=True)
class Crossing:
    """Where a band crosses an interface: height, radius, and its angle from the vertical just
    below and just above (radians, negative when the band leans inward), with the two frictions.
    Snell's law: mu_below sin(angle_below) = mu_above sin(angle_above)."""
    height: float
    radius: float
    angle_below: float
    angle_above: float
    mu_below: float
    mu_above: float

    @property
    def snell_residual(self):
        """mu_below sin(a_below) - mu_above sin(a_above) (zero on a refracted band)."""
        return self.mu_below * math.sin(self.angle_below) - self.mu_above * math.sin(self.angle_above)

    def scaled(self, f):
        return dataclasses.replace(self, height=self.height * f, radius=self.radius * f)


@dataclasses.dataclass(frozen=True)
class Segment:
    """A stretch of band that runs along an interface (a deflected band): at ``height``, from radius
    ``r_from`` inward to ``r_to`` (0 when it runs to the axis), on the side of friction ``mu``."""
    height: float
    r_from: float
    r_to: float
    mu: float

    def scaled(self, f):
        return dataclasses.replace(self, height=self.height * f, r_from=self.r_from * f, r_to=self.r_to * f)


@dataclasses.dataclass(frozen=True)
class Band:
    """One extremal band of the cell (H, Rs).

    ``kind`` is ``'open'`` (reaches the surface at radius R_c; h_top == H),
    ``'closed'`` (a cupola on the axis at height h_top < H; R_c == 0) or, in a
    Couette cell, ``'wall'`` (ends on the inner cylinder at the contact height
    h_top, with the contact angle ``contact_angle`` from the vertical; above it
    the grains slip along the cylinder, so the surface flow is localised at
    R_c == R_i; ``dissipation`` includes that slip).
    ``deficit`` is 1 - R_c/R_s, computed without cancellation (1 for closed).
    ``morse_index`` counts the independent directions in which D decreases
    (0 for a local minimum); ``stable`` is ``morse_index == 0``.
    ``h`` and ``r`` sample the band from the bottom (R_s, 0) to its top end;
    :meth:`point` and :meth:`radius` evaluate it anywhere.  ``cell`` is the
    :class:`Cell` it belongs to.  In a layered cell ``crossings`` lists the
    interfaces the band crosses (:class:`Crossing`) and ``segments`` the
    stretches it runs along one (:class:`Segment`); a band with segments is
    ``deflected``: a constrained band (it runs along an interface, held by it), whose
    ``morse_index`` counts the negative directions of its second variation on the critical
    cone (the stretch held, its ends moving; :mod:`eulag.search.deflection`).
    """
    kind: str
    H: float
    Rs: float
    R_c: float
    h_top: float
    dissipation: float
    deficit: float
    stable: Optional[bool]
    morse_index: Optional[int]
    stats: SolverStats = dataclasses.field(repr=False, compare=False)   # cost, not physics
    # curve(t) -> (r, h) at curve parameter t in [0, 1] from the bottom, at R_s = 1.
    _curve: Callable = dataclasses.field(repr=False, compare=False)
    cell: Optional[Cell] = dataclasses.field(default=None, repr=False)
    #: Interfaces crossed, from the bottom up (layered cells).
    crossings: tuple = ()
    #: Stretches along an interface: a deflected band, constrained by the interface, not an extremal.
    segments: tuple = ()
    #: A wall band's angle from the vertical where it meets the cylinder (radians, negative: the
    #: band leans inward); cos(angle) = mu_w/mu there.  None for other kinds.
    contact_angle: Optional[float] = None
    # The samples h, r are made on first use: a solve that only needs R_c does not pay for them.
    _samples: dict = dataclasses.field(default_factory=dict, init=False, repr=False, compare=False)

    def _replaced(self, **changes):
        """A copy with other fields that leave the band itself as it is (its cell object, its stats),
        keeping what has been read of its profile."""
        band = dataclasses.replace(self, **changes)
        band._samples.update(self._samples)
        return band

    def _parts(self):
        return self._curve.parts() if hasattr(self._curve, "parts") else [(0.0, 1.0, self._curve)]

    def _dense(self):
        """The band's dense profile (:class:`eulag.model.profile.Profile`), built once from its pieces."""
        dense = self._samples.get("dense")
        if dense is None:
            dense = self._samples["dense"] = Profile(self._parts(), scale=max(1.0, self.H / self.Rs))
        return dense

    def _profile(self):
        if "h" not in self._samples:
            # the samples read off the dense profile where its pieces come as polynomials (nothing is
            # sampled to build it, and it is kept for radius() and point()); else straight from the
            # pieces, one evaluation each, which agree with the profile to its tolerance, 1e-13
            dense = self._samples.get("dense")
            if dense is None:
                dense = read_profile(self._parts(), scale=max(1.0, self.H / self.Rs))
                if dense is not None:
                    self._samples["dense"] = dense
            r, h = dense.point(_SAMPLE_T) if dense is not None else self._curve(_SAMPLE_T)
            if self.Rs != 1.0:
                r, h = r * self.Rs, h * self.Rs
            r[0], h[0] = self.Rs, 0.0
            r[-1], h[-1] = {"open": (self.R_c, self.H), "wall": (self.R_c, self.h_top)}.get(
                self.kind, (0.0, self.h_top))
            self._samples.update(h=h, r=r)
        return self._samples

    @property
    def h(self) -> np.ndarray:
        """Heights of PROFILE_POINTS samples from the bottom (0) to the top end."""
        return self._profile()["h"]

    @property
    def r(self) -> np.ndarray:
        """Radii at :attr:`h`, from R_s to R_c (open), 0 (closed) or R_i (wall)."""
        return self._profile()["r"]

    @property
    def ratio(self) -> float:
        """H/R_s."""
        return self.H / self.Rs

    def point(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(r, h) at arc-length fraction t (0 = bottom, 1 = top end), dense output."""
        return self._point(_real_array("t", t))

    def _point(self, t):
        if t.size and not (t.min() >= 0 and t.max() <= 1):      # (NaN fails it)
            raise ValueError("t must lie in [0, 1]")
        rr, hh = self._dense().point(t)
        if not t.ndim:
            return float(rr) * self.Rs, float(hh) * self.Rs
        return rr * self.Rs, hh * self.Rs

    def radius(self, h: ArrayLike) -> Union[float, np.ndarray]:
        """r at height h (0 <= h <= h_top), vectorised over heights: read from the band's dense
        profile (:mod:`eulag.model.profile`), nothing integrated again; the band is a graph r(h)
        (on a segment along an interface, the radius where the band arrives from below)."""
        return self._radius(_real_array("h", h))

    def _radius(self, h):
        if h.size and not (h.min() >= 0 and h.max() <= self.h_top * (1 + 1e-14)):    # (NaN fails it)
            raise ValueError(f"h must lie in [0, h_top={self.h_top:.12g}]")
        dense = self._dense()
        if not dense.graph:
            raise ValueError("this band is not a graph r(h); use Band.point")
        out = dense.radius(np.atleast_1d(h).ravel() / self.Rs) * self.Rs
        return out.reshape(h.shape) if h.ndim else float(out[0])

    def torque(self, density: float, friction: float, length_unit: float, gravity: float = STANDARD_GRAVITY) -> float:
        """The torque T in N m that the band transmits between the rotating and the resting part of
        the cell (what a rheometer driving the cell measures), in the narrow-band sliding model::

            T = 2 pi g rho mu_1 D length_unit^4,

        with ``D = int mu(h)/mu_1 r^2 sqrt(1 + r'^2) w(h) dh`` the band's :attr:`dissipation` (each layer's
        friction relative to the bottom layer's, the load's head in the pressure head w, in a Couette
        cell the slip along the cylinder with mu_w), in the units of the cell to the fourth power.


        Parameters
        ----------
        density : float
            The bulk density rho of the grains, kg/m**3.
        friction : float
            The bottom layer's effective friction coefficient mu_1 (the layers' mu are relative to it).
        length_unit : float
            Metres in one unit of the cell's lengths (0.001 for a cell given in millimetres).
        gravity : float
            g in m/s**2.
        """
        rho = _positive("density", density)
        mu = _positive("friction", friction)
        unit = _positive("length_unit", length_unit)
        g = _positive("gravity", gravity)
        return 2.0 * math.pi * g * rho * mu * self.dissipation * unit**4

    @property
    def deflected(self) -> bool:
        """True for a band that runs along an interface."""
        return bool(self.segments)

    @property
    def surcharge(self) -> float:
        """h0 of the band's cell."""
        return self.cell.surcharge if self.cell is not None else 0.0

    def scaled(self, Rs: float) -> Band:
        """The same band in a cell of slip radius Rs (lengths * Rs, D * Rs**4)."""
        Rs = check_Rs(Rs)
        f = Rs / self.Rs
        cell = self.cell.scaled(Rs) if self.cell is not None else None
        return dataclasses.replace(
            self, H=self.H * f, Rs=Rs, R_c=self.R_c * f, h_top=self.h_top * f,
            dissipation=self.dissipation * f**4, cell=cell,
            crossings=tuple(c.scaled(f) for c in self.crossings),
            segments=tuple(g.scaled(f) for g in self.segments))

    def summary(self) -> dict:
        """A dict of the scalar fields (for JSON and CSV): lengths in the units of R_s, D in R_s**4,
        the contact angle in radians (``contact_angle_rad``), ``seconds`` of wall time."""
        return {
            "kind": self.kind, "H": self.H, "Rs": self.Rs, "H_over_Rs": self.ratio,
            "surcharge": self.surcharge,
            "R_c": self.R_c, "h_top": self.h_top, "dissipation": self.dissipation,
            "deficit": self.deficit, "stable": self.stable, "morse_index": self.morse_index,
            "crossings": len(self.crossings), "deflected": self.deflected,
            "inner_radius": self.cell.inner_radius if self.cell is not None else 0.0,
            "janssen_length": self.cell.janssen_length if self.cell is not None else None,
            "contact_angle_rad": self.contact_angle,
            "method": self.stats.method, "not_searched": self.stats.not_searched, "shots": self.stats.shots,
            "nfev": self.stats.nfev, "seconds": self.stats.seconds,
        }
