"""A cell's model against measurements: band positions and torques, residuals, chi-squared, p-value.

With a ``sigma`` per row, the normalised residual is (r - r_model)/sigma (a torque row's:
(T - T_model)/sigma_torque) and chi2 = the sum of their squares over every row, with as many
degrees of freedom as rows (nothing is fitted), and p the chance of a chi2 at least as large if
the model and the sigmas are right.  Without sigmas (a table of one kind) the residuals are scaled
by their own root mean square: chi2 then equals the number of rows by construction and no p-value
is given (``sigma_given`` is False, and the result says so).  A table of both kinds needs both
sigmas: the two kinds' residuals have different units, and only sigmas make them one chi2.

A torque row is compared with T = 2 pi g rho mu_1 D of the same band (:meth:`eulag.Band.torque`),
so torque rows need the ``density`` (kg/m^3), the bottom layer's ``friction`` mu_1 and the
``length_unit`` (metres per unit of R_s).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from eulag.data import predict as prediction
from eulag.data.measurements import Measurements, Source, read
from eulag.model.cell import check_janssen
from eulag.model.results import STANDARD_GRAVITY, _positive


#: The units of a result's numbers, said in its JSON.
UNITS = {"H": "the unit of Rs", "h": "the unit of Rs", "r": "the unit of Rs", "sigma": "the unit of Rs",
         "model_r": "the unit of Rs", "residual": "the unit of Rs", "normalised": "1 (residual / sigma)",
         "chi2": "1", "torque": "N m", "sigma_torque": "N m", "model_torque": "N m", "torque_residual": "N m",
         "density": "kg/m^3", "length_unit": "m per unit of Rs", "gravity": "m/s^2", "friction": "1"}


@dataclasses.dataclass(frozen=True)
class Material:
    """What turns a band's D into a torque in N m: ``density`` (kg/m^3), the bottom layer's ``friction``
    mu_1, ``length_unit`` (m per unit of R_s) and ``gravity`` (m/s^2)."""
    density: float
    friction: float
    length_unit: float
    gravity: float = STANDARD_GRAVITY

    def torque(self, band, friction=None) -> float:
        return band.torque(self.density, self.friction if friction is None else friction, self.length_unit,
                           self.gravity)


def material(table: Measurements, density, friction, length_unit, gravity=STANDARD_GRAVITY,
             friction_free=False) -> Optional[Material]:
    """The material for a table's torque rows, checked (a ValueError naming what is missing); None
    when the table has no torque rows."""
    if table.torques is None:
        return None
    from eulag.model.results import length_unit as unit_of
    missing = [name for name, value in (("density", density), ("friction", friction), ("length_unit", length_unit))
               if value is None and not (name == "friction" and friction_free)]
    if missing:
        raise ValueError(f"the table has torque rows: give {', '.join(missing)} (density in kg/m^3, friction the "
                         "bottom layer's mu_1, length_unit the metres in one unit of Rs)")
    return Material(_positive("density", density), 1.0 if friction is None else _positive("friction", friction),
                    unit_of(length_unit), _positive("gravity", gravity))


@dataclasses.dataclass(frozen=True)
class TorqueRow:
    """One torque measurement against the model: ``H`` in the unit of R_s, torques in N m;
    ``normalised`` is the residual over sigma_torque (or over the residuals' rms without sigmas)."""
    H: float
    torque: float
    sigma_torque: Optional[float]
    model_torque: float
    torque_residual: float
    normalised: float
    kind: str


@dataclasses.dataclass(frozen=True)
class Row:
    """One measurement against the model: lengths in the unit of R_s; ``normalised`` is the residual
    over sigma (or over the residuals' rms without sigmas); ``kind`` the kind of band compared with."""
    H: float
    h: float
    r: float
    sigma: Optional[float]
    model_r: float
    residual: float
    normalised: float
    kind: str


@dataclasses.dataclass(frozen=True)
class Comparison:
    """``rows`` (:class:`Row`), ``chi2``, ``dof``, ``p_value`` (None without sigmas), ``branch``,
    ``sigma_given``, the cell (``spec``) and the bands compared with (``bands``: {H: Band})."""
    rows: tuple
    chi2: float
    dof: int
    p_value: Optional[float]
    branch: str
    sigma_given: bool
    spec: prediction.CellSpec
    bands: dict = dataclasses.field(repr=False, compare=False)
    torque_rows: tuple = ()
    material: Optional[Material] = None

    @property
    def note(self) -> str:
        return ("" if self.sigma_given else "no sigma in the table: residuals scaled by their rms, so chi2 = "
                "the number of rows and no p-value")

    def as_dict(self) -> dict:
        """JSON-ready: lengths in the unit of R_s."""
        return {"units": UNITS, "eulag": _version(), "cell": cell_record(self.spec), "branch": self.branch,
                "material": None if self.material is None else dataclasses.asdict(self.material),
                "chi2": self.chi2, "dof": self.dof, "p_value": self.p_value,
                "sigma_given": self.sigma_given, "note": self.note,
                "rows": [dataclasses.asdict(r) for r in self.rows],
                "torque_rows": [dataclasses.asdict(r) for r in self.torque_rows]}


def _version():
    from eulag import __version__
    return __version__


def cell_record(spec) -> dict:
    """The cell a result was computed for, for a saved file to stand alone (lengths in the unit of Rs)."""
    return {"Rs": spec.Rs, "surcharge": spec.surcharge, "layers": [list(x) for x in spec.layers],
            "inner_radius": spec.inner_radius, "wall_friction": spec.wall_friction,
            "janssen_length": spec.janssen_length}


def chi2_p_value(chi2: float, dof: int) -> float:
    """P(chi-squared with ``dof`` degrees of freedom >= chi2)."""
    from scipy.stats import chi2 as distribution
    return float(distribution.sf(chi2, dof))


def compare(data: Source, *, Rs: float = 1.0, surcharge: float = 0.0, layers=(), inner_radius: float = 0.0,
            wall_friction: Optional[float] = None, branch: str = "global", rtol: Optional[float] = None,
            density: Optional[float] = None, friction: Optional[float] = None, length_unit=None,
            gravity: float = STANDARD_GRAVITY, progress=None, janssen_length: Optional[float] = None) -> Comparison:
    """Compare measured band positions and torques with the model's bands of the cell (lengths in
    the unit of Rs, torques in N m).

    Parameters
    ----------
    data : path, mapping of columns, sequence of rows or Measurements
        The table (columns H, h, r, sigma, torque, sigma_torque; see :mod:`eulag.data.measurements`).
    Rs, surcharge, layers, inner_radius, wall_friction, janssen_length
        The cell without its filling height, as for :func:`eulag.solve`; at each measured H the
        layers that start below H.
    branch : str
        Which band each row is compared with: 'global' (least dissipation), 'open', 'closed', 'wall'
        (the stable band of that kind), 'filling' or 'emptying' (the band followed as the cell is
        filled or emptied slowly).
    density, friction, length_unit, gravity
        For torque rows (required where the table has any): kg/m^3, the bottom layer's mu_1, metres
        per unit of Rs (or 'mm', 'cm', 'm', 'in', 'um'), m/s^2.
    progress : callable, optional
        ``progress(done, total)`` after each filling height solved.

    Returns
    -------
    Comparison
    """
    prediction.check_branch(branch)
    Rs = prediction.check_spec_Rs(Rs)
    spec = prediction.CellSpec(Rs, surcharge, tuple(tuple(x) for x in layers), inner_radius, wall_friction,
                               check_janssen(janssen_length, Rs))
    spec.check()
    prediction.check_branch(branch, spec)
    table = read(data)
    mat = material(table, density, friction, length_unit, gravity)
    table.check_cell(spec.Rs)
    _check_sigmas(table)
    model_r, kinds, found = prediction.predict(spec, table.H, table.h, branch, rtol, extra_heights=_torque_heights(table),
                                               progress=progress)
    model_T, T_kinds = model_torques(table, found, mat)
    return _comparison(table, model_r, kinds, found, branch, spec, table.rows, model_T, T_kinds, mat)


def _torque_heights(table):
    return table.torques.H if table.torques is not None else ()


def _check_sigmas(table):
    """A table of both kinds needs both sigmas (the module's docstring)."""
    if table.torques is not None and len(table) and (table.sigma is None) != (table.torques.sigma is None):
        raise ValueError("a table of positions and torques needs sigma for both kinds or for neither "
                         "(sigma for the positions, sigma_torque for the torques)")
    if table.torques is not None and len(table) and table.sigma is None:
        raise ValueError("a table of positions and torques needs sigma and sigma_torque: only they make the two "
                         "kinds' residuals (lengths and N m) one chi2")


def model_torques(table, found, mat, friction=None):
    """(model torque at each torque row, the kind of band) from the bands ``found`` ({H: Band})."""
    if table.torques is None:
        return np.zeros(0), []
    bands = [found[float(H)] for H in table.torques.H]
    return np.array([mat.torque(b, friction) for b in bands]), [b.kind for b in bands]


def _scaled(residual, sigma):
    if sigma is not None:
        return residual / sigma
    rms = math.sqrt(float(np.mean(residual ** 2))) if residual.size else 0.0
    return residual / rms if rms > 0 else np.zeros_like(residual)


def _comparison(table: Measurements, model_r, kinds, found, branch, spec, dof, model_T=np.zeros(0), T_kinds=(),
                mat=None):
    residual = table.r - model_r
    normalised = _scaled(residual, table.sigma)
    T = table.torques
    T_residual = (T.torque - model_T) if T is not None else np.zeros(0)
    T_normalised = _scaled(T_residual, T.sigma if T is not None else None)
    chi2 = float(np.sum(normalised ** 2) + np.sum(T_normalised ** 2))
    sigma_given = (table.sigma is not None or not len(table)) and (T is None or T.sigma is not None)
    p = chi2_p_value(chi2, dof) if sigma_given and dof > 0 else None
    rows = tuple(Row(float(table.H[i]), float(table.h[i]), float(table.r[i]),
                     None if table.sigma is None else float(table.sigma[i]), float(model_r[i]),
                     float(residual[i]), float(normalised[i]), kinds[i]) for i in range(len(table)))
    torque_rows = () if T is None else tuple(
        TorqueRow(float(T.H[i]), float(T.torque[i]), None if T.sigma is None else float(T.sigma[i]), float(model_T[i]),
                  float(T_residual[i]), float(T_normalised[i]), T_kinds[i]) for i in range(len(T)))
    return Comparison(rows, chi2, dof, p, branch, sigma_given, spec, found, torque_rows, mat)
