"""A cell's model against measured band positions: residuals, chi-squared and its p-value.

With a ``sigma`` per row, the normalised residual is (r - r_model)/sigma and
chi2 = sum of its squares, with as many degrees of freedom as rows (nothing is fitted), and p the
chance of a chi2 at least as large if the model and the sigmas are right.  Without sigmas the
residuals are scaled by their own root mean square: chi2 then equals the number of rows by
construction and no p-value is given (``sigma_given`` is False, and the result says so).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from eulag.data import predict as prediction
from eulag.data.measurements import Measurements, Source, read


#: The units of a result's numbers, said in its JSON.
UNITS = {"H": "the unit of Rs", "h": "the unit of Rs", "r": "the unit of Rs", "sigma": "the unit of Rs",
         "model_r": "the unit of Rs", "residual": "the unit of Rs", "normalised": "1 (residual / sigma)",
         "chi2": "1"}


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

    @property
    def note(self) -> str:
        return ("" if self.sigma_given else "no sigma in the table: residuals scaled by their rms, so chi2 = "
                "the number of rows and no p-value")

    def as_dict(self) -> dict:
        """JSON-ready: lengths in the unit of R_s."""
        return {"units": UNITS, "branch": self.branch, "chi2": self.chi2, "dof": self.dof, "p_value": self.p_value,
                "sigma_given": self.sigma_given, "note": self.note,
                "rows": [dataclasses.asdict(r) for r in self.rows]}


def chi2_p_value(chi2: float, dof: int) -> float:
    """P(chi-squared with ``dof`` degrees of freedom >= chi2)."""
    from scipy.stats import chi2 as distribution
    return float(distribution.sf(chi2, dof))


def compare(data: Source, *, Rs: float = 1.0, surcharge: float = 0.0, layers=(), inner_radius: float = 0.0,
            wall_friction: Optional[float] = None, branch: str = "global", rtol: Optional[float] = None) -> Comparison:
    """Compare measured band positions with the model's bands of the cell (lengths in the unit of Rs).

    Parameters
    ----------
    data : path, mapping of columns, sequence of rows or Measurements
        The table (columns H, h, r, sigma; see :mod:`eulag.data.measurements`).
    Rs, surcharge, layers, inner_radius, wall_friction
        The cell without its filling height, as for :func:`eulag.solve`; at each measured H the
        layers that start below H.
    branch : str
        Which band each row is compared with: 'global' (least dissipation), 'open', 'closed', 'wall'
        (the stable band of that kind), 'filling' or 'emptying' (the band followed as the cell is
        filled or emptied slowly).

    Returns
    -------
    Comparison
    """
    prediction.check_branch(branch)
    spec = prediction.CellSpec(Rs, surcharge, tuple(tuple(x) for x in layers), inner_radius, wall_friction)
    spec.check()
    table = read(data)
    table.check_cell(spec.Rs)
    model_r, kinds, found = prediction.predict(spec, table.H, table.h, branch, rtol)
    return _comparison(table, model_r, kinds, found, branch, spec, dof=len(table))


def _comparison(table: Measurements, model_r, kinds, found, branch, spec, dof):
    residual = table.r - model_r
    if table.sigma is not None:
        normalised = residual / table.sigma
    else:
        rms = math.sqrt(float(np.mean(residual ** 2)))
        normalised = residual / rms if rms > 0 else np.zeros_like(residual)
    chi2 = float(np.sum(normalised ** 2))
    p = chi2_p_value(chi2, dof) if table.sigma is not None and dof > 0 else None
    rows = tuple(Row(float(table.H[i]), float(table.h[i]), float(table.r[i]),
                     None if table.sigma is None else float(table.sigma[i]), float(model_r[i]),
                     float(residual[i]), float(normalised[i]), kinds[i]) for i in range(len(table)))
    return Comparison(rows, chi2, dof, p, branch, table.sigma is not None, spec, found)
