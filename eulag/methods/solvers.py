"""The driver: one ``solve`` and one ``extremals`` for every cell and every method.

A :class:`~eulag.model.Cell` is the problem; a method is the algorithm
(``solve(cell, method=...)``).  Every method implements the same small
protocol, :class:`Method`, on the unit cell (R_s = 1) and answers with a
:class:`~eulag.model.MethodResult` (a status with its message, the bands, the
cost); the driver scales the bands back and turns a failed status into a
:class:`~eulag.model.SolveError` that says what was tried.
"""
from __future__ import annotations

import dataclasses
import time
import warnings
from typing import Optional, Protocol, Sequence, Tuple, Union, runtime_checkable

from eulag.methods import family, forward, reverse
from eulag.methods.continuation import Continuation, check_continuation
from eulag.model import Band, Cell, IncompleteSearchWarning, MethodResult, SolveError, Status, as_cell, check_rtol
from eulag.shots import common


#: Friction layers: (height, mu) pairs, heights increasing (lengths in the units of R_s).
Layers = Sequence[Tuple[float, float]]


@runtime_checkable
class Method(Protocol):
    """What a method provides: a name, a default tolerance and two calls on a unit cell."""
    name: str
    default_rtol: float

    def minimum(self, cell: Cell, kind: str, rtol: float) -> MethodResult:
        """The stable band of ``kind`` ('open' or 'closed'), or a status saying why there is none."""

    def extremals(self, cell: Cell, rtol: float) -> MethodResult:
        """Every extremal the method can find, least dissipation first."""


def not_searched(solver, cell):
    """What ``solver`` cannot see in ``cell`` ("" when it searches every kind of band): a method
    may say so by a ``not_searched(cell)`` of its own; the complete ones have none."""
    own = getattr(solver, "not_searched", None)
    return own(cell) if own is not None else ""


def _mark_incomplete(bands, solver, cell):
    """The bands with ``stats.not_searched`` set, and a warning, where the method is not complete."""
    missed = not_searched(solver, cell)
    if not missed:
        return bands
    warnings.warn(f"{solver.name} did not search {missed}: its least band is a local answer, not "
                  "necessarily the least-dissipation band (the default method searches every kind)",
                  IncompleteSearchWarning, stacklevel=3)
    return [dataclasses.replace(b, stats=dataclasses.replace(b.stats, not_searched=missed))
            if b.stats is not None else b for b in bands]


def _forward(ivp_method):
    return lambda: forward.ForwardShooting(ivp_method)


def _collocation():
    from eulag.methods.collocation import Collocation
    return Collocation()


def _direct(name):
    def make():
        from eulag.methods import direct
        return {"direct-gradient": direct.DirectGradient, "direct-random": direct.DirectRandom}[name]()
    return make


#: name -> factory of a fresh method object.
METHODS = {
    "family": family.FamilyMethod,
    "reverse": reverse.ReverseShooting,
    "forward": forward.ForwardShooting,
    "forward-RK45": _forward("RK45"),
    "forward-LSODA": _forward("LSODA"),
    "forward-Radau": _forward("Radau"),
    "bvp": _collocation,
    "direct-gradient": _direct("direct-gradient"),
    "direct-random": _direct("direct-random"),
}


def default_method(cell):
    """The fastest accurate path for the cell: the cached scale-free family where the cell has it."""
    return "family" if cell.is_plain else "reverse"


def get_method(method, cell=None):
    """The method object for a name (None = the cell's default); ValueError naming ``method`` otherwise."""
    if method is None:
        method = default_method(cell) if cell is not None else "family"
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, not {method!r}")
    return METHODS[method]()


def _prepare(H, Rs, surcharge, layers, inner_radius, wall_friction, method, rtol, janssen_length=None,
             pressure=None, continuation=None):
    law = None
    if pressure is not None:
        from eulag.equations.user_pressure import as_pressure
        law = as_pressure(pressure)
        if isinstance(H, Cell):
            raise ValueError("pressure: pass it in the Cell (pressure_law=) or with the cell's parameters, not "
                             "beside a Cell")
    cell = as_cell(H, Rs, surcharge, layers, inner_radius, wall_friction, janssen_length, law)
    solver = get_method(method, cell)
    if not cell.is_hydrostatic and solver.name != "reverse":
        what = "Janssen's pressure (janssen_length)" if cell.has_janssen else "a pressure of your own (pressure)"
        raise ValueError(f"method {solver.name!r} does not handle {what}; the default, 'reverse', does")
    if check_continuation(continuation) is not None and isinstance(solver, reverse.ReverseShooting):
        solver.continuation = continuation         # this call's method object, made for it
    return cell, cell.unit(), solver, check_rtol(rtol, solver.default_rtol)


def _scaled(bands, cell):
    return [b.scaled(cell.Rs) for b in bands] if cell.Rs != 1.0 else list(bands)


def _raise(solver, cell, rtol, results):
    if results and all(r.status is Status.UNSUPPORTED for _, r in results):
        # a method that does not handle the cell is bad input, not a failed solve
        raise ValueError(f"method {solver.name!r} does not handle the cell {cell.describe()}: "
                         f"{results[0][1].message}")
    said = "; ".join(f"{what}: {r.describe()}" for what, r in results)
    raise SolveError(f"{solver.name} (rtol={rtol:g}) in the cell {cell.describe()}: {said}")


def extremals(H: Union[float, Cell], Rs: float = 1.0, *, surcharge: float = 0.0, layers: Layers = (),
              inner_radius: float = 0.0, wall_friction: Optional[float] = None, method: Optional[str] = None,
              rtol: Optional[float] = None, janssen_length: Optional[float] = None,
              pressure: Optional[object] = None, continuation: Optional[Continuation] = None) -> list[Band]:
    """Every extremal band of the cell, sorted by dissipation.

    Parameters
    ----------
    H : float or Cell
        Filling height (1e-3 <= H/Rs <= 100), or a whole :class:`Cell`.
    Rs : float
        Radius of the resting disk.
    surcharge : float
        h0 = P0/(rho g) >= 0, the surcharge as a head of grains.
    layers : tuple of (height, mu)
        Friction layers: from ``height`` up the friction is ``mu`` (the bottom
        layer's is 1).  Bands refract by Snell's law at each interface
        (``Band.crossings``); bands deflected along an interface
        (``Band.segments``, constrained minimisers with ``morse_index`` None)
        are returned too by ``reverse``, the default.
    inner_radius, wall_friction : float, optional
        A split-bottom Couette cell: a still inner cylinder of radius R_i < Rs
        with wall friction mu_w (relative to the bottom layer's 1).  Bands may
        end on it (kind ``'wall'``, contact height ``h_top``, ``contact_angle``);
        there are then no cupolas.  Found by ``reverse``, the default.
    method : str, optional
        One of :data:`METHODS`.  The default is ``family`` for the plain cell
        (scale-free shots cached per process) and ``reverse`` otherwise
        (free-end families scanned and polished by Newton).  ``forward`` and
        ``forward-RK45/LSODA/Radau`` shoot from (Rs, 0); ``bvp`` is scipy's
        solve_bvp; ``direct-gradient`` and ``direct-random`` minimise the
        discretised D (one minimum, resolution from rtol).
    rtol : float, optional
        Relative tolerance of the integrator (default: the method's).
    janssen_length : float, optional
        lambda of Janssen's pressure rho g [lambda + (h0 - lambda) exp(-(H - h)/lambda)] in the
        unit of Rs (0.25 <= lambda/Rs <= 1e4); None or inf, the default, is the hydrostatic
        pressure.  Solved by ``reverse``, the default for such a cell.
    pressure : sympy expression or eulag.Pressure, optional
        A pressure head of your own, P(z) = p/(rho g) in the unit of Rs, z = H - h the depth
        (``eulag.Pressure(expression, **values)`` gives its other symbols' values): derived and
        generated at run time, solved by ``reverse`` on the numpy path.  Positive on 0 < z <= H;
        P(0) is the surface's load (no ``surcharge`` beside it).
    continuation : eulag.Continuation, optional
        One object for a run of cells that change a little from one to the next (a sweep, a map's
        row, a fit's evaluations): a layered, loaded, Couette or Janssen cell's certified search
        starts from the run's last one, where that cell is near (each parameter within 5 % of its
        scale), and runs cold where its certificate does not hold (:mod:`eulag.methods.continuation`).
        The answers are an independent solve's to the solve's tolerance.

    Returns
    -------
    list of Band
        Open and closed extremals, least dissipation first, each with its
        Morse index.  Near H/Rs = 1/sqrt(2) the plain cell has infinitely
        many; those with top radius or apex depth above 1e-9 Rs are returned.

    Raises
    ------
    ValueError
        For bad input, naming the argument.
    SolveError
        When the method finds no extremal or does not handle the cell.
    """
    cell, unit, solver, rtol = _prepare(H, Rs, surcharge, layers, inner_radius, wall_friction, method, rtol,
                                        janssen_length, pressure, continuation)
    result = solver.extremals(unit, rtol)
    if not result.success or not result.bands:
        _raise(solver, cell, rtol, [("extremals", result)])
    bands = _mark_incomplete(sorted(result.bands, key=lambda b: b.dissipation), solver, unit)
    return _scaled(bands, cell)


def solve(H: Union[float, Cell], Rs: float = 1.0, *, surcharge: float = 0.0, layers: Layers = (),
          inner_radius: float = 0.0, wall_friction: Optional[float] = None, method: Optional[str] = None,
          rtol: Optional[float] = None, janssen_length: Optional[float] = None,
          pressure: Optional[object] = None, continuation: Optional[Continuation] = None) -> Band:
    """The band of least dissipation in the cell.

    It is a local minimum, so only the stable band of each kind is computed
    (``Method.minimum``), and of a kind only where it can exist: in the plain
    cell no cupola is stable below H1 and no open band above H2.  The one
    with the smaller D is returned (in a layered cell, of every refracted and
    deflected candidate).  Parameters and errors as for :func:`extremals`.

    Examples
    --------
    >>> import eulag
    >>> band = eulag.solve(0.3)
    >>> band.kind, round(band.R_c, 6)
    ('open', 0.952783)
    >>> eulag.solve(0.3, surcharge=0.5).R_c < band.R_c
    True
    """
    t0 = time.perf_counter()
    cell, unit, solver, rtol = _prepare(H, Rs, surcharge, layers, inner_radius, wall_friction, method, rtol,
                                        janssen_length, pressure, continuation)
    results = [(kind, solver.minimum(unit, kind, rtol)) for kind in possible_minima(unit)]
    minima = [r.bands[0] for _, r in results if r.success and r.bands]
    if not minima:
        _raise(solver, cell, rtol, results)
    best = min(minima, key=lambda b: b.dissipation)
    if continuation is None and isinstance(best._curve, common._StoredSteps):
        best._curve.resolved()            # the band returned is laid out now (a run of cells reads none)
    # (what the search read of it stays: a Couette cell's samples)
    best = best._replaced(stats=_whole_solve(best.stats, [r for _, r in results], t0))
    return _scaled(_mark_incomplete([best], solver, unit), cell)[0]


def _whole_solve(stats, results, t0):
    """The stats of a solve: every kind's shots and evaluations (a search that one kind read from
    another's, cached, counted once) and the seconds of the whole solve; ``stats`` the winner's."""
    counted = [r.stats for r in results if r.stats is not None and not r.stats.cached]
    return dataclasses.replace(stats, shots=sum(s.shots for s in counted), nfev=sum(s.nfev for s in counted),
                               seconds=time.perf_counter() - t0,
                               cached=all(r.stats is None or r.stats.cached for r in results))


#: The plain cell's folds (R_s = 1), found by eulag.scenes.branches.transition and checked against
#: mpmath in the tests, rounded outward: a cupola is stable only for H/Rs >= H1, an open band
#: only for H/Rs <= H2.
PLAIN_H1, PLAIN_H2 = 0.6968031116, 0.7426791859


def possible_minima(unit):
    """The kinds whose stable band can exist in the unit cell (both where the cell has no such bound)."""
    if not unit.is_plain:
        return common.cell_kinds(unit)
    return tuple(kind for kind, ok in (("open", unit.H <= PLAIN_H2), ("closed", unit.H >= PLAIN_H1)) if ok)

