"""A table's CSV text, by the compiled kernel where it is built: byte for byte the text of
:meth:`rodsim.core.table.Table.to_csv`, four to five times faster.

A run's tables are numbers, and Python's ``repr`` of a double (the shortest decimal that
reads back as the same double) costs about 0.6 us: the default run writes some 50,000 of
them, a tenth of what the whole command costs.  :func:`rodsim.kernels.jit.csv_rows` writes the
same digits (Ryu: Adams, PLDI 2018) in repr's layout into one byte buffer.

It takes a table whose columns are all numeric arrays (floats, integers; not bools); any other
table, or a process without the kernels built ahead of time (:mod:`rodsim.kernels.aot`: a JIT-only
or numpy-only install, which would not load numba to write a file), is written by
:meth:`~rodsim.core.table.Table.to_csv`.  ``tests/test_table_text.py`` checks both give the same
text, on every double class (subnormal, powers of ten and two, random bit patterns).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from rodsim.core.table import Table
from rodsim.kernels import aot

__all__ = ["CHUNK_ROWS", "FIELD_BYTES", "csv_chunks", "numeric_bits", "to_csv"]

FIELD_BYTES = 26
"""Bytes a field may take with its comma: repr of a double is at most 24 characters
(``-2.2250738585072014e-308``), an int64 at most 20."""

CHUNK_ROWS = 16_384
"""Rows formatted per call of the kernel (a buffer of at most a few megabytes)."""


def numeric_bits(table: Table) -> tuple[np.ndarray, np.ndarray] | None:
    """``(bits, integer)`` as :func:`rodsim.kernels.jit.csv_rows` takes them: each float column
    as its IEEE bits, each integer column as itself (int64), and which are integers; None for
    a table with a column of another kind (strings, bools, objects, unsigned beyond int64)."""
    cols = [table[c] for c in table.columns]
    if not cols or not len(table):
        return None
    bits = np.empty((len(table), len(cols)), dtype=np.int64)
    integer = np.zeros(len(cols), dtype=np.int64)
    for j, v in enumerate(cols):
        if v.ndim != 1:
            return None
        if v.dtype.kind == "f":
            bits[:, j] = v.astype(np.float64, copy=False).view(np.int64)
        elif v.dtype.kind == "i" or (v.dtype.kind == "u" and (v <= np.iinfo(np.int64).max).all()):
            bits[:, j] = v
            integer[j] = 1
        else:
            return None
    return bits, integer


def to_csv(table: Any) -> str:
    """``table`` as CSV text (a :class:`~rodsim.core.table.Table`, or anything with pandas'
    ``to_csv``): :meth:`Table.to_csv`'s text, written by the compiled kernel where it can."""
    return "".join(csv_chunks(table))


def csv_chunks(table: Any) -> Iterator[str]:
    """The text of :func:`to_csv` in pieces of :data:`CHUNK_ROWS` rows (the header first),
    each made as it is asked for: a large table (a run's shapes) is written to its file
    without its whole text, or its bits, in memory at once."""
    if not isinstance(table, Table):
        yield table.to_csv(index=False)
        return
    kernels = aot.load()  # None without the built modules, or with RODSIM_KERNELS=jit
    if kernels is None or not len(table):
        yield table.to_csv(index=False)
        return
    starts = range(0, len(table), CHUNK_ROWS)
    if table.of_arrays:  # each chunk's bits as it is written (one dtype a column)
        numeric = numeric_bits(table.head(1)) is not None
        parts = (numeric_bits(table.rows(s, s + CHUNK_ROWS)) for s in starts)
    else:  # lists: their dtype is the whole column's, not a chunk's
        whole = numeric_bits(table)
        numeric = whole is not None
        parts = ((whole[0][s : s + CHUNK_ROWS], whole[1]) for s in starts) if numeric else ()
    if not numeric:
        yield table.to_csv(index=False)
        return
    yield Table(table.columns).to_csv(index=False)
    width = len(table.columns)
    buffer = np.empty(min(len(table), CHUNK_ROWS) * (FIELD_BYTES * width + 1), np.uint8)
    for bits, integer in parts:
        n = kernels.csv_rows(bits, integer, buffer)
        yield buffer[:n].tobytes().decode("ascii")
