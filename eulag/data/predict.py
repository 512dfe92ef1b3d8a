"""The model's radius where a measurement was taken: which band, and where on it.

A measured cell is the cell's parameters without its filling height (:class:`CellSpec`); at each
measured H it is the cell of that height, with the friction layers that start below H.  Which band
a row is compared with is the ``branch``:

- ``global``: the least-dissipation band;
- ``open``, ``closed``, ``wall``: the stable band of that kind (a row whose cell has none is an error);
- ``filling`` and ``emptying``: the band a cell follows as it is filled (from H/R_s = 0.05) or emptied
  (from the larger of 2 R_s and the highest H measured) slowly: it stays on its stable branch while
  that branch exists and, where it ends, jumps to the least-dissipation stable band there, so it
  jumps at the end of a branch, not at H*.  The branch is followed in steps of at most 0.01 R_s.

Where on the band: a surface point (h = H) is R_c for an open band, 0 for a cupola (it does not
reach the surface) and R_i for a band that ends on a Couette cell's cylinder (observed there, where
the grains slip along the wall); a point in the bulk is the band's radius at h, 0 above a cupola's
apex and R_i above a wall band's contact.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from eulag.methods import solvers
from eulag.methods.continuation import Continuation
from eulag.model import Band, Cell, SolveError

BRANCHES = ("global", "open", "closed", "wall", "filling", "emptying")
#: The largest step in H/R_s with which filling and emptying follow a branch.
PROTOCOL_STEP = 0.01
#: Where filling starts and the least height emptying starts from (units of R_s).
FILLING_START, EMPTYING_START = 0.05, 2.0


@dataclasses.dataclass(frozen=True)
class CellSpec:
    """A cell without its filling height: lengths in the unit of R_s, frictions relative to the
    bottom layer's 1 (``layers``: (height, mu) pairs, heights increasing)."""
    Rs: float = 1.0
    surcharge: float = 0.0
    layers: tuple = ()
    inner_radius: float = 0.0
    wall_friction: Optional[float] = None
    janssen_length: Optional[float] = None      # Janssen's lambda (None: hydrostatic), the unit of R_s

    def at(self, H: float) -> Cell:
        """The cell filled to H: the layers that start below it."""
        layers = tuple((h, mu) for h, mu in self.layers if h < H)
        return Cell(H, self.Rs, self.surcharge, layers, self.inner_radius, self.wall_friction, self.janssen_length)

    def check(self) -> None:
        """The spec's own checks (those of a tall cell with every layer), before any work."""
        top = max([h for h, _ in self.layers], default=0.0)
        Cell(max(1.0 * self.Rs, 2 * top), self.Rs, self.surcharge, tuple(self.layers), self.inner_radius,
             self.wall_friction, self.janssen_length)


def check_branch(branch: str, spec: Optional["CellSpec"] = None) -> str:
    """The branch's name; with the cell, also that the cell can have that kind of band (a cell with
    no cylinder has no wall band, a Couette cell no cupola on the axis)."""
    if not isinstance(branch, str) or branch not in BRANCHES:
        raise ValueError(f"branch must be one of {', '.join(BRANCHES)}, not {branch!r}")
    if spec is not None and branch == "wall" and not spec.inner_radius:
        raise ValueError("branch: a wall band ends on an inner cylinder, and this cell has none (give "
                         "inner_radius, or another branch)")
    if spec is not None and branch == "closed" and spec.inner_radius:
        raise ValueError("branch: a Couette cell's bands end on its cylinder, not on the axis (branch 'wall', "
                         "not 'closed')")
    return branch


def stable_band(cell: Cell, kind: str, rtol: Optional[float] = None, continuation=None) -> Band:
    """The stable band of ``kind`` in ``cell`` (the least-dissipation one where there are several)."""
    minima = [b for b in solvers.extremals(cell, rtol=rtol, continuation=continuation) if b.kind == kind and b.stable]
    if not minima:
        raise SolveError(f"no stable {kind} band in the cell {cell.describe()}")
    return minima[0]


def _position(band):
    return band.R_c if band.kind == "open" else band.h_top


def _follow(spec, heights, start, rtol):
    """{H: band} along the filling or emptying protocol from ``start`` through ``heights`` (in the
    order met): the global band at the start, then the branch followed step by step (each step's
    search continuing from the one before, :class:`eulag.Continuation`)."""
    steps = [float(start)]
    for H in heights:
        n = math.ceil(abs(H - steps[-1]) / (PROTOCOL_STEP * spec.Rs))
        steps += [float(x) for x in np.linspace(steps[-1], H, n + 1)[1:]]
    wanted = {float(H) for H in heights}
    run = Continuation()
    band = solvers.solve(spec.at(steps[0]), rtol=rtol, continuation=run)
    out = {steps[0]: band} if steps[0] in wanted else {}
    for H in steps[1:]:
        stable = [b for b in solvers.extremals(spec.at(H), rtol=rtol, continuation=run) if b.stable]
        same = [b for b in stable if b.kind == band.kind]
        if same:                                   # stay on the branch while it exists
            band = min(same, key=lambda b: abs(_position(b) - _position(band)))
        else:                                      # its end: the least-dissipation stable band there
            band = stable[0] if stable else solvers.solve(spec.at(H), rtol=rtol, continuation=run)
        if H in wanted:
            out[H] = band
    return out


def bands(spec: CellSpec, heights, branch: str = "global", rtol: Optional[float] = None, progress=None,
          runs: Optional[dict] = None) -> dict:
    """{H: the band of ``branch``} at each of the measured filling heights (``progress(done, total)``
    after each, where the branch is solved height by height).  ``runs``: {H: eulag.Continuation},
    each height's solve made through its run (one made and put there where it is missing, which
    records the search for a later :meth:`~eulag.Continuation.follower`); not for the filling and
    emptying protocols, which make their own."""
    check_branch(branch)
    heights = sorted({float(H) for H in heights})
    if branch == "filling":
        return _follow(spec, heights, min(FILLING_START * spec.Rs, heights[0]), rtol)
    if branch == "emptying":
        return _follow(spec, heights[::-1], max(EMPTYING_START * spec.Rs, heights[-1]), rtol)
    out = {}
    for i, H in enumerate(heights):
        run = None if runs is None else runs.setdefault(H, Continuation())
        out[H] = (solvers.solve(spec.at(H), rtol=rtol, continuation=run) if branch == "global"
                  else stable_band(spec.at(H), branch, rtol, run))
        if progress is not None:
            progress(i + 1, len(heights))
    return out


def radius_on(band: Band, h: float) -> float:
    """The radius a measurement at height h sees on ``band`` (see the module's docstring)."""
    return float(radii_on(band, np.array([float(h)]))[0])


def radii_on(band: Band, h) -> np.ndarray:
    """:func:`radius_on` at every height of the array ``h`` at once (one lookup on the band's profile)."""
    h = np.asarray(h, dtype=float)
    inner = band.cell.inner_radius if band.cell is not None else 0.0
    above = {"open": band.R_c, "closed": 0.0, "wall": inner}[band.kind]
    out = np.full(h.shape, float(above))
    inside = h < band.H if band.kind == "open" else h <= band.h_top
    if np.any(inside):
        out[inside] = band.radius(h[inside])
    return out


def check_spec_Rs(Rs) -> float:
    """The split radius of a measured cell, checked first (a ValueError naming Rs, before any other
    check can blame something else for it)."""
    from eulag.model import check_Rs
    return check_Rs(Rs)


def predict(spec: CellSpec, H, h, branch: str = "global", rtol: Optional[float] = None, extra_heights=(),
            progress=None, runs: Optional[dict] = None):
    """(model radius at each row, the kind of band each row was compared with, {H: band}); the bands
    are found at the rows' heights and at ``extra_heights`` (a table's torque rows), through
    ``runs`` (:func:`bands`)."""
    H, h = np.asarray(H, dtype=float), np.asarray(h, dtype=float)
    found = bands(spec, np.concatenate([H, np.asarray(extra_heights, dtype=float)]), branch, rtol, progress, runs)
    radii = np.empty(H.shape)
    for height, band in found.items():
        rows = H == height
        radii[rows] = radii_on(band, h[rows])
    kinds = [found[float(Hi)].kind for Hi in H]
    return radii, kinds, found
