"""Fit a cell's unknown parameters to measured band positions, with honest errors.

The free parameters are any of ``wall_friction``, ``layer_mu_K`` and ``layer_height_K`` (K = 1 for
the first interface), ``surcharge`` and ``split_radius`` (the effective R_s, the band's foot).  The
fit minimises chi2 = sum ((r - r_model)/sigma)**2 over the rows (sigma = 1 without sigmas, whose
errors are then scaled by chi2/dof) in two stages: a global one (a grid over the bounds, since chi2
jumps where the least band changes kind) and a local one (scipy's least_squares from the grid's
best point, with the sensitivities below as its Jacobian).

**Sensitivities** d r_model / d theta are central differences of accurate solves extrapolated by
Richardson (steps h and h/2, error of order h**4 with h = 1e-3 of the parameter's scale):
about 1e-9 relative where the band is smooth in theta, tested against plain differences.

**Errors** are the square roots of the diagonal of (J^T J)^-1 at the optimum (J: the sensitivities
over sigma), the correlation its normalised form.  A parameter the data cannot fix (no modelled
radius moves with it, or it moves them only as another one does) is reported in ``unidentified``
with the reason, and gets no value.  Each parameter's **profile** is chi2 over its bounds with the
others held at the optimum (a conditional profile), with the interval where it lies within 1 of
the minimum.
"""
from __future__ import annotations

import dataclasses
import math
import re
import time
from typing import Callable, Optional

import numpy as np

from eulag.data import predict as prediction
from eulag.data.compare import (
    UNITS,
    Material,
    Row,
    TorqueRow,
    _check_sigmas,
    cell_record,
    chi2_p_value,
    material,
    model_torques,
)
from eulag.model.results import STANDARD_GRAVITY
from eulag.data.measurements import Source, read
from eulag.model import SolveError
from eulag.model.cell import JANSSEN_MIN, check_janssen

_NAME = re.compile(r"^(wall_friction|surcharge|split_radius|friction|janssen_length|layer_mu_(\d+)|layer_height_(\d+))$")
#: Richardson's base step, as a fraction of a parameter's scale.
SENSITIVITY_STEP = 1e-3
#: Grid points per free parameter in the global stage, by the number of free parameters.
GRID_POINTS = {1: 9, 2: 5, 3: 3}


def parameter_names(spec: prediction.CellSpec) -> list:
    names = ["wall_friction", "surcharge", "split_radius", "janssen_length"]
    for k in range(1, len(spec.layers) + 1):
        names += [f"layer_mu_{k}", f"layer_height_{k}"]
    return names


def check_free(free, spec: prediction.CellSpec) -> tuple:
    """The free parameters' names, checked against the cell (a ValueError naming ``free``)."""
    if isinstance(free, str):
        free = [free]
    free = [str(x).replace("-", "_") for x in free]
    if not free:
        raise ValueError("free: name at least one parameter to fit")
    for name in free:
        m = _NAME.match(name)
        if not m:
            raise ValueError(f"free: unknown parameter {name!r} (choose from wall_friction, surcharge, "
                             "split_radius, friction, janssen_length, layer_mu_K, layer_height_K)")
        k = m.group(2) or m.group(3)
        if k is not None and not 1 <= int(k) <= len(spec.layers):
            raise ValueError(f"free: {name} names interface {k}, but the cell has {len(spec.layers)} "
                             f"(give it with layers=/--layer)")
        if name == "wall_friction" and not spec.inner_radius:
            raise ValueError("free: wall_friction needs a Couette cell (inner_radius=/--inner-radius)")
    if len(set(free)) != len(free):
        raise ValueError(f"free: a parameter is named twice in {free}")
    return tuple(free)


def value_of(spec, name):
    if name == "friction":
        raise ValueError("friction is a property of the material, not of the cell")
    if name == "wall_friction":
        return spec.wall_friction
    if name == "surcharge":
        return spec.surcharge
    if name == "split_radius":
        return spec.Rs
    if name == "janssen_length":
        return spec.janssen_length
    kind, k = name.rsplit("_", 1)
    height, mu = spec.layers[int(k) - 1]
    return mu if kind == "layer_mu" else height


def with_values(spec, names, values) -> prediction.CellSpec:
    layers = [list(x) for x in spec.layers]
    change = {}
    for name, v in zip(names, values):
        v = float(v)
        if name == "friction":              # the material's, applied to the torques (_Model)
            continue
        if name == "wall_friction":
            change["wall_friction"] = v
        elif name == "surcharge":
            change["surcharge"] = v
        elif name == "split_radius":
            change["Rs"] = v
        elif name == "janssen_length":
            change["janssen_length"] = v
        else:
            kind, k = name.rsplit("_", 1)
            layers[int(k) - 1][1 if kind == "layer_mu" else 0] = v
    return dataclasses.replace(spec, layers=tuple(tuple(x) for x in layers), **change)


def default_bounds(spec, name, table):
    """The range a parameter is searched over unless given."""
    if name in ("wall_friction", "friction"):
        return (0.05, 2.0)
    if name == "surcharge":
        return (0.0, 2.0 * spec.Rs)
    if name == "split_radius":
        return ((float(np.max(table.r)) * 1.0000001 if len(table) else 0.5 * spec.Rs), 1.5 * spec.Rs)
    if name == "janssen_length":                      # Cell's range from its floor, 0.25 Rs
        return (JANSSEN_MIN * spec.Rs, 10.0 * spec.Rs)
    kind, k = name.rsplit("_", 1)
    k = int(k) - 1
    if kind == "layer_mu":
        return (0.1, 10.0)
    below = spec.layers[k - 1][0] if k > 0 else 0.0
    above = spec.layers[k + 1][0] if k + 1 < len(spec.layers) else float(np.max(_all_heights(table)))
    gap = 1e-3 * (above - below)
    return (below + gap, above - gap)


@dataclasses.dataclass(frozen=True)
class FitResult:
    """``params`` and ``errors`` ({name: value}, lengths in the unit of R_s), ``correlation`` ({name:
    {name: rho}}), ``chi2``, ``dof``, ``p_value`` (None without sigmas), ``rows`` (:class:`Row`, the
    residuals at the optimum with the kind each was matched to), ``unidentified`` ([{name, reason}]),
    ``profiles`` ({name: {values, chi2, interval}}), ``sensitivities`` ({name: [d r_model/d theta per
    row]}), ``sigma_given``, ``evaluations`` (model evaluations, ``followed_evaluations`` of them
    the sensitivities' that followed the bands of the evaluation they differ from), ``seconds``."""
    params: dict
    errors: dict
    correlation: dict
    chi2: float
    dof: int
    p_value: Optional[float]
    rows: tuple
    unidentified: list
    profiles: dict
    sensitivities: dict
    sigma_given: bool
    evaluations: int
    seconds: float
    branch: str
    #: {name: 'lower' or 'upper'}: the parameters whose best value is that bound (no symmetric error;
    #: their profile's interval is one-sided, from the bound)
    at_bound: dict = dataclasses.field(default_factory=dict)
    #: {name: [lo, hi]}: the bounds searched, in the unit of each parameter
    bounds: dict = dataclasses.field(default_factory=dict)
    #: the torque rows against the model at the optimum (:class:`eulag.data.compare.TorqueRow`)
    torque_rows: tuple = ()
    #: the cell fitted (its fixed parameters; the fitted ones are in ``params``) and the material
    spec: Optional[prediction.CellSpec] = None
    material: Optional[Material] = None
    followed_evaluations: int = 0

    @property
    def note(self) -> str:
        return ("" if self.sigma_given else "no sigma in the table: errors scaled by the residuals "
                "(chi2/dof), no p-value")

    def as_dict(self) -> dict:
        return {"units": dict(UNITS, wall_friction="1 (relative to the bottom layer's friction)",
                              layer_mu_K="1 (relative to the bottom layer's friction)",
                              layer_height_K="the unit of Rs", surcharge="the unit of Rs (a head of grains)",
                              split_radius="the unit of Rs", friction="1 (the bottom layer's mu_1)",
                              janssen_length="the unit of Rs (Janssen's lambda)"),
                "params": self.params, "errors": self.errors, "correlation": self.correlation, "chi2": self.chi2,
                "dof": self.dof, "p_value": self.p_value, "rows": [dataclasses.asdict(r) for r in self.rows],
                "unidentified": self.unidentified, "profiles": self.profiles, "branch": self.branch,
                "at_bound": self.at_bound, "bounds": self.bounds,
                "cell": None if self.spec is None else cell_record(self.spec),
                "material": None if self.material is None else dataclasses.asdict(self.material),
                "torque_rows": [dataclasses.asdict(r) for r in self.torque_rows], "eulag": _version(),
                "sigma_given": self.sigma_given, "note": self.note, "evaluations": self.evaluations,
                "followed_evaluations": self.followed_evaluations, "seconds": self.seconds}


def _all_heights(table):
    """The filling heights of every row, positions and torques."""
    return np.concatenate([table.H, table.torques.H if table.torques is not None else np.zeros(0)])


class _Model:
    """The residuals of one table (positions, then torques) against the cell at parameter values, counted."""

    def __init__(self, table, spec, names, branch, rtol, mat=None):
        self.table, self.spec, self.names, self.branch, self.rtol, self.mat = table, spec, names, branch, rtol, mat
        T = table.torques
        self.data = np.concatenate([table.r, T.torque if T is not None else np.zeros(0)])
        self.sigma = np.concatenate([table.sigma if table.sigma is not None else np.ones(len(table)),
                                     (T.sigma if T.sigma is not None else np.ones(len(T))) if T is not None
                                     else np.zeros(0)])
        self.friction = names.index("friction") if "friction" in names else None
        self.evaluations = self.followed = 0
        self.searched_in_followed = 0                  # cells of followed evaluations that were searched after all
        self._last = None                              # (theta, {H: Continuation}) of the last full evaluation

    def radii(self, theta, follow=None):
        """The model's value at every row (radii, then torques) and the kind of band each was matched to.
        ``follow``: the runs of a full evaluation at a nearby theta (:meth:`runs_at`), whose least bands
        are followed into this evaluation's cells with no search (a sensitivity's evaluation)."""
        self.evaluations += 1
        spec = with_values(self.spec, self.names, theta)
        heights = self.table.torques.H if self.table.torques is not None else ()
        if follow is not None:
            runs = {H: run.follower() for H, run in follow.items()}
            self.followed += 1
        else:                  # each height's search recorded (the protocols make their own runs)
            runs = None if self.branch in ("filling", "emptying") else {}
        radii, kinds, found = prediction.predict(spec, self.table.H, self.table.h, self.branch, self.rtol,
                                                 extra_heights=heights, runs=runs)
        if follow is None and runs is not None:
            self._last = (np.array(theta, dtype=float), runs)
        elif follow is not None:
            self.searched_in_followed += sum(run.cold for run in runs.values())
        mu = None if self.friction is None else float(theta[self.friction])
        torques, torque_kinds = model_torques(self.table, found, self.mat, mu)
        return np.concatenate([radii, torques]), list(kinds) + list(torque_kinds)

    def runs_at(self, theta):
        """The runs of the full evaluation at ``theta`` (the last one's where it was there, else one
        made now), or None (the protocols: each evaluation searches)."""
        if self.branch in ("filling", "emptying"):
            return None
        if self._last is None or not np.array_equal(self._last[0], theta):
            self.radii(theta)
        return self._last[1]

    def near(self, theta):
        """r_model at thetas near ``theta`` as the sensitivities need them: each band the full
        evaluation's at ``theta`` followed along its branch (:class:`eulag.methods.continuation.Following`)."""
        runs = self.runs_at(theta)
        return lambda t: self.radii(t, follow=runs)[0]

    def residuals(self, theta):
        try:
            values, _ = self.radii(theta)
        except (SolveError, ValueError):
            return np.full(self.data.size, 1e3)        # no band (or no cell) there: far off
        return (self.data - values) / self.sigma


def sensitivities(model_radii: Callable, theta, scales, bounds) -> np.ndarray:
    """d r_model / d theta_j at ``theta`` (rows x parameters), extrapolated by Richardson from steps h
    and h/2, h = SENSITIVITY_STEP x scale: central differences where theta_j lies at least 2h inside
    its bounds, one-sided ones (into the box, second order before extrapolation) where it lies
    nearer a bound, as on it: a parameter at its bound has a slope there too."""
    theta = np.asarray(theta, dtype=float)
    columns = []
    for j in range(theta.size):
        lo, hi = bounds[j]
        h = SENSITIVITY_STEP * scales[j]

        def at(delta):
            t = theta.copy()
            t[j] += delta
            return model_radii(t)
        if theta[j] - lo >= 2 * h and hi - theta[j] >= 2 * h:
            d1 = (at(h) - at(-h)) / (2 * h)
            d2 = (at(h / 2) - at(-h / 2)) / h
            columns.append((4 * d2 - d1) / 3)
            continue
        side = 1.0 if theta[j] - lo < hi - theta[j] else -1.0      # step into the box
        h = min(h, 0.25 * (hi - lo))
        f0 = at(0.0)

        def one_sided(step):                 # (-3 f(0) + 4 f(step) - f(2 step)) / (2 step): error O(step**2)
            return side * (-3 * f0 + 4 * at(side * step) - at(2 * side * step)) / (2 * step)
        columns.append((4 * one_sided(h / 2) - one_sided(h)) / 3)
    return np.column_stack(columns)


def check_bounds(name: str, lo, hi, table=None) -> tuple:
    """A free parameter's bounds (lo, hi) in the user's unit, checked before any work: two finite
    numbers, lo < hi, inside the parameter's own range; the split radius's upper bound must let a
    band reach the largest measured r.  A ValueError naming ``bounds`` and the parameter."""
    floor = {"wall_friction": (0.0, False, "a wall friction mu_w > 0"),
             "friction": (0.0, False, "a friction coefficient mu_1 > 0"),
             "surcharge": (0.0, True, "a surcharge head h0 >= 0"),
             "split_radius": (0.0, False, "a split radius Rs > 0"),
             "janssen_length": (0.0, False, "a Janssen length lambda > 0")}
    if name.startswith("layer_mu_"):
        floor[name] = (0.0, False, "a layer's friction mu > 0")
    elif name.startswith("layer_height_"):
        floor[name] = (0.0, False, "an interface height h > 0")
    least, closed, what = floor[name]
    if lo < least or (lo == least and not closed):
        raise ValueError(f"bounds: {name} = {lo:.12g} .. {hi:.12g} reaches below {what}")
    if name == "split_radius" and table is not None and len(table):
        slack = 3 * table.sigma if table.sigma is not None else np.zeros(len(table))
        reach = table.r - slack
        i = int(np.argmax(reach))
        if hi * (1 + 1e-12) < reach[i]:
            raise ValueError(f"bounds: split_radius up to {hi:.12g} cannot reach the data: every band lies at r <= "
                             f"Rs, and row {i + 1} has r = {table.r[i]:.12g}"
                             f"{' (more than 3 sigma above)' if table.sigma is not None else ''}")
    return lo, hi


def _bounds_pair(name, value):
    """The user's (lo, hi) for ``name`` as two floats; a ValueError naming ``bounds`` otherwise."""
    try:
        lo, hi = value
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        raise ValueError(f"bounds: {name} needs two numbers (lo, hi), not {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"bounds: {name} needs lo < hi, finite, not ({lo!r}, {hi!r})")
    return lo, hi


def fit(data: Source, free, *, Rs: float = 1.0, surcharge: float = 0.0, layers=(), inner_radius: float = 0.0,
        wall_friction: Optional[float] = None, branch: str = "global", bounds: Optional[dict] = None,
        rtol: Optional[float] = None, profile_points: int = 15,
        progress: Optional[Callable[[str], None]] = None, density: Optional[float] = None,
        friction: Optional[float] = None, length_unit=None, gravity: float = STANDARD_GRAVITY,
        janssen_length: Optional[float] = None) -> FitResult:
    """Fit the ``free`` parameters of the cell to measured band positions (weighted least squares).

    Parameters
    ----------
    data : table
        The measurements (see :mod:`eulag.data.measurements`); lengths in the unit of Rs.
    free : sequence of str
        The parameters to fit: ``wall_friction``, ``layer_mu_K``, ``layer_height_K``, ``surcharge``,
        ``split_radius``, ``friction`` (torque rows), ``janssen_length`` (Janssen's lambda).  Their values in the cell arguments are ignored (the grid decides the start).
    Rs, surcharge, layers, inner_radius, wall_friction, janssen_length
        The cell, as for :func:`eulag.solve`, without its filling height.  A free layer parameter
        needs its layer given (any value).
    branch : str
        Which band each row is matched to, as for :func:`eulag.compare`.
    bounds : dict, optional
        {name: (lo, hi)} for the free parameters (defaults: wall friction 0.05-2, layer friction
        0.1-10, a layer height between its neighbours, surcharge 0-2 Rs, split radius from the
        largest measured r to 1.5 Rs, Janssen length 0.25-10 Rs).
    progress : callable, optional
        Called with a line of text at each stage.

    Returns
    -------
    FitResult
    """
    from scipy.optimize import least_squares
    t0 = time.perf_counter()
    say = progress or (lambda text: None)
    prediction.check_branch(branch)
    layers = tuple(tuple(x) for x in layers)
    if wall_friction is None and inner_radius:
        wall_friction = 1.0
    Rs = prediction.check_spec_Rs(Rs)
    spec = prediction.CellSpec(Rs, surcharge, layers, inner_radius, wall_friction, check_janssen(janssen_length, Rs))
    names = check_free(free, spec)
    prediction.check_branch(branch, spec)
    table = read(data)
    if "friction" in names and table.torques is None:
        raise ValueError("free: friction is fixed by torque rows (columns H, torque), and the table has none")
    mat = material(table, density, friction, length_unit, gravity, friction_free="friction" in names)
    _check_sigmas(table)
    given = {} if bounds is None else {str(k).replace("-", "_"): v for k, v in bounds.items()}
    for name in given:
        if name not in names:
            raise ValueError(f"bounds: {name} is not a free parameter ({', '.join(names)})")
    box = []
    for name in names:
        if name in given:
            lo, hi = _bounds_pair(name, given[name])
            box.append(check_bounds(name, lo, hi, table))
        else:
            box.append(tuple(float(x) for x in default_bounds(spec, name, table)))
    spec.check()
    table.check_cell(box[names.index("split_radius")][1] if "split_radius" in names else spec.Rs,
                     n_free=len(names))
    model = _Model(table, spec, names, branch, rtol, mat)

    # global stage: a grid over the bounds (chi2 jumps where the least band changes kind)
    n_grid = GRID_POINTS.get(len(names), 3)
    axes = [np.linspace(lo + 0.02 * (hi - lo), hi - 0.02 * (hi - lo), n_grid) for lo, hi in box]
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(names), -1).T
    say(f"global stage: {len(grid)} cells on a grid over the bounds")
    chi2s = [float(np.sum(model.residuals(theta) ** 2)) for theta in grid]
    start = grid[int(np.argmin(chi2s))]

    # local stage: least squares from the grid's best point, the sensitivities as its Jacobian
    # each parameter's scale: its size, or a tenth of its range where it is near 0
    scales = np.array([max(abs(x), 0.1 * (hi - lo)) for (lo, hi), x in zip(box, start)])

    def jacobian(theta):
        try:
            return -sensitivities(model.near(theta), theta, scales, box) / model.sigma[:, None]
        except (SolveError, ValueError):
            return np.zeros((table.rows, len(names)))
    say("local stage: least squares with Richardson sensitivities")
    lower, upper = np.array([b[0] for b in box]), np.array([b[1] for b in box])
    solution = least_squares(model.residuals, start, jac=jacobian, bounds=(lower, upper), x_scale=scales,
                             xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=60)
    theta = solution.x.copy()
    sens = sensitivities(model.near(theta), theta, scales, box)
    radii, kinds = model.radii(theta)
    residual = (model.data - radii) / model.sigma
    # a parameter on its bound is reported there (lmfit's rule): the data would take it further out
    say("errors and identifiability")
    gradient = -2.0 * (residual / model.sigma) @ sens             # d chi2 / d theta
    at_bound = {}
    for j, name in enumerate(names):
        lo, hi = box[j]
        near = 1e-8 * (hi - lo)
        side = int(solution.active_mask[j])
        if side < 0 or (theta[j] - lo <= near and gradient[j] >= 0):
            theta[j], at_bound[name] = lo, "lower"
        elif side > 0 or (hi - theta[j] <= near and gradient[j] <= 0):
            theta[j], at_bound[name] = hi, "upper"
    if at_bound:
        radii, kinds = model.radii(theta)
        residual = (model.data - radii) / model.sigma
    chi2 = float(np.sum(residual ** 2))

    # errors from the sensitivities at the optimum; unidentified parameters get no number, and one on
    # its bound no symmetric one (its interval is one-sided)
    unidentified = []
    for j, name in enumerate(names):
        reason = _unidentified_reason(spec, name, table, sens[:, j], scales[j])
        if reason.startswith("no modelled radius") and _moves_elsewhere(model.near, theta, j, scales, box, spec):
            reason = ""
        if reason:
            unidentified.append({"name": name, "reason": reason})
    keep = [j for j, name in enumerate(names) if name not in {u["name"] for u in unidentified}]
    free_inside = [j for j in keep if names[j] not in at_bound]
    J = sens[:, free_inside] / model.sigma[:, None]
    dof = table.rows - len(keep)
    sigma_given = (table.sigma is not None or not len(table)) and (table.torques is None or table.torques.sigma is not None)
    errors, correlation = {}, {}
    if free_inside:
        u, s, vt = np.linalg.svd(J * scales[free_inside], full_matrices=False)
        if s[-1] <= 1e-10 * s[0]:
            worst = free_inside[int(np.argmax(np.abs(vt[-1])))]
            partner = free_inside[int(np.argsort(np.abs(vt[-1]))[-2])] if len(free_inside) > 1 else worst
            unidentified.append({"name": names[worst], "reason": f"it moves the modelled radii only as "
                                 f"{names[partner]} does (the sensitivities are linearly dependent)"})
            keep = [j for j in keep if j != worst]
            free_inside = [j for j in free_inside if j != worst]
            J = sens[:, free_inside] / model.sigma[:, None]
            dof = table.rows - len(keep)
    scale2 = chi2 / max(dof, 1) if not sigma_given else 1.0
    # the error of each parameter with the others held (for the profile's points near the optimum)
    conditional = {}
    for j in keep:
        info_jj = float(np.sum((sens[:, j] / model.sigma) ** 2))
        conditional[names[j]] = math.sqrt(scale2 / info_jj) if info_jj > 0 else 0.1 * (box[j][1] - box[j][0])
    if free_inside:
        info = J.T @ J
        cov = np.linalg.inv(info) * scale2
        cov = 0.5 * (cov + cov.T)                                  # symmetric to the last bit
        err = np.sqrt(np.diag(cov))
        for a, ja in enumerate(free_inside):
            errors[names[ja]] = float(err[a])
            correlation[names[ja]] = {names[jb]: 1.0 if a == b else float(cov[a, b] / (err[a] * err[b]))
                                      for b, jb in enumerate(free_inside)}
    params = {names[j]: float(theta[j]) for j in keep}

    # conditional profiles over the bounds
    profiles = {}
    for j in keep:
        say(f"profile of {names[j]}")
        # the bounds, and points near the optimum on the scale of the conditional error
        near = theta[j] + conditional[names[j]] * np.array([-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0])
        values = np.linspace(box[j][0], box[j][1], profile_points)
        values = np.unique(np.clip(np.append(values, near), box[j][0], box[j][1]))
        curve = []
        for v in values:
            t = theta.copy()
            t[j] = v
            curve.append(float(np.sum(model.residuals(t) ** 2)))
        interval = _crossings(values, np.array(curve), theta[j], chi2 + scale2)
        on_bound = at_bound.get(names[j])
        if on_bound == "lower":
            interval[0] = float(box[j][0])
        elif on_bound == "upper":
            interval[1] = float(box[j][1])
        profiles[names[j]] = {"values": values.tolist(), "chi2": curve, "interval": interval,
                              "one_sided": on_bound is not None}
    p = chi2_p_value(chi2, dof) if sigma_given and dof > 0 else None
    rows = tuple(Row(float(table.H[i]), float(table.h[i]), float(table.r[i]),
                     None if table.sigma is None else float(table.sigma[i]), float(radii[i]),
                     float(table.r[i] - radii[i]), float(residual[i]), kinds[i]) for i in range(len(table)))
    n, T = len(table), table.torques
    torque_rows = () if T is None else tuple(
        TorqueRow(float(T.H[i]), float(T.torque[i]), None if T.sigma is None else float(T.sigma[i]),
                  float(radii[n + i]), float(T.torque[i] - radii[n + i]), float(residual[n + i]), kinds[n + i])
        for i in range(len(T)))
    return FitResult(params, errors, correlation, chi2, dof, p, rows, unidentified, profiles,
                     {names[j]: sens[:, j].tolist() for j in range(len(names))}, sigma_given,
                     model.evaluations, time.perf_counter() - t0, branch,
                     {k: v for k, v in at_bound.items() if k in params}, {n: list(b) for n, b in zip(names, box)},
                     torque_rows, spec, mat, model.followed)


def _version():
    from eulag import __version__
    return __version__


def _unidentified_reason(spec, name, table, column, scale):
    """Why the data cannot fix ``name`` (or "" when they can)."""
    if name.startswith("layer_"):
        k = int(name.rsplit("_", 1)[1])
        height = spec.layers[k - 1][0]
        if np.all(_all_heights(table) <= height):
            return (f"interface {k} (at h = {height:.6g}) lies above every measured filling height, so no "
                    "measured cell has that layer")
    if np.max(np.abs(column)) * scale <= 1e-9 * spec.Rs:
        return "no modelled radius changes with it (every sensitivity is below 1e-9 Rs per unit of its scale)"
    return ""


def _moves_elsewhere(near, theta, j, scales, box, spec):
    """Whether parameter j moves some modelled radius somewhere in its bounds other than at the
    optimum (at the middle and at both quarters): "unidentified" is said only where it moves none."""
    lo, hi = box[j]
    for x in (lo + 0.25 * (hi - lo), 0.5 * (lo + hi), lo + 0.75 * (hi - lo)):
        t = np.array(theta, dtype=float)
        t[j] = x
        try:
            column = sensitivities(near(t), t, scales, box)[:, j]
        except (SolveError, ValueError):
            continue
        if np.max(np.abs(column)) * scales[j] > 1e-9 * spec.Rs:
            return True
    return False


def _crossings(values, curve, best, level):
    """[lo, hi] where the profile rises through ``level`` on either side of ``best`` (linear
    interpolation between profile points; None where it stays below within the bounds)."""
    lo = hi = None
    below = curve <= level
    i0 = int(np.argmin(np.abs(values - best)))
    for i in range(i0, 0, -1):
        if below[i] and not below[i - 1]:
            lo = float(np.interp(level, [curve[i], curve[i - 1]], [values[i], values[i - 1]]))
            break
    for i in range(i0, len(values) - 1):
        if below[i] and not below[i + 1]:
            hi = float(np.interp(level, [curve[i], curve[i + 1]], [values[i], values[i + 1]]))
            break
    return [lo, hi]
