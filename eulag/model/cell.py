"""The cell: what a split-bottom cell is, and how every input is checked.

A split-bottom cell is filled to height H over a disk of radius R_s, perhaps
under a surcharge P0 = rho g h0 on its surface and with horizontal layers of
different friction.  A narrow shear band r(h) from (R_s, 0) makes stationary

    D[r] = integral mu(h) r^2 sqrt(1 + r'^2) (H + h0 - h) dh

(Coulomb friction under hydrostatic pressure; :mod:`eulag.equations.derivation` holds
the equations).  D scales as lambda**4 when every length scales by lambda, so
a band depends only on the cell's lengths in units of R_s: solvers work on
:meth:`Cell.unit` (R_s = 1) and :meth:`Band.scaled` restores units.

A split-bottom *Couette* cell adds a still inner cylinder r = R_i < R_s with
wall friction mu_w: a band may end on it at a contact height h_w, above which
the grains slip along the cylinder at the cost

    D_wall = R_i**2 integral_{h_w}^{H} min(mu_w, mu(h)) (H + h0 - h) dh

(where mu_w exceeds the layer's mu the grains shear beside the wall instead).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from typing import Any, Optional

from eulag.model import heads

#: The largest inner cylinder, as a fraction of R_s (transitions and diagrams are tested up to it).
INNER_RADIUS_MAX = 0.95
#: H/R_s range over which eulag's answers are tested against the reference.
RATIO_MIN, RATIO_MAX = 1e-3, 100.0
#: Largest surcharge h0/R_s accepted (the tests cover 0 <= h0/R_s <= 2).
SURCHARGE_MAX = 10.0
#: Most layers a cell may have (a solve's cost grows about linearly with them: 6 s at 50 on this machine).
LAYERS_MAX = 100
#: Janssen lengths lambda/R_s accepted (the bands are checked against an independent minimiser
#: from lambda/R_s = 0.25 up; inf, or None, is the hydrostatic head).
JANSSEN_MIN, JANSSEN_MAX = 0.25, 1e4
#: R_s range for which D ~ R_s**4 stays a normal float.
RS_MIN, RS_MAX = 1e-75, 1e75

#: The corner cone r = sqrt(2) (H - h): the band that ends exactly at (0, H).
CORNER_RATIO = 1 / math.sqrt(2)

#: Samples in Band.h / Band.r.
PROFILE_POINTS = 241


class IncompleteSearchWarning(UserWarning):
    """A method that cannot see every kind of band in the cell answered: its least band is the
    least of those it found (``SolverStats.not_searched`` says what it left out)."""


class SolveError(RuntimeError):
    """A solve did not converge; the message says what was tried."""


def real_number(name, value):
    """``value`` as a float if it is one real scalar: a Python or numpy number or a 0-d numeric numpy
    array; a ValueError naming ``name`` for a string, a bool, a container or anything else."""
    if hasattr(value, "ndim") and hasattr(value, "dtype") and getattr(value, "ndim", None) == 0 \
            and value.dtype.kind in "iuf":
        value = value.item()                          # a 0-d array or a numpy scalar
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, not {value!r}")
    return float(value)


def check_positive(name, value):
    """Return value as a finite positive float, or raise ValueError naming the argument."""
    value = real_number(name, value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, not {value!r}")
    if value <= 0:
        raise ValueError(f"{name} must be positive, not {value!r}")
    return value


def check_Rs(Rs):
    """A slip radius for which D ~ Rs**4 is representable."""
    Rs = check_positive("Rs", Rs)
    if not RS_MIN <= Rs <= RS_MAX:
        raise ValueError(f"Rs must lie in [{RS_MIN:.12g}, {RS_MAX:.12g}] so that D ~ Rs**4 is a "
                         f"representable number, not {Rs!r}")
    return Rs


def check_surcharge(surcharge, Rs=1.0):
    """h0 = P0/(rho g) >= 0, finite, and h0/Rs <= SURCHARGE_MAX."""
    h0 = real_number("surcharge", surcharge)
    if not math.isfinite(h0) or h0 < 0:
        raise ValueError(f"surcharge must be a finite length >= 0, not {surcharge!r}")
    if h0 / Rs > SURCHARGE_MAX:
        raise ValueError(f"surcharge/Rs = {h0 / Rs:.12g} is outside the supported range "
                         f"[0, {SURCHARGE_MAX:.12g}]")
    return h0


def check_wall(inner_radius, wall_friction, Rs):
    """R_i in [0, R_s) and, with R_i > 0, a finite wall friction mu_w > 0 (given only with R_i)."""
    R_i = real_number("inner_radius", inner_radius)
    if not math.isfinite(R_i) or R_i < 0:
        raise ValueError(f"inner_radius must be a finite length >= 0, not {inner_radius!r}")
    if R_i >= Rs:
        raise ValueError(f"inner_radius must be smaller than Rs = {Rs:.12g}, not {inner_radius!r}")
    if R_i > INNER_RADIUS_MAX * Rs:
        # the open band that touches so close a cylinder does so on its free-end series, before the
        # shots start, and the Couette transition's touching height is then not found
        raise ValueError(f"inner_radius/Rs = {R_i / Rs:.12g} is outside the supported range "
                         f"[0, {INNER_RADIUS_MAX:g}]")
    if R_i == 0.0:
        if wall_friction is not None:
            raise ValueError(f"wall_friction = {wall_friction!r} was given without an inner_radius "
                             "(there is no wall)")
        return 0.0, None
    if wall_friction is None:
        raise ValueError("wall_friction is required with an inner_radius (mu_w relative to the "
                         "bottom layer's friction 1)")
    mu_w = real_number("wall_friction", wall_friction)
    if not math.isfinite(mu_w) or mu_w <= 0:
        # mu_w -> 0 is a limit, not a cell: the band would meet a frictionless wall horizontally,
        # where its contact condition (tangent's vertical component mu_w/mu) leaves no shot to start
        raise ValueError(f"wall_friction must be a finite mu_w > 0 (mu_w = 0, a frictionless wall, is the limit "
                         f"the bands approach as mu_w -> 0, not a cell eulag solves), not {wall_friction!r}")
    return R_i, mu_w


def check_janssen(janssen_length, Rs):
    """lambda (None or inf: hydrostatic, returned as None), finite lambda/Rs in [JANSSEN_MIN, JANSSEN_MAX]."""
    if janssen_length is None:
        return None
    lam = real_number("janssen_length", janssen_length)
    if lam == math.inf:
        return None
    if not math.isfinite(lam) or lam <= 0:
        raise ValueError(f"janssen_length must be a length > 0 (inf: hydrostatic), not {janssen_length!r}")
    if not JANSSEN_MIN <= lam / Rs <= JANSSEN_MAX:
        raise ValueError(f"janssen_length/Rs = {lam / Rs:.12g} is outside the supported range "
                         f"[{JANSSEN_MIN:g}, {JANSSEN_MAX:g}] (inf, the default, is the hydrostatic head)")
    return lam


def check_layers(layers, H):
    """A tuple of (height, mu) pairs, heights strictly increasing inside (0, H), mu finite > 0."""
    if isinstance(layers, (set, frozenset, dict, str, bytes)):
        raise ValueError(f"layers must be an ordered sequence of (height, mu) pairs, not {layers!r}")
    try:
        pairs = tuple(tuple(layer) for layer in layers)
    except TypeError:
        raise ValueError(f"layers must be a sequence of (height, mu) pairs, not {layers!r}") from None
    if len(pairs) > LAYERS_MAX:
        raise ValueError(f"layers: at most {LAYERS_MAX} layers are supported, not {len(pairs)}")
    out, last = [], 0.0
    for i, pair in enumerate(pairs):
        if len(pair) != 2:
            raise ValueError(f"layers[{i}] must be a (height, mu) pair, not {pair!r}")
        height, friction = pair
        for what, v in (("height", height), ("mu", friction)):
            try:
                ok = math.isfinite(real_number(what, v))
            except ValueError:
                ok = False
            if not ok:
                raise ValueError(f"layers[{i}]: {what} must be a finite real number, not {v!r}")
        height, friction = real_number("height", height), real_number("mu", friction)
        if not last < height < H:
            raise ValueError(f"layers[{i}]: heights must increase strictly inside (0, H={H:.12g}); "
                             f"got {height:.12g} after {last:.12g}")
        if friction <= 0:
            raise ValueError(f"layers[{i}]: mu must be > 0, not {friction:.12g}")
        out.append((height, friction))
        last = height
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class Cell:
    """A split-bottom cell: the problem that every method solves.

    Parameters
    ----------
    H : float
        Filling height; 1e-3 <= H/Rs <= 100.
    Rs : float
        Radius of the resting disk.
    surcharge : float
        h0 = P0/(rho g), the surcharge pressure as a head of grains, >= 0.
    layers : tuple of (height, mu)
        From ``height`` upward the friction coefficient is ``mu``, relative to
        the bottom layer's 1.  Heights strictly increasing inside (0, H).
    inner_radius : float
        R_i of a still inner cylinder (a split-bottom Couette cell), 0 <= R_i < Rs;
        0 (the default) is the disk geometry.
    wall_friction : float
        mu_w, the friction of the grains on the cylinder relative to the bottom
        layer's 1; required with ``inner_radius`` > 0, and only then.
    janssen_length : float, optional
        lambda of Janssen's pressure p = rho g [lambda + (h0 - lambda) exp(-(H - h)/lambda)], a
        length in the unit of Rs (lambda = R_w/(2 K mu_wall) for a container of radius R_w);
        None or inf (the default) is the hydrostatic pressure rho g (H + h0 - h).

    Notes
    -----
    All input checks live here: bad input raises ValueError naming the
    argument.  The cell knows its symmetry (:attr:`scale_free`): D scales as
    ``lambda**4`` under a common dilation of every length, so bands depend only on
    :meth:`unit`; the plain cell then depends on H/Rs alone.
    """
    H: float
    Rs: float = 1.0
    surcharge: float = 0.0
    layers: tuple = ()
    inner_radius: float = 0.0
    wall_friction: Optional[float] = None
    janssen_length: Optional[float] = None
    pressure_law: Optional[Any] = None      # eulag.equations.user_pressure.UserPressure

    def __post_init__(self):
        H = check_positive("H", self.H)
        Rs = check_Rs(self.Rs)
        ratio = H / Rs
        if not RATIO_MIN <= ratio <= RATIO_MAX:
            raise ValueError(
                f"H/Rs = {ratio:.12g} is outside the supported range "
                f"[{RATIO_MIN:.12g}, {RATIO_MAX:.12g}] (H={H:.12g}, Rs={Rs:.12g})")
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "Rs", Rs)
        object.__setattr__(self, "surcharge", check_surcharge(self.surcharge, Rs))
        object.__setattr__(self, "layers", check_layers(self.layers, H))
        R_i, mu_w = check_wall(self.inner_radius, self.wall_friction, Rs)
        object.__setattr__(self, "inner_radius", R_i)
        object.__setattr__(self, "wall_friction", mu_w)
        object.__setattr__(self, "janssen_length", check_janssen(self.janssen_length, Rs))
        if self.pressure_law is not None:
            self._check_pressure_law()

    def _check_pressure_law(self):
        """A pressure of the user's own (eulag.equations.user_pressure.UserPressure): positive on the
        cell, alone (no Janssen length), and its surface head is the cell's surcharge."""
        law = self.pressure_law
        if self.janssen_length is not None:
            raise ValueError("pressure: give either a pressure of your own or a janssen_length, not both")
        law.check_on(self.H)
        if self.surcharge and abs(self.surcharge - law.h0) > 1e-12 * max(1.0, law.h0) * self.Rs:
            raise ValueError(f"surcharge: with a pressure of your own the surface head is its P(0) = {law.h0:.12g}; "
                             "give no surcharge")
        object.__setattr__(self, "surcharge", check_surcharge(float(law.h0), self.Rs))

    @property
    def ratio(self) -> float:
        """H/R_s."""
        return self.H / self.Rs

    @classmethod
    def _beyond_range(cls, H):
        """A plain unit cell past RATIO_MAX, for internal use only (the cached family reaches it)."""
        cell = object.__new__(cls)
        for name, value in (("H", float(H)), ("Rs", 1.0), ("surcharge", 0.0), ("layers", ()),
                            ("inner_radius", 0.0), ("wall_friction", None), ("janssen_length", None),
                            ("pressure_law", None)):
            object.__setattr__(cell, name, value)
        return cell

    @property
    def load(self) -> float:
        """h0/R_s, the dimensionless surcharge p."""
        return self.surcharge / self.Rs

    @property
    def is_plain(self) -> bool:
        """No surcharge, no layers, no inner cylinder, hydrostatic pressure: the paper's cell."""
        return (self.surcharge == 0.0 and not self.has_friction_layers and not self.has_wall
                and self.is_hydrostatic)

    @property
    def has_janssen(self) -> bool:
        """Janssen's pressure (a finite janssen_length) instead of the hydrostatic head."""
        return self.janssen_length is not None

    @property
    def is_hydrostatic(self) -> bool:
        """The paper's pressure rho g (H + h0 - h): no Janssen length, no pressure of the user's own."""
        return self.janssen_length is None and self.pressure_law is None

    @property
    def pressure(self):
        """The pressure as the shots take it (:mod:`eulag.model.heads`): (kappa, h0), kappa =
        1/lambda (0 for the hydrostatic head), or the user's pressure law."""
        if self.pressure_law is not None:
            return self.pressure_law
        return (0.0 if self.janssen_length is None else 1.0 / self.janssen_length, self.surcharge)

    def pressure_head(self, h: float) -> float:
        """The pressure over rho g at height h: H + h0 - h, or Janssen's head."""
        return heads.head(self.head(h), self.pressure)

    @property
    def has_wall(self) -> bool:
        """A still inner cylinder (a split-bottom Couette cell)."""
        return self.inner_radius > 0.0

    def without_wall(self) -> Cell:
        """The same cell without its inner cylinder (the disk geometry)."""
        return dataclasses.replace(self, inner_radius=0.0, wall_friction=None)

    def wall_mu(self, h: float) -> float:
        """The friction that slip along the cylinder pays at height h: mu_w, or the layer's mu where
        that is smaller (the grains then shear beside the wall instead)."""
        if self.wall_friction is None:
            raise ValueError("wall_mu: this cell has no inner cylinder")
        return min(self.wall_friction, self.mu(h))

    def wall_cost(self, h_w: float) -> float:
        """R_i**2 integral_{h_w}^{H} min(mu_w, mu(h)) P(h) dh: the slip above a contact at h_w (P the
        pressure head, H + h0 - h when hydrostatic)."""
        edges = [h_w] + [h for h, _ in self.layers if h_w < h < self.H] + [self.H]
        total = 0.0
        for a, b in zip(edges, edges[1:]):
            # integral of (H + h0 - h) over [a, b], in heads (no cancellation near the surface)
            total += self.wall_mu(0.5 * (a + b)) * heads.integral(self.head(b), self.head(a), self.pressure)
        return self.inner_radius ** 2 * total

    @property
    def has_friction_layers(self) -> bool:
        """Any layer whose friction differs from the bottom layer's."""
        return any(mu != 1.0 for _, mu in self.layers)

    @property
    def scale_free(self):
        """The dimensionless parameters that fix every band (the cell's symmetry)."""
        if self.is_plain:
            return ("H/Rs",)
        names = ["H/Rs"] + (["h0/Rs"] if self.surcharge else [])
        names += [f"h{i + 1}/Rs, mu{i + 1}" for i in range(len(self.layers))]
        names += ["Ri/Rs, mu_w"] if self.has_wall else []
        names += ["lambda/Rs"] if self.has_janssen else []
        return tuple(names + (["the pressure law"] if self.pressure_law is not None else []))

    def unit(self) -> Cell:
        """The same cell with R_s = 1 (where solvers work)."""
        if self.Rs == 1.0:
            return self
        return self.scaled(1.0)

    def scaled(self, Rs: float) -> Cell:
        """The same cell with slip radius Rs (every length times Rs/self.Rs)."""
        f = Rs / self.Rs
        return Cell(self.H * f, Rs, self.surcharge * f, tuple((h * f, m) for h, m in self.layers),
                    self.inner_radius * f, self.wall_friction,
                    None if self.janssen_length is None else self.janssen_length * f,
                    None if self.pressure_law is None else self.pressure_law.scaled(f))

    def head(self, h: float) -> float:
        """Pressure head H + h0 - h (the variable w of the equations)."""
        return self.H + self.surcharge - h

    @functools.cached_property
    def interfaces(self) -> tuple:
        """(w_k, h_k, mu_below, mu_above) of every interface where mu changes, from the top down
        (w increasing); a layer of the same friction as the one below makes no corner.  Made once
        a cell (a search asks for them some thirty times)."""
        out, below = [], 1.0
        for height, friction in self.layers:
            if friction != below:
                out.append((self.H + self.surcharge - height, height, below, friction))
            below = friction
        return tuple(sorted(out))

    def mu(self, h: float) -> float:
        """Friction coefficient at height h (bottom layer 1)."""
        value = 1.0
        for height, friction in self.layers:
            if h >= height:
                value = friction
        return value

    def describe(self) -> str:
        parts = [f"H = {self.H:.12g}", f"Rs = {self.Rs:.12g}"]
        if self.surcharge:
            parts.append(f"surcharge h0 = {self.surcharge:.12g}")
        for height, friction in self.layers:
            parts.append(f"layer mu = {friction:.12g} from h = {height:.12g}")
        if self.has_wall:
            parts.append(f"inner cylinder Ri = {self.inner_radius:.12g} with wall friction {self.wall_friction:.12g}")
        if self.has_janssen:
            parts.append(f"Janssen length {self.janssen_length:.12g}")
        if self.pressure_law is not None:
            parts.append(f"pressure head {self.pressure_law!r}")
        return ", ".join(parts)


def as_cell(H, Rs=1.0, surcharge=0.0, layers=(), inner_radius=0.0, wall_friction=None, janssen_length=None,
            pressure_law=None):
    """A Cell from either a Cell or its parameters."""
    if isinstance(H, Cell):
        if (Rs, surcharge, layers, inner_radius, wall_friction, janssen_length, pressure_law) != (
                1.0, 0.0, (), 0.0, None, None, None):
            raise ValueError("pass either a Cell or its parameters, not both")
        return H
    return Cell(H, Rs, surcharge, layers, inner_radius, wall_friction, janssen_length, pressure_law)


def check_cell(H, Rs):
    """Validate a plain cell and return (H, Rs, H/Rs)."""
    cell = Cell(H, Rs)
    return cell.H, cell.Rs, cell.ratio


def check_rtol(rtol, default):
    """None means the method's default; otherwise 1e-13 <= rtol <= 1e-2 (scipy's integrators
    warn below about 100 machine epsilons)."""
    if rtol is None:
        return default
    rtol = check_positive("rtol", rtol)
    if not 1e-13 <= rtol <= 1e-2:
        raise ValueError(f"rtol must lie in [1e-13, 1e-2], not {rtol!r}")
    return rtol
