"""A band as a function: its dense profile, built once from its pieces and read by array lookups.

A band's curve is a chain of pieces, each a vectorised map tau in [0, 1] -> (r, h) (the shots'
dense output, a series, a stretch along an interface).  :class:`Profile` samples each piece once
on a uniform grid in tau and keeps, on every grid interval, the quintic through the six nearest
samples of its piece (local Lagrange interpolation, error O(dtau**6)); a piece's grid is doubled
until halving it would change the interpolant by less than :data:`TOLERANCE` (the even samples'
quintic is compared with the odd samples, whose error is 64 times this grid's).  Then

- ``point(t)`` is one ``searchsorted`` over the intervals and one Horner evaluation;
- ``radius(h)`` (a band that is a graph r(h)) is a ``searchsorted`` over the intervals' heights,
  which increase along such a band, and Newton on each interval's quintic h(v), safeguarded by its
  bracket: no root finder calls the integrator, and every height is answered at once.

A piece given as polynomials on intervals (its ``intervals``) is used as it is, and nothing is
sampled: a compiled dense shot's steps (the integrator's continuous extension, quartic, with the
accuracy of the step), a loaded cell's last graph shot (:func:`eulag.shots.graph_shots.graph_curve`),
a plain band's part of the cached scale-free shot (its DOP853 steps, of degree 7, cut at the band's
foot and scaled: :class:`eulag.shots.scale_free._ScaledPiece`), and the series at a free end, the
same piece of every band of a kind up to scale, whose quintics are made once per process and scaled
(:class:`eulag.shots.free_ends._SeriesPiece`).  The intervals of a band keep the highest degree of
its pieces (the lower ones padded with zeros, which Horner passes through to the same bits).  A
stretch along an interface is a straight piece, exact in the quintic; a wall contact is a piece's
end, exact by construction.  The pieces' own accuracy (the shots' tolerance) is kept: the
interpolation adds at most about :data:`TOLERANCE` relative to it.  The interpolation's maps are
exact rationals rounded once (:func:`_monomial_maps`): near a cupola's apex, where r(h) turns,
every error in h shows in r magnified.
"""
from __future__ import annotations

import fractions
import functools
import math

import numpy as np

#: The interpolation error a piece's grid is refined to (relative to the band's size).
TOLERANCE = 1e-13
#: Grid intervals of a piece, or of each part where a piece is halved; how often it may be halved.
INTERVALS, MOST_HALVINGS = 64, 24
_NODES = 6


def _monomial_maps():
    """For each stencil offset o (the stencil's first node at v = o, nodes o .. o + 5, the interval
    at v in [0, 1]): the matrix taking the six samples to the quintic's monomial coefficients in v.
    Made exactly, in rationals (the Lagrange basis expanded), then rounded once: an inverse in
    floating point errs by 1e-14 in its entries, which a sample of size 1 carries into every value."""
    maps = {}
    for o in range(-5, 1):
        nodes = list(range(o, o + _NODES))
        columns = []
        for i, node in enumerate(nodes):
            poly = [fractions.Fraction(1)]                 # the basis polynomial of this node, lowest first
            for other in nodes[:i] + nodes[i + 1:]:
                # times (v - other) / (node - other)
                poly = [(a - other * b) / (node - other) for a, b in zip([0] + poly, poly + [0])]
            columns.append(poly)
        maps[o] = np.array([[float(columns[i][k]) for i in range(_NODES)] for k in range(_NODES)])
    return maps


_MAPS = _monomial_maps()

#: radius()'s Newton compiled (:func:`eulag.shots.compiled.profile_radii`, the same operations and
#: bits): bound when a process loads numba's kernels, which reading never does on its own (a
#: process that needed no kernel reads with numpy).
compiled_radii = None


def _coefficients(samples):
    """(intervals, 6) monomial coefficients in v of each interval's quintic, from a piece's samples:
    inside, the stencil centred on the interval; at each end, the piece's first or last six."""
    m = samples.size - 1
    windows = np.lib.stride_tricks.sliding_window_view(samples, _NODES)     # window j: samples j .. j + 5
    out = np.empty((m, _NODES))
    out[2:m - 2] = windows[:m - 4] @ _MAPS[-2].T
    out[0], out[1] = _MAPS[0] @ windows[0], _MAPS[-1] @ windows[0]
    out[m - 2], out[m - 1] = _MAPS[-3] @ windows[m - 5], _MAPS[-4] @ windows[m - 5]
    return out


def _line(ends):
    """The coefficients of the straight interval between two samples."""
    c = np.zeros((1, _NODES))
    c[0, 0], c[0, 1] = ends[0], ends[1] - ends[0]
    return c


def _horner(c, v):
    """The polynomials of monomial coefficients c (rows, degree + 1) at v, row by row."""
    n = c.shape[1] - 1
    out = c[:, n] * v + c[:, n - 1]
    for p in range(n - 2, -1, -1):
        out = out * v + c[:, p]
    return out


def _horner_rows(c, v):
    """:func:`_horner` of coefficients given as rows (degree + 1, points), one a power: the same
    operations, in place."""
    out = c[-1] * v
    out += c[-2]
    for p in range(c.shape[0] - 3, -1, -1):
        out *= v
        out += c[p]
    return out


def _samples_and_error(f, a, b, m):
    """Samples (r, h) of f on m intervals of [a, b] in tau, and the estimated error of their quintics:
    the half grid's quintics at the odd samples err about 64 times as much as this grid's."""
    r, h = (np.asarray(x, dtype=float) for x in f(np.linspace(a, b, m + 1)))
    v_odd = np.full(m // 2, 0.5)
    worst = 0.0
    for samples in (r, h):
        worst = max(worst, float(np.max(np.abs(_horner(_coefficients(samples[::2]), v_odd) - samples[1::2]))))
    return r, h, worst / 64.0


def _refined(f, scale, a=0.0, b=1.0, depth=0, intervals=INTERVALS):
    """[(tau_a, tau_b, r, h, error)] covering [a, b]: a sub-range is halved where its grid of
    ``intervals`` does not reach :data:`TOLERANCE` (a band's curvature can grow fast towards an
    end, as a loaded band's near the axis), at most :data:`MOST_HALVINGS` times."""
    r, h, error = _samples_and_error(f, a, b, intervals)
    if error <= TOLERANCE * scale or depth >= MOST_HALVINGS or not math.isfinite(error):
        return [(a, b, r, h, error)]
    mid = 0.5 * (a + b)
    return (_refined(f, scale, a, mid, depth + 1, intervals)
            + _refined(f, scale, mid, b, depth + 1, intervals))


def sampled_intervals(f, scale, intervals=INTERVALS):
    """A piece f(tau) -> (r, h) as quintics on intervals of its own tau in [0, 1], refined to
    :data:`TOLERANCE` times ``scale``: (each interval's start, its length, the monomial coefficients
    of r and of h (intervals, 6), the sampled heights at each interval's ends, the interpolation's
    estimated error).  What :class:`Profile` makes of a piece given only as a function, and what a
    piece shared by many bands keeps, made once (on a finer grid of ``intervals``)."""
    left, dt, cr, ch, h_lo, h_hi, error = [], [], [], [], [], [], 0.0
    for tau_a, tau_b, r_s, h_s, err in _refined(f, scale, intervals=intervals):
        m = r_s.size - 1
        cr.append(_coefficients(r_s) if m >= _NODES else _line(r_s))
        ch.append(_coefficients(h_s) if m >= _NODES else _line(h_s))
        error = max(error, err)
        left.append(tau_a + (tau_b - tau_a) * np.arange(m) / m)
        dt.append(np.full(m, (tau_b - tau_a) / m))
        h_lo.append(h_s[:-1]); h_hi.append(h_s[1:])
    return tuple(np.concatenate(x) for x in (left, dt, cr, ch, h_lo, h_hi)) + (error,)


@functools.lru_cache(maxsize=None)
def _binomials(n):
    return np.array([[math.comb(k, j) for j in range(n)] for k in range(n)], dtype=float)


@functools.lru_cache(maxsize=None)
def reversal(width):
    """The matrix taking monomial coefficients in x to those in v = 1 - x, of polynomials with
    ``width`` coefficients (a step read backwards, from its far end; read-only)."""
    out = _binomials(width) * (-1.0) ** np.arange(width)[None, :]
    out.flags.writeable = False
    return out


def shifted(c, a):
    """Monomial coefficients (rows, n) of p(a + (1 - a) v) from those of p(u): a polynomial on [a, 1]
    of its interval read on the whole of a new one."""
    n = c.shape[1]
    k, j = np.arange(n)[:, None], np.arange(n)[None, :]
    return c @ (_binomials(n) * a ** np.maximum(k - j, 0) * (1.0 - a) ** j)


def tail(left, step, c_r, c_h, a):
    """Intervals (start, length, coefficients of r, of h) in tau in [0, 1] of a piece's part from
    its tau = a to 1, read on [0, 1]: the interval met at a cut there."""
    i = max(int(np.searchsorted(left, a, side="right")) - 1, 0)
    v0 = (a - left[i]) / step[i]
    c_r, c_h = c_r[i:].copy(), c_h[i:].copy()
    if v0 > 0.0:
        c_r[0], c_h[0] = shifted(np.stack([c_r[0], c_h[0]]), v0)
    right = left[i:] + step[i:]
    start = np.concatenate([[a], left[i + 1:]])
    scale = 1.0 / (1.0 - a)
    start = (start - a) * scale
    start[0] = 0.0
    return start, (right - np.concatenate([[a], left[i + 1:]])) * scale, c_r, c_h


class Profile:
    """The dense profile of a band from its pieces [(t_start, t_end, f)], f(tau) -> (r, h) vectorised
    (lengths at R_s = 1; t in [0, 1] from the bottom to the top end)."""

    def __init__(self, parts, scale=1.0):
        t_left, dt, cr, ch, h_lo, h_hi = [], [], [], [], [], []
        self.error = 0.0
        flat = []
        for t_a, t_b, f in parts:
            if not t_b > t_a:
                continue
            intervals = getattr(f, "intervals", None)
            if intervals is not None:
                # a piece given as polynomials on its intervals (a shot's steps, or a piece that many
                # bands share, made once): read as it is (a stretch is never given so)
                left, step, c_r, c_h = intervals
                h_lo.append(c_h[:, 0]); h_hi.append(np.sum(c_h, axis=1))
            else:
                r, h = (np.asarray(a, dtype=float) for a in f(np.array([0.0, 1.0])))
                if abs(h[1] - h[0]) <= 1e-15 * scale and _is_straight(f, r, h):
                    # a stretch along an interface: exactly one straight interval
                    flat.append((float(h[0]), float(r[0])))
                    cr.append(_line(r)); ch.append(_line(h))
                    t_left.append(np.array([t_a])); dt.append(np.array([t_b - t_a]))
                    h_lo.append(h[:1]); h_hi.append(h[1:])
                    continue
                left, step, c_r, c_h, lo, hi, err = sampled_intervals(f, scale)
                self.error = max(self.error, err)
                h_lo.append(lo); h_hi.append(hi)
            cr.append(c_r); ch.append(c_h)
            t_left.append(t_a + (t_b - t_a) * left); dt.append((t_b - t_a) * step)
        self._t = np.concatenate(t_left)
        self._dt = np.concatenate(dt)
        width = max(c.shape[1] for c in cr)               # the highest degree of any piece
        # the coefficients as rows (degree + 1, intervals), one a power (zeros above a piece's
        # degree), and h's derivative in v
        self._cr_rows, self._ch_rows = np.zeros((width, self._t.size)), np.zeros((width, self._t.size))
        start = 0
        for c_r, c_h in zip(cr, ch):
            end = start + c_r.shape[0]
            self._cr_rows[:c_r.shape[1], start:end] = c_r.T
            self._ch_rows[:c_h.shape[1], start:end] = c_h.T
            start = end
        self._ch_slope_rows = self._ch_rows[1:] * np.arange(1, width)[:, None]
        self._h_lo, self._h_hi = np.concatenate(h_lo), np.concatenate(h_hi)
        #: (height, radius where the band arrives from below) of each stretch along an interface
        self.flat = tuple(flat)
        #: The band is a graph r(h): its heights never fall (they stay level only along its stretches).
        self.graph = bool(np.all(self._h_hi >= self._h_lo))
        self._rising = np.nonzero(self._h_hi > self._h_lo)[0]
        self._lo_rising, self._hi_rising = self._h_lo[self._rising], self._h_hi[self._rising]

    def point(self, t):
        """(r, h) at curve parameters t in [0, 1] (arrays of t's shape)."""
        t = np.asarray(t, dtype=float)
        flat_t = np.atleast_1d(t).ravel()
        i = np.minimum(np.maximum(np.searchsorted(self._t, flat_t, side="right") - 1, 0), self._t.size - 1)
        v = (flat_t - self._t[i]) / self._dt[i]
        r, h = _horner_rows(self._cr_rows.take(i, axis=1), v), _horner_rows(self._ch_rows.take(i, axis=1), v)
        return r.reshape(t.shape), h.reshape(t.shape)

    def slope(self, t):
        """(dr/dt, dh/dt) at curve parameters t in [0, 1] (arrays of t's shape)."""
        t = np.asarray(t, dtype=float)
        flat_t = np.atleast_1d(t).ravel()
        i = np.minimum(np.maximum(np.searchsorted(self._t, flat_t, side="right") - 1, 0), self._t.size - 1)
        v = (flat_t - self._t[i]) / self._dt[i]
        powers = np.arange(1, self._cr_rows.shape[0])[:, None]
        r = _horner_rows(self._cr_rows[1:].take(i, axis=1) * powers, v) / self._dt[i]
        h = _horner_rows(self._ch_slope_rows.take(i, axis=1), v) / self._dt[i]
        return r.reshape(t.shape), h.reshape(t.shape)

    def foot_slope(self):
        """dr/dh at the band's foot (t = 0), from its first interval's polynomials."""
        return float(self._cr_rows[1, 0] / self._ch_rows[1, 0])

    def radius(self, h):
        """r at heights h (a flat array, within the band's heights), the band being a graph r(h);
        at a stretch's height, where the band arrives from below."""
        h = np.asarray(h, dtype=float)
        rising, lo, hi = self._rising, self._lo_rising, self._hi_rising
        j = np.minimum(np.searchsorted(hi, h, side="left"), rising.size - 1)   # (never below 0)
        i = rising[j]
        if compiled_radii is not None:
            r = compiled_radii(self._ch_rows, self._ch_slope_rows, self._cr_rows, i, lo[j], hi[j], h)
        else:
            r = self._newton_radii(h, i, lo[j], hi[j])
        for height, r_from in self.flat:      # the band arrives along the stretch from below
            r = np.where(h == height, r_from, r)
        return r

    def _newton_radii(self, h, i, lo, hi):
        """The radii at heights h on the intervals i (their heights lo, hi): Newton on each interval's
        h(v), vectorised (the numpy path; :func:`eulag.shots.compiled.profile_radii` compiled)."""
        c = self._ch_rows.take(i, axis=1)              # (degree + 1, heights): each power a row
        slope = self._ch_slope_rows.take(i, axis=1)
        tiny = 4e-16 * np.maximum(1.0, np.abs(h))
        with np.errstate(all="ignore"):
            v = np.minimum(np.maximum((h - lo) / (hi - lo), 0.0), 1.0)
            # plain Newton while every iterate stays on its interval (h(v) rises there: it converges
            # from the linear guess in three steps), then Newton safeguarded by each bracket
            a = b = None
            for _ in range(60):
                g = _horner_rows(c, v)
                g -= h
                done = np.abs(g) <= tiny
                if done.all():
                    break
                if a is None:
                    new = v - g / _horner_rows(slope, v)
                    if np.all((new >= 0.0) & (new <= 1.0)):     # (NaN fails it)
                        v = np.where(done, v, new)
                        continue
                    # the brackets the iterates so far give: h rises on each interval
                    a, b = np.zeros(h.size), np.ones(h.size)
                below = g < 0
                a = np.where(below, v, a)
                b = np.where(below, b, v)
                new = v - g / _horner_rows(slope, v)
                bad = ~((new >= a) & (new <= b))          # NaN too: Newton left the bracket
                new = np.where(bad, 0.5 * (a + b), new)
                v = np.where(done, v, new)
        return _horner_rows(self._cr_rows.take(i, axis=1), v)


def _is_straight(f, r, h):
    """Whether the piece f, with ends (r, h), is the straight stretch between them."""
    tau = np.array([0.25, 0.5, 0.75])
    rr, hh = (np.asarray(a, dtype=float) for a in f(tau))
    return bool(np.allclose(rr, r[0] + (r[1] - r[0]) * tau, rtol=0, atol=1e-15 * max(1.0, abs(r[0])))
                and np.all(hh == h[0]))
