"""A run's tables without pandas (rodsim.core.table): the CSV text is pandas' to the byte, on
every shipped config's run and on tables of awkward values, and a run from the command
line never imports pandas."""

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import rodsim
from rodsim.core.table import Table
from rodsim.runs.runner import TABLES, run
from rodsim.runs.validation import flatten

SHORT = {"time.t_end": 0.3, "rod.nodes": 21}

AWKWARD = {
    "floats": [0.1, 1e-05, 1e16, -0.0, 123456.0, 1 / 3, 2.5e-300],
    "with_nan": [1.0, math.nan, None, 3.0, np.float64(0.2), 7, 1e300],
    "ints": [1, 2, np.int64(3), -4, 0, 10**12, 5],
    "int_and_none": [1, None, 3, 4, 5, 6, 7],
    "bools": [True, False, np.bool_(True), True, False, False, True],
    "bool_and_none": [True, None, False, True, True, False, None],
    "text": ["a", "b,c", 'say "hi"', "line\nbreak", "", None, "ok"],
    "mixed": ["x", 1.5, 2, True, None, math.nan, np.float64(1e-7)],
    "inf": [math.inf, -math.inf, 1.0, 2.0, 3.0, 4.0, 5.0],
}


def pandas_text(rows, columns):
    return pd.DataFrame(rows, columns=columns).to_csv(index=False)


@pytest.mark.parametrize("name", list(AWKWARD))
def test_awkward_columns_are_written_as_pandas_writes_them(name):
    rows = [{name: v, "n": i} for i, v in enumerate(AWKWARD[name])]
    cols = [name, "n"]
    assert Table.from_records(rows, cols).to_csv() == pandas_text(rows, cols)


def test_missing_keys_empty_tables_and_arrays_as_pandas():
    rows = [{"a": 1.0}, {"b": "x"}, {"a": 2.5, "b": None, "c": 9}]
    assert Table.from_records(rows, ["a", "b"]).to_csv() == pandas_text(rows, ["a", "b"])
    assert Table.from_records([], ["t", "x"]).to_csv() == pandas_text([], ["t", "x"])
    assert Table([]).to_csv() == pd.DataFrame().to_csv(index=False)
    arrays = {"i": np.arange(4), "f": np.array([0.5, np.nan, 1e-9, 3.0])}
    assert Table(["i", "f"], arrays).to_csv() == pd.DataFrame(arrays).to_csv(index=False)
    with pytest.raises(ValueError, match="unequal"):
        Table(["a", "b"], {"a": [1, 2], "b": [1]})


def test_to_frame_is_the_frame_pandas_builds():
    rows = [{"t": 0.0, "k": 1, "ok": True, "s": "a"}, {"t": 0.5, "k": 2, "ok": False, "s": "b"}]
    cols = ["t", "k", "ok", "s", "never"]  # a column no row has: NaN, as pandas makes it
    pd.testing.assert_frame_equal(
        Table.from_records(rows, cols).to_frame(), pd.DataFrame(rows, columns=cols)
    )
    rows = [{"t": 0.0, "x": None}, {"t": 0.5, "x": 2.0}]  # None among numbers: NaN
    pd.testing.assert_frame_equal(
        Table.from_records(rows, ["t", "x"]).to_frame(), pd.DataFrame(rows, columns=["t", "x"])
    )


EXAMPLES = rodsim.examples()


@pytest.mark.parametrize("name", list(EXAMPLES["name"]))
def test_every_shipped_configs_tables_are_pandas_text(name):
    """The files of a run: written from Tables, byte for byte what pandas writes."""
    text = EXAMPLES.set_index("name").loc[name, "text"]
    cfg = rodsim.configure(text, SHORT)
    lean = run(cfg, frames=False)
    for key in TABLES:
        table = lean[key]
        frame = table.to_frame() if isinstance(table, Table) else table
        assert table.to_csv(index=False) == frame.to_csv(index=False), key
    row = {**flatten(cfg), **lean["summary"]}
    assert Table.from_records([row], list(row)).to_csv() == pd.DataFrame([row]).to_csv(index=False)


def test_a_command_line_run_never_imports_pandas(tmp_path):
    code = (
        "import sys\n"
        "from rodsim.cli.main import main\n"
        f"sys.argv = ['rodsim', 'run', 'configs/default.yaml', 'time.t_end=8', "
        "'light.intensity=3', "
        f"'-o', {str(tmp_path / 'o')!r}]\n"
        "try:\n    main()\nexcept SystemExit as e:\n    code = e.code\n"
        "print('pandas' in sys.modules, code)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip().splitlines()[-1] == "False 0", out.stderr
    run_back = rodsim.load(tmp_path / "o")  # and the Python API shows it as pandas
    assert isinstance(run_back.timeseries, pd.DataFrame) and len(run_back.timeseries)
