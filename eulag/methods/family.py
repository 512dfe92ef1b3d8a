"""The plain cell's fast path: every extremal from two cached scale-free shots.

D scales as lambda**4 under a dilation, so the plain cell's regular band with
top radius R_c is R_c times the one with R_c = 1, and likewise for cupolas:
one shot per kind (:func:`eulag.shots.scale_free.scale_free_shot`, cached per
process) carries every extremal of every plain cell, which meets it where
w = k r (k = H/R_s).
"""
from __future__ import annotations

import time

from eulag.model import MethodResult, SolverStats, Status
from eulag.shots.common import DEFAULT_RTOL, KINDS, _success, _unsupported
from eulag.shots.scale_free import ScaleFreeShot, band_on_shot, family_bands, scale_free_shot


class FamilyMethod:
    """The plain cell's fast path: crossings of the cached scale-free shots with w = k r."""
    name = "family"
    default_rtol = DEFAULT_RTOL

    def _shot(self, kind, rtol):
        cached = scale_free_shot.cache_info().currsize
        shot = scale_free_shot(kind, rtol)
        return shot, scale_free_shot.cache_info().currsize > cached

    def extremals(self, cell, rtol, kinds=KINDS):
        """Every extremal of the plain ``cell`` of each of ``kinds`` (a Couette cell asks for the open
        ones alone: a cupola would cross its cylinder)."""
        if not cell.is_plain:
            return _unsupported(self.name, cell, "the scale-free family exists only in the plain cell")
        t0 = time.perf_counter()
        bands, shots, nfev = [], 0, 0
        for kind in kinds:
            shot, fresh = self._shot(kind, rtol)
            shots, nfev = shots + fresh, nfev + (shot.nfev if fresh else 0)
            stats = SolverStats(self.name, int(fresh), shot.nfev if fresh else 0,
                                time.perf_counter() - t0, cached=not fresh)
            bands += family_bands(cell, kind, shot, stats)
        return _success(bands, SolverStats(self.name, shots, nfev, time.perf_counter() - t0))

    def minimum(self, cell, kind, rtol):
        """The stable band of ``kind``: the first crossing, before the first fold."""
        if not cell.is_plain:
            return _unsupported(self.name, cell, "the scale-free family exists only in the plain cell")
        t0 = time.perf_counter()
        k = cell.H
        shot, fresh = self._shot(kind, rtol)
        stats = lambda: SolverStats(self.name, int(fresh), shot.nfev if fresh else 0,
                                    time.perf_counter() - t0, cached=not fresh)
        x = ScaleFreeShot.series_crossing(kind, k)
        if x is not None:
            return _success([band_on_shot(kind, shot, cell, x=x, stats=stats())], stats())
        found = shot.first_crossing(k)
        if found is None:
            return MethodResult(Status.NO_BRANCH, message=f"the {kind} branch folds back before H/Rs = {k:g}",
                                stats=stats())
        return _success([band_on_shot(kind, shot, cell, s=found, stats=stats())], stats())
