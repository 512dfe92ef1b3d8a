"""The sliding model: what a cell and a band are, and how inputs are checked.

A split-bottom cell is filled to height H over a disk of radius R_s.  A narrow
shear band r(h) from (R_s, 0) makes stationary

    D[r] = integral_0^H r**2 sqrt(1 + r'**2) (H - h) dh

(Coulomb friction under hydrostatic pressure; :mod:`eulag.derivation` holds
the equations).  D scales as lambda**4 when H, R_s and r scale by lambda, so
every band depends on H/R_s alone; solvers work at R_s = 1 and
:meth:`Band.scaled` restores units.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Callable, Optional

import numpy as np

#: H/R_s range over which eulag's answers are tested against the reference.
RATIO_MIN, RATIO_MAX = 1e-3, 100.0

#: The corner cone r = sqrt(2) (H - h): the band that ends exactly at (0, H).
CORNER_RATIO = 1 / math.sqrt(2)

#: Samples in Band.h / Band.r.
PROFILE_POINTS = 241


class SolveError(RuntimeError):
    """A solve did not converge; the message says what was tried."""


def check_positive(name, value):
    """Return value as a finite positive float, or raise ValueError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, not {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, not {value!r}")
    if value <= 0:
        raise ValueError(f"{name} must be positive, not {value!r}")
    return value


def check_cell(H, Rs):
    """Validate a cell and return (H, Rs, H/Rs); the ratio must lie in the supported range."""
    H = check_positive("H", H)
    Rs = check_positive("Rs", Rs)
    ratio = H / Rs
    if not RATIO_MIN <= ratio <= RATIO_MAX:
        raise ValueError(
            f"H/Rs = {ratio:.6g} is outside the supported range "
            f"[{RATIO_MIN:g}, {RATIO_MAX:g}] (H={H:g}, Rs={Rs:g})")
    return H, Rs, ratio


def check_rtol(rtol, default):
    """None means the method's default; otherwise 1e-14 <= rtol <= 1e-2."""
    if rtol is None:
        return default
    rtol = check_positive("rtol", rtol)
    if not 1e-14 <= rtol <= 1e-2:
        raise ValueError(f"rtol must lie in [1e-14, 1e-2], not {rtol!r}")
    return rtol


@dataclasses.dataclass(frozen=True)
class SolverStats:
    """What a solve cost: the method, shots (IVP integrations), RHS evaluations, wall time."""
    method: str
    shots: int
    nfev: int
    seconds: float
    cached: bool = False   # True when a stored scale-free trajectory was reused
    error_estimate: Optional[float] = None   # methods that estimate their own error say it here


@dataclasses.dataclass(frozen=True)
class Band:
    """One extremal band of the cell (H, Rs).

    ``kind`` is ``'open'`` (reaches the surface at radius R_c; h_top == H) or
    ``'closed'`` (a cupola on the axis at height h_top < H; R_c == 0).
    ``deficit`` is 1 - R_c/R_s, computed without cancellation (1 for closed).
    ``morse_index`` counts the independent directions in which D decreases
    (0 for a local minimum); ``stable`` is ``morse_index == 0``.
    ``h`` and ``r`` sample the band from the bottom (R_s, 0) to its top end;
    :meth:`point` and :meth:`radius` evaluate it anywhere.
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
    stats: SolverStats = dataclasses.field(repr=False)
    # curve(t) -> (r, h) at curve parameter t in [0, 1] from the bottom, at R_s = 1.
    _curve: Callable = dataclasses.field(repr=False, compare=False)
    # The samples h, r are made on first use: a solve that only needs R_c does not pay for them.
    _samples: dict = dataclasses.field(default_factory=dict, init=False, repr=False, compare=False)

    def _profile(self):
        if not self._samples:
            r, h = self._curve(np.linspace(0.0, 1.0, PROFILE_POINTS))
            r, h = r * self.Rs, h * self.Rs
            r[0], h[0] = self.Rs, 0.0
            r[-1], h[-1] = (self.R_c, self.H) if self.kind == "open" else (0.0, self.h_top)
            self._samples.update(h=h, r=r)
        return self._samples

    @property
    def h(self):
        """Heights of PROFILE_POINTS samples from the bottom (0) to the top end."""
        return self._profile()["h"]

    @property
    def r(self):
        """Radii at :attr:`h`, from R_s to R_c (open) or 0 (closed)."""
        return self._profile()["r"]

    @property
    def ratio(self):
        """H/R_s."""
        return self.H / self.Rs

    def point(self, t):
        """(r, h) at arc-length fraction t (0 = bottom, 1 = top end), dense output."""
        t = np.asarray(t, dtype=float)
        if np.any((t < 0) | (t > 1)) or not np.all(np.isfinite(t)):
            raise ValueError("t must lie in [0, 1]")
        rr, hh = self._curve(t)
        return rr * self.Rs, hh * self.Rs

    def radius(self, h):
        """r at height h (0 <= h <= h_top), dense output; the band is a graph r(h)."""
        h = np.asarray(h, dtype=float)
        if np.any((h < 0) | (h > self.h_top * (1 + 1e-14))) or not np.all(np.isfinite(h)):
            raise ValueError(f"h must lie in [0, h_top={self.h_top:g}]")
        if np.any(np.diff(self.h) <= 0):
            raise ValueError("this band is not a graph r(h); use Band.point")
        from scipy.optimize import brentq
        # Bracket on the samples, then solve h(t) = target on the dense curve.
        grid = np.linspace(0.0, 1.0, self.h.size)
        out = []
        for target in np.atleast_1d(h) / self.Rs:
            i = int(np.clip(np.searchsorted(self.h / self.Rs, target), 1, grid.size - 1))
            f = lambda t: self._curve(t)[1] - target
            a, b = grid[i - 1], grid[i]
            fa, fb = f(a), f(b)
            if fa * fb >= 0:        # at an end point (up to rounding)
                t = a if abs(fa) <= abs(fb) else b
            else:
                t = brentq(f, a, b, xtol=1e-15, rtol=1e-15)
            out.append(self._curve(t)[0] * self.Rs)
        out = np.array(out)
        return out.reshape(h.shape) if h.ndim else float(out[0])

    def scaled(self, Rs):
        """The same band in a cell of slip radius Rs (lengths * Rs, D * Rs**4)."""
        f = Rs / self.Rs
        return dataclasses.replace(
            self, H=self.H * f, Rs=Rs, R_c=self.R_c * f, h_top=self.h_top * f,
            dissipation=self.dissipation * f**4)

    def summary(self):
        """A dict of the scalar fields (for JSON and CSV)."""
        return {
            "kind": self.kind, "H": self.H, "Rs": self.Rs, "H_over_Rs": self.ratio,
            "R_c": self.R_c, "h_top": self.h_top, "dissipation": self.dissipation,
            "deficit": self.deficit, "stable": self.stable, "morse_index": self.morse_index,
            "method": self.stats.method, "shots": self.stats.shots,
            "nfev": self.stats.nfev, "seconds": self.stats.seconds,
        }
