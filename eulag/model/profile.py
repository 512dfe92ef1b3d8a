"""A band as a function: its dense profile, built once from its pieces and read by array lookups.

A band's curve is a chain of pieces, each a vectorised map tau in [0, 1] -> (r, h) (the shots'
dense output, a series, a stretch along an interface).  :class:`Profile` samples each piece once
on a uniform grid in tau and keeps, on every grid interval, the quintic through the six nearest
samples of its piece (local Lagrange interpolation, error O(dtau**6)); a piece's grid is doubled
until halving it would change the interpolant by less than :data:`TOLERANCE` (the even samples'
quintic is compared with the odd samples, whose error is 64 times this grid's).  Then

- ``point(t)`` is one ``searchsorted`` over the intervals and one Horner evaluation of r and h
  together (the coefficients are kept as rows (2, degree + 1, intervals): r's and h's, one power
  a row); a band's samples are a ``point`` where its pieces come as polynomials
  (:func:`read_profile`);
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

import bisect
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
#: One interval's start (a stretch's), read-only.
_START = np.zeros(1)
_START.flags.writeable = False

#: radius()'s Newton compiled (:func:`eulag.shots.compiled.profile_radii`, the same operations and
#: bits): bound when a process loads numba's kernels, which reading never does on its own (a
#: process that needed no kernel reads with numpy).
compiled_radii = None
#: point()'s evaluation compiled (:func:`eulag.shots.compiled.profile_points`, the same bits), bound
#: with compiled_radii.
compiled_points = None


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


def _horner(c, v):
    """The polynomials of monomial coefficients c (rows, degree + 1) at v, row by row."""
    n = c.shape[1] - 1
    out = c[:, n] * v + c[:, n - 1]
    for p in range(n - 2, -1, -1):
        out = out * v + c[:, p]
    return out


def _horner_pairs(c, v):
    """:func:`_horner_rows` of r's and h's coefficients at once, c (2, degree + 1, points): the same
    operations on each."""
    out = c[:, -1] * v
    out += c[:, -2]
    for p in range(c.shape[1] - 3, -1, -1):
        out *= v
        out += c[:, p]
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
    (2, 6, intervals): r's and h's, one power a row, the sampled heights at each interval's ends, the
    interpolation's estimated error).  What :class:`Profile` makes of a piece given only as a
    function, and what a piece shared by many bands keeps, made once (on a finer grid of ``intervals``)."""
    left, dt, rows, h_lo, h_hi, error = [], [], [], [], [], 0.0
    for tau_a, tau_b, r_s, h_s, err in _refined(f, scale, intervals=intervals):
        m = r_s.size - 1
        rows.append(np.stack([_coefficients(r_s).T, _coefficients(h_s).T]))     # (m >= INTERVALS)
        error = max(error, err)
        left.append(tau_a + (tau_b - tau_a) * np.arange(m) / m)
        dt.append(np.full(m, (tau_b - tau_a) / m))
        h_lo.append(h_s[:-1]); h_hi.append(h_s[1:])
    return (np.concatenate(left), np.concatenate(dt), np.concatenate(rows, axis=2), np.concatenate(h_lo),
            np.concatenate(h_hi), error)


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


def recentred(c, a, b):
    """Monomial coefficients of p(a + b v) from those of p(u), ``c`` (rows, n), each row a
    polynomial lowest first: a Taylor shift by a (Horner's, n**2/2 multiply-adds), then v's powers
    of b.  In Python floats: a band's profile recentres a step or two, and a few dozen scalar
    operations cost less than the array operations of a matrix product on a few numbers."""
    out = []
    for row in c.tolist():
        n = len(row)
        for i in range(n - 1):
            for j in range(n - 2, i - 1, -1):
                row[j] += a * row[j + 1]
        power = 1.0
        for j in range(1, n):
            power *= b
            row[j] *= power
        out.append(row)
    return out


def shifted(c, a):
    """Monomial coefficients (rows, n) of p(a + (1 - a) v) from those of p(u): a polynomial on [a, 1]
    of its interval read on the whole of a new one."""
    return recentred(c, a, 1.0 - a)


def tail(left, step, rows, a):
    """Intervals (start, length, coefficients (2, degree + 1, intervals)) in tau in [0, 1] of a
    piece's part from its tau = a to 1, read on [0, 1]: the interval met at a cut there."""
    i = max(bisect.bisect_right(left, a) - 1, 0)
    v0 = (a - left[i]) / step[i]
    rows = rows[:, :, i:].copy()
    if v0 > 0.0:
        rows[:, :, 0] = shifted(rows[:, :, 0], v0)
    scale = 1.0 / (1.0 - a)
    start = left[i:] - a
    start *= scale
    start[0] = 0.0
    length = left[i:] + step[i:]                   # each interval's end, less its start (the cut's: a)
    length[1:] -= left[i + 1:]
    length[0] -= a
    length *= scale
    return start, length, rows


class _NeedsSampling(Exception):
    """A piece is given only as a function: its profile must sample it (:func:`read_profile`)."""


class Profile:
    """The dense profile of a band from its pieces [(t_start, t_end, f)], f(tau) -> (r, h) vectorised
    (lengths at R_s = 1; t in [0, 1] from the bottom to the top end).

    Its intervals' starts and lengths in t and their coefficients (2, degree + 1, intervals), r's
    and h's, one power a row, are all a reading needs; what only :meth:`radius` needs (the
    intervals' heights, whether the band is a graph r(h)) is made when first asked for."""

    def __init__(self, parts, scale=1.0, sample=True):
        blocks, ends, flat = [], [], []
        self.error = 0.0
        for t_a, t_b, f in parts:
            if not t_b > t_a:
                continue
            intervals = getattr(f, "intervals", None)
            sampled = None                          # the heights sampled at the intervals' ends
            if intervals is not None:
                # a piece given as polynomials on its intervals (a shot's steps, or a piece that many
                # bands share, made once): read as it is (a stretch is never given so)
                left, step, rows = intervals
            else:
                r, h = (np.asarray(x, dtype=float) for x in f(np.array([0.0, 1.0])))
                if abs(h[1] - h[0]) <= 1e-15 * scale and _is_straight(f, r, h):
                    # a stretch along an interface: exactly one straight interval
                    flat.append((float(h[0]), float(r[0])))
                    left, step, rows = _START, _START + 1.0, np.array([[[r[0]], [r[1] - r[0]]],
                                                                       [[h[0]], [h[1] - h[0]]]])
                    sampled = (h[:1], h[1:])
                elif not sample:
                    raise _NeedsSampling
                else:
                    left, step, rows, lo, hi, err = sampled_intervals(f, scale)
                    self.error = max(self.error, err)
                    sampled = (lo, hi)
            blocks.append((t_a, t_b, left, step, rows))
            ends.append((rows.shape[2], sampled))
        if len(blocks) == 1 and blocks[0][:2] == (0.0, 1.0):   # (contiguous, as the compiled reading takes them)
            _, _, left, step, rows = blocks[0]
            self._t, self._dt, self._rows = (np.ascontiguousarray(x) for x in (left, step, rows))
        else:
            # each piece's intervals mapped into its share of t, written where they go
            size = sum(b[4].shape[2] for b in blocks)
            width = max(b[4].shape[1] for b in blocks)           # the highest degree of any piece
            self._t, self._dt = np.empty(size), np.empty(size)
            # zeros above a piece's degree (Horner passes them exactly)
            same = all(b[4].shape[1] == width for b in blocks)
            self._rows = np.empty((2, width, size)) if same else np.zeros((2, width, size))
            start = 0
            for t_a, t_b, left, step, rows in blocks:
                end = start + rows.shape[2]
                span = t_b - t_a
                np.multiply(left, span, out=self._t[start:end])
                self._t[start:end] += t_a
                np.multiply(step, span, out=self._dt[start:end])
                self._rows[:, :rows.shape[1], start:end] = rows
                start = end
        self._ends = ends
        #: (height, radius where the band arrives from below) of each stretch along an interface
        self.flat = tuple(flat)

    @functools.cached_property
    def _heights(self):
        """(each interval's height at its start, at its end; the intervals where h rises, their
        heights): from the sampled heights where a piece was sampled, else its polynomials."""
        ch = self._rows[1]
        h_lo, h_hi = ch[0].copy(), ch.sum(axis=0)
        start = 0
        for size, sampled in self._ends:
            if sampled is not None:
                h_lo[start:start + size], h_hi[start:start + size] = sampled
            start += size
        rising = np.nonzero(h_hi > h_lo)[0]
        return h_lo, h_hi, rising, h_lo[rising], h_hi[rising]

    @property
    def _h_lo(self):
        return self._heights[0]

    @property
    def _h_hi(self):
        return self._heights[1]

    @functools.cached_property
    def graph(self) -> bool:
        """The band is a graph r(h): its heights never fall (they stay level only along its stretches)."""
        h_lo, h_hi = self._heights[:2]
        return bool(np.all(h_hi >= h_lo))

    @functools.cached_property
    def _ch_slope_rows(self):
        """h's derivative in v, one power a row."""
        width = self._rows.shape[1]
        return self._rows[1, 1:] * np.arange(1, width)[:, None]

    def point(self, t):
        """(r, h) at curve parameters t in [0, 1] (arrays of t's shape)."""
        t = np.asarray(t, dtype=float)
        flat_t = t if t.ndim == 1 else t.ravel()
        if compiled_points is not None:
            y = compiled_points(self._t, self._dt, self._rows, flat_t)
            return y[0].reshape(t.shape), y[1].reshape(t.shape)
        i = np.searchsorted(self._t, flat_t, side="right")
        i -= 1
        np.minimum(np.maximum(i, 0, out=i), self._t.size - 1, out=i)
        v = flat_t - self._t[i]
        v /= self._dt[i]
        y = _horner_pairs(self._rows.take(i, axis=2), v)
        return y[0].reshape(t.shape), y[1].reshape(t.shape)

    def slope(self, t):
        """(dr/dt, dh/dt) at curve parameters t in [0, 1] (arrays of t's shape)."""
        t = np.asarray(t, dtype=float)
        flat_t = np.atleast_1d(t).ravel()
        i = np.minimum(np.maximum(np.searchsorted(self._t, flat_t, side="right") - 1, 0), self._t.size - 1)
        v = (flat_t - self._t[i]) / self._dt[i]
        powers = np.arange(1, self._rows.shape[1])[:, None]
        r = _horner_rows(self._rows[0, 1:].take(i, axis=1) * powers, v) / self._dt[i]
        h = _horner_rows(self._ch_slope_rows.take(i, axis=1), v) / self._dt[i]
        return r.reshape(t.shape), h.reshape(t.shape)

    def foot_slope(self):
        """dr/dh at the band's foot (t = 0), from its first interval's polynomials."""
        return float(self._rows[0, 1, 0] / self._rows[1, 1, 0])

    def radius(self, h):
        """r at heights h (a flat array, within the band's heights), the band being a graph r(h);
        at a stretch's height, where the band arrives from below."""
        h = np.asarray(h, dtype=float)
        _, _, rising, lo, hi = self._heights
        j = np.minimum(np.searchsorted(hi, h, side="left"), rising.size - 1)   # (never below 0)
        i = rising[j]
        if compiled_radii is not None:
            r = compiled_radii(self._rows[1], self._ch_slope_rows, self._rows[0], i, lo[j], hi[j], h)
        else:
            r = self._newton_radii(h, i, lo[j], hi[j])
        for height, r_from in self.flat:      # the band arrives along the stretch from below
            r = np.where(h == height, r_from, r)
        return r

    def _newton_radii(self, h, i, lo, hi):
        """The radii at heights h on the intervals i (their heights lo, hi): Newton on each interval's
        h(v), vectorised (the numpy path; :func:`eulag.shots.compiled.profile_radii` compiled)."""
        c = self._rows[1].take(i, axis=1)              # (degree + 1, heights): each power a row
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
        return _horner_rows(self._rows[0].take(i, axis=1), v)


def read_profile(parts, scale=1.0):
    """The :class:`Profile` of the pieces if every piece comes as polynomials (or is a stretch), so
    that nothing is sampled; else None (what a band's first samples read: a piece given only as a
    function is then evaluated at the samples, cheaper than sampling it to the tolerance)."""
    try:
        return Profile(parts, scale, sample=False)
    except _NeedsSampling:
        return None


def _is_straight(f, r, h):
    """Whether the piece f, with ends (r, h), is the straight stretch between them."""
    tau = np.array([0.25, 0.5, 0.75])
    rr, hh = (np.asarray(a, dtype=float) for a in f(tau))
    return bool(np.allclose(rr, r[0] + (r[1] - r[0]) * tau, rtol=0, atol=1e-15 * max(1.0, abs(r[0])))
                and np.all(hh == h[0]))
