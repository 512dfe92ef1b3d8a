"""The bench's reading section: what a band costs once it is found, on fresh cells of every scene.

For each scene a cell the process has not solved (H moved by a fresh offset each run; the plain
cell reads its cached scale-free trajectory, which is its design) is solved, then its band is read:
the first ``band.h`` (samples read off the dense profile it builds), ``band.radius`` at 100 heights on
a band's first call (which builds the dense profile, :mod:`eulag.model.profile`) and once it is built, and beside them the way a band was read before
(a brentq per height on the band's dense curve, the peer this replaced).  Then a compare of
100,000 rows at 5 filling heights, and the example fits (from ``examples/`` in a clone), each
against its target, named by what it measures.
"""
from __future__ import annotations

import math
import pathlib
import time

import numpy as np

#: The scenes: name -> (H, cell keyword arguments).
SCENES = {"plain": (0.5, {}), "plain cupola": (1.2, {}),
          "two layers (0.25, mu2 = 0.5)": (0.5, dict(layers=((0.25, 0.5),))),
          "loaded (h0 = 0.5)": (0.3, dict(surcharge=0.5)),
          "Couette (R_i = 0.6, mu_w = 0.5)": (0.5, dict(inner_radius=0.6, wall_friction=0.5))}
#: The scenes whose solve is also timed against its compiled floor (the plain cell runs no kernel).
FLOOR_SCENES = dict(((name, cell) for name, cell in SCENES.items() if cell[1]), **{
    "three layers (0.11, 0.23, 0.37)": (0.57, dict(layers=((0.11, 1.6), (0.23, 0.55), (0.37, 1.3)))),
    "Janssen (lambda = R_s/2)": (0.6, dict(janssen_length=0.5))})
TARGET_RADIUS_100, TARGET_FIRST_H, TARGET_COMPARE = 0.2e-3, 0.1e-3, 3.0
#: Fresh bands each scene's first reads are timed on (the least kept: one read of 0.1 ms is noise's).
FIRST_READS = 5
TARGET_FITS = {"couette_wall_friction": 0.8, "two_layer_mu2": 1.2, "two parameters (32 rows, 8 heights)": 6.0}
FITS = {"couette_wall_friction": (["wall_friction"], dict(Rs=85.0, inner_radius=65.0)),
        "two_layer_mu2": (["layer_mu_1"], dict(layers=((0.2, 1.0),)))}


def _timed(f):
    t0 = time.perf_counter()
    value = f()
    return time.perf_counter() - t0, value


def brentq_reading(band, heights):
    """The peer: r at each height by brentq on the band's own dense curve h(t) = target (what
    ``Band.radius`` did before the dense profile: one root finding per height)."""
    from scipy.optimize import brentq
    curve = band._curve
    grid = np.linspace(0.0, 1.0, 241)
    h_grid = curve(grid)[1] * band.Rs
    out = []
    for target in heights:
        i = int(np.clip(np.searchsorted(h_grid, target), 1, grid.size - 1))
        f = lambda t: curve(t)[1] * band.Rs - target
        a, b = grid[i - 1], grid[i]
        fa, fb = f(a), f(b)
        t = (a if abs(fa) <= abs(fb) else b) if fa * fb >= 0 else brentq(f, a, b, xtol=1e-15, rtol=1e-15)
        out.append(curve(t)[0] * band.Rs)
    return np.array(out)


def two_parameter_rows(rng):
    """32 bulk points of a two-layer cell (mu_2 = 0.6 from h = 0.25) at 8 filling heights, the
    model's radii plus noise of sigma 0.003 (a fresh draw each run)."""
    import eulag
    rows = []
    for H in np.linspace(0.35, 0.7, 8):
        band = eulag.solve(H, layers=((0.25, 0.6),))
        for f in (0.2, 0.4, 0.6, 0.8):
            rows.append((H, f * H, float(band.radius(f * H)) + rng.normal(0.0, 0.003), 0.003))
    return rows


#: eulag.shots.compiled's kernels, each timed for the floor (a test keeps the list whole).
FLOOR_KERNELS = ("_descend_compiled", "_readings_compiled", "_graph_compiled", "_family_compiled", "_cupola_compiled",
                 "_on_series_compiled", "_open_compiled", "_closed_compiled", "_family_starts_compiled",
                 "_family_floor_compiled", "_profile_radii_compiled",
                 "_profile_points_compiled", "_trace_layers_compiled")


def compiled_floor(solve, repeats=5):
    """(seconds of the whole solve, seconds inside the compiled kernels, kernel calls), the least of
    ``repeats`` fresh calls of ``solve()``: the kernels (the shots, a layer's starts off the cached
    family, the cupolas' starts and those all series to the floor, the scan's slope bound, and the
    series of a pressure other than the hydrostatic one) are wrapped by a timer for the measurement
    (its own cost, a perf_counter pair a call, is in the whole solve's time, not the floor's)."""
    from eulag.search import slope_bound
    from eulag.shots import compiled, pressure_ends
    compiled.load()
    kernels = {name: getattr(compiled, name) for name in FLOOR_KERNELS}
    bound = slope_bound._kernel()
    series = pressure_ends._bind()        # the series' recursions and a scan's ends (Janssen's), compiled
    spent = [0.0, 0]

    def timed(kernel):
        def call(*args):
            t0 = time.perf_counter()
            out = kernel(*args)
            spent[0] += time.perf_counter() - t0
            spent[1] += 1
            return out
        return call
    best = None
    try:
        for name, kernel in kernels.items():
            setattr(compiled, name, timed(kernel))
        slope_bound._bound = timed(bound)
        pressure_ends._bound = tuple(timed(kernel) for kernel in series)
        for i in range(repeats):
            spent[:] = [0.0, 0]
            t_all, _ = _timed(lambda i=i: solve(i))
            if best is None or t_all < best[0]:
                best = (t_all, spent[0], spent[1])
    finally:
        for name, kernel in kernels.items():
            setattr(compiled, name, kernel)
        slope_bound._bound = bound
        pressure_ends._bound = series
    return best


def run(quick=False, log=print, examples=None):
    """The section's lines for summary.txt."""
    import eulag
    rng = np.random.default_rng(int(time.time() * 1e6) % 2**32)
    lines = [f"Reading a band (fresh cells, the least of {FIRST_READS}; times in ms; 'before': a brentq per height on "
             "the band's dense curve):",
             f"  {'scene':34s} {'solve':>8s} {'first h':>8s} {'r(100 h)':>9s} {'again':>8s} {'before':>9s} "
             f"{'ratio':>7s} {'largest |r - before|':>21s}"]
    worst_radius = worst_first = worst_radius_first = 0.0
    for H, kwargs in SCENES.values():                          # numba's kernels loaded, numpy warm
        warm = eulag.solve(1.1 * H, **kwargs)
        warm.h, warm.radius(np.linspace(0.0, 0.5 * warm.h_top, 10))    # the reading's code run once, on another cell
    for name, (H, kwargs) in SCENES.items():
        # the first reads of FIRST_READS fresh bands (cells this process has not solved), the least
        t_solve = t_first = t_radius_first = math.inf
        for i in range(FIRST_READS):
            H_i = H * (1 + 1e-3 * (i + rng.uniform(0.5, 1.0)))
            t, band = _timed(lambda: eulag.solve(H_i, **kwargs))
            t_solve = min(t_solve, t)
            t_first = min(t_first, _timed(lambda: band.h)[0])
            heights = np.linspace(0.0, 0.98 * band.h_top, 100)
            fresh = eulag.solve(H_i * (1 + 1e-9), **kwargs)      # its profile not built yet
            t_radius_first = min(t_radius_first, _timed(lambda: fresh.radius(heights))[0])
        band.radius(heights[:1])                              # its profile built: the next call reads it
        t_radius, r = _timed(lambda: band.radius(heights))
        t_before, r_before = _timed(lambda: brentq_reading(band, heights))
        worst_radius, worst_first = max(worst_radius, t_radius), max(worst_first, t_first)
        worst_radius_first = max(worst_radius_first, t_radius_first)
        lines.append(f"  {name:34s} {t_solve * 1e3:8.2f} {t_first * 1e3:8.2f} {t_radius_first * 1e3:9.2f} "
                     f"{t_radius * 1e3:8.3f} {t_before * 1e3:9.2f} {t_before / t_radius:6.0f}x "
                     f"{np.max(np.abs(r - r_before)):21.1e}")
    lines += ["", "The compiled floor (each scene's fresh solve against the time inside the compiled kernels; least of 5):",
              f"  {'scene':34s} {'solve ms':>9s} {'kernels ms':>11s} {'calls':>6s} {'ratio':>6s}"]
    from eulag.shots import compiled
    worst_floor = 0.0 if compiled.enabled() else None
    if worst_floor is None:             # no kernel runs: there is no compiled floor to stand against
        lines.append("  not measured: the numpy path runs here (numba is not installed, or EULAG_COMPILED=0)")
    for name, (H, kwargs) in FLOOR_SCENES.items() if worst_floor is not None else ():
        eulag.solve(1.1 * H, **kwargs)                 # its kernels loaded, on another cell
        offset = rng.uniform(0.1, 0.9)
        t_all, t_kernels, calls = compiled_floor(lambda i: eulag.solve(H * (1 + 1e-3 * (offset + i)), **kwargs))
        worst_floor = max(worst_floor, t_all / t_kernels)
        lines.append(f"  {name:34s} {t_all * 1e3:9.2f} {t_kernels * 1e3:11.3f} {calls:6d} {t_all / t_kernels:5.1f}x")
    log("compare of 100,000 rows at 5 filling heights")
    n = 20_000 if not quick else 2_000
    H_rows = np.repeat([0.2, 0.3, 0.4, 0.5, 0.6], n)
    bands = {H: eulag.solve(H) for H in np.unique(H_rows)}
    h_rows = rng.uniform(0.0, 1.0, H_rows.size) * H_rows
    from eulag.data.predict import radii_on
    r_rows = np.concatenate([radii_on(bands[H], h_rows[H_rows == H]) for H in np.unique(H_rows)])
    r_rows = r_rows + np.clip(rng.normal(0.0, 1e-3, H_rows.size), -3e-3, 3e-3)     # noise of sigma, within 3 sigma
    t_compare, result = _timed(lambda: eulag.compare({"H": H_rows, "h": h_rows, "r": r_rows,
                                                      "sigma": np.full(H_rows.size, 1e-3)}))
    lines.append(f"  compare of {H_rows.size:,} rows at 5 filling heights: {t_compare:.2f} s "
                 f"(chi2 = {result.chi2:.4g})")
    fit_times = {}
    # the examples of a clone: beside the package, or in the folder the bench is run from
    folders = [pathlib.Path(examples)] if examples else [pathlib.Path(__file__).resolve().parents[2] / "examples",
                                                         pathlib.Path.cwd() / "examples"]
    folder = next((f for f in folders if (f / "two_layer_mu2.csv").exists()), folders[0])
    if not quick and not (folder / "two_layer_mu2.csv").exists():
        # an installed package has no examples: say so, not leave the two fits' rows out silently
        lines.append(f"  fits of the examples not run: no examples/ beside the package or in {pathlib.Path.cwd()} "
                     "(run the bench from a clone's top folder)")
    for name, (free, cell) in FITS.items():
        path = folder / f"{name}.csv"
        if quick or not path.exists():            # the quick run (and an installed package) fit nothing
            continue
        log(f"fit of {name}")
        t_fit, fitted = _timed(lambda: eulag.fit(path, free, **cell))
        fit_times[name] = (t_fit, fitted)
        lines.append(f"  fit {name}: {t_fit:.2f} s ({fitted.evaluations} model evaluations, "
                     f"{fitted.followed_evaluations} followed; {free[0]} = "
                     f"{fitted.params[free[0]]:.10g} +- {fitted.errors[free[0]]:.3g})")
    if not quick:
        log("a two-parameter fit (a layer's friction and height) of 32 rows at 8 filling heights")
        rows = two_parameter_rows(rng)
        t_two, fitted = _timed(lambda: eulag.fit(rows, ["layer_mu_1", "layer_height_1"], layers=((0.3, 1.0),)))
        fit_times["two parameters (32 rows, 8 heights)"] = (t_two, fitted)
        lines.append(f"  fit of layer_mu_1 and layer_height_1 to 32 rows at 8 heights: {t_two:.2f} s "
                     f"({fitted.evaluations} model evaluations, {fitted.followed_evaluations} followed; "
                     f"mu_2 = {fitted.params['layer_mu_1']:.6g} +- "
                     f"{fitted.errors['layer_mu_1']:.2g}, h_1 = {fitted.params['layer_height_1']:.6g} +- "
                     f"{fitted.errors['layer_height_1']:.2g}; truth 0.6 and 0.25)")
    verdict = lambda ok: "met" if ok else "NOT met"
    lines += ["", "Targets (reading a band, compare, fits and the solve's compiled floor):",
              (f"  every scene's solve over its compiled floor, largest: {worst_floor:.1f}x (target <= 2.5): "
               f"{verdict(worst_floor <= 2.5)}" if worst_floor is not None else
               "  every scene's solve over its compiled floor: not measured (the numpy path runs)"),
              f"  band.radius at 100 heights, largest over the scenes once the profile is built: "
              f"{worst_radius * 1e3:.3f} ms (target <= {TARGET_RADIUS_100 * 1e3:g}): {verdict(worst_radius <= TARGET_RADIUS_100)}",
              f"  band.radius at 100 heights, largest over the scenes on a band's first call (its profile built "
              f"in it): {worst_radius_first * 1e3:.3f} ms (target <= {TARGET_RADIUS_100 * 1e3:g}): "
              f"{verdict(worst_radius_first <= TARGET_RADIUS_100)}",
              f"  the first band.h, largest over the scenes: {worst_first * 1e3:.2f} ms (target <= "
              f"{TARGET_FIRST_H * 1e3:g}): {verdict(worst_first <= TARGET_FIRST_H)}"]
    if not quick:
        lines.append(f"  compare of 100,000 rows at 5 heights: {t_compare:.2f} s (target <= {TARGET_COMPARE:g}): "
                     f"{verdict(t_compare <= TARGET_COMPARE)}")
    for name, (t_fit, _) in fit_times.items():
        lines.append(f"  fit {name}: {t_fit:.2f} s (target <= {TARGET_FITS[name]:g}): "
                     f"{verdict(t_fit <= TARGET_FITS[name])}")
    return lines
