"""Are the committed figures (docs/figures) current?  ``make figures-check`` redraws every
figure of ``make figures`` from its configs and compares the tables each figure plots (the
CSV beside it) with the committed ones: the same rows, text equal, numbers to :data:`RTOL`
of their column's scale (a time series on the committed times).

Usage: python tests/check_figures.py FRESH_DIR [DOCS_DIR]   (exit 1 naming what is stale)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

RTOL = 1e-3
"""Two tables agree when each number is within this fraction of its column's scale (its
largest magnitude): far below what a figure shows, far above what another CPU moves.
Round-off across CPUs, BLAS kernels and numba targets moves results by about 1e-10 of scale;
an adaptive run (rk23) accepts other steps, which moves its samples by up to its ``rtol``
(1e-4 in the figures' configs); a snap time moves by up to its bisection bracket."""

ESTIMATE_RTOL = 0.25
"""Error estimates and spreads (``*error*``, ``*_std``) are differences of runs, which
cancel most digits: they agree to this fraction of their column's scale."""

GROUP_KEYS = ("theta_I", "Lambda")
"""The columns that name a run inside a figure's table (one curve per value)."""


def differences(fresh: Path, committed: Path) -> list[str]:
    """What differs between the tables of two figure directories (empty: current)."""
    problems = []
    for old in sorted(committed.glob("*.png")):
        new_csv, old_csv = fresh / f"{old.stem}.csv", old.with_suffix(".csv")
        if not new_csv.exists():
            problems.append(f"{old.name}: make figures drew no {new_csv.name}")
            continue
        if not old_csv.exists():
            problems.append(f"{old.name}: no {old_csv.name} beside it")
            continue
        problems += [
            f"{old.name}: {p}" for p in _compare(pd.read_csv(new_csv), pd.read_csv(old_csv))
        ]
    for new in sorted(fresh.glob("*.png")):
        if not (committed / new.name).exists():
            problems.append(f"{new.name}: drawn by make figures but not in {committed}")
    return problems


def _on_times(new: pd.DataFrame, old: pd.DataFrame) -> pd.DataFrame:
    """``new``'s time series sampled at ``old``'s times (an adaptive run accepts other steps
    on another CPU), run by run; unchanged when both have the same times."""
    if "t" not in new or "t" not in old:
        return new
    if len(new) == len(old) and np.allclose(new["t"], old["t"], rtol=1e-12, atol=1e-12):
        return new
    keys = [k for k in GROUP_KEYS if k in new and k in old]
    values = [c for c in new.columns if c not in (*keys, "t") and _numeric(new[c])]
    parts = []
    for key, o in old.groupby(keys, sort=False) if keys else [((), old)]:
        n = new
        for k, v in zip(keys, key if isinstance(key, tuple) else (key,), strict=True):
            n = n[np.isclose(n[k], v)]
        if n.empty:
            return new  # another run: left to the comparison to report
        part = o.copy()
        for c in values:
            part[c] = np.interp(o["t"], n["t"], n[c])
        parts.append(part)
    return pd.concat(parts).loc[old.index]


def _numeric(col: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)


def _compare(new: pd.DataFrame, old: pd.DataFrame) -> list[str]:
    if list(new.columns) != list(old.columns):
        return [f"columns {list(old.columns)} -> {list(new.columns)}"]
    new = _on_times(new, old)
    if len(new) != len(old):
        return [f"{len(old)} rows -> {len(new)}"]
    out = []
    for c in new.columns:
        a, b = new[c].reset_index(drop=True), old[c].reset_index(drop=True)
        if _numeric(a) and _numeric(b):
            x, y = a.to_numpy(float), b.to_numpy(float)
            rtol = ESTIMATE_RTOL if ("error" in c or c.endswith("_std")) else RTOL
            scale = float(np.nanmax(np.abs(y), initial=0.0)) or 1.0
            bad = ~np.isclose(x, y, rtol=0.0, atol=rtol * scale, equal_nan=True)
            if bad.any():
                i = int(np.argmax(bad))
                out.append(
                    f"column {c}: {int(bad.sum())} values differ (row {i}: {y[i]!r} -> {x[i]!r})"
                )
        elif not a.astype(str).equals(b.astype(str)):
            out.append(f"column {c}: values differ")
    return out


def main(argv: list[str]) -> int:
    fresh = Path(argv[1])
    committed = (
        Path(argv[2]) if len(argv) > 2 else Path(__file__).resolve().parents[1] / "docs" / "figures"
    )
    problems = differences(fresh, committed)
    for p in problems:
        print(f"stale: {p}", file=sys.stderr)
    if problems:
        print("make docs-figures redraws and copies them", file=sys.stderr)
        return 1
    print(f"{committed}: every figure is current")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
