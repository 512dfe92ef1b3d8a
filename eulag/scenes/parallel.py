"""Maps of many cells on an existing engine: any ``concurrent.futures.Executor``.

A process pool (``concurrent.futures.ProcessPoolExecutor``) uses the cores of
one machine; a Dask cluster, ``dask.distributed.Client(...).get_executor()``,
those of many (``pip install ".[dask]"``).  Each cell is solved where the
executor runs it, and the results come back in the order of the cells, the
same numbers as a serial run.

A band carries its profile as a closure over the solver's dense output,
which cannot travel between processes: a band sent back is
:func:`portable`, its profile made again (by solving its cell in the
receiving process) when it is first drawn.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses


class ResolvedCurve:
    """A band's profile that is made again when first asked for: among the extremals of its cell
    (R_s = 1), the band of the same kind and Morse index nearest in its end (R_c, h_top), then in D.
    (By D alone a band next to a fold could come back as its saddle: there the two differ in D by
    less than its rounding, in their ends by the square root of the distance to the fold.)"""

    def __init__(self, band):
        self.cell = band.cell.unit() if band.cell is not None else None
        self.kind, self.index = band.kind, band.morse_index
        self.end = (band.R_c / band.Rs, band.h_top / band.Rs)
        self.dissipation = band.dissipation / band.Rs**4
        self.curve = None

    def __getstate__(self):
        return dict(vars(self), curve=None)

    def _distance(self, band):
        return (band.morse_index != self.index, abs(band.R_c - self.end[0]) + abs(band.h_top - self.end[1]),
                abs(band.dissipation - self.dissipation))

    def __call__(self, t):
        return self.resolved()(t)

    def parts(self):
        return self.resolved().parts()

    def resolved(self):
        if self.curve is None:
            from eulag.methods import solvers
            # the default tolerance first (most bands were made with it: the same curve to the bit);
            # a band made more tightly (a transition's band 1e-12 below its fold) needs the tight solve
            found = []
            for rtol in (None, 1e-12):
                found += [b for b in solvers.extremals(self.cell, rtol=rtol) if b.kind == self.kind]
                best = min(found, key=self._distance)
                if self._distance(best)[:2] <= (False, 1e-12):
                    break
            self.curve = best._curve
        return self.curve


def portable(band):
    """The band with its profile made again on demand (picklable)."""
    return dataclasses.replace(band, _curve=ResolvedCurve(band))


def check_executor(executor):
    """None (serial) or a concurrent.futures.Executor; ValueError naming ``executor`` otherwise."""
    if executor is not None and not isinstance(executor, concurrent.futures.Executor):
        raise ValueError(f"executor must be a concurrent.futures.Executor (a process pool, or a Dask "
                         f"client's get_executor()), not {executor!r}")
    return executor


def map_in_order(function, items, executor=None, progress=None):
    """[function(item) for item in items], on ``executor`` if given; results in the order of ``items``.
    ``progress(done, total)`` is called as results arrive (in order)."""
    items = list(items)
    check_executor(executor)
    if executor is None:
        out = []
        for i, item in enumerate(items):
            out.append(function(item))
            if progress:
                progress(i + 1, len(items))
        return out
    futures = [executor.submit(function, item) for item in items]
    out = []
    for i, future in enumerate(futures):
        out.append(future.result())
        if progress:
            progress(i + 1, len(items))
    return out


def workers_executor(workers):
    """A process pool of ``workers`` processes, or None for a serial run (workers = 1)."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, not {workers!r}")
    return None if workers == 1 else concurrent.futures.ProcessPoolExecutor(max_workers=workers)


def portable_fields(record):
    """A dataclass (a transition) with every Band in its fields, or in a tuple field, made portable."""
    from eulag.model import Band
    changes = {}
    for field in dataclasses.fields(record):
        value = getattr(record, field.name)
        if isinstance(value, Band):
            changes[field.name] = portable(value)
        elif isinstance(value, tuple) and value and all(isinstance(v, Band) for v in value):
            changes[field.name] = tuple(portable(v) for v in value)
    return dataclasses.replace(record, **changes)
