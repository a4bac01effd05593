"""Behaviour kept: every golden case (tests/golden/cases.py) gives the tables it gave when it
was captured -- exact for statuses, regimes, counts and strings, 1e-9 relative for floats.

A value that legitimately moved is listed in MOVED with the reason and the test that shows
the new value is at least as close to a fine reference.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
from cases import HERE, cases, run_case  # noqa: E402

RTOL = 1e-9
MOVED: dict[tuple[str, str], str] = {}
"""(case, column) -> why the value moved, and which test shows it is not worse."""


def _close(case: str, table: str, col: str, new, old, scale: float) -> None:
    if (case, col) in MOVED:
        return
    if isinstance(old, str) or isinstance(new, str) or isinstance(old, (bool, np.bool_)):
        assert str(new) == str(old), (case, table, col, new, old)
        return
    new, old = float(new), float(old)
    if math.isnan(old) or math.isnan(new):
        assert math.isnan(old) and math.isnan(new), (case, table, col, new, old)
        return
    assert abs(new - old) <= RTOL * max(abs(old), scale) + 1e-300, (case, table, col, new, old)


def _compare(case: str, table: str, new: pd.DataFrame, old: pd.DataFrame) -> None:
    assert list(new.columns) == list(old.columns), (case, table)
    assert len(new) == len(old), (case, table, len(new), len(old))
    for col in old.columns:
        finite = old[col].dtype.kind == "f" and bool(np.isfinite(old[col]).any())
        scale = float(np.nanmax(np.abs(old[col]))) if finite else 0.0
        for a, b in zip(new[col], old[col], strict=True):
            _close(case, table, col, a, b, scale if np.isfinite(scale) else 0.0)


@pytest.mark.parametrize("case", list(cases()))
def test_golden(case, tmp_path):
    res = run_case(case)
    gold = HERE / case
    # write and read back, so that both sides have gone through CSV
    pd.DataFrame([res["summary"]]).to_csv(tmp_path / "s.csv", index=False)
    res["events"].to_csv(tmp_path / "e.csv", index=False)
    res["timeseries"].to_csv(tmp_path / "t.csv", index=False)
    for table, name in (("summary", "summary.csv"), ("events", "events.csv")):
        new = pd.read_csv(tmp_path / f"{table[0]}.csv")
        _compare(case, table, new, pd.read_csv(gold / name))
    new = pd.read_csv(tmp_path / "t.csv")
    _compare(case, "timeseries", new, pd.read_csv(gold / "timeseries.csv.gz"))
