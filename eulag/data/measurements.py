"""A table of measured band positions, read and checked once.

One row a measurement: ``H`` (the filling height), ``h`` (the height of the point; a surface point
has ``h = H``, or leaves it empty), ``r`` (the band's radius there) and, optionally, ``sigma`` (its
standard uncertainty).  Every length is in one unit, the unit of the cell's R_s.  A table comes from
a CSV file (a header is required; extra columns are ignored and named in a warning), a mapping of
column arrays, or a sequence of rows (mappings or (H, h, r[, sigma]) tuples).  Every bad table gets
one ``ValueError`` that names the row (counted from 1, the header not counted) and the column.
"""
from __future__ import annotations

import csv
import dataclasses
import math
import pathlib
import warnings
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from eulag.model import RATIO_MAX, RATIO_MIN, real_number

#: The columns a table may have; the others are ignored (and named in a warning).
COLUMNS = ("H", "h", "r", "sigma")


class ExtraColumnsWarning(UserWarning):
    """A table had columns eulag does not read."""


@dataclasses.dataclass(frozen=True)
class Measurements:
    """Checked measurements: arrays ``H``, ``h``, ``r`` (lengths in the unit of R_s) and ``sigma``
    (None when the table gave none: errors are then scaled by the residuals).  ``surface`` marks
    the rows with h = H."""
    H: np.ndarray
    h: np.ndarray
    r: np.ndarray
    sigma: Optional[np.ndarray]
    source: str = "table"

    def __len__(self) -> int:
        return int(self.H.size)

    @property
    def surface(self) -> np.ndarray:
        return self.h == self.H

    @property
    def heights(self) -> np.ndarray:
        """The distinct filling heights, increasing."""
        return np.unique(self.H)

    def check_cell(self, Rs: float, n_free: int = 0) -> None:
        """Checks that need the cell: r <= R_s, H/R_s inside the supported range, and more rows than
        free parameters; a ValueError naming the row and column otherwise."""
        for i in range(len(self)):
            # a band starts at the split radius and moves inward: a measured r may pass Rs only by
            # its own noise (3 sigma)
            slack = 3 * self.sigma[i] if self.sigma is not None else 0.0
            if self.r[i] > Rs * (1 + 1e-12) + slack:
                raise ValueError(f"row {i + 1}, column r: r = {self.r[i]:.12g} exceeds Rs = {Rs:.12g}"
                                 f"{' by more than 3 sigma' if slack else ''} (a band starts at the split radius "
                                 "and moves inward)")
            ratio = self.H[i] / Rs
            if not RATIO_MIN <= ratio <= RATIO_MAX:
                raise ValueError(f"row {i + 1}, column H: H/Rs = {ratio:.12g} is outside the supported range "
                                 f"[{RATIO_MIN:g}, {RATIO_MAX:g}]")
        if n_free and len(self) <= n_free:
            raise ValueError(f"the table has {len(self)} rows, not more than the {n_free} free parameters: "
                             "nothing would be left to test the fit")


Source = Union[str, pathlib.Path, Mapping[str, Any], Sequence[Any], Measurements]


def read(source: Source) -> Measurements:
    """Measurements from a CSV path, a mapping of column arrays or a sequence of rows."""
    if isinstance(source, Measurements):
        return source
    if isinstance(source, (str, pathlib.Path)):
        return _from_rows(_read_csv(pathlib.Path(source)), source=str(source))
    if isinstance(source, Mapping):
        columns = {str(k): v for k, v in source.items()}
        _warn_extra(columns)
        for need in ("H", "r"):
            if need not in columns:
                raise ValueError(f"the table has no column {need!r} (columns: {', '.join(columns) or 'none'})")
        n = len(columns["H"])
        for name in columns:
            if name in COLUMNS and len(columns[name]) != n:
                raise ValueError(f"column {name}: {len(columns[name])} values, but column H has {n}")
        rows = [{name: columns[name][i] for name in COLUMNS if name in columns} for i in range(n)]
        return _from_rows(rows, source="mapping")
    if isinstance(source, (set, frozenset)):
        raise ValueError("the table must be ordered (a sequence of rows), not a set")
    try:
        items = list(source)
    except TypeError:
        raise ValueError(f"a table is a CSV path, a mapping of columns or a sequence of rows, not {source!r}") \
            from None
    rows = []
    for i, item in enumerate(items):
        if isinstance(item, Mapping):
            row = {str(k): v for k, v in item.items()}
            _warn_extra(row)
            rows.append(row)
        else:
            try:
                values = list(item)
            except TypeError:
                raise ValueError(f"row {i + 1}: a row is a mapping or (H, h, r[, sigma]), not {item!r}") from None
            if not 3 <= len(values) <= 4:
                raise ValueError(f"row {i + 1}: a row is (H, h, r) or (H, h, r, sigma), not {len(values)} values")
            rows.append(dict(zip(COLUMNS, values)))
    return _from_rows(rows, source="rows")


def _warn_extra(row):
    extra = [k for k in row if k not in COLUMNS]
    if extra:
        warnings.warn(f"columns ignored: {', '.join(extra)} (eulag reads {', '.join(COLUMNS)})",
                      ExtraColumnsWarning, stacklevel=4)


def _read_csv(path):
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if path.is_dir():
        raise ValueError(f"{path}: is a directory, not a table")
    text = path.read_text()
    if not text.strip():
        raise ValueError(f"{path}: the file is empty")
    reader = csv.reader(line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#"))
    header = [c.strip() for c in next(reader)]
    if "H" not in header or "r" not in header:
        try:
            [float(c) for c in header]
            numeric = True
        except ValueError:
            numeric = False
        if numeric:
            raise ValueError(f"{path}: the first line holds numbers, not a header (H,h,r[,sigma] is required)")
        raise ValueError(f"{path}: the header names no column {'H' if 'H' not in header else 'r'} "
                         f"(header: {','.join(header)}; required: H, r; optional: h, sigma)")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ValueError(f"{path}: the header names {', '.join(dup)} more than once")
    _warn_extra(dict.fromkeys(header))
    rows = []
    for i, values in enumerate(reader):
        if len(values) != len(header):
            raise ValueError(f"row {i + 1}: {len(values)} values under a header of {len(header)} columns")
        rows.append({name: value.strip() for name, value in zip(header, values) if name in COLUMNS})
    if not rows:
        raise ValueError(f"{path}: the table has a header but no rows")
    return rows


def _number(row, i, name, text):
    if isinstance(text, str):
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"row {i + 1}, column {name}: not a number: {text!r}") from None
    else:
        try:
            value = real_number(name, text)
        except ValueError:
            raise ValueError(f"row {i + 1}, column {name}: not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"row {i + 1}, column {name}: {value!r} is not finite")
    if value < 0:
        raise ValueError(f"row {i + 1}, column {name}: {value:.12g} is negative")
    return value


def _empty(value):
    """An empty cell of a table (NaN is not empty: it is an error)."""
    return value is None or (isinstance(value, str) and not value.strip())


def _from_rows(rows, source):
    if not rows:
        raise ValueError("the table has no rows")
    has_sigma = any("sigma" in row and not _empty(row["sigma"]) for row in rows)
    H, h, r, sigma = [], [], [], []
    seen = {}
    for i, row in enumerate(rows):
        for need in ("H", "r"):
            if need not in row or _empty(row[need]):
                raise ValueError(f"row {i + 1}, column {need}: missing")
        Hi = _number(row, i, "H", row["H"])
        if Hi == 0:
            raise ValueError(f"row {i + 1}, column H: a filling height must be positive")
        hi = Hi if "h" not in row or _empty(row["h"]) else _number(row, i, "h", row["h"])
        if hi > Hi * (1 + 1e-12):
            raise ValueError(f"row {i + 1}, column h: h = {hi:.12g} lies above the filling height H = {Hi:.12g}")
        hi = min(hi, Hi)
        ri = _number(row, i, "r", row["r"])
        if has_sigma:
            if "sigma" not in row or _empty(row["sigma"]):
                raise ValueError(f"row {i + 1}, column sigma: missing (give every row a sigma, or none)")
            si = _number(row, i, "sigma", row["sigma"])
            if si == 0:
                raise ValueError(f"row {i + 1}, column sigma: an uncertainty must be positive")
            sigma.append(si)
        key = (Hi, hi, ri)
        if key in seen:
            raise ValueError(f"row {i + 1}: the same (H, h, r) as row {seen[key] + 1} (a duplicate row)")
        seen[key] = i
        H.append(Hi)
        h.append(hi)
        r.append(ri)
    return Measurements(np.array(H), np.array(h), np.array(r), np.array(sigma) if has_sigma else None, source)


#: The public name: ``eulag.read_measurements(source)``.
read_measurements = read
