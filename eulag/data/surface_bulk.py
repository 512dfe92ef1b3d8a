"""The bulk from the surface, model-free: the paper's surface-bulk relation on measured points.

If the surface position of a cell's band depends on its shape only through H/R_s, R_c = R_s f(H/R_s),
then the part of the band above height h is itself the band of a cell of split radius r(h) and
height H - h, so

    R_s f(H/R_s) = r f((H - h)/r),

which fixes r(h) from f alone.  Here f is interpolated through a user's surface points
(H_i, R_c,i) of one cell: a monotone piecewise-cubic (PCHIP) interpolant of R_c/R_s in H/R_s,
which keeps the data's monotonicity (and is refused where the points are not monotone).  The
points' sigmas are carried to r(h) to first order through both values of f the relation uses (at
H/R_s and at (H - h)/r), which rest on the same points and so are correlated: dr/d f_k =
-(r w_k((H - h)/r) - R_s w_k(H/R_s)) / (f(x) - x f'(x)), w_k(x) = d f(x)/d f_k the interpolant's
sensitivity to point k, and var r = sum_k (dr/d f_k sigma_k/R_s)**2.  At h -> 0 the two uses meet
and the error vanishes, as it must (r(0) = R_s).  A height h whose (H - h)/r falls
outside the data's range of H/R_s is not inferred (the arrays stop there).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from eulag.data.measurements import Source, read
from eulag.model import check_Rs, check_positive
from eulag.shots.common import brentq


@dataclasses.dataclass(frozen=True)
class BulkProfile:
    """The inferred band of the cell filled to ``H``: arrays ``h``, ``r`` and ``r_err`` (lengths in the
    unit of R_s), from the bottom up to the highest height the data reach."""
    H: float
    Rs: float
    h: np.ndarray
    r: np.ndarray
    r_err: np.ndarray
    x_range: tuple          # the data's range of H/R_s


class SurfaceCurve:
    """f(x) = R_c/R_s at x = H/R_s through the surface points, monotone, with its uncertainty."""

    def __init__(self, x, f, f_err):
        from scipy.interpolate import PchipInterpolator
        order = np.argsort(x)
        self.x, self.f = np.asarray(x)[order], np.asarray(f)[order]
        self.f_err = None if f_err is None else np.asarray(f_err)[order]
        if self.x.size < 3:
            raise ValueError(f"surface data: {self.x.size} points; at least 3 are needed to interpolate "
                             "R_c/R_s in H/R_s")
        if np.any(np.diff(self.x) <= 0):
            raise ValueError("surface data: two points at the same H (one surface point per filling height)")
        steps = np.diff(self.f)
        if not (np.all(steps <= 0) or np.all(steps >= 0)):
            bad = int(np.argmax((steps > 0) if np.sum(steps > 0) < np.sum(steps < 0) else (steps < 0)))
            raise ValueError(f"surface data: R_c/R_s is not monotone in H (between H/R_s = {self.x[bad]:.6g} and "
                             f"{self.x[bad + 1]:.6g}); the surface-bulk relation needs a monotone R_c(H)")
        self._f = PchipInterpolator(self.x, self.f, extrapolate=False)
        self._df = self._f.derivative()
        self._weights = None

    def __call__(self, x):
        # an end of the range met by rounding (x_hi (1 + eps)) is the end itself
        span = 1e-12 * (self.x[-1] - self.x[0])
        if self.x[0] - span <= x < self.x[0]:
            x = self.x[0]
        elif self.x[-1] < x <= self.x[-1] + span:
            x = self.x[-1]
        return float(self._f(x))

    def slope(self, x):
        """f'(x), of the same interpolant."""
        return float(self._df(x))

    def weights(self, x):
        """d f(x) / d f_k for every point k: the interpolant's sensitivity to each value (PCHIP's
        slopes depend on the data, so by central differences of the interpolant itself)."""
        from scipy.interpolate import PchipInterpolator
        if self._weights is None:
            step = 1e-7 * max(1.0, float(np.max(np.abs(self.f))))
            pairs = []
            for k in range(self.f.size):
                up, down = self.f.copy(), self.f.copy()
                up[k] += step
                down[k] -= step
                pairs.append((PchipInterpolator(self.x, up, extrapolate=False),
                              PchipInterpolator(self.x, down, extrapolate=False)))
            self._weights = (pairs, step)
        pairs, step = self._weights
        x = self._clamped(x)
        return np.array([(float(a(x)) - float(b(x))) / (2 * step) for a, b in pairs])

    def _clamped(self, x):
        span = 1e-12 * (self.x[-1] - self.x[0])
        return min(max(x, self.x[0]), self.x[-1]) if self.x[0] - span <= x <= self.x[-1] + span else x


def bulk_from_surface(surface_data: Source, H: float, Rs: float, heights: int = 60) -> BulkProfile:
    """The bulk band r(h) of the cell (H, Rs) inferred from measured surface points of one cell.

    Parameters
    ----------
    surface_data : table
        Surface points: rows with h = H (or h empty), columns H, r (= R_c) and optionally sigma; all
        in the unit of Rs.  Bulk rows (h < H) are refused.
    H : float
        The filling height to infer the bulk band of; inside the data's range of H.
    Rs : float
        The split radius of the cell the points were measured in.
    heights : int
        How many heights h from 0 up to sample.

    Returns
    -------
    BulkProfile
    """
    Rs = check_Rs(Rs)
    H = check_positive("H", H)
    table = read(surface_data)
    if not np.all(table.surface):
        i = int(np.argmin(table.surface))
        raise ValueError(f"{table.place(i)}, column h: bulk_from_surface takes surface points (h = H), not h = "
                         f"{table.h[i]:.12g} below H = {table.H[i]:.12g}")
    table.check_cell(Rs)
    curve = SurfaceCurve(table.H / Rs, table.r / Rs, None if table.sigma is None else table.sigma / Rs)
    x_lo, x_hi = float(curve.x[0]), float(curve.x[-1])
    if not x_lo <= H / Rs <= x_hi:
        raise ValueError(f"H/Rs = {H / Rs:.12g} lies outside the surface data's range [{x_lo:.6g}, {x_hi:.6g}]")
    target = Rs * curve(H / Rs)               # R_c of the cell (H, Rs)
    hs, rs, errs = [], [], []
    for h in np.linspace(0.0, H, heights + 1)[:-1]:
        if h == 0.0:
            r, err = Rs, 0.0
        else:
            # r f((H - h)/r) = target, for r in (0, Rs]: (H - h)/r must stay in the data's range
            lo = max((H - h) / x_hi, 1e-300)
            hi = min(Rs, (H - h) / x_lo)
            if not lo < hi:
                break

            def g(r):
                return r * curve((H - h) / r) - target
            g_lo, g_hi = g(lo), g(hi)
            if not (math.isfinite(g_lo) and math.isfinite(g_hi)) or g_lo * g_hi > 0:
                break
            r = brentq(g, lo, hi, xtol=1e-14 * Rs, rtol=1e-14)
            x = (H - h) / r
            # dg/dr = f(x) - x f'(x); both values of f rest on the same points (module docstring)
            slope = curve(x) - x * curve.slope(x)
            if curve.f_err is None:
                err = 0.0
            elif slope:
                dr = -(r * curve.weights(x) - Rs * curve.weights(H / Rs)) / slope
                err = float(np.sqrt(np.sum((dr * curve.f_err) ** 2)))
            else:
                err = math.inf
        hs.append(h)
        rs.append(r)
        errs.append(err)
    return BulkProfile(H, Rs, np.array(hs), np.array(rs), np.array(errs), (x_lo, x_hi))
