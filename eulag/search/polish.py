"""Polishing a scanned family's brackets into roots, and the close pairs no sign change shows.

A scan gives each family's residual F and its slope F' at many parameters (see
:mod:`eulag.search.candidates`); here a bracket becomes a root by Newton on accurate shots
(:func:`_polish`, kept inside its bracket unless the accurate ends show the scan's signs were
off), and an interval where F keeps its sign but turns back towards zero is searched for the
two close roots it may hold (:func:`_may_turn_through_zero`, :func:`_close_pair`: Rolle's
theorem, as near a fold of the family).
"""
from __future__ import annotations

import math

import numpy as np

from eulag.shots import batch
from eulag.shots.common import brentq

#: Newton stops where its iterate lies within this (relative) of the root: the last step was this
#: small (the next one is far smaller), or, where the steps contract quadratically, the predicted
#: error of the iterate is (:func:`_converged`), which saves the shot that would only confirm it.
NEWTON_TOL = 1e-14
#: Newton's first shot from a bracket wider than :data:`LOOSE_BRACKET` (relative) is shot at this
#: tolerance: the secant's own error there (about C width**2 / 4) is larger than this shot's, and
#: the next, accurate shot's step reaches the root as it would from an accurate first one (a third
#: of the cost of an accurate shot at the layered solve's rtol 1e-12).
LOOSE_RTOL, LOOSE_BRACKET = 1e-9, 1e-4
#: A loose shot's error in F, with a margin (measured: up to 9.2e-11 over the bench's layered,
#: Couette and Janssen cells; tested): a scan point within the scan's error of zero is shot loose,
#: and accurately only where the loose F lies within this of zero.
LOOSE_ACCURACY = 1e-8


def accurate_near_zero(quick, p, F, slope, ok, breaks=()):
    """Shoot again the scan points whose F lies within the scan's error of zero
    (:data:`eulag.shots.batch.SCAN_ACCURACY`), whose signs the scan cannot be trusted with, writing
    (F, F') into ``F`` and ``slope``; returns how many shots were taken.  Each is shot at
    :data:`LOOSE_RTOL` (``quick(p, loose=True)``), and accurately only where that shot's F lies
    within its own error of zero (:data:`LOOSE_ACCURACY`) or it did not land.

    A run of such points next to a root is dense where the refinement clustered the scan, and
    only two of its points decide anything when F is monotone there: between the run's landed
    neighbours (whose signs are the scan's to trust) F' keeps one sign, far from zero against its
    curvature bound (twice the largest divided difference of F' around, as the certificate reads
    it), and no kink of F lies inside.  Then F has one root there at most, at the scan's one sign
    change, and only the two points around that change are shot (none where the neighbours agree
    in sign); if their accurate signs are the scan's, every other point's sign is the scan's too
    and the brackets, and so the polished roots, are those that shooting every point gives.
    Otherwise every point of the run is shot."""
    near = ok & (np.abs(F) < batch.SCAN_ACCURACY)
    idx = np.nonzero(near)[0]
    if not idx.size:
        return 0
    shot = 0

    def reshoot(i):
        nonlocal shot
        shot += 1
        got = quick(p[i], loose=True)
        if got is None or not abs(got[0]) >= LOOSE_ACCURACY:
            shot += 1                                 # within the loose shot's own error of zero
            got = quick(p[i])
        if got is not None:
            F[i], slope[i] = got
        return got
    for run in np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1):
        i0, i1 = int(run[0]), int(run[-1])
        change = _one_monotone_change(p, F, slope, ok, i0 - 1, i1 + 1, breaks) if run.size > 2 else None
        if change is None:
            for i in run.tolist():
                reshoot(i)
            continue
        done, trusted = set(), True
        for i in (change, change + 1) if change >= 0 else ():
            if i0 <= i <= i1:
                expected = np.sign(F[i])
                got = reshoot(i)
                done.add(i)
                trusted &= got is not None and np.sign(got[0]) == expected
        if not trusted:
            for i in run.tolist():
                if i not in done:
                    reshoot(i)
    return shot


def _one_monotone_change(p, F, slope, ok, a, b, breaks):
    """Where F changes sign between the scan points a .. b (index k: between k and k + 1; -1: it
    does not), if F is monotone on [p[a], p[b]] as :func:`accurate_near_zero` asks and the scan's
    signs change there once at most; else None."""
    if a < 0 or b >= p.size or not (ok[a] and ok[b]):
        return None
    if any(p[a] < k < p[b] for k in breaks):
        return None
    d = slope[a:b + 1]
    if not np.all(np.isfinite(d)):
        return None
    lo, hi = max(a - 1, 0), min(b + 1, p.size - 1)
    with np.errstate(all="ignore"):
        dd = np.abs(np.diff(slope[lo:hi + 1])) / np.diff(p[lo:hi + 1])
    dd = dd[np.isfinite(dd)]
    if not dd.size:
        return None
    K = 2.0 * float(np.max(dd))
    # F' cannot reach zero between two points: it moves by at most K times their distance (so it
    # keeps one sign over the span)
    if not np.all(np.minimum(np.abs(d[:-1]), np.abs(d[1:])) > K * np.diff(p[a:b + 1])):
        return None
    if np.min(np.abs(d)) <= 1e-3 * np.max(np.abs(d)):
        return None
    signs = np.sign(F[a:b + 1])
    changes = np.nonzero(signs[:-1] != signs[1:])[0]
    if changes.size > 1 or np.any(signs == 0):
        return None
    return a + int(changes[0]) if changes.size else -1


def _hermite_basis(theta):
    """The cubic Hermite basis at fractions ``theta`` of an interval, as
    :func:`eulag.shots.compiled.hermite_crossing` forms it: the weights of the value at the start,
    the start's slope (times the width), the value at the end and the end's slope (read-only, shared)."""
    t2 = theta * theta
    basis = (2 * t2 * theta - 3 * t2 + 1, t2 * theta - 2 * t2 + theta, -2 * t2 * theta + 3 * t2, t2 * theta - t2)
    for b in basis:
        b.flags.writeable = False
    return basis


#: Where :func:`_may_turn_through_zero` reads the interpolant: 33 points of the interval.
_HERMITE_BASIS = _hermite_basis(np.linspace(0.0, 1.0, 33))


def _may_turn_through_zero(fa, fb, da, db, width):
    """Whether F, of one sign at both ends of a scan interval, may turn back through zero inside it:
    F' changes sign there towards zero, and the cubic Hermite interpolant of (F, F') at the ends
    dips to within a quarter of the smaller end value (a turning point far from zero is skipped)."""
    if not (math.isfinite(da) and math.isfinite(db)) or fa * fb <= 0:
        return False
    sign = 1.0 if fa > 0 else -1.0
    if not (sign * da < 0 < sign * db):             # F' must point to zero at a and away at b
        return False
    h00, h10, h01, h11 = _HERMITE_BASIS
    # hermite_crossing's value, in its order of operations (the same bits), without its slope
    value = h00 * fa + h10 * width * da + h01 * fb + h11 * width * db
    return float(np.min(sign * value)) < 0.25 * min(abs(fa), abs(fb))


def _close_pair(quick, a, b):
    """The two roots of F inside [a, b] where F keeps its sign at both ends, or none.

    Between two roots of F lies a root of F' (Rolle), and near a fold of the family the pair can be
    closer than any scan spacing, so no sign change of F shows it: the turning point t (F'(t) = 0,
    brentq on accurate shots) is shot, and if F(t) has the other sign, [a, t] and [t, b] each hold
    one root, each found strictly inside its bracket (Newton could jump to its neighbour)."""
    ends = [quick(a), quick(b)]
    if any(e is None for e in ends) or ends[0][1] * ends[1][1] >= 0 or ends[0][0] * ends[1][0] <= 0:
        return []

    def slope(q):
        got = quick(q)
        return math.nan if got is None else got[1]
    try:
        t = brentq(slope, a, b, xtol=1e-15, rtol=1e-15)
    except ValueError:                                # a shot that did not land inside
        return []
    mid = quick(t)
    if mid is None or mid[0] * ends[0][0] >= 0:
        return []

    def value(q):
        got = quick(q)
        return math.nan if got is None else got[0]
    roots = []
    for lo, hi in ((a, t), (t, b)):
        try:
            roots.append(brentq(value, lo, hi, xtol=1e-15, rtol=1e-15))
        except ValueError:
            pass
    return roots


def _converged(step, t, last_step, contraction):
    """Whether the Newton iterate after ``step`` (from near ``t``) is within :data:`NEWTON_TOL` of the
    root.  Near a simple root e_{k+1} = C e_k**2, C = F''/(2F'), so the iterate's error is about
    C step**2; C comes from the steps themselves (step / last_step**2, where the steps already
    shrink a hundredfold) or, on the first step, from ``contraction`` (an upper bound of |C| from the
    scan's slopes across the bracket, with a margin).  Either way the step must already be
    below 1e-6 (relative), deep in Newton's quadratic regime."""
    scale = max(1.0, abs(t))
    if step <= NEWTON_TOL * scale:
        return True
    if step > 1e-6 * scale:
        return False
    if last_step is not None and last_step > 0.0 and step <= 1e-2 * last_step:
        return step ** 3 <= NEWTON_TOL * scale * last_step ** 2
    return contraction is not None and contraction * step ** 2 <= NEWTON_TOL * scale


def _polish(quick, a, b, fa, fb, da=None, db=None):
    """The root of F bracketed by the scan in [a, b]: Newton with accurate shots (``quick(p)`` ->
    (F, F'), or None where the shot does not land; ``quick(p, loose=True)`` at :data:`LOOSE_RTOL`,
    Newton's first from a wide bracket), from the secant.  The scan's signs carry its
    own error, so a root within that error of a scan point may lie just outside the bracket:
    Newton may leave it by its width or by the parameter change that the scan's error in F
    (:data:`eulag.shots.batch.SCAN_ACCURACY`) makes at the accurate slope, at most 1e-3 (a dense scan's
    bracket is narrower than that error), but such a root is kept only where accurate values at
    the bracket's ends show no sign change (else Newton jumped to a close neighbour root, as near a
    fold); where Newton fails or jumped, bisection on accurate values decides.  ``da``, ``db``: the
    scan's slopes at a and b, whose difference bounds F'' for Newton's first stop (:func:`_converged`)."""
    t = a - fa * (b - a) / (fb - fa)
    # F'' across the bracket, ten times over (the scan's slopes carry its error)
    curvature = 10.0 * abs(db - da) / (b - a) if da is not None and db is not None else None
    lo = hi = None
    outside = None        # a root Newton found beyond the bracket: right only if the scan's signs were not
    last_step = None
    loose = b - a > LOOSE_BRACKET * max(1.0, abs(a))
    for _ in range(12):
        got = quick(t, loose=True) if loose else quick(t)
        if got is None:
            if loose:                                 # astray at the loose tolerance: shoot it accurately
                loose = False
                continue
            break
        f, d = got
        if f == 0.0 and not loose:
            if a <= t <= b:
                return t
            outside = t
            break
        if lo is None:
            margin = b - a
            if d:
                margin = max(margin, min(batch.SCAN_ACCURACY / abs(d), 1e-3 * max(1.0, abs(t))))
            lo, hi = a - margin, b + margin
        new = t - f / d if d else math.nan
        if not lo < new < hi:
            break
        step = abs(new - t)
        contraction = None if curvature is None or not d or not math.isfinite(curvature) else \
            curvature / (2.0 * abs(d)) + 1.0
        if not loose and _converged(step, t, last_step, contraction):
            if a <= new <= b:
                return new
            outside = new     # next to a close neighbour root Newton may jump to it: check the ends
            break
        # (a loose step's size counts as the last one: its error makes the next step no smaller,
        # so the contraction read from the two overestimates C)
        last_step, t, loose = step, new, False
    ends = [quick(a), quick(b)]
    if any(e is None for e in ends) or ends[0][0] * ends[1][0] > 0:
        return outside        # accurate ends agree in sign: the scan's were off, the root lies beyond
    fa = ends[0][0]
    for _ in range(200):
        t = 0.5 * (a + b)
        got = quick(t)
        if got is None:
            return None
        if (got[0] > 0) == (fa > 0):
            a, fa = t, got[0]
        else:
            b = t
        if b - a <= 1e-14 * max(1.0, abs(t)):
            return t
    return t
