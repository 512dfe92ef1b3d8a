"""Numbers quoted in README.md that `eulag bench` does not make, from the code as it is:

    python benchmarks/readme_numbers.py

Layered solves over random cells; the Couette cell: Fenistein's cell (R_i/R_s = 65/85), the
transition for mu_w = 0.3, 0.6 and 1 and under a load, the experiment comparison, the R_i -> 0 limit,
errors against the mpmath reference; solve times over random cells (warm process, each cell fresh:
the candidate cache is cleared); the cost against the number of layers.  The layered transitions
(slower, a minute or more a cell) alone:

    python benchmarks/readme_numbers.py layered-transitions

Bands along two interfaces, over random three-layer cells whose friction grows upward at both
interfaces, and the strong-weak-strong cell of the README (a minute):

    python benchmarks/readme_numbers.py multi-stretch

The solve timings alone (layered, many layers, Couette):

    python benchmarks/readme_numbers.py speed
"""
import math
import statistics
import time

import numpy as np

import eulag
from eulag.methods import reverse
from eulag.scenes import couette
from eulag.tools import reference

RHO = 65 / 85


def transitions():
    print("Fenistein's cell, R_i/R_s = 65/85:")
    for m in (0.3, 0.6, 1.0):
        tr = couette.wall_transition(1.0, RHO, m)
        if tr.order == "first":
            o, w = tr.bands_H_star
            print(f"  mu_w = {m:g}: first order; H_touch = {tr.H_touch:.10f}, H_fold = {tr.H_fold:.10f} "
                  f"(contact h_w = {tr.band_fold.h_top:.6f}), H* = {tr.H_star:.10f} (open R_c = {o.R_c:.6f}, "
                  f"wall h_w = {w.h_top:.6f}, D = {o.dissipation:.10f}); window {tr.H_touch - tr.H_fold:.6f}")
        else:
            print(f"  mu_w = {m:g}: continuous at H_touch = {tr.H_touch:.10f}")
    tr = couette.wall_transition(1.0, RHO, 0.6, 0.5)
    print(f"  under a load h0/R_s = 0.5, mu_w = 0.6: {tr.order} order, stable wall bands from H = {tr.H_fold:.10f} "
          f"({tr.fold_kind}), H* = {tr.H_star:.10f}, H_touch = {tr.H_touch:.10f}")


def experiment_comparison():
    from eulag.scenes import experiment
    print("the cylinder leaves R_c unchanged up to H*; there the disk geometry's R_c against the fit:")
    for m in (0.3, 0.6, 1.0):
        tr = couette.wall_transition(1.0, RHO, m)
        R_c = tr.bands_H_star[0].R_c
        fit = float(experiment.fit_top_radius(tr.H_star))
        print(f"  mu_w = {m:g}: H* = {tr.H_star:.4f}, R_c = {R_c:.4f}, fit {fit:.4f}, difference {R_c - fit:.4f}")


def small_radius():
    cupola = [b for b in eulag.extremals(1.0) if b.kind == "closed"][0]
    print(f"R_i -> 0 at H/R_s = 1, mu_w = 0.6 (cupola h_top = {cupola.h_top:.10f}, D = {cupola.dissipation:.10f}):")
    for rho in (1e-1, 1e-2, 1e-3):
        band = [b for b in eulag.extremals(1.0, inner_radius=rho, wall_friction=0.6) if b.morse_index == 0][0]
        print(f"  R_i = {rho:g}: h_w - h_top = {band.h_top - cupola.h_top:.3e}, "
              f"D - D_cupola = {band.dissipation - cupola.dissipation:.3e}")


def errors():
    worst = 0.0
    x, p, rho, mu_w = 0.62, 0.13, 0.72, 0.5
    for kind_rows in (reference.wall_extremals(x, p, (), rho, mu_w, grid=8, near_surface=0),):
        band = [b for b in eulag.extremals(x, surcharge=p, inner_radius=rho, wall_friction=mu_w) if b.kind == "wall"][0]
        (h_ref, D_ref), = kind_rows
        worst = max(worst, abs(band.h_top - float(h_ref)), abs(band.dissipation - float(D_ref)))
    x, p, layers, rho, mu_w = 0.85, 0.17, ((0.21, 0.85), (0.37, 1.25), (0.52, 0.9)), 0.55, 0.88
    (h_k, c, D_ref), = reference.pinned_extremals(x, p, layers, rho, mu_w)
    band = eulag.solve(x, surcharge=p, layers=layers, inner_radius=rho, wall_friction=mu_w)
    worst_pinned = max(abs(np.cos(band.contact_angle) - float(c)), abs(band.dissipation - float(D_ref)))
    print(f"largest error against the reference: wall band {worst:.1e}, pinned band {worst_pinned:.1e}")


def speed(n=25):
    rng = np.random.default_rng(17)
    plain, layered = [], []
    for _ in range(n):
        x, rho, mu_w = rng.uniform(0.3, 1.2), rng.uniform(0.3, 0.9), rng.uniform(0.2, 1.2)
        reverse.layered_candidates.cache_clear()
        t0 = time.perf_counter()
        eulag.solve(x, inner_radius=rho, wall_friction=mu_w)
        plain.append(time.perf_counter() - t0)
        layers = ((0.3 * x, rng.uniform(0.6, 1.6)), (0.6 * x, rng.uniform(0.6, 1.6)))
        reverse.layered_candidates.cache_clear()
        t0 = time.perf_counter()
        eulag.solve(x, surcharge=rng.uniform(0.0, 0.5), layers=layers, inner_radius=rho, wall_friction=mu_w)
        layered.append(time.perf_counter() - t0)
    for name, times in (("plain Couette", plain), ("three-layer loaded Couette", layered)):
        print(f"{name} solve over {n} random cells: median {1e3 * statistics.median(times):.0f} ms "
              f"({1e3 * min(times):.0f}-{1e3 * max(times):.0f} ms)")


def layered_speed(n=25):
    rng = np.random.default_rng(16)
    for layers_count in (1, 2):
        times = []
        for _ in range(n):
            x = rng.uniform(0.3, 1.2)
            heights = np.sort(rng.uniform(0.15, 0.85, layers_count)) * x
            layers = tuple((float(h), float(rng.choice([rng.uniform(0.3, 0.9), rng.uniform(1.1, 3.0)])))
                           for h in heights)
            reverse.layered_candidates.cache_clear()
            t0 = time.perf_counter()
            eulag.solve(x, layers=layers)
            times.append(time.perf_counter() - t0)
        print(f"{layers_count + 1}-layer solve over {n} random cells: median {1e3 * statistics.median(times):.0f} ms "
              f"({1e3 * min(times):.0f}-{1e3 * max(times):.0f} ms)")


def many_layers():
    rng = np.random.default_rng(3)
    out = []
    for n in (2, 5, 10, 20, 50):
        hs = np.sort(rng.uniform(0.05, 0.95, n)) * 0.8
        layers = tuple((float(h), float(rng.uniform(0.7, 1.4))) for h in hs)
        reverse.layered_candidates.cache_clear()
        t0 = time.perf_counter()
        eulag.solve(0.8, layers=layers)
        out.append(f"{n} layers {1e3 * (time.perf_counter() - t0):.0f} ms")
    print("cost against the number of layers (H/R_s = 0.8, random frictions 0.7-1.4): " + ", ".join(out))


def layered_transitions(only=None):
    """The transition as a two-layer cell is filled (interfaces fixed), against the plain cell's window."""
    import sys
    plain = eulag.transition()
    print(f"plain cell: H1 = {plain.H1:.10f}, H* = {plain.H_star:.10f}, H2 = {plain.H2:.10f} "
          f"(window {plain.H2 - plain.H1:.6f})")
    for h1, m in only or ((0.2, 0.5), (0.2, 2.0), (0.4, 0.5), (0.4, 2.0)):
        t0 = time.process_time()
        tr = eulag.transition(layers=((h1, m),))
        print(f"h1 = {h1:g} R_s, mu2/mu1 = {m:g} ({time.process_time() - t0:.0f} s CPU):")
        for e in tr.events:
            print(f"  change at H = {e.H:.10f}: {e.what}, {e.type_before} -> {e.type_after}")
        for r in tr.ranges:
            print(f"  minima '{r.type}': {r.start:.10f} ({r.start_is}) to {r.end:.10f} ({r.end_is})")
        for a, b, lo, hi in tr.windows:
            print(f"  coexist: {a} & {b}: [{lo:.10f}, {hi:.10f}] (width {hi - lo:.6f})")
        if tr.unresolved:
            print(f"  the search found no band at H = {list(tr.unresolved)}")
        sys.stdout.flush()


def multi_stretch(n=300, seed=1):
    """How often a band runs along two interfaces, whether it is ever a minimum or the least band."""
    rng = np.random.default_rng(seed)
    cells = with_two = bands = least = minima = 0
    indices, t0 = {}, time.process_time()
    for i in range(n):
        H = round(rng.uniform(0.3, 1.5), 4)
        h1 = round(rng.uniform(0.01, 0.5) * H, 4)
        h2 = round(rng.uniform(h1 + 0.05 * H, 0.95 * H), 4)
        m2 = round(rng.uniform(1.02, 2.0), 4)
        m3 = round(m2 * rng.uniform(1.02, 3.0), 4)
        p = 0.0 if i % 2 == 0 else round(rng.uniform(0.0, 0.5), 3)
        found = eulag.extremals(H, surcharge=p, layers=((h1, m2), (h2, m3)))
        cells += 1
        two = [b for b in found if len(b.segments) == 2]
        with_two += bool(two)
        bands += len(two)
        least += found[0] in two
        minima += sum(b.morse_index == 0 for b in two)
        for b in two:
            indices[b.morse_index] = indices.get(b.morse_index, 0) + 1
    print(f"{cells} random cells (H/R_s in [0.3, 1.5], 1 < mu2 < mu3, loads up to 0.5 in half): "
          f"{with_two} have bands along both interfaces, {bands} bands in all, Morse indices "
          f"{dict(sorted(indices.items()))}, {minima} of them minima, {least} the least band "
          f"({time.process_time() - t0:.0f} s CPU)")
    x, layers = 0.6, ((0.15, 0.6), (0.4, 1.2))
    print(f"strong-weak-strong cell H/R_s = {x}, layers {layers}:")
    for b in eulag.extremals(x, layers=layers):
        path = ", ".join(f"crosses h = {c.height:g} at {math.degrees(c.angle_below):.2f} -> "
                         f"{math.degrees(c.angle_above):.2f} deg" for c in b.crossings)
        along = ", ".join(f"along h = {g.height:g} from r = {g.r_from:.4f} to {g.r_to:.4f}" for g in b.segments)
        print(f"  {b.kind} D = {b.dissipation:.10f} index {b.morse_index}: {path}; {along}")


if __name__ == "__main__":
    import sys
    if sys.argv[1:] == ["layered-transitions"]:
        layered_transitions()
        sys.exit(0)
    if sys.argv[1:] == ["multi-stretch"]:
        multi_stretch()
        sys.exit(0)
    eulag.solve(0.5, inner_radius=0.5, wall_friction=0.5)        # warm: imports and the cached family
    if sys.argv[1:] == ["speed"]:                                 # the timings alone
        layered_speed()
        many_layers()
        speed()
        sys.exit(0)
    layered_speed()
    many_layers()
    transitions()
    experiment_comparison()
    small_radius()
    errors()
    speed()
