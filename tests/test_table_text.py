"""A table's CSV text by the compiled kernel (rodsim.files.table_text, rodsim.kernels.jit.csv_rows)
is
byte for byte Python's (rodsim.core.table.Table.to_csv: repr of each double), on every class of
double, and a table the kernel cannot take is written by Python."""

from __future__ import annotations

import numpy as np
import pytest

from rodsim.core.table import Table
from rodsim.files import table_text
from rodsim.kernels import aot

pytestmark = pytest.mark.skipif(
    aot.load() is None, reason="the kernels are not built ahead of time"
)


def kernel_lines(values: np.ndarray) -> list[str]:
    bits = np.ascontiguousarray(values, dtype=np.float64).reshape(-1, 1).view(np.int64)
    out = np.empty(len(bits) * (table_text.FIELD_BYTES + 1), dtype=np.uint8)
    n = aot.load().csv_rows(bits, np.zeros(1, dtype=np.int64), out)
    return out[:n].tobytes().decode("ascii").split("\n")[:-1]


def python_lines(values: np.ndarray) -> list[str]:
    return ["" if v != v else repr(v) for v in values.tolist()]


EDGES = [
    *(
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.1,
        0.2,
        0.3,
        1 / 3,
        2 / 3,
        123.0,
        123.456,
        100.0,
        0.30000000000000004,
    ),
    *(1e-5, 1e-4, 1.5e-5, 9.999e-5, 0.0001, 1e15, 1e16, 9.999999999999999e15, 1.5e16, 1e22, 1e23),
    *(5e-324, -5e-324, 1e-323, 2.225073858507201e-308, 2.2250738585072014e-308),
    *(1.7976931348623157e308, -1.7976931348623157e308, 2.0**53, 2.0**53 + 2, 2.0**63, 2.0**64),
    *(9007199254740993.0, 4.35, 0.7, 5e-310, 1e100, 1e-100, 1e300, 1e-300),
    *(np.inf, -np.inf, np.nan),
]


def test_every_class_of_double_reads_as_repr_writes_it():
    powers = [10.0**k for k in range(-323, 309)] + [2.0**k for k in range(-1074, 1024)]
    near = np.array(powers)
    vals = np.concatenate(
        [np.array(EDGES), near, -near, np.nextafter(near, 0), np.nextafter(near, np.inf)]
    )
    assert kernel_lines(vals) == python_lines(vals)


def test_random_doubles_read_as_repr_writes_them():
    rng = np.random.default_rng(20261218)
    bits = rng.integers(-(2**63), 2**63 - 1, size=200_000, dtype=np.int64, endpoint=True)
    y = rng.standard_normal(100_000) * 10.0 ** rng.integers(-12, 12, 100_000)
    vals = np.concatenate(
        [bits.view(np.float64), y, np.round(y, 4), y.astype(np.float32).astype(float)]
    )
    assert kernel_lines(vals) == python_lines(vals)


def test_a_table_of_numbers_is_the_same_text():
    rng = np.random.default_rng(3)
    n = table_text.CHUNK_ROWS + 17  # more than one call of the kernel
    t = Table(
        ["t", "node", "x", "count,quoted", "u"],
        {
            "t": np.repeat(np.arange(n // 7 + 1) * 0.01, 7)[:n],
            "node": np.arange(n) - 5,
            "x": np.where(rng.random(n) < 0.1, np.nan, rng.standard_normal(n)),
            "count,quoted": np.full(n, np.iinfo(np.int64).min),
            "u": np.arange(n, dtype=np.uint32),
        },
    )
    assert table_text.numeric_bits(t) is not None
    assert table_text.to_csv(t) == t.to_csv(index=False)
    listed = Table(["a", "b"], {"a": [1.0, 2.5, 1e-7], "b": [1, 2, -3]})
    assert table_text.to_csv(listed) == listed.to_csv(index=False)


@pytest.mark.parametrize(
    "data",
    [
        {"a": np.array([True, False]), "b": np.array([1.0, 2.0])},  # bools: True, False
        {"a": ["x", "y"], "b": np.array([1.0, 2.0])},  # text
        {"a": [None, 1.0], "b": np.array([1.0, 2.0])},  # a missing value of a list
        {"a": np.array([2**64 - 1, 1], dtype=np.uint64), "b": np.array([1.0, 2.0])},
        {"a": np.zeros(0), "b": np.zeros(0)},  # no rows
    ],
)
def test_a_table_the_kernel_cannot_take_is_written_by_python(data):
    t = Table(list(data), data)
    assert table_text.numeric_bits(t) is None
    assert table_text.to_csv(t) == t.to_csv(index=False)


def test_a_run_writes_the_same_files_with_and_without_the_kernel(tmp_path, monkeypatch):
    from rodsim.files import outputs
    from rodsim.runs import runner
    from rodsim.runs.validation import validate

    cfg = validate({"rod": {"nodes": 21}, "time": {"t_end": 1.5, "dt": 0.02}})
    result = runner.run(cfg, frames=False)

    def text(files):  # shapes.csv comes in pieces, made as they are written
        return {k: v if isinstance(v, str) else "".join(v) for k, v in files.items()}

    fast = text(outputs.run_files(cfg, result, 0.0))
    monkeypatch.setattr(table_text.aot, "load", lambda: None)
    slow = text(outputs.run_files(cfg, result, 0.0))
    for name in ("timeseries.csv", "shapes.csv", "events.csv"):
        assert fast[name] == slow[name], name
    assert len(result["timeseries"]) > 50 and len(result["shapes"]) >= 2 * 21


def test_a_large_table_is_written_in_pieces_that_make_the_same_text():
    n = 3 * table_text.CHUNK_ROWS + 17
    rng = np.random.default_rng(5)
    t = Table(
        ["t", "node", "x"], {"t": rng.random(n), "node": np.arange(n), "x": rng.normal(size=n)}
    )
    pieces = list(table_text.csv_chunks(t))
    if table_text.aot.load() is not None:
        assert len(pieces) == 1 + 4  # the header, then one piece per chunk of rows
    assert "".join(pieces) == t.to_csv(index=False)
    mixed = Table(["a"], {"a": [1, 2.5]})  # a list: its dtype is the whole column's
    assert "".join(table_text.csv_chunks(mixed)) == mixed.to_csv(index=False)
