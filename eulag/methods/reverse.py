"""Reverse shooting: from the free end of this cell alone (the default for loaded and layered cells)."""
from __future__ import annotations

import dataclasses
import functools
import time

from eulag.methods import open_fold
from eulag.methods.family import FamilyMethod
from eulag.model import MethodResult, SolverStats, Status
from eulag.search import candidates
from eulag.shots.common import DEFAULT_RTOL, KINDS, _LazyCurve, _success, make_band
from eulag.shots.free_ends import FreeEndShot, _RootFinder
from eulag.shots.graph_shots import fast_minimum, graph_curve, small_height_deficit
from eulag.shots.loaded_branches import stable_branch_root
from eulag.shots.scale_free import ScaleFreeShot, band_on_shot, family_bands, stable_cupola_top


class ReverseShooting:
    """Shoot from the free end for this cell alone.

    Plain cell: one scale-free IVP per kind (for :meth:`minimum` stopped at its
    first crossing), as :class:`FamilyMethod` but without the cache.  Loaded
    cell: the free-end family R_c (open, starting at r'(H) = 0) or h_top
    (closed, on the apex series).  :meth:`minimum` runs Newton with the Jacobi
    field's slope from a guess (for the open band on the graph r(w), the fast
    path) and, if that does not land on a stable band, walks the branch at this
    load from the minimum's end; :meth:`extremals` scans the whole family.
    Layered cell: both families scanned through the layers and the bands
    deflected along an interface (:func:`layered_candidates`); the minimum of
    a kind is the least D of its candidates.
    """
    name = "reverse"
    default_rtol = DEFAULT_RTOL
    loaded_rtol = 1e-12           # enough for 1e-11 on a regular end
    # the graph shots' tolerances: 9.5e-13 in R_c at H/Rs = 0.3, h0/Rs = 0.5; D of a cupola can be ~30
    graph_rtol = {"open": 1e-10, "closed": 1e-12}
    graph_fast_path = True
    #: Decide open cells clearly past their load's open fold on the process's fold table (open_fold).
    use_fold_table = True

    #: A run of nearby cells' searches (eulag.methods.continuation.Continuation), or None: each cell alone.
    continuation = None

    def _layered(self, cell, rtol):
        """(every candidate of a layered, Couette or non-hydrostatic unit cell, read again?): from the
        per-process cache, or warm from the continuation's last search."""
        if self.continuation is not None:
            return self.continuation.candidates(cell, rtol, _candidates)
        hits = layered_candidates.cache_info().hits
        found = layered_candidates(cell, rtol)
        return found, layered_candidates.cache_info().hits > hits

    def minimum(self, cell, kind, rtol):
        t0 = time.perf_counter()
        if cell.has_friction_layers or cell.has_wall or not cell.is_hydrostatic:
            # No fold structure to start Newton from: every candidate of the kind, least D first
            # (deflected bands included; the least of them all is the global minimum).
            found, again = self._layered(cell, max(rtol, self.loaded_rtol))
            # constrained minimisers (deflected, or pinned at a corner of the cylinder) have no index
            bands = [b for b in found.bands if b.kind == kind and b.morse_index in (0, None)]
            # the other kind's minimum of the same solve reads the same search: cached, not counted twice
            stats = dataclasses.replace(found.stats, seconds=time.perf_counter() - t0, cached=again)
            if not bands:
                return MethodResult(Status.NO_BRANCH, message=f"no stable or deflected {kind} band "
                                    f"({found.stats.shots} shots){_pressure_hint(cell)}", stats=stats)
            return _success(bands[:1], stats)
        if cell.is_plain:
            return self._plain_minimum(cell, kind, rtol, t0)
        finder = _RootFinder(cell, kind, max(rtol, self.loaded_rtol))
        # past the open fold no open band is stable: the fold table says so at once where this
        # process has its nodes, and after a failed Newton otherwise (computing them then)
        knew = kind == "open" and self.use_fold_table and open_fold.knows(cell.surcharge)
        if knew:
            past = self._past_open_fold(cell, finder, t0)
            if past is not None:
                return past
        if kind == "open":       # the minimum is the root next to R_c = R_s
            guess = 1.0 - min(0.9, small_height_deficit(cell.H, cell.surcharge))
        else:
            # The head alone enters the equation, so the stable cupola of this cell is the plain
            # cell's of height H + h0 if its apex lies below the surface: the cached scale-free
            # cupola gives the guess, and says when there is none (this cell's own shots decide
            # the band itself).
            guess = stable_cupola_top(cell.H + cell.surcharge)
            if guess is None or guess > cell.H:
                return MethodResult(Status.NO_BRANCH, message=(
                    "no stable cupola with its apex below the loaded surface"), stats=SolverStats(
                        self.name, 0, 0, time.perf_counter() - t0))
        found = None
        if self.graph_fast_path:
            found = fast_minimum(cell, kind, max(rtol, self.graph_rtol[kind]), guess, finder.count_many,
                                 dense=True)
        if found is not None:
            param, D, _, _, steps = found
            stats = SolverStats(self.name + " (graph)", finder.shots, finder.nfev, time.perf_counter() - t0)
            if steps is not None:     # read from the last shot's steps when drawn (a few array operations:
                # the other kind's band, which the solve does not return, is never drawn)
                curve = _LazyCurve(lambda: graph_curve(cell, kind, steps[1], steps[0]))
            else:                     # the numpy path's graph shots keep no steps: shot again when drawn
                curve = _LazyCurve(lambda: FreeEndShot(cell, kind, param, max(rtol, self.loaded_rtol)).band(stats)._curve)
            R_c, h_top = (param, cell.H) if kind == "open" else (0.0, param)
            return _success([make_band(cell, kind, R_c, h_top, D, 1.0 - R_c, 0, curve, stats)], stats)
        if kind == "open" and self.use_fold_table and not knew:
            past = self._past_open_fold(cell, finder, t0)
            if past is not None:
                return past
        root = finder.newton(guess)
        if root is None or root.morse_index != 0:
            root = stable_branch_root(cell, kind, finder)
        stats = SolverStats(self.name, finder.shots, finder.nfev, time.perf_counter() - t0)
        if root is None or root.morse_index != 0:
            return MethodResult(Status.NO_BRANCH, message=f"no stable {kind} band ({finder.shots} shots)",
                                stats=stats)
        return _success([root.band(stats)], stats)

    def _past_open_fold(self, cell, finder, t0):
        """NO_BRANCH if the fold table shows the cell past its load's open fold, else None; the
        shots of the nodes computed for it now are this solve's."""
        past, height, shots, nfev = open_fold.past_open_fold(cell)
        finder.count_many(shots, nfev)
        if not past:
            return None
        # decided on nodes this process had computed before: a stored answer, cached
        stats = SolverStats(self.name + " (fold table)", finder.shots, finder.nfev, time.perf_counter() - t0,
                            cached=finder.shots == 0)
        return MethodResult(Status.NO_BRANCH, stats=stats, message=(
            f"no stable open band: H/Rs = {cell.H:.9g} lies past the open branch's first fold, "
            f"H/Rs = {height:.9g} at h0/Rs = {cell.surcharge:.9g} ({finder.shots} shots)"))

    def _plain_minimum(self, cell, kind, rtol, t0):
        k = cell.H
        x = ScaleFreeShot.series_crossing(kind, k)
        if x is not None:
            stats = SolverStats(self.name, 0, 0, time.perf_counter() - t0)
            return _success([band_on_shot(kind, None, cell, x=x, stats=stats)], stats)
        event = lambda s, y: y[1] - k * y[0]
        event.terminal = True
        shot = ScaleFreeShot(kind, rtol, events=[event], stop_at_fold=True)
        stats = SolverStats(self.name, 1, shot.nfev, time.perf_counter() - t0)
        # The event can miss a crossing just before the fold (no sign change across the
        # last step), so read crossings off the nodes plus the fold as well.
        found = list(shot.event_times[0]) or shot.crossings(k)
        if not found:
            return MethodResult(Status.NO_BRANCH, message=f"the {kind} branch folds back before H/Rs = {k:g}",
                                stats=stats)
        return _success([band_on_shot(kind, shot, cell, s=found[0], stats=stats)], stats)

    def extremals(self, cell, rtol):
        if not cell.is_plain:
            # A loaded cell is a layered cell with no interface: the same certified scan of both
            # free-end families (the per-shot scan below lost the open pair within 3e-3 below the
            # fold H2, and cost 2-3 times as much).
            return self._layered(cell, max(rtol, self.loaded_rtol))[0]
        t0 = time.perf_counter()
        bands, shots, nfev = [], 0, 0
        for kind in KINDS:
            # The plain cell: crossings from the step nodes plus folds, not solve_ivp events (two
            # crossings astride a fold can fall inside one step with no sign change at its ends).
            t1 = time.perf_counter()
            shot = ScaleFreeShot(kind, rtol)
            shots, nfev = shots + 1, nfev + shot.nfev
            bands += family_bands(cell, kind, shot, SolverStats(self.name, 1, shot.nfev, time.perf_counter() - t1))
        stats = SolverStats(self.name, shots, nfev, time.perf_counter() - t0)
        if not bands:
            return MethodResult(Status.NOT_CONVERGED, message="no extremal found", stats=stats)
        return _success(bands, stats)


def _pressure_hint(cell):
    """Why a Janssen cell may have no band the search resolves (empty for other cells)."""
    if not cell.has_janssen:
        return ""
    lam = cell.janssen_length
    if cell.surcharge >= lam:
        return (f"; with the load h0 = {cell.surcharge:.6g} >= lambda = {lam:.6g} Janssen's pressure does not grow "
                "with depth, and past the open band's fold no band leaves the floor")
    if cell.H / lam > 12:
        return (f"; Janssen's pressure is saturated over the depth (H/lambda = {cell.H / lam:.6g}): a cupola lies "
                "flat on the floor, its apex below about 1e-8 R_s at H/lambda = 17")
    return ""


#: Free-end shots per kind in a layered cell's scan: clustered to the ends, evenly spaced, and
#: bisections towards the edge of each range of landed shots (every sign change is then refined).


@functools.lru_cache(maxsize=32)
def layered_candidates(cell, rtol):
    """Every candidate of a layered or Couette unit cell (:func:`eulag.search.candidates.layered_candidates`),
    kept for the other kind's minimum of the same solve."""
    return _candidates(cell, rtol)


def _candidates(cell, rtol, warm=None, follow=None):
    """Every candidate of a layered or Couette unit cell, the search warm from ``warm`` (a nearby
    cell's SearchRecord, :func:`eulag.search.candidates.layered_candidates`) where it can be, or
    ``follow``'s least bands followed into this cell with no search where they can be."""
    if cell.has_wall and cell.without_wall().is_plain:
        return _plain_couette_candidates(cell, rtol, warm, follow)
    return candidates.layered_candidates(cell, rtol, warm=warm, follow=follow)


def _plain_couette_candidates(cell, rtol, warm=None, follow=None):
    """A plain cell with an inner cylinder: its open bands are the plain cell's that stay off the
    cylinder (R_c > R_i, from the cached family), and only the wall family is scanned (warm from a
    nearby cell's search ``warm``, or its least band followed from ``follow``:
    :func:`eulag.search.candidates.layered_candidates`)."""
    t0 = time.perf_counter()
    inner = cell.inner_radius
    plain = FamilyMethod().extremals(cell.without_wall(), DEFAULT_RTOL, kinds=("open",))
    # a plain open band narrows all the way up (r falls as h rises along the whole scale-free open
    # family: tested), so it stays off the cylinder where its top end does
    opens = [b._replaced(cell=cell) for b in plain.bands if b.kind == "open" and b.R_c > inner]
    walls = candidates.layered_candidates(cell, rtol, kinds=("wall",), warm=warm, follow=follow)
    shots = plain.stats.shots + walls.stats.shots
    # the plain cell's shots may come from the per-process cache; the wall family's never do
    stats = SolverStats(walls.stats.method, shots, plain.stats.nfev + walls.stats.nfev, time.perf_counter() - t0)
    bands = [b._replaced(stats=stats) for b in opens + list(walls.bands)]
    if not bands:
        return MethodResult(Status.NOT_CONVERGED, message=f"no open or wall band found ({shots} shots)",
                            stats=stats, search=walls.search)
    return dataclasses.replace(_success(bands, stats), search=walls.search)
