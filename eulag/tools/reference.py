"""Independent high-precision reference (mpmath, 20 digits), written by hand on purpose.

(One module of about 650 lines, on purpose: the independent reference shares no code with the
rest of eulag, so its series, shots and roots stay together, away from the code they check.)


It shares no code with the rest of eulag (not the generated right-hand
sides, not the weight of :mod:`eulag.equations.derivation`): the Euler-Lagrange
equations were re-derived on paper in graph forms, and every answer is found
by this module's own scan and roots.  Used by the tests and `eulag bench`.

Plain cell, in a logarithmic variable that removes the singular end, started
on the two-term Frobenius series very close to it:

open, R_c = 1, depth w = exp(t), v = w dr/dw:
    r_t = v,   v_t = 2 (w**2 + v**2) / r - v**3 / w**2,   D_t = r**2 w sqrt(w**2 + v**2)
    start: r = 1 + w**2/2, v = w**2, D = w**2/2 at w = 1e-7 (error O(w**4) ~ 1e-28, below the working precision)
closed, u_0 = 1, radius rho = exp(t), v = rho du/drho, u = head:
    u_t = v,   v_t = -v - 2 v**3 / rho**2 + (rho**2 + v**2) / u,   D_t = rho**2 u sqrt(rho**2 + v**2)
    start: u = 1 + rho**2/6, v = rho**2/3, D = rho**3/3 at rho = 1e-7

The cell through the point (radius, depth) has H/R_s = depth/radius; a band
at H/R_s = k is a root of depth - k radius.

Loaded open band (surcharge head p = h0/R_s), as r(d) of the depth d below
the surface, head w = p + d, a regular end r(0) = R_c, r_d(0) = 0::

    r_dd = (1 + r_d**2) (2/r - r_d/w),   D_d = r**2 w sqrt(1 + r_d**2)

Loaded cupola: the plain cupola of height H + h0 (the head is all that
enters the equation), provided its apex lies below the surface.

Layered cells (20 digits): see the section below; the refraction is done by hand on the
graph slopes.
"""
import functools

import mpmath as mp

#: Working digits: ten more than the 1e-10 the tests ask for (the errors quoted go down to 1e-15).
mp.mp.dps = 20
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


def _roots(g, grid, values=None):
    """Every sign change of g on the grid (its ``values`` there, if known), refined by mpmath's
    bracketing solver."""
    values = [g(t) for t in grid] if values is None else values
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
    return list(_extremals(kind, k, span, mp.mp.dps))


#: The scan's step in the log-length t.  The scale-free shot does not depend on H/R_s, so the scan
#: points lie on one lattice t = i * SCAN_STEP for every cell, and the shot is read there once.
SCAN_STEP = 100


@functools.lru_cache(maxsize=None)
def _radius_on_lattice(kind, i, dps):
    """The shot's first component (r, or the head u) at t = i / SCAN_STEP."""
    return _solution(kind)(mp.mpf(i) / SCAN_STEP)[0]


@functools.lru_cache(maxsize=None)
def _extremals(kind, k, span, dps):
    """:func:`extremals`, kept per process (the bench and the tests ask for the same cells); the
    working precision is part of the key."""
    k = mp.mpf(k)
    if kind == "open":       # the floor is at depth w = k r >= k (r >= R_c = 1)
        lo = mp.log(k) - 1
    else:                    # ... and at radius rho >= 1/k (the head u >= u_0 = 1)
        lo = mp.log(min(mp.mpf("0.5"), 1 / (2 * k)))
    first = int(mp.floor(lo * SCAN_STEP))
    lattice = range(first, first + span * SCAN_STEP + 1)
    grid = [mp.mpf(i) / SCAN_STEP for i in lattice]
    if kind == "open":
        values = [mp.exp(t) - k * _radius_on_lattice(kind, i, dps) for i, t in zip(lattice, grid)]
    else:
        values = [_radius_on_lattice(kind, i, dps) - k * mp.exp(t) for i, t in zip(lattice, grid)]
    return tuple(_band_at(kind, k, t) for t in _roots(_crossing_function(kind, k), grid, values))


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

def _layer_shot(r, q, d_from, d_to, p):
    """(r, q, D / mu) at depth d_to of the graph band with (r, q = r_d) at depth d_from (head w = p + d),
    inside one layer."""
    def f(d, y):
        rr, qq, _ = y
        w = p + d
        return [qq, (1 + qq**2) * (2 / rr - qq / w), rr**2 * w * mp.sqrt(1 + qq**2)]
    y = mp.odefun(f, d_from, [r, q, mp.mpf(0)])(d_to)
    return y[0], y[1], y[2]


def _loaded_open_shot(p, R_c, depth):
    """(r, r_d, D) at the given depth of the loaded open band with top radius R_c."""
    return _layer_shot(mp.mpf(R_c), mp.mpf(0), mp.mpf(0), depth, p)


def loaded_open(x, p, grid=10):
    """Reference open bands (R_c, D) of the loaded cell (x = H/R_s, p = h0/R_s): its own scan in R_c.

    Returns the roots of r(H) = R_s with R_c >= R_s/4, from the top radius downward (the first
    is the minimum)."""
    return list(_loaded_open(x, p, grid, mp.mp.dps))


@functools.lru_cache(maxsize=None)
def _loaded_open(x, p, grid, dps):
    """:func:`loaded_open`, kept per process; the working precision is part of the key."""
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
    return tuple(out)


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


# ----------------------------------------------------------------- layered cell
#
# Friction layers ((h_1, mu_1), ...), mu = 1 below h_1.  Inside a layer the band solves the
# graph equation of the loaded cell in the depth d = H - h (head w = p + d); at an interface the
# slope q = dr/dd is refracted by hand: mu_below q_b / sqrt(1 + q_b**2) = mu_above q_a /
# sqrt(1 + q_a**2) (mu sin a continuous, sin a = -q / sqrt(1 + q**2)).  The top of the band:
# p > 0, the regular surface r(0) = R_c, q(0) = 0; p = 0, the plain scale-free open band dilated
# by R_c; a cupola, the scale-free cupola dilated by its apex head, down to the first interface
# (or the floor).  A deflected band's lower piece is horizontal where it meets the interface; it
# is integrated as the head u(rho) with u_rhorho = (1 + u_rho**2) (1/u - 2 u_rho/rho).

class Critical(ArithmeticError):
    """The band meets an interface past the critical angle: no refracted band."""


def _column(x, p, layers):
    """The layers from the surface down: [(depth_top, depth_bottom, mu)], depth d = H - h."""
    heights = [mp.mpf(0)] + [mp.mpf(h) for h, _ in layers] + [x]
    mus = [mp.mpf(1)] + [mp.mpf(m) for _, m in layers]
    return [(x - heights[i + 1], x - heights[i], mus[i]) for i in range(len(mus))][::-1]


def _refract(q, mu_above, mu_below):
    """The slope below an interface: mu q / sqrt(1 + q**2) continuous."""
    s = mu_above * q / mp.sqrt(1 + q**2) / mu_below
    if abs(s) >= 1:
        raise Critical(s)
    return s / mp.sqrt(1 - s**2)


def _graph_down(r, q, D, d, column, p, stop=None):
    """Integrate a graph band from depth d (inside the layer below d, already refracted) through
    every layer to the floor, refracting at each interface; or stop at the interface at depth
    ``stop`` (before refracting).  Returns (r, q, D)."""
    for top, bottom, mu in column:
        if bottom <= d:
            continue
        end = bottom if stop is None else min(bottom, stop)
        r, q, dD = _layer_shot(r, q, d, end, p)
        D, d = D + mu * dD, end
        if stop is not None and end >= stop:
            return r, q, D
        nxt = [m for t, _, m in column if t == bottom]
        if nxt:                                    # refract into the layer below
            q = _refract(q, mu, nxt[0])
    return r, q, D


def layered_open_shot(x, p, layers, R_c, stop=None):
    """(r, q, D) at the floor (or at the interface at depth ``stop``) of the open band with top radius R_c."""
    x, p, R_c = mp.mpf(x), mp.mpf(p), mp.mpf(R_c)
    column = _column(x, p, layers)
    top, first, mu = column[0]
    if p > 0:
        r, q, D = _layer_shot(R_c, mp.mpf(0), mp.mpf(0), first, p)
        D *= mu
    else:
        w1 = first / R_c
        y = _solution("open")(mp.log(w1))
        r, q, D = R_c * y[0], y[1] / w1, mu * R_c**4 * y[2]
    if stop is not None and stop <= first:
        return r, q, D
    q = _refract(q, mu, column[1][2])
    return _graph_down(r, q, D, first, column, p, stop)


def layered_closed_shot(x, p, layers, h_top, stop=None):
    """(r, q, D) at the floor (or at depth ``stop``) of the cupola with apex height h_top."""
    x, p, h_top = mp.mpf(x), mp.mpf(p), mp.mpf(h_top)
    column = _column(x, p, layers)
    d_apex = x - h_top
    u0 = p + d_apex
    layer = next(i for i, (t, b, _) in enumerate(column) if t <= d_apex < b)
    _, first, mu = column[layer]
    sol = _solution("closed")
    target = (p + first) / u0                      # the scale-free head at the layer's bottom
    # the first crossing of U(t) = target: bracket on a grid in t = ln(rho/u0), then refine
    # from just inside the solution's start (at a lower working precision log(START) can round below it)
    lo = mp.log(2 * START)
    ts = [lo + i * (mp.log(10) - lo) / 60 for i in range(61)]
    g = lambda t: sol(t)[0] - target
    with mp.workdps(12):
        vals = [g(t) for t in ts]
    i = next(j for j in range(60) if vals[j] * vals[j + 1] <= 0)
    t = mp.findroot(g, (ts[i], ts[i + 1]), solver="anderson", tol=mp.mpf(10) ** -26)
    y = sol(t)
    rho1 = mp.exp(t)
    r, q, D = u0 * rho1, rho1 / y[1], mu * u0**4 * y[2]
    if first >= x or (stop is not None and stop <= first):
        return r, q, D
    q = _refract(q, mu, column[layer + 1][2])
    return _graph_down(r, q, D, first, column, p, stop)


def _scan_roots(g, grid, edges=10):
    """Roots of g by the reference's own scan (12 digits for signs) and findroot on each bracket.
    Where g fails next to a value (past a critical angle), the scan bisects towards the edge."""
    def value(c):
        try:
            return g(c)
        except (Critical, ZeroDivisionError, ValueError, StopIteration):
            return None
    with mp.workdps(12):
        vals = [value(c) for c in grid]
        points = list(zip(grid, vals))
        for (a, fa), (b, fb) in zip(list(points), list(points)[1:]):
            if (fa is None) == (fb is None):
                continue
            good, bad = (a, b) if fa is not None else (b, a)
            for _ in range(edges):
                mid = (good + bad) / 2
                fm = value(mid)
                if fm is None:
                    bad = mid
                else:
                    points.append((mid, fm))
                    good = mid
        points.sort(key=lambda pv: pv[0])
        grid, vals = [pv[0] for pv in points], [pv[1] for pv in points]
    out = []
    for a, b, fa, fb in zip(grid, grid[1:], vals, vals[1:]):
        if fa is not None and fb is not None and fa * fb < 0:
            out.append(mp.findroot(g, (a, b), solver="anderson", tol=mp.mpf(10) ** (4 - 2 * mp.mp.dps)))
    return out


#: Working digits of the layered reference: 20 (1e-10 is asked of eulag; each layer is a new odefun).
LAYERED_DPS = 20


def layered_extremals(x, p, layers, grid=24, kinds=("open", "closed")):
    """Reference refracted bands of a layered cell: [(kind, R_c, h_top, D)], from its own scans in
    R_c over (0.05, 1) and in h_top over (0, H)."""
    with mp.workdps(LAYERED_DPS):
        return _layered_extremals(mp.mpf(x), mp.mpf(p), layers, grid, kinds)


def _layered_extremals(x, p, layers, grid, kinds):
    out = []
    cs = [mp.mpf("0.05") + mp.mpf("0.95") * (1 - (mp.mpf(i) / grid) ** 2) for i in range(grid)][::-1]
    if "open" in kinds:
        for c in _scan_roots(lambda c: layered_open_shot(x, p, layers, c)[0] - 1, cs):
            out.append(("open", c, x, layered_open_shot(x, p, layers, c)[2]))
    hs = [x * (mp.mpf(i) + mp.mpf("0.5")) / grid for i in range(grid)]
    if "closed" in kinds:
        for h in _scan_roots(lambda h: layered_closed_shot(x, p, layers, h)[0] - 1, hs):
            out.append(("closed", mp.mpf(0), h, layered_closed_shot(x, p, layers, h)[2]))
    return out


def _lower_piece(x, p, h1, r_a):
    """(u(R_s) - (H + h0), D) of the bottom-layer band horizontal at (r_a, h1), as the head u(rho)."""
    def f(rho, y):
        u, v, _ = y
        return [v, (1 + v**2) * (1 / u - 2 * v / rho), rho**2 * u * mp.sqrt(1 + v**2)]
    y = mp.odefun(f, mp.mpf(r_a), [p + x - h1, mp.mpf(0), mp.mpf(0)])(mp.mpf(1))
    return y[0] - (p + x), y[2]


def deflected(x, p, layers, grid=24, tops=True, dps=LAYERED_DPS):
    """Reference deflected bands of a two-layer cell with a stronger top layer (mu_2 > 1):
    [(kind, R_c, h_top, D, r_a, r_b)] from the reference's own scans in r_a and in the top piece's
    R_c / h_top (``tops=False``: the lids only, r_b = 0).  The stretch along the interface costs
    w_1 (r_a**3 - r_b**3)/3 (bottom layer mu = 1).  ``dps``: working digits."""
    with mp.workdps(dps):
        return _deflected(x, p, layers, grid, tops)


def _deflected(x, p, layers, grid, tops):
    (h1, mu2), = layers
    x, p, h1, mu2 = mp.mpf(x), mp.mpf(p), mp.mpf(h1), mp.mpf(mu2)
    w1, d1 = p + x - h1, x - h1
    ras = [mp.mpf(i + 1) / (grid + 1) for i in range(grid)]
    lowers = [(a, _lower_piece(x, p, h1, a)[1]) for a in _scan_roots(lambda a: _lower_piece(x, p, h1, a)[0], ras)]
    out = []
    critical = lambda q: mu2 * q / mp.sqrt(1 + q**2) - 1      # mu_2 |sin a| = mu_1 = 1
    cs = [mp.mpf("0.02") + mp.mpf("0.97") * i / (grid - 1) for i in range(grid)]
    hs = [h1 + (x - h1) * (mp.mpf(i) + mp.mpf("0.5")) / grid for i in range(grid)]
    uppers = []
    if tops:                # the top pieces that meet the interface at the critical angle
        uppers += [("open", c, x, layered_open_shot(x, p, layers, c, stop=d1))
                   for c in _scan_roots(lambda c: critical(layered_open_shot(x, p, layers, c, stop=d1)[1]), cs)]
        uppers += [("closed", mp.mpf(0), h, layered_closed_shot(x, p, layers, h, stop=d1))
                   for h in _scan_roots(lambda h: critical(layered_closed_shot(x, p, layers, h, stop=d1)[1]), hs)]
    for r_a, D_low in lowers:
        out.append(("closed", mp.mpf(0), h1, D_low + w1 * r_a**3 / 3, r_a, mp.mpf(0)))
        for kind, R_c, h_top, (r_b, _, D_up) in uppers:
            if r_b <= r_a:
                out.append((kind, R_c, h_top, D_low + w1 * (r_a**3 - r_b**3) / 3 + D_up, r_a, r_b))
    return out


def layered_minimum(x, p, layers, grid=24):
    """The least-dissipation band (kind, R_c, h_top, D, deflected) of a layered cell, from the
    reference's own refracted and (two-layer, stronger top) deflected bands."""
    found = [row + (False,) for row in layered_extremals(x, p, layers, grid)]
    if len(layers) == 1 and layers[0][1] > 1:
        found += [row[:4] + (True,) for row in deflected(x, p, layers, grid)]
    return min(found, key=lambda row: row[3])


# ----------------------------------------------------------------- stretches along two interfaces
#
# A three-layer cell whose friction grows upward (1 < mu_2 < mu_3) can hold a stretch along each
# interface: the lower piece (bottom layer, horizontal at (r_a1, h_1), to (R_s, 0)); the stretch
# along h_1 from r_a1 in to r_b1; the middle piece in layer 2, which leaves h_1 at r_b1 at the
# critical angle (mu_2 |sin a| = 1) and arrives horizontally at (r_a2, h_2); the stretch along h_2
# from r_a2 in to r_b2; the top piece, which leaves h_2 at the critical angle (mu_3 |sin a| = mu_2)
# for the surface or an apex, or none (a lid on h_2, r_b2 = 0).  The middle piece is shot as the
# head u(rho) from its horizontal end, down and outward, until the head reaches h_1.

def _middle_piece(x, p, h_lo, h_hi, r_a, rho_max=mp.mpf("1.2")):
    """(r_b, v = du/drho, D / mu_2) where the head u(rho), horizontal at (r_a, h_hi), reaches h_lo.
    Raises ValueError if it does not before rho_max (such a piece leaves no stretch inside R_s) or
    turns vertical on the way."""
    def f(rho, y):
        u, v, _ = y
        return [v, (1 + v**2) * (1 / u - 2 * v / rho), rho**2 * u * mp.sqrt(1 + v**2)]
    r_a, target = mp.mpf(r_a), p + x - mp.mpf(h_lo)
    sol = mp.odefun(f, r_a, [p + x - mp.mpf(h_hi), mp.mpf(0), mp.mpf(0)])
    rhos = [r_a + (rho_max - r_a) * i / 40 for i in range(41)]
    prev = rhos[0]
    for rho in rhos[1:]:
        y = sol(rho)
        if y[1] > 1000:
            raise ValueError("the middle piece turns vertical")
        if y[0] >= target:
            r_b = mp.findroot(lambda t: sol(t)[0] - target, (prev, rho), solver="anderson",
                              tol=mp.mpf(10) ** (4 - 2 * mp.mp.dps))
            y = sol(r_b)
            return r_b, y[1], y[2]
        prev = rho
    raise ValueError("the middle piece does not reach the interface below")


def two_stretch(x, p, layers, grid=24, tops=True, dps=LAYERED_DPS):
    """Reference bands with a stretch along both interfaces of a three-layer cell whose friction
    grows upward: [(kind, R_c, h_top, D, (r_a1, r_b1), (r_a2, r_b2))], from the reference's own
    scans in r_a1 (lower piece), r_a2 (middle piece) and the top piece's R_c / h_top
    (``tops=False``: the lids on h_2 only)."""
    with mp.workdps(dps):
        return _two_stretch(x, p, layers, grid, tops)


def _two_stretch(x, p, layers, grid, tops):
    (h1, mu2), (h2, mu3) = layers
    x, p, h1, h2, mu2, mu3 = (mp.mpf(v) for v in (x, p, h1, h2, mu2, mu3))
    if not 1 < mu2 < mu3:
        raise ValueError("two stretches need a friction that grows upward at both interfaces")
    w1, w2, d2 = p + x - h1, p + x - h2, x - h2
    ras = [mp.mpf(i + 1) / (grid + 1) for i in range(grid)]
    lowers = [(a, _lower_piece(x, p, h1, a)[1]) for a in _scan_roots(lambda a: _lower_piece(x, p, h1, a)[0], ras)]
    # the middle piece leaves h_1 at mu_2 sin a = 1, sin a = 1/sqrt(1 + v**2)
    middle = lambda a: _middle_piece(x, p, h1, h2, a)
    middles = [(a,) + middle(a) for a in _scan_roots(lambda a: mu2 / mp.sqrt(1 + middle(a)[1] ** 2) - 1, ras)]
    critical = lambda q: mu3 * q / mp.sqrt(1 + q**2) - mu2   # the top piece leaves h_2: mu_3 |sin a| = mu_2
    cs = [mp.mpf("0.02") + mp.mpf("0.97") * i / (grid - 1) for i in range(grid)]
    hs = [h2 + (x - h2) * (mp.mpf(i) + mp.mpf("0.5")) / grid for i in range(grid)]
    uppers = [("closed", mp.mpf(0), h2, (mp.mpf(0), None, mp.mpf(0)))]       # the lid on h_2
    if tops:
        uppers += [("open", c, x, layered_open_shot(x, p, layers, c, stop=d2))
                   for c in _scan_roots(lambda c: critical(layered_open_shot(x, p, layers, c, stop=d2)[1]), cs)]
        uppers += [("closed", mp.mpf(0), h, layered_closed_shot(x, p, layers, h, stop=d2))
                   for h in _scan_roots(lambda h: critical(layered_closed_shot(x, p, layers, h, stop=d2)[1]), hs)]
    out = []
    for r_a1, D_low in lowers:
        for r_a2, r_b1, _, D_mid in middles:
            if r_b1 > r_a1:
                continue
            for kind, R_c, h_top, (r_b2, _, D_up) in uppers:
                if r_b2 <= r_a2:
                    D = (D_low + w1 * (r_a1**3 - r_b1**3) / 3 + mu2 * D_mid
                         + mu2 * w2 * (r_a2**3 - r_b2**3) / 3 + D_up)
                    out.append((kind, R_c, h_top, D, (r_a1, r_b1), (r_a2, r_b2)))
    return out


# ----------------------------------------------------------------- Couette cell (inner cylinder)
#
# A band that ends on the still cylinder r = R_i at depth d_w below the surface leaves it at the
# junction angle: 1/sqrt(1 + r_d**2) = mu_wall/mu (re-derived on paper: moving the contact along
# the wall, d/dh_w of the bulk integral is the "energy" L - r' L_r' = mu r**2 w / sqrt(1 + r'**2),
# and of the slip integral -mu_wall R_i**2 w), so r_d = sqrt((mu/mu_wall)**2 - 1) >= 0 going down.
# mu_wall = min(mu_w, mu of the layer); the slip costs R_i**2 integral_0^{d_w} mu_wall (p + d) dd.

def _wall_slip(x, p, layers, rho, mu_w, d_w):
    """R_i**2 integral over depths (0, d_w) of min(mu_w, mu) (p + d): the slip above the contact."""
    total = mp.mpf(0)
    for top, bottom, mu in _column(x, p, layers):
        a, b = top, min(bottom, d_w)
        if b > a:
            total += min(mu_w, mu) * ((p + b)**2 - (p + a)**2) / 2
    return rho**2 * total


def wall_shot(x, p, layers, rho, mu_w, h_w):
    """(r, q, D) at the floor of the band that leaves the cylinder r = rho at height h_w (D with the slip)."""
    x, p, rho, mu_w, h_w = (mp.mpf(v) for v in (x, p, rho, mu_w, h_w))
    column = _column(x, p, layers)
    d_w = x - h_w
    layer = next(i for i, (t, b, _) in enumerate(column) if t <= d_w < b)
    top, first, mu = column[layer]
    ratio = mu / min(mu_w, mu)
    q = mp.sqrt(ratio**2 - 1)
    r, q, dD = _layer_shot(rho, q, d_w, first, p)
    D = mu * dD
    if layer + 1 < len(column):                    # (not first < x: the scan rounds the column)
        q = _refract(q, mu, column[layer + 1][2])
        r, q, D = _graph_down(r, q, D, first, column, p)
    return r, q, D + _wall_slip(x, p, layers, rho, mu_w, d_w)


def wall_extremals(x, p, layers, rho, mu_w, grid=12, near_surface=6):
    """Reference wall bands [(h_w, D)] of a Couette cell (x = H/R_s, p = h0/R_s, rho = R_i/R_s), from
    the reference's own scan of the contact height: ``grid`` even steps over (0, H) and
    ``near_surface`` contact depths geometric from 1e-4 H up (the saddle next to the open band's
    touching height has its contact just below the surface).  The junction angle jumps where the
    contact crosses an interface, so each layer's span of heights is scanned on its own."""
    with mp.workdps(LAYERED_DPS):
        x = mp.mpf(x)
        heights = [x * (mp.mpf(i) + mp.mpf("0.5")) / grid for i in range(grid)]
        heights += [x - x * mp.mpf(10) ** (-4 + 3 * mp.mpf(i) / max(1, near_surface)) for i in range(near_surface)]
        edges = [mp.mpf(0)] + [mp.mpf(h) for h, _ in layers] + [x]
        g = lambda h: wall_shot(x, p, layers, rho, mu_w, h)[0] - 1
        out = []
        for lo, hi in zip(edges, edges[1:]):
            inside = (lo + (hi - lo) / 100, hi - (hi - lo) / 100)      # off the interfaces themselves
            span = sorted(set(h for h in heights if inside[0] < h < inside[1]) | set(inside))
            out += [(h, wall_shot(x, p, layers, rho, mu_w, h)[2]) for h in _scan_roots(g, span)]
        return out


def _pinned_shot(x, p, layers, rho, mu_w, k, c):
    """(r, q, D) at the floor of the band pinned where interface k (from the bottom) meets the cylinder,
    leaving it into the layer below with vertical tangent component c; D with the slip above."""
    column = _column(x, p, layers)
    h_k = mp.mpf(layers[k][0])
    d_k = x - h_k
    below = len(layers) - k                        # the column runs from the surface down
    top, first, mu = column[below]
    r, q, dD = _layer_shot(mp.mpf(rho), mp.sqrt(1 - c**2) / c, d_k, first, p)
    D = mu * dD
    if below + 1 < len(column):                    # (not first < x: the scan rounds the column)
        q = _refract(q, mu, column[below + 1][2])
        r, q, D = _graph_down(r, q, D, first, column, p)
    return r, q, D + _wall_slip(x, p, layers, mp.mpf(rho), mp.mpf(mu_w), d_k)


def pinned_extremals(x, p, layers, rho, mu_w, grid=10, dps=LAYERED_DPS):
    """Reference wall bands pinned at an interface's corner with the cylinder [(h_k, c, D)].

    Re-derived: the reduced cost of the contact height has a kink at h_k; it is a minimum when
    below the corner mu_b c <= min(mu_w, mu_b) and above it the refracted tangent (Snell:
    mu_b sqrt(1 - c**2) = mu_a sqrt(1 - c_a**2)) has mu_a c_a >= min(mu_w, mu_a).
    ``dps``: working digits."""
    out = []
    with mp.workdps(dps):
        x, mu_w = mp.mpf(x), mp.mpf(mu_w)
        mus = [mp.mpf(1)] + [mp.mpf(m) for _, m in layers]
        for k in range(len(layers)):
            mu_b, mu_a = mus[k], mus[k + 1]
            if mu_a == mu_b:
                continue
            c_hi = min(mu_w, mu_b) / mu_b
            c_above = min(mu_w, mu_a) / mu_a
            # c >= c_lo  <=>  the refracted c_a >= c_above
            s = mu_a * mp.sqrt(1 - c_above**2) / mu_b
            c_lo = mp.sqrt(1 - s**2) if s < 1 else mp.mpf(0)
            if not c_lo < c_hi:
                continue
            lo = max(c_lo, mp.mpf("0.01"))
            cs = [lo + (c_hi - lo) * (mp.mpf(i) + mp.mpf("0.5")) / grid for i in range(grid)]
            g = lambda c: _pinned_shot(x, p, layers, rho, mu_w, k, c)[0] - 1
            for c in _scan_roots(g, cs):
                out.append((mp.mpf(layers[k][0]), c, _pinned_shot(x, p, layers, rho, mu_w, k, c)[2]))
    return out
