"""Record builders shared by the scenes (scene -> records; the runner turns them into tables).

A run's time series and shapes are rows of numbers, many per step: :class:`RowLog` keeps them
as blocks of a 2-D float array (a compiled block of steps hands over its rows as one array;
a single row is one tuple), so that recording makes no Python object per value and the
table's columns are array slices.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence

import numpy as np

from rodsim.core.table import Table

__all__ = ["EVENT_COLUMNS", "SHAPE_COLUMNS", "RowLog", "shape_block", "shape_log"]

SHAPE_COLUMNS = ["t", "node", "s", "x", "y", "theta", "kappa0"]
"""The columns of ``shapes.csv``."""

EVENT_COLUMNS = [
    "t",
    "mid_height_before",
    "mid_height_after",
    "direction",
    "energy_released",
    "lowest_eigenvalue_before",
    "mode",
]
"""The columns of ``events.csv`` (a snap: :func:`rodsim.scenes.snap.event_row`)."""


class RowLog:
    """Rows of numbers in fixed columns, kept as blocks of a float array.

    Parameters
    ----------
    columns : sequence of str
        The column names, in the order of each row's values.
    ints : iterable of str, optional
        Columns whose values are integers (written ``3``, not ``3.0``).
    """

    def __init__(self, columns: Sequence[str], ints: Iterable[str] = ()) -> None:
        self.columns = list(columns)
        self.ints = frozenset(ints)
        self._blocks: list[np.ndarray] = []
        self._rows: list[tuple] = []
        self._n = 0

    def add(self, *values: float) -> None:
        """Append one row (its values in the order of :attr:`columns`)."""
        if len(values) != len(self.columns):
            raise ValueError(f"a row of {len(values)} values for {len(self.columns)} columns")
        self._rows.append(values)
        self._n += 1

    def append(self, row: Mapping[str, float]) -> None:
        """Append one row given as a mapping (a column it lacks is NaN, a key not in
        :attr:`columns` is left out, as :meth:`rodsim.core.table.Table.from_records`)."""
        nan = math.nan
        self.add(*(nan if row.get(c) is None else row[c] for c in self.columns))

    def extend(self, block: np.ndarray) -> None:
        """Append the rows of a 2-D array (one column per name; the array is kept)."""
        block = np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape[1] != len(self.columns):
            raise ValueError(f"a block of shape {block.shape} for {len(self.columns)} columns")
        self._flush()
        self._blocks.append(block)
        self._n += block.shape[0]

    def _flush(self) -> None:
        if self._rows:
            self._blocks.append(np.array(self._rows, dtype=float))
            self._rows = []

    def __len__(self) -> int:
        return self._n

    def array(self) -> np.ndarray:
        """All rows, shape ``(len(self), len(columns))``."""
        self._flush()
        if len(self._blocks) != 1:
            joined = np.concatenate(self._blocks) if self._blocks else np.empty((0, 0))
            self._blocks = [joined.reshape(-1, len(self.columns))]
        return self._blocks[0]

    def __getitem__(self, i: int) -> dict[str, float]:
        """Row ``i`` as a dict (column to value)."""
        row = zip(self.columns, self.array()[i], strict=True)
        return {c: (int(v) if c in self.ints else float(v)) for c, v in row}

    def __iter__(self) -> Iterator[dict[str, float]]:
        """The rows as dicts (slow: for inspection, not for the time loop)."""
        return (self[i] for i in range(self._n))

    def column(self, name: str) -> np.ndarray:
        """One column's values."""
        return self.array()[:, self.columns.index(name)]

    def last(self, name: str) -> float:
        """The last row's value in column ``name`` (IndexError when there is no row)."""
        if not self._n:
            raise IndexError("no row recorded")
        j = self.columns.index(name)
        return float(self._rows[-1][j]) if self._rows else float(self._blocks[-1][-1, j])

    def table(self) -> Table:
        """The rows as a :class:`rodsim.core.table.Table`."""
        a = self.array()
        data = {
            c: (a[:, j].astype(np.int64) if c in self.ints else a[:, j])
            for j, c in enumerate(self.columns)
        }
        return Table(self.columns, data)


def shape_block(
    t: float, h: float, x: np.ndarray, tangents: np.ndarray, kappa0_nodes: np.ndarray
) -> np.ndarray:
    """The shape rows ``t, node, s, x, y, theta, kappa0`` (:data:`SHAPE_COLUMNS`), one per
    node, as an array of shape ``(N, 7)``.

    Parameters
    ----------
    t : float
        Time (tau).
    h : float
        Segment length (the node ``i`` is at arc length ``i h``).
    x : ndarray, shape (N, 2)
        Node positions (lab frame).
    tangents : ndarray, shape (N,)
        Node tangent angles (rad, lab frame).
    kappa0_nodes : ndarray, shape (N,)
        Natural curvature at the nodes (1/L).
    """
    n = x.shape[0]
    node = np.arange(n, dtype=float)
    out = np.empty((n, len(SHAPE_COLUMNS)))
    out[:, 0] = t
    out[:, 1] = node
    out[:, 2] = node * h
    out[:, 3:5] = x
    out[:, 5] = tangents
    out[:, 6] = kappa0_nodes
    return out


def shape_log() -> RowLog:
    """An empty log of shape rows (its ``node`` column integer)."""
    return RowLog(SHAPE_COLUMNS, ints=("node",))
