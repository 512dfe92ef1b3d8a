"""A run of nearby cells, each search starting from the last one's (sweeps, maps, fits).

``eulag.solve(cell, continuation=run)`` (and ``eulag.extremals``), with one :class:`Continuation`
``run`` for a run of cells that change a little from one to the next, start each layered, loaded,
Couette or Janssen cell's certified search from the previous cell's
(:func:`eulag.search.candidates.layered_candidates` with ``warm``): a third of the cold grid, the
previous cell's roots, the cold grid next to what moves with the cell (interfaces, the edges of
the landed ranges, the ends of a range), and each interval's curvature bound the larger of this
scan's and the previous cell's denser one.  Where that bound does not clear every interval, or the
cells are not near (:func:`eulag.search.candidates.is_near`), the cold search runs: the answers are
an independent solve's, to the solve's tolerance (tested against cold searches along walks in
every scene).  Plain cells keep their cached scale-free family (nothing to continue).
"""
from __future__ import annotations


class Continuation:
    """The last search of a run of cells; ``warm`` counts the searches that started from the one
    before and stood, ``cold`` those that ran the cold grid (among them a warm scan whose
    certificate did not hold: its shots are in that solve's stats too)."""

    def __init__(self):
        self.record = None
        self.warm = self.cold = 0
        self._last = None                     # ((cell, rtol), result): the other kind's minimum reads it

    def candidates(self, cell, rtol, search):
        """(the MethodResult of every candidate of the unit cell, whether it was read again): the
        search ``search(cell, rtol, warm=record)``, warm where the last cell's record is near."""
        if self._last is not None and self._last[0] == (cell, rtol):
            return self._last[1], True
        result = self._search(cell, rtol, search)
        self._last = ((cell, rtol), result)
        return result, False

    def _search(self, cell, rtol, search):
        """This run's search of a new cell, counted."""
        result = search(cell, rtol, warm=self.record)
        warmed = result.stats is not None and result.stats.method.endswith("(warm)")
        self.warm += warmed
        self.cold += not warmed
        if result.search is not None:
            self.record = result.search
        return result

    def __repr__(self):
        return f"Continuation(warm={self.warm}, cold={self.cold})"

    def follower(self):
        """A run that follows this run's last search into nearby cells (:class:`Following`)."""
        return Following(self.record)


class Following(Continuation):
    """Nearby cells whose bands are the last search's least band of each kind followed into them,
    every root of their pieces polished by Newton from that search's, with no search
    (:func:`eulag.search.candidates.followed_candidates`): a band along its branch, as a derivative
    needs (a fit's sensitivities), at a fraction of a search's cost.  A band born between the two
    cells is not seen, so this is not for a cell's own answer.  Where a root is not followed (a
    fold, a shot astray, cells not near) the cell is searched cold.  ``followed`` and ``cold``
    count the cells."""

    def __init__(self, record):
        super().__init__()
        self.base = record
        self.followed = 0

    def _search(self, cell, rtol, search):
        result = search(cell, rtol, follow=self.base)
        followed = result.stats is not None and result.stats.method.endswith("(followed)")
        self.followed += followed
        self.cold += not followed
        return result

    def follower(self):
        return Following(self.base)

    def __repr__(self):
        return f"Following(followed={self.followed}, cold={self.cold})"


def check_continuation(continuation):
    """None or a Continuation; ValueError naming ``continuation`` otherwise."""
    if continuation is not None and not isinstance(continuation, Continuation):
        raise ValueError(f"continuation must be an eulag.Continuation (one per run of nearby cells), "
                         f"not {continuation!r}")
    return continuation
