"""Shared by the benchmarks: the machine, the date, repeated timings, and the CSV they write.

Every benchmark writes ``docs/bench/<name>.csv`` (committed): one row per figure, with the
machine and the date on every row, so that a number quoted in the docs always says where and
when it was measured.  ``benchmarks/report.py`` renders those files into the docs.
"""

from __future__ import annotations

import datetime
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
BENCH_DIR = ROOT / "docs" / "bench"


def machine() -> dict[str, str]:
    """Where a figure was measured."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "date": datetime.date.today().isoformat(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {cpu}",
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def timed(
    fn: Callable[[], object], repeats: int = 3, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, object]:
    """Median time of ``repeats`` calls on ``clock`` (wall by default), and the last result."""
    samples, out = [], None
    for _ in range(repeats):
        t0 = clock()
        out = fn()
        samples.append(clock() - t0)
    return float(np.median(samples)), out


def write(name: str, rows: list[dict]) -> Path:
    """Write ``docs/bench/<name>.csv`` with the machine columns on every row."""
    BENCH_DIR.mkdir(parents=True, exist_ok=True)
    info = machine()
    df = pd.DataFrame([{**r, **info} for r in rows])
    path = BENCH_DIR / f"{name}.csv"
    df.to_csv(path, index=False)
    print(f"# wrote {path.relative_to(ROOT)}")
    return path
