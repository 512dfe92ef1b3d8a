"""A table of measurements, read and checked once: band positions and, optionally, torques.

A **position row** is ``H`` (the filling height), ``h`` (the height of the point; a surface point
has ``h = H``, or leaves it empty), ``r`` (the band's radius there) and, optionally, ``sigma`` (its
standard uncertainty).  A **torque row** is ``H`` and ``torque`` (the torque a rheometer measured,
N m) and, optionally, ``sigma_torque`` (N m); it leaves ``h`` and ``r`` empty.  A table holds either
kind or both, each row one kind, said by the columns it fills.  Every length is in one unit, the
unit of the cell's R_s.  Within a kind, give every row a sigma or none.

A table comes from a CSV file, a mapping of column arrays, or a sequence of rows (mappings or (H,
h, r[, sigma]) tuples).  A CSV file is read as spreadsheets write it: UTF-8 with or without a
byte-order mark (Excel's "CSV UTF-8"), UTF-16 with its mark; comma-, semicolon- or tab-separated
(the header's separator is used; with semicolons a decimal comma is read as a point); ``#`` lines
and blank lines skipped; a header is required, ``σ`` read as ``sigma``.  Extra columns are ignored
and named in a warning, as are rows repeated exactly (repeated measurements that agree to the
recorded precision are data).  Every bad table gets one ``ValueError`` that names the place: in a
file the **line** of the file (counted from 1, comments and the header included), elsewhere the
row (counted from 1), and the column.
"""
from __future__ import annotations

import codecs
import csv
import dataclasses
import math
import pathlib
import re
import warnings
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from eulag.model import RATIO_MAX, RATIO_MIN, real_number

#: The columns a table may have; the others are ignored (and named in a warning).
COLUMNS = ("H", "h", "r", "sigma", "torque", "sigma_torque")
#: Header names read as another column's.
ALIASES = {"σ": "sigma", "σ_torque": "sigma_torque"}


class ExtraColumnsWarning(UserWarning):
    """A table had columns eulag does not read."""


class RepeatedRowsWarning(UserWarning):
    """A table repeated a row exactly (kept: repeated measurements are data)."""


@dataclasses.dataclass(frozen=True)
class Torques:
    """Checked torque rows: arrays ``H`` (the unit of R_s), ``torque`` (N m) and ``sigma`` (N m, or
    None), with ``where`` naming each row's place in its source ("line 4", "row 2")."""
    H: np.ndarray
    torque: np.ndarray
    sigma: Optional[np.ndarray]
    where: tuple = ()

    def __len__(self) -> int:
        return int(self.H.size)


@dataclasses.dataclass(frozen=True)
class Measurements:
    """Checked measurements: the position rows' arrays ``H``, ``h``, ``r`` (lengths in the unit of R_s)
    and ``sigma`` (None when the table gave none: errors are then scaled by the residuals), and the
    torque rows (``torques``, a :class:`Torques`, or None).  ``surface`` marks the rows with h = H;
    ``where`` names each position row's place in its source."""
    H: np.ndarray
    h: np.ndarray
    r: np.ndarray
    sigma: Optional[np.ndarray]
    source: str = "table"
    torques: Optional[Torques] = None
    where: tuple = ()

    def __len__(self) -> int:
        return int(self.H.size)

    @property
    def rows(self) -> int:
        """Every row, positions and torques."""
        return len(self) + (len(self.torques) if self.torques is not None else 0)

    @property
    def surface(self) -> np.ndarray:
        return self.h == self.H

    @property
    def heights(self) -> np.ndarray:
        """The distinct filling heights of the position rows, increasing."""
        return np.unique(self.H)

    def place(self, i: int) -> str:
        """Where position row i stands in its source."""
        return self.where[i] if self.where else f"row {i + 1}"

    def check_cell(self, Rs: float, n_free: int = 0) -> None:
        """Checks that need the cell: r <= R_s, H/R_s inside the supported range, and more rows than
        free parameters; a ValueError naming the line (or row) and column otherwise."""
        for i in range(len(self)):
            # a band starts at the split radius and moves inward: a measured r may pass Rs only by
            # its own noise (3 sigma)
            slack = 3 * self.sigma[i] if self.sigma is not None else 0.0
            if self.r[i] > Rs * (1 + 1e-12) + slack:
                raise ValueError(f"{self.place(i)}, column r: r = {self.r[i]:.12g} exceeds Rs = {Rs:.12g}"
                                 f"{' by more than 3 sigma' if slack else ''} (a band starts at the split radius "
                                 "and moves inward)")
            _check_ratio(self.H[i] / Rs, self.place(i))
        if self.torques is not None:
            for i in range(len(self.torques)):
                _check_ratio(self.torques.H[i] / Rs, self.torques.where[i] if self.torques.where else f"row {i + 1}")
        if n_free and self.rows <= n_free:
            raise ValueError(f"the table has {self.rows} rows, not more than the {n_free} free parameters: "
                             "nothing would be left to test the fit")


def _check_ratio(ratio, place):
    if not RATIO_MIN <= ratio <= RATIO_MAX:
        raise ValueError(f"{place}, column H: H/Rs = {ratio:.12g} is outside the supported range "
                         f"[{RATIO_MIN:g}, {RATIO_MAX:g}]")


Source = Union[str, pathlib.Path, Mapping[str, Any], Sequence[Any], Measurements]


def read(source: Source) -> Measurements:
    """Measurements from a CSV path, a mapping of column arrays or a sequence of rows."""
    if isinstance(source, Measurements):
        return source
    if isinstance(source, (str, pathlib.Path)):
        rows, lines = _read_csv(pathlib.Path(source))
        return _from_rows(rows, source=str(source), where=tuple(f"line {n}" for n in lines))
    if isinstance(source, Mapping):
        columns = {ALIASES.get(str(k).strip(), str(k).strip()): v for k, v in source.items()}
        _warn_extra(columns)
        if "H" not in columns or ("r" not in columns and "torque" not in columns):
            need = "H" if "H" not in columns else "r"
            raise ValueError(f"the table has no column {need!r} (columns: {', '.join(columns) or 'none'}; "
                             "required: H, and r or torque)")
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
            row = {ALIASES.get(str(k).strip(), str(k).strip()): v for k, v in item.items()}
            _warn_extra(row)
            rows.append(row)
        else:
            try:
                values = list(item)
            except TypeError:
                raise ValueError(f"row {i + 1}: a row is a mapping or (H, h, r[, sigma]), not {item!r}") from None
            if not 3 <= len(values) <= 4:
                raise ValueError(f"row {i + 1}: a row is (H, h, r) or (H, h, r, sigma), not {len(values)} values")
            rows.append(dict(zip(COLUMNS[:4], values)))
    return _from_rows(rows, source="rows")


def _warn_extra(row):
    extra = [k for k in row if k not in COLUMNS]
    if extra:
        warnings.warn(f"columns ignored: {', '.join(extra)} (eulag reads {', '.join(COLUMNS)}; σ is read as sigma)",
                      ExtraColumnsWarning, stacklevel=4)


def _decode(path):
    """The file's text: UTF-8 (a byte-order mark dropped) or UTF-16 with its mark; a ValueError
    naming the file and what it holds otherwise."""
    raw = path.read_bytes()
    if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        try:
            return raw.decode("utf-16")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path}: not readable as UTF-16 text, which its first bytes announce ({exc.reason})") \
                from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.start} is {raw[exc.start:exc.start + 1]!r}); save the "
                         "table as CSV UTF-8 (or UTF-16 with its byte-order mark)") from None


_DECIMAL_COMMA = re.compile(r"^\s*[+-]?(\d+,\d*|,\d+)([eE][+-]?\d+)?\s*$")


def _read_csv(path):
    """(rows as {column: text}, the file line of each row)."""
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if path.is_dir():
        raise ValueError(f"{path}: is a directory, not a table")
    text = _decode(path)
    if not text.strip():
        raise ValueError(f"{path}: the file is empty")
    numbered = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
                if line.strip() and not line.lstrip().startswith("#")]
    if not numbered:
        raise ValueError(f"{path}: no header (the file holds only comments and blank lines)")
    first = numbered[0][1]
    delimiter = "," if "," in first else ";" if ";" in first else "\t" if "\t" in first else ","
    parsed = list(csv.reader([line for _, line in numbered], delimiter=delimiter))
    header = [ALIASES.get(c.strip(), c.strip()) for c in parsed[0]]
    if "H" not in header or ("r" not in header and "torque" not in header):
        try:
            [float(c) for c in header]
            numeric = True
        except ValueError:
            numeric = False
        if numeric:
            raise ValueError(f"{path}: line {numbered[0][0]} holds numbers, not a header (H,h,r[,sigma] is required)")
        hint = ""
        if len(header) == 1 and any(sep in first for sep in (";", "\t", "|", " ")):
            hint = " (is it separated by something other than a comma, a semicolon or a tab?)"
        raise ValueError(f"{path}: the header names no column {'H' if 'H' not in header else 'r'} "
                         f"(header: {','.join(header)}; required: H, and r or torque; optional: h, sigma, "
                         f"sigma_torque){hint}")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ValueError(f"{path}: the header names {', '.join(dup)} more than once")
    _warn_extra(dict.fromkeys(header))
    rows, lines = [], []
    for (n, _), values in zip(numbered[1:], parsed[1:]):
        if len(values) != len(header):
            raise ValueError(f"line {n}: {len(values)} values under a header of {len(header)} columns"
                             f"{' (separated by ' + repr(delimiter) + ')' if delimiter != ',' else ''}")
        if delimiter == ";":                    # a spreadsheet of a decimal-comma locale
            values = [v.replace(",", ".") if _DECIMAL_COMMA.match(v) else v for v in values]
        rows.append({name: value.strip() for name, value in zip(header, values) if name in COLUMNS})
        lines.append(n)
    if not rows:
        raise ValueError(f"{path}: the table has a header but no rows")
    return rows, lines


def _number(place, name, text):
    if isinstance(text, str):
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{place}, column {name}: not a number: {text!r}") from None
    else:
        try:
            value = real_number(name, text)
        except ValueError:
            raise ValueError(f"{place}, column {name}: not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{place}, column {name}: {value!r} is not finite")
    if value < 0:
        raise ValueError(f"{place}, column {name}: {value:.12g} is negative")
    return value


def _empty(value):
    """An empty cell of a table (NaN is not empty: it is an error)."""
    return value is None or (isinstance(value, str) and not value.strip())


def _from_rows(rows, source, where=()):
    if not rows:
        raise ValueError("the table has no rows")
    places = list(where) if where else [f"row {i + 1}" for i in range(len(rows))]
    torque_rows = [i for i, row in enumerate(rows) if not _empty(row.get("torque"))]
    for i in torque_rows:
        if not _empty(rows[i].get("r")):
            raise ValueError(f"{places[i]}: a row is one kind, a position (h, r) or a torque, not both "
                             "(put them on rows of their own)")
    position_rows = [i for i in range(len(rows)) if i not in set(torque_rows)]
    has_sigma = any(not _empty(rows[i].get("sigma")) for i in position_rows)
    H, h, r, sigma, kept = [], [], [], [], []
    seen, repeated = {}, []
    for i in position_rows:
        row, place = rows[i], places[i]
        for need in ("H", "r"):
            if _empty(row.get(need)):
                raise ValueError(f"{place}, column {need}: missing")
        Hi = _number(place, "H", row["H"])
        if Hi == 0:
            raise ValueError(f"{place}, column H: a filling height must be positive")
        hi = Hi if _empty(row.get("h")) else _number(place, "h", row["h"])
        if hi > Hi * (1 + 1e-12):
            raise ValueError(f"{place}, column h: h = {hi:.12g} lies above the filling height H = {Hi:.12g}")
        hi = min(hi, Hi)
        ri = _number(place, "r", row["r"])
        si = _uncertainty(row, place, "sigma", "position") if has_sigma else None
        if has_sigma:
            sigma.append(si)
        _remember(seen, (Hi, hi, ri, si), place, repeated)
        H.append(Hi)
        h.append(hi)
        r.append(ri)
        kept.append(place)
    torques = _torques(rows, torque_rows, places, repeated) if torque_rows else None
    if repeated:
        warnings.warn(f"rows repeated exactly, each kept as a measurement of its own: {'; '.join(repeated)}",
                      RepeatedRowsWarning, stacklevel=3)
    return Measurements(np.array(H), np.array(h), np.array(r), np.array(sigma) if has_sigma else None, source,
                        torques, tuple(kept))


def _uncertainty(row, place, column, kind):
    """A row's sigma in ``column``, where its kind's rows have sigmas: present and positive."""
    if _empty(row.get(column)):
        raise ValueError(f"{place}, column {column}: missing (give every {kind} row a {column}, or none)")
    value = _number(place, column, row[column])
    if value == 0:
        raise ValueError(f"{place}, column {column}: an uncertainty must be positive")
    return value


def _remember(seen, key, place, repeated):
    """Note a row that repeats an earlier one exactly (kept: a repeated measurement is data)."""
    if key in seen:
        repeated.append(f"{place} repeats {seen[key]}")
    else:
        seen[key] = place


def _torques(rows, indices, places, repeated):
    has_sigma = any(not _empty(rows[i].get("sigma_torque")) for i in indices)
    H, T, sigma, where, seen = [], [], [], [], {}
    for i in indices:
        row, place = rows[i], places[i]
        if _empty(row.get("H")):
            raise ValueError(f"{place}, column H: missing")
        Hi = _number(place, "H", row["H"])
        if Hi == 0:
            raise ValueError(f"{place}, column H: a filling height must be positive")
        Ti = _number(place, "torque", row["torque"])
        if Ti == 0:
            raise ValueError(f"{place}, column torque: a measured torque must be positive (N m)")
        si = _uncertainty(row, place, "sigma_torque", "torque") if has_sigma else None
        if has_sigma:
            sigma.append(si)
        _remember(seen, (Hi, Ti, si), place, repeated)
        H.append(Hi)
        T.append(Ti)
        where.append(place)
    return Torques(np.array(H), np.array(T), np.array(sigma) if has_sigma else None, tuple(where))


#: The public name: ``eulag.read_measurements(source)``.
read_measurements = read
