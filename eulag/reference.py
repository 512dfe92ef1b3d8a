"""Independent high-precision reference (mpmath, 30 digits), written by hand.

Used by the tests and `eulag bench`; it shares no code with the rest of
eulag: the equations are the Euler-Lagrange equations re-derived on paper in graph form, in a logarithmic variable that removes the
singular end, started on the two-term Frobenius series very close to it:

open, R_c = 1, depth w = exp(t), v = w dr/dw:
    r_t = v,   v_t = 2 (w**2 + v**2) / r - v**3 / w**2,   D_t = r**2 w sqrt(w**2 + v**2)
    start: r = 1 + w**2/2, v = w**2, D = w**2/2 at w = 1e-7 (error O(w**4) ~ 1e-28)
closed, u_0 = 1, radius rho = exp(t), v = rho du/drho, u = depth:
    u_t = v,   v_t = -v - 2 v**3 / rho**2 + (rho**2 + v**2) / u,   D_t = rho**2 u sqrt(rho**2 + v**2)
    start: u = 1 + rho**2/6, v = rho**2/3, D = rho**3/3 at rho = 1e-7

The cell through the point (radius, depth) has H/R_s = depth/radius; a band
at H/R_s = k is a root of depth - k radius, refined with mpmath.findroot.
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


def band(kind, k, guess):
    """Reference (R_c/R_s, h_top/R_s, D/R_s**4) at H/R_s = k, refined from a guess.

    ``guess`` is the scale-free length of the root: for open bands the depth
    w (= H/R_c), for closed the radius rho (= R_s/u_0).
    """
    k = mp.mpf(k)
    sol = _solution(kind)
    if kind == "open":
        g = lambda t: mp.exp(t) - k * sol(t)[0]
    else:
        g = lambda t: sol(t)[0] - k * mp.exp(t)
    t = mp.findroot(g, mp.log(mp.mpf(guess)), tol=mp.mpf(10) ** -26)
    y = sol(t)
    if kind == "open":
        radius, D = y[0], y[2]
        return 1 / radius, k, D / radius**4
    rho, D = mp.exp(t), y[2]
    return mp.mpf(0), (y[0] - 1) / rho, D / rho**4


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
