"""Benchmark: ``make figures`` from scratch (every sweep, figure and GIF of the paper's
figures), into a temporary directory; wall and CPU time of the whole command, medians of
three (one with ``--quick``).  The CPU time misses the sweeps' workers: they are children
of a worker server that make does not wait for.

Writes ``docs/bench/figures.csv``.  Usage: python benchmarks/bench_figures.py [--quick]
"""

from __future__ import annotations

import resource
import statistics
import subprocess
import sys
import tempfile
import time

from common import ROOT, write


def _once() -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            ["make", "figures", f"FIG={tmp}/figures"], cwd=ROOT, check=True, capture_output=True
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    reps = 1 if "--quick" in sys.argv else 3
    runs = [_once() for _ in range(reps)]
    wall = statistics.median(w for w, _ in runs)
    cpu = statistics.median(c for _, c in runs)
    rows = [
        {"figure": "make figures from scratch: wall (target 30)", "seconds": wall,
         "repeats": reps},
        {"figure": "make figures from scratch: CPU (the processes make waits for)",
         "seconds": cpu, "repeats": reps},
    ]  # fmt: skip
    for r in rows:
        print(f"{r['figure']:62s} {r['seconds']:8.1f} s")
    write("figures", rows)


if __name__ == "__main__":
    main()
