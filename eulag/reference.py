"""Independent high-precision reference (mpmath, 30 digits), written by hand on purpose.

It shares no code with the rest of eulag (not the generated right-hand
sides, not the weight of :mod:`eulag.derivation`): the Euler-Lagrange
equations were re-derived on paper in graph forms, and every answer is found
by this module's own scan and roots.  Used by the tests and `eulag bench`.

Plain cell, in a logarithmic variable that removes the singular end, started
on the two-term Frobenius series very close to it:

open, R_c = 1, depth w = exp(t), v = w dr/dw:
    r_t = v,   v_t = 2 (w**2 + v**2) / r - v**3 / w**2,   D_t = r**2 w sqrt(w**2 + v**2)
    start: r = 1 + w**2/2, v = w**2, D = w**2/2 at w = 1e-7 (error O(w**4) ~ 1e-28)
closed, u_0 = 1, radius rho = exp(t), v = rho du/drho, u = head:
    u_t = v,   v_t = -v - 2 v**3 / rho**2 + (rho**2 + v**2) / u,   D_t = rho**2 u sqrt(rho**2 + v**2)
    start: u = 1 + rho**2/6, v = rho**2/3, D = rho**3/3 at rho = 1e-7

The cell through the point (radius, depth) has H/R_s = depth/radius; a band
at H/R_s = k is a root of depth - k radius.

Loaded open band (surcharge head p = h0/R_s), as r(d) of the depth d below
the surface, head w = p + d, a regular end r(0) = R_c, r_d(0) = 0:
    r_dd = (1 + r_d**2) (2/r - r_d/w),   D_d = r**2 w sqrt(1 + r_d**2)
Loaded cupola: the plain cupola of height H + h0 (the head is all that
enters the equation), provided its apex lies below the surface.
"""
import functools

import mpmath as mp

mp.mp.dps = 30
START = mp.mpf("1e-7")


@functools.lru_cache(maxsize=None)
def _solution(kind):
    t0 = mp.log(START)
    x = START
    if kind == "open":
        def f(t, y):
            r, v, D = y
            w = mp.exp(t)
            return [v, 2 * (w**2 + v**2) / r - v**3 / w**2, r**2 * w * mp.sqrt(w**2 + v**2)]
        y0 = [1 + x**2 / 2, x**2, x**2 / 2]
    else:
        def f(t, y):
            u, v, D = y
            rho = mp.exp(t)
            return [v, -v - 2 * v**3 / rho**2 + (rho**2 + v**2) / u, rho**2 * u * mp.sqrt(rho**2 + v**2)]
        y0 = [1 + x**2 / 6, x**2 / 3, x**3 / 3]
    return mp.odefun(f, t0, y0)


def _crossing_function(kind, k):
    sol = _solution(kind)
    if kind == "open":
        return lambda t: mp.exp(t) - k * sol(t)[0]
    return lambda t: sol(t)[0] - k * mp.exp(t)


def _roots(g, grid):
    """Every sign change of g on the grid, refined by mpmath's bracketing solver."""
    values = [g(t) for t in grid]
    out = []
    for a, b, fa, fb in zip(grid, grid[1:], values, values[1:]):
        if fa == 0:
            out.append(a)
        elif fa * fb < 0:
            out.append(mp.findroot(g, (a, b), solver="anderson", tol=mp.mpf(10) ** -27))
    return out


def _band_at(kind, k, t):
    y = _solution(kind)(t)
    if kind == "open":
        radius, D = y[0], y[2]
        return 1 / radius, k, D / radius**4
    rho, D = mp.exp(t), y[2]
    return mp.mpf(0), (y[0] - 1) / rho, D / rho**4


def extremals(kind, k, span=4):
    """Reference (R_c, h_top, D) (R_s = 1) of every band of ``kind`` at H/R_s = k that a scan of
    the scale-free shot over ``span`` units of log-length from the nearest possible root finds, in the shot's order (minimum first)."""
    k = mp.mpf(k)
    if kind == "open":       # the floor is at depth w = k r >= k (r >= R_c = 1)
        lo = mp.log(k) - 1
    else:                    # ... and at radius rho >= 1/k (the head u >= u_0 = 1)
        lo = mp.log(min(mp.mpf("0.5"), 1 / (2 * k)))
    hi = lo + span
    grid = [lo + (hi - lo) * i / 400 for i in range(401)]
    return [_band_at(kind, k, t) for t in _roots(_crossing_function(kind, k), grid)]


def minimum(k):
    """The least-dissipation band (kind, R_c, h_top, D) of the plain cell, from the reference's own roots."""
    found = [(kind, *b) for kind in ("open", "closed") for b in extremals(kind, k)]
    return min(found, key=lambda row: row[3])


def band(kind, k, guess):
    """Reference (R_c/R_s, h_top/R_s, D/R_s**4) at H/R_s = k, refined from a guess (folds and
    Maxwell checks).  ``guess`` is the scale-free length of the root: for open bands the depth
    w (= H/R_c), for closed the radius rho (= R_s/u_0)."""
    k = mp.mpf(k)
    t = mp.findroot(_crossing_function(kind, k), mp.log(mp.mpf(guess)), tol=mp.mpf(10) ** -26)
    return _band_at(kind, k, t)


def fold(kind, guess):
    """Reference fold of H/R_s along a branch: d ln(H/R_s)/dt = 0, i.e. v = r (open) or v = u (closed).

    Returns (H/R_s, D/R_s**4) at the fold; ``guess`` as in :func:`band`.
    """
    sol = _solution(kind)
    t = mp.findroot(lambda t: sol(t)[1] - sol(t)[0], mp.log(mp.mpf(guess)), tol=mp.mpf(10) ** -26)
    y = sol(t)
    if kind == "open":
        return mp.exp(t) / y[0], y[2] / y[0] ** 4
    rho = mp.exp(t)
    return y[0] / rho, y[2] / rho**4


def maxwell_offset(k, guess_open, guess_closed):
    """Reference estimate of H*/R_s - k: one Newton step on D_open - D_closed from k."""
    def gap(kk):
        d_open = band("open", kk, guess_open)[2]
        d_closed = band("closed", kk, guess_closed)[2]
        return d_open - d_closed
    k, dk = mp.mpf(k), mp.mpf("1e-8")
    slope = (gap(k + dk) - gap(k - dk)) / (2 * dk)
    return -gap(k) / slope


# ----------------------------------------------------------------- loaded cell

def _loaded_open_shot(p, R_c, depth):
    """(r, r_d, D) at the given depth of the loaded open band with top radius R_c."""
    def f(d, y):
        r, q, D = y
        w = p + d
        return [q, (1 + q**2) * (2 / r - q / w), r**2 * w * mp.sqrt(1 + q**2)]
    return mp.odefun(f, 0, [mp.mpf(R_c), mp.mpf(0), mp.mpf(0)])(depth)


def loaded_open(x, p, grid=10):
    """Reference open bands (R_c, D) of the loaded cell (x = H/R_s, p = h0/R_s): its own scan in R_c.

    Returns the roots of r(H) = R_s with R_c >= R_s/4, from the top radius downward (the first
    is the minimum)."""
    x, p = mp.mpf(x), mp.mpf(p)
    with mp.workdps(12):      # the scan needs signs only
        # R_c in [0.25, 1): every open minimum of 0 <= h0/R_s <= 2 (R_c >= 0.39 at the open fold)
        cs = [1 - mp.mpf("0.75") * (mp.mpf(i) / grid) ** 2 for i in range(grid + 1)]
        vals = []
        for c in cs:
            try:
                vals.append(_loaded_open_shot(p, c, x)[0] - 1)
            except (ZeroDivisionError, ValueError):
                vals.append(None)
    g = lambda c: _loaded_open_shot(p, c, x)[0] - 1
    out = []
    for a, b, fa, fb in zip(cs, cs[1:], vals, vals[1:]):
        if fa is not None and fb is not None and fa * fb < 0:
            c = mp.findroot(g, (a, b), solver="anderson", tol=mp.mpf(10) ** -26)
            out.append((c, _loaded_open_shot(p, c, x)[2]))
    return out


def loaded_closed(x, p):
    """Reference cupolas (h_top, D) of the loaded cell: plain cupolas of H + h0 whose apex is below the surface."""
    x, p = mp.mpf(x), mp.mpf(p)
    out = []
    for _, h_top, D in extremals("closed", x + p):
        if h_top <= x:
            out.append((h_top, D))
    return out


def junction_height(p):
    """H/R_s at which the cupola's apex sits exactly on the loaded surface: u_0 = p.

    The scale-free cupola (u_0 = 1) scaled by p reaches r = R_s at rho = 1/p."""
    p = mp.mpf(p)
    u = _solution("closed")(mp.log(1 / p))[0]
    return p * u - p


def _loaded_open_with_jacobi(p, R_c):
    """odefun of (r, r_d, D, eta, eta_d) from the loaded surface; eta = dr/dR_c (the Jacobi field).

    eta_dd = g_r eta + g_q eta_d with g = (1 + q**2)(2/r - q/w):
    g_r = -2 (1 + q**2)/r**2,  g_q = 2 q (2/r - q/w) - (1 + q**2)/w."""
    def f(d, y):
        r, q, D, e, ed = y
        w = p + d
        g_r = -2 * (1 + q**2) / r**2
        g_q = 2 * q * (2 / r - q / w) - (1 + q**2) / w
        return [q, (1 + q**2) * (2 / r - q / w), r**2 * w * mp.sqrt(1 + q**2), ed, g_r * e + g_q * ed]
    return mp.odefun(f, 0, [mp.mpf(R_c), mp.mpf(0), mp.mpf(0), mp.mpf(1), mp.mpf(0)])


def loaded_open_fold(p, grid=6):
    """Reference open fold H2 at the load p: the band whose Jacobi field vanishes at its foot.

    Along the family with top radius R_c the cell's H/R_s is the depth x(R_c) where r = R_s;
    it is stationary (a fold) where eta = dr/dR_c vanishes there.  Own scan in R_c over
    [0.3, 0.75] (the open fold's R_c is 0.39 ... 0.59 for 0 < p <= 2), then a secant root.
    Returns (H2, R_c at the fold)."""
    p = mp.mpf(p)

    def foot(c):
        sol = _loaded_open_with_jacobi(p, c)
        d = mp.findroot(lambda d: sol(d)[0] - 1, mp.mpf("0.5"), tol=mp.mpf(10) ** -26)
        return d, sol(d)[3]
    cs = [mp.mpf("0.3") + mp.mpf("0.45") * i / (grid - 1) for i in range(grid)]
    with mp.workdps(15):
        etas = [foot(c)[1] for c in cs]
    for a, b, fa, fb in zip(cs, cs[1:], etas, etas[1:]):
        if fa * fb < 0:
            c = mp.findroot(lambda c: foot(c)[1], (a, b), solver="anderson", tol=mp.mpf(10) ** -24)
            return foot(c)[0], c
    raise ValueError(f"no open fold bracketed at p = {p}")


def loaded_minimum(x, p):
    """The least-dissipation band (kind, R_c or h_top, D) of the loaded cell from the reference's own roots."""
    found = [("open", c, D) for c, D in loaded_open(x, p)[:1]] + \
        [("closed", h, D) for h, D in loaded_closed(x, p)[:1]]
    return min(found, key=lambda row: row[2])
