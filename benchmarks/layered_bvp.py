"""eulag.solve against a careful solve_bvp user on two-layer cells, side by side in one run:

    python benchmarks/layered_bvp.py     (the last run: benchmarks/layered_bvp_result.txt)

The baseline (a strong version of the peer, tuned here, not in `eulag bench`): the refracted open
band as two segments stacked on one mesh tau in [0, 1] -- the top layer as r(d) over depths
d = d1 tau, the bottom layer over d = d1 + h1 tau -- with Snell's law
mu_top q/sqrt(1 + q**2) = mu_bottom q/sqrt(1 + q**2) and continuity of r as interior boundary
conditions, q = dr/dd.  Without a load the surface is a regular singular point: its linear part
-q/tau goes to solve_bvp's S term (which imposes the regular end), the rest stays in f.  Right-hand
side and boundary conditions have analytic Jacobians (SymPy, lambdified once).  Three initial
guesses (R_c from the plain cell's small-H formula, 0.6 and 0.85, each with the small-H profile),
the least D of those that converge kept; tol 1e-8 and 1e-9, 40 initial nodes.  Timings are the
best of 5 (eulag: its candidate cache cleared before each, so no cell is answered from a cache);
errors are against the mpmath reference's own least open band (reference.layered_extremals).
"""
import math
import time

import numpy as np
import sympy as sp
from scipy.integrate import solve_bvp

import eulag
from eulag import reference, reverse

CELLS = (  # (H/R_s, h0/R_s, layers): cells whose least band is a refracted open band
    (0.5, 0.0, ((0.25, 0.5),)),
    (0.4, 0.0, ((0.13, 0.7),)),
    (0.6, 0.0, ((0.21, 0.8),)),
    (0.45, 0.3, ((0.2, 0.6),)),
    (0.3, 0.0, ((0.17, 1.4),)),
    (0.35, 0.5, ((0.1, 1.3),)),
)


def _system(singular):
    """f(tau, y; d1, d2, p) (without the singular -q_A/tau when ``singular``, p = 0) and df/dy, lambdified."""
    tau, d1, d2, p = sp.symbols("tau d1 d2 p")
    rA, qA, DA, rB, qB, DB = y = sp.symbols("rA qA DA rB qB DB")
    wA, wB = p + d1 * tau, p + d1 + d2 * tau
    if singular:   # wA = d1 tau: -d1 qA (1 + qA**2)/wA = -qA/tau - qA**3/tau, the first is S y / tau
        top = d1 * (1 + qA**2) * 2 / rA - qA**3 / sp.Max(tau, 1e-300)
    else:
        top = d1 * (1 + qA**2) * (2 / rA - qA / wA)
    f = sp.Matrix([d1 * qA, top, d1 * rA**2 * wA * sp.sqrt(1 + qA**2),
                   d2 * qB, d2 * (1 + qB**2) * (2 / rB - qB / wB), d2 * rB**2 * wB * sp.sqrt(1 + qB**2)])
    args = (tau, y, d1, d2, p)
    return sp.lambdify(args, list(f), "numpy"), sp.lambdify(args, f.jacobian(y).tolist(), "numpy")


SYSTEMS = {True: _system(True), False: _system(False)}


def _bvp_open(x, p, layers, tol, guess):
    (h1, mu2), = layers
    d1, d2 = x - h1, h1
    singular = p == 0
    F, JAC = SYSTEMS[singular]
    nfev = [0]

    def fun(tau, y):
        nfev[0] += tau.size
        out = F(tau, y, d1, d2, p)
        return np.array([np.broadcast_to(v, tau.shape) for v in out], dtype=float)

    def fun_jac(tau, y):
        rows = JAC(tau, y, d1, d2, p)
        return np.array([[np.broadcast_to(v, tau.shape) for v in row] for row in rows], dtype=float)

    def bc(ya, yb):
        sA, sB = yb[1] / math.sqrt(1 + yb[1]**2), ya[4] / math.sqrt(1 + ya[4]**2)
        return np.array([ya[1], ya[2], ya[3] - yb[0], mu2 * sA - sB, ya[5], yb[3] - 1.0])

    def bc_jac(ya, yb):
        Ja, Jb = np.zeros((6, 6)), np.zeros((6, 6))
        Ja[0, 1] = Ja[1, 2] = Ja[2, 3] = Ja[4, 5] = 1.0
        Jb[2, 0] = -1.0
        Jb[3, 1] = mu2 / (1 + yb[1]**2) ** 1.5
        Ja[3, 4] = -1.0 / (1 + ya[4]**2) ** 1.5
        Jb[5, 3] = 1.0
        return Ja, Jb

    tau = np.linspace(0.0, 1.0, 40)
    dA, dB = d1 * tau, d1 + d2 * tau                  # depths; small-H profile r = R_c + w**2/2
    wA, wB = p + dA, p + dB
    y = np.vstack([guess + (wA**2 - p**2) / 2, wA, np.zeros_like(tau),
                   guess + (wB**2 - p**2) / 2, wB, np.zeros_like(tau)])
    S = np.zeros((6, 6))
    S[1, 1] = -1.0
    with np.errstate(all="ignore"):
        sol = solve_bvp(fun, bc, tau, y, fun_jac=fun_jac, bc_jac=bc_jac, S=S if singular else None,
                        tol=tol, max_nodes=20000)
    if sol.status != 0 or not np.all(np.isfinite(sol.y)) or np.any(sol.y[0] <= 0) or np.any(sol.y[3] <= 0):
        return None, nfev[0]
    return (sol.y[0, 0], mu2 * sol.y[2, -1] + sol.y[5, -1]), nfev[0]


def careful_bvp(x, p, layers, tol):
    """The least-D open band of three guesses: (R_c, D), or None."""
    found = []
    for guess in (1 - x * x / 2, 0.6, 0.85):
        got, _ = _bvp_open(x, p, layers, tol, guess)
        if got is not None:
            found.append(got)
    return min(found, key=lambda t: t[1]) if found else None


def _best_time(call, repeats=5):
    best, out = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = call()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    eulag.solve(0.5, layers=((0.25, 0.5),))            # warm: imports and the cached family
    careful_bvp(0.5, 0.0, ((0.25, 0.5),), 1e-8)
    print(f"{'cell':38s} {'eulag ms':>9s} {'error':>8s} | {'bvp 1e-8 ms':>11s} {'error':>8s} "
          f"{'ratio':>6s} | {'bvp 1e-9 ms':>11s} {'error':>8s} {'ratio':>6s}")
    ratios = {1e-8: [], 1e-9: []}
    for x, p, layers in CELLS:
        rows = reference.layered_extremals(x, p, layers, kinds=("open",))
        _, R_ref, _, D_ref = min(rows, key=lambda r: r[3])
        R_ref, D_ref = float(R_ref), float(D_ref)

        def fresh():
            reverse.layered_candidates.cache_clear()
            return eulag.solve(x, surcharge=p, layers=layers)
        te, band = _best_time(fresh)
        if band.kind != "open" or band.deflected:
            raise SystemExit(f"cell {x, p, layers}: eulag's least band is not a refracted open band")
        err_e = max(abs(band.R_c - R_ref), abs(band.dissipation - D_ref))
        line = f"H/Rs={x:g} h0/Rs={p:g} layers={layers}"
        out = f"{line:38s} {te * 1e3:9.2f} {err_e:8.1e} |"
        for tol in (1e-8, 1e-9):
            tb, got = _best_time(lambda: careful_bvp(x, p, layers, tol))
            if got is None:
                out += f" {'failed':>11s} {'':8s} {'':6s} |"
                continue
            err_b = max(abs(got[0] - R_ref), abs(got[1] - D_ref))
            ratios[tol].append(tb / te)
            out += f" {tb * 1e3:11.2f} {err_b:8.1e} {tb / te:6.2f} |"
        print(out.rstrip(" |"))
    for tol, r in ratios.items():
        if r:
            print(f"solve_bvp (tol {tol:g}) time / eulag time: median {np.median(r):.2f}, "
                  f"range {min(r):.2f}-{max(r):.2f} over {len(r)} cells")


if __name__ == "__main__":
    main()
