"""A run's tables without pandas, and pandas itself when it is asked for.

A run's tables (time series, events, shapes, its summary row) are built here as columns of
plain values, and written as CSV by :meth:`Table.to_csv`: the text that
``pandas.DataFrame(rows, columns=...).to_csv(index=False)`` writes, byte for byte
(``tests/test_table.py`` checks it on every shipped config's run and on tables of mixed
types).  pandas' import (0.4 to 0.6 s) was the largest part of a short run's start-up; a run
from the command line now never imports it.  :meth:`Table.to_frame` gives the DataFrame,
which is what :class:`rodsim.Run` shows a user.

``pd`` is pandas, imported on first use (``pd.DataFrame`` ...): the modules that build
sweeps' tables and figures use it as they would ``import pandas as pd``.

How :meth:`Table.to_csv` writes a column, as pandas infers its dtype:

* all booleans: ``True`` / ``False``;
* all integers: as integers;
* numbers, with at least one float or a missing value (``None``, NaN): as floats, in
  Python's shortest round-trip form (``repr``), a missing value as an empty field;
* anything else (strings, mixed): each value as ``str``, floats as ``repr``, a missing value
  as an empty field.

Fields are quoted as the ``csv`` module's ``QUOTE_MINIMAL`` quotes them, lines end in ``\\n``.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["Table", "as_frame", "pandas_module", "pd", "swept_keys", "table_result"]


def pandas_module():
    """pandas, imported now (0.4 to 0.6 s the first time)."""
    import pandas

    return pandas


class _Pandas:
    """pandas, imported on the first attribute asked of it."""

    def __getattr__(self, name: str) -> Any:
        return getattr(pandas_module(), name)


pd = _Pandas()


def _is_missing(v: Any) -> bool:
    return v is None or (isinstance(v, (float, np.floating)) and math.isnan(v))


def _is_bool(v: Any) -> bool:
    return isinstance(v, (bool, np.bool_))


def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not _is_bool(v)


def _is_number(v: Any) -> bool:
    return _is_int(v) or isinstance(v, (float, np.floating))


def _field(v: Any) -> str:
    """One value of an object column, as pandas writes it."""
    if _is_missing(v):
        return ""
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if _is_bool(v):
        return str(bool(v))
    if _is_int(v):
        return str(int(v))
    return str(v)


def _plain(values: Sequence[Any]) -> bool:
    """A numeric array column, whose fields never need CSV quoting."""
    return isinstance(values, np.ndarray) and values.dtype.kind in "fiub"


REPEATS = 4
"""A float column of at least this many values per distinct value is formatted once per
value (a shape's time and arc length: ``repr`` of a double costs about half a microsecond)."""


def _float_text(values: np.ndarray) -> list[str]:
    """The fields of a float array: the shortest repr of each value, NaN written empty; a
    column of repeated values formats each distinct one once (not where it holds ``-0.0``,
    which :func:`numpy.unique` merges with ``0.0``)."""
    if values.size >= 64:
        distinct, where = np.unique(values, return_inverse=True)
        zero = values == 0.0
        if distinct.size * REPEATS <= values.size and not np.signbit(values[zero]).any():
            texts = [("" if t == "nan" else t) for t in map(float.__repr__, distinct.tolist())]
            return [texts[i] for i in where.ravel().tolist()]
    out = list(map(float.__repr__, values.tolist()))
    return [("" if t == "nan" else t) for t in out] if "nan" in out else out


def _column_text(values: Sequence[Any]) -> list[str]:
    """The fields of one column (see the module)."""
    if isinstance(values, np.ndarray) and values.dtype.kind in "fiub":
        kind = values.dtype.kind
        if kind == "f":
            return _float_text(values.astype(float, copy=False))
        if kind == "b":
            return list(map(str, values.tolist()))
        return list(map(int.__repr__, values.tolist()))
    vals = list(values)
    kinds = {type(v) for v in vals}
    if kinds == {float}:  # the common column, one pass in C: NaN is written empty
        out = list(map(float.__repr__, vals))
        return [("" if t == "nan" else t) for t in out] if "nan" in out else out
    if kinds == {int} or kinds == {bool}:
        return list(map(str, vals))
    if vals and all(_is_bool(v) for v in vals):
        return [str(bool(v)) for v in vals]
    if vals and all(_is_int(v) for v in vals):
        return [str(int(v)) for v in vals]
    if all(_is_number(v) or _is_missing(v) for v in vals):
        return ["" if _is_missing(v) else repr(float(v)) for v in vals]
    return [_field(v) for v in vals]


class Table:
    """Named columns of equal length (the run's tables; see the module).

    Parameters
    ----------
    columns : sequence of str
        The column names, in order.
    data : mapping of str to sequence, optional
        Each column's values (a list or a 1-D array); a column not given is empty.
    """

    def __init__(self, columns: Sequence[str], data: Mapping[str, Sequence] | None = None):
        self.columns = [str(c) for c in columns]
        data = data or {}
        self._data = {c: data[c] if c in data else [] for c in self.columns}
        sizes = {len(v) for v in self._data.values()}
        if len(sizes) > 1:
            raise ValueError(f"columns of unequal lengths {sorted(sizes)}")

    @classmethod
    def from_records(cls, rows: Iterable[Mapping[str, Any]], columns: Sequence[str]) -> Table:
        """The table of ``rows`` (dicts) in ``columns``: a key a row lacks is missing there,
        a key not in ``columns`` is left out (as ``pandas.DataFrame(rows, columns=...)``)."""
        rows = list(rows)
        return cls(columns, {c: [r.get(c) for r in rows] for c in columns})

    def __len__(self) -> int:
        return len(self._data[self.columns[0]]) if self.columns else 0

    @property
    def empty(self) -> bool:
        return len(self) == 0 or not self.columns

    def __getitem__(self, column: str) -> np.ndarray:
        """A column's values as an array."""
        return np.asarray(self._data[column])

    def rows(self, start: int, stop: int) -> Table:
        """Rows ``start`` to ``stop`` (views of the array columns)."""
        return Table(self.columns, {c: self._data[c][start:stop] for c in self.columns})

    def head(self, n: int) -> Table:
        """The first ``n`` rows."""
        return self.rows(0, n)

    @property
    def of_arrays(self) -> bool:
        """Whether every column is an array (one dtype from its first row to its last)."""
        return all(isinstance(self._data[c], np.ndarray) for c in self.columns)

    def __setitem__(self, column: str, values: Sequence) -> None:
        """Set a column's values (a new column goes last)."""
        if self.columns and len(values) != len(self):
            raise ValueError(f"column {column!r}: {len(values)} values for {len(self)} rows")
        if column not in self._data:
            self.columns.append(column)
        self._data[column] = values

    def __repr__(self) -> str:
        return f"<Table {len(self)} rows x {len(self.columns)} columns: {self.columns}>"

    def to_csv(self, index: bool = False) -> str:
        """The table as CSV text, as pandas' ``to_csv(index=False)`` writes it."""
        if index:
            raise ValueError("a Table has no index: to_csv(index=False)")
        if not self.columns:
            return "\n"
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        cols = [_column_text(self._data[c]) for c in self.columns]
        if all(_plain(self._data[c]) for c in self.columns):  # numbers: nothing to quote
            lines = map(",".join, zip(*cols, strict=True))
            return buf.getvalue() + "".join(line + "\n" for line in lines)
        w.writerows(zip(*cols, strict=True))
        return buf.getvalue()

    def to_frame(self):
        """The table as a ``pandas.DataFrame`` (pandas imported now), with the dtypes
        ``pandas.DataFrame(rows, columns=...)`` gives: a column no row had is NaN."""
        pandas = pandas_module()
        data = {}
        for c, v in self._data.items():
            if isinstance(v, np.ndarray):
                data[c] = v
            elif len(v) and all(x is None for x in v):
                data[c] = np.full(len(v), np.nan)
            else:
                data[c] = list(v)
        return pandas.DataFrame(data, columns=self.columns)


def as_frame(table: Any):
    """``table`` as a DataFrame: a :class:`Table` converted, anything else as it is."""
    return table.to_frame() if isinstance(table, Table) else table


def swept_keys(res: Any) -> list[str]:
    """The config keys (dotted columns) of a sweep's results (a DataFrame) that take
    several values."""
    return [c for c in res.columns if "." in c and res[c].nunique(dropna=False) > 1]


def table_result(summary: dict[str, Any], **tables: Any) -> dict[str, Any]:
    """A result whose answer is its summary and its own tables (an onset's probes, a
    boundary's or a followed cycle's points), in the form of a run's result
    (:func:`rodsim.runs.runner.simulate`): no timeseries, events or shapes, and ``ok``
    when the summary's status is."""
    empty = pd.DataFrame()
    return {
        "summary": summary,
        "timeseries": empty,
        "events": empty,
        "shapes": empty,
        **tables,
        "ok": summary["status"] == "ok",
    }
