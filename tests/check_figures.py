"""Are the committed figures (docs/figures) current?  ``make figures-check`` redraws every
figure of ``make figures`` from its configs and compares the tables each figure plots (the
CSV beside it) with the committed ones: the same rows, text equal, numbers to ``RTOL``
(results differ across CPUs in their last digits, never by this much).

Usage: python tests/check_figures.py FRESH_DIR [DOCS_DIR]   (exit 1 naming what is stale)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

RTOL, ATOL = 1e-6, 1e-9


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


def _compare(new: pd.DataFrame, old: pd.DataFrame) -> list[str]:
    if list(new.columns) != list(old.columns):
        return [f"columns {list(old.columns)} -> {list(new.columns)}"]
    if len(new) != len(old):
        return [f"{len(old)} rows -> {len(new)}"]
    out = []
    for c in new.columns:
        a, b = new[c], old[c]
        if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
            x, y = a.to_numpy(float), b.to_numpy(float)
            bad = ~np.isclose(x, y, rtol=RTOL, atol=ATOL, equal_nan=True)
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
