"""The open-closed transition under Janssen's pressure, and how far it moves from the paper's.

Janssen's length lambda breaks the plain cell's scale freedom, so its branches are not one
scale-free curve each: the folds are found on the cells themselves.  H2, the open branch's fold,
is the highest H with a stable open band; H1 the lowest with a stable cupola (the fold of the
closed branch, or under a load the junction where its apex reaches the surface); both by
bisection on whether the certified search (:func:`eulag.extremals`) finds that stable band,
which near a fold finds the close pair it ends in.  H_star is the root of D_open - D_closed
between them.  :func:`deviation_map` says how far the least band moves from the hydrostatic one, and
:func:`star_shift_length` below which Janssen length H_star moves by more than a given fraction.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable, Optional, Sequence

from eulag.methods import solvers
from eulag.model import SolveError, check_Rs, check_surcharge
from eulag.model.cell import check_janssen
from eulag.scenes.branches import Transition
from eulag.shots.common import brentq

#: Relative width to which the folds are bisected.
FOLD_XTOL = 1e-10
#: The scan of H/R_s that brackets the folds.
SCAN = tuple(0.2 + 0.05 * i for i in range(37))           # 0.2 .. 2.0


@functools.lru_cache(maxsize=256)
def _minima(H, p, lam):
    """{kind: the least stable band of that kind} of the unit cell (one search for both kinds)."""
    try:
        bands = solvers.extremals(H, 1.0, surcharge=p, janssen_length=lam)
    except SolveError:
        return {}
    out = {}
    for b in bands:
        if b.stable and not b.deflected and (b.kind not in out or b.dissipation < out[b.kind].dissipation):
            out[b.kind] = b
    return out


def _stable(H, kind, p, lam):
    """The least stable band of ``kind`` of the unit cell, or None."""
    return _minima(float(H), float(p), float(lam)).get(kind)


def _edge(kind, p, lam, inside, outside, xtol=FOLD_XTOL):
    """Bisect between an H with a stable band of ``kind`` and one without."""
    while abs(outside - inside) > xtol * inside:
        mid = 0.5 * (inside + outside)
        if _stable(mid, kind, p, lam) is not None:
            inside = mid
        else:
            outside = mid
    return inside


def janssen_transition(Rs: float = 1.0, janssen_length: float = math.inf, surcharge: float = 0.0,
                       fold_xtol: float = FOLD_XTOL) -> Transition:
    """H1 < H_star < H2 of the cell (Rs, surcharge) under Janssen's pressure of length
    ``janssen_length`` (the unit of Rs; a :class:`~eulag.scenes.branches.Transition`, scaled to Rs).
    ``fold_xtol``: the folds' relative width (H_star is root-found to 1e-14 whatever it is)."""
    Rs = check_Rs(Rs)
    h0 = check_surcharge(surcharge, Rs)
    lam = check_janssen(janssen_length, Rs)
    if lam is None:
        raise ValueError("janssen_length: give a finite Janssen length (the hydrostatic transition is "
                         "eulag.transition)")
    p, lam_u = h0 / Rs, lam / Rs
    has = {kind: [_stable(H, kind, p, lam_u) is not None for H in SCAN] for kind in ("open", "closed")}
    # H2 in the first scan interval where the stable open band ends, H1 in the one where the cupola starts
    ends = [i for i in range(1, len(SCAN)) if has["open"][i - 1] and not has["open"][i]]
    starts = [i for i in range(1, len(SCAN)) if has["closed"][i] and not has["closed"][i - 1]]
    if not ends or not starts:
        raise SolveError(f"no open-closed transition found over H/Rs in [{SCAN[0]:g}, {SCAN[-1]:g}] at "
                         f"lambda/Rs = {lam_u:.12g}, h0/Rs = {p:.12g}")
    i2, i1 = ends[0], starts[0] - 1
    H2 = _edge("open", p, lam_u, SCAN[i2 - 1], SCAN[i2], fold_xtol)
    H1 = _edge("closed", p, lam_u, SCAN[i1 + 1], SCAN[i1], fold_xtol)
    if not H1 < H2:
        raise SolveError(f"H1 = {H1:.12g} is not below H2 = {H2:.12g} at lambda/Rs = {lam_u:.12g}")
    band_H1, band_H2 = _stable(H1, "closed", p, lam_u), _stable(H2, "open", p, lam_u)

    def gap(H):
        return _stable(H, "open", p, lam_u).dissipation - _stable(H, "closed", p, lam_u).dissipation
    span = H2 - H1
    H_star = brentq(gap, H1 + 1e-9 * span, H2 - 1e-9 * span, xtol=1e-14, rtol=1e-14)
    star = (_stable(H_star, "open", p, lam_u), _stable(H_star, "closed", p, lam_u))
    kind = "junction" if band_H1.H - band_H1.h_top < 1e-6 else "fold"
    return Transition(Rs=Rs, H1=H1 * Rs, H2=H2 * Rs, H_star=H_star * Rs, band_H1=band_H1.scaled(Rs),
                      band_H2=band_H2.scaled(Rs), bands_H_star=tuple(b.scaled(Rs) for b in star), surcharge=h0,
                      H1_kind=kind, janssen_length=lam)


@dataclasses.dataclass(frozen=True)
class Deviation:
    """The least band at (H, lambda) against the hydrostatic cell's at the same H (R_s = 1): its
    ``kind`` and the hydrostatic one's; ``deviation`` ``abs(R_c - R_c_hydro)`` for two open bands,
    ``abs(h_top - h_top_hydro)`` for two cupolas, None where the kinds differ."""
    H: float
    janssen_length: float
    kind: str
    hydrostatic_kind: str
    deviation: Optional[float]


def deviation_map(heights: Sequence[float], lengths: Sequence[float], surcharge: float = 0.0,
                  progress: Optional[Callable[[int, int], None]] = None) -> list:
    """:class:`Deviation` over the grid (every H for each lambda, the unit of R_s): where the
    paper's neglect of Janssen's effect moves the band, and by how much."""
    plain = [solvers.solve(H, surcharge=surcharge) for H in heights]
    out = []
    for i, lam in enumerate(lengths):
        for H, ref in zip(heights, plain):
            band = solvers.solve(H, surcharge=surcharge, janssen_length=lam)
            if band.kind != ref.kind:
                dev = None
            else:
                dev = abs(band.R_c - ref.R_c) if band.kind == "open" else abs(band.h_top - ref.h_top)
            out.append(Deviation(float(H), float(lam), band.kind, ref.kind, dev))
        if progress is not None:
            progress(i + 1, len(lengths))
    return out


def star_shift_length(fraction: float = 0.01, surcharge: float = 0.0, lo: float = 0.25, hi: float = 100.0) -> float:
    """The Janssen length (the unit of R_s) below which H_star moves by more than ``fraction`` of the
    hydrostatic cell's: the root of ``abs(H_star(lambda)/H_star - 1) = fraction`` in log lambda (the shift
    grows as lambda falls)."""
    from eulag.scenes import branches
    base = branches.transition(1.0, surcharge).H_star
    # the folds only bracket H_star here: to 1e-6, H_star itself to 1e-14
    shift = lambda log_lam: abs(janssen_transition(1.0, math.exp(log_lam), surcharge, fold_xtol=1e-6).H_star
                                / base - 1) - fraction
    if shift(math.log(lo)) < 0 or shift(math.log(hi)) > 0:
        raise SolveError(f"H_star's shift does not cross {fraction:g} between lambda/Rs = {lo:g} and {hi:g}")
    return math.exp(brentq(shift, math.log(lo), math.log(hi), xtol=1e-5, rtol=1e-8))
