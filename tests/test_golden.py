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

RTOL, ATOL = 1e-9, 1e-12
_DENSE = "rk23 steps are checked one by one and snaps bracketed on their dense output"
_EXTRAPOLATE = "kappa0 past a snap is the scheme's own update (was exponential Euler's)"
_GRID = "a breakpoint inside a step is a step's end (the old loop split the step)"
MOVED: dict[tuple[str, str], str] = {
    ("beam-rk23", "summary"): _DENSE,
    ("beam-rk23", "events"): _DENSE,
    ("beam-rk23", "timeseries"): _DENSE,
    ("beam-euler", "lowest_eigenvalue_before"): _EXTRAPOLATE,
    ("beam-raycast-schedule", "summary"): _GRID,
    ("beam-raycast-schedule", "timeseries"): _GRID,
    **{
        (case, "reason"): "an ok ring no longer carries the loop's 'reached t_end' message"
        for case in (
            "ring_rolling",
            "fig_ring",
            "ring_map",
            "ring-euler",
            "ring-exponential",
            "ring-node-shift",
        )
    },
}
"""(case, column or table) -> why the value moved; test_moved_values_are_not_worse shows,
against a fine reference, that the new values are at least as close as the old."""
FINE = {  # the reference of each moved case
    "beam-rk23": ["time.rtol=1e-8", "time.atol=1e-10", "time.dt=0.01"],
    "beam-euler": ["time.dt=0.001"],
    "beam-raycast-schedule": ["time.dt=0.001"],
}
ADDED = {"t_final", "t_stop", "stop_reason"}
"""Columns added since capture: t_final (the ring ends with it, as the beam); the beam's t_stop
and stop_reason (clamped.stop_when_converged)."""


def _same(new, old, scale: float) -> bool:
    if isinstance(old, str) or isinstance(new, str) or isinstance(old, (bool, np.bool_)):
        return str(new) == str(old)
    new, old = float(new), float(old)
    if math.isnan(old) or math.isnan(new):
        return math.isnan(old) and math.isnan(new)
    return abs(new - old) <= RTOL * max(abs(old), scale) + ATOL


def _compare(case: str, table: str, new: pd.DataFrame, old: pd.DataFrame) -> list[str]:
    """The differences of one table (a list of messages)."""
    if (case, table) in MOVED:
        return []
    cols = [c for c in old.columns if (case, c) not in MOVED]
    added = [c for c in new.columns if c not in old.columns]
    bad = [f"{table}: new columns {added}"] if set(added) - ADDED else []
    if [c for c in new.columns if c in old.columns] != list(old.columns):
        bad.append(f"{table}: columns {list(new.columns)} != {list(old.columns)}")
        return bad
    if len(new) != len(old):
        return bad + [f"{table}: {len(new)} rows, golden {len(old)}"]
    for col in cols:
        finite = old[col].dtype.kind == "f" and bool(np.isfinite(old[col]).any())
        scale = float(np.nanmax(np.abs(old[col]))) if finite else 0.0
        for i, (a, b) in enumerate(zip(new[col], old[col], strict=True)):
            if not _same(a, b, scale):
                bad.append(f"{table}.{col}[{i}]: {a!r} != {b!r}")
                break
    return bad


@pytest.mark.parametrize("case", list(cases()))
def test_golden(case, tmp_path):
    res = run_case(case)
    gold = HERE / case
    # write and read back, so that both sides have gone through CSV
    pd.DataFrame([res["summary"]]).to_csv(tmp_path / "s.csv", index=False)
    res["events"].to_csv(tmp_path / "e.csv", index=False)
    res["timeseries"].to_csv(tmp_path / "t.csv", index=False)
    bad = []
    for table, name in (("summary", "summary.csv"), ("events", "events.csv")):
        new = pd.read_csv(tmp_path / f"{table[0]}.csv")
        bad += _compare(case, table, new, pd.read_csv(gold / name))
    new = pd.read_csv(tmp_path / "t.csv")
    bad += _compare(case, "timeseries", new, pd.read_csv(gold / "timeseries.csv.gz"))
    assert not bad, (case, bad)


@pytest.mark.parametrize("case", list(FINE))
def test_moved_values_are_not_worse(case):
    from rodsim.config import load_config
    from rodsim.runner import simulate

    stem, overrides = cases()[case]
    ref = simulate(
        load_config(HERE.parents[1] / "configs" / f"{stem}.yaml", overrides + FINE[case])
    )
    new = run_case(case)
    old = pd.read_csv(HERE / case / "summary.csv").iloc[0]
    old_ts = pd.read_csv(HERE / case / "timeseries.csv.gz")

    def errors(summary, final_mid):
        out = [abs(summary[k] - ref["summary"][k]) for k in ("first_snap_time", "period")]
        out.append(abs(final_mid - ref["timeseries"]["mid_height"].iloc[-1]))
        return np.nansum(out)

    e_new = errors(new["summary"], new["timeseries"]["mid_height"].iloc[-1])
    e_old = errors(old, old_ts["mid_height"].iloc[-1])
    assert e_new <= e_old * (1 + 1e-6), (case, e_new, e_old)
