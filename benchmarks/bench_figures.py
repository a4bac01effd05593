"""Benchmark: ``make figures`` from scratch (every sweep, figure and GIF of the paper's
figures), into a temporary directory; wall and CPU time of the whole command, medians of
three (one with ``--quick``).  The CPU time misses the sweeps' workers: they are children
of a worker server that make does not wait for.

Before and after in the same run, in alternation: ``make figures`` as it is, and with numba's
JIT kernels loading their cache (``RODSIM_KERNELS=jit``: how it ran when the issue of a run's
cost was filed, before the kernels were built ahead of time; the CSV kernel is off then too).

Writes ``docs/bench/figures.csv``.  Usage: python benchmarks/bench_figures.py [--quick]
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from common import ROOT, write


def _once(env: dict[str, str] | None = None) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            ["make", "figures", f"FIG={tmp}/figures"],
            cwd=ROOT,
            check=True,
            capture_output=True,
            env={**os.environ, **(env or {})},
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    reps = 1 if "--quick" in sys.argv else 3
    _once({"RODSIM_KERNELS": "jit"})  # numba's cache filled, as on a machine that ran before
    runs, before = [], []
    for _ in range(reps):
        runs.append(_once())
        before.append(_once({"RODSIM_KERNELS": "jit"}))
    wall = statistics.median(w for w, _ in runs)
    cpu = statistics.median(c for _, c in runs)
    rows = [
        {"figure": "before: make figures with numba's JIT kernels, cached: wall",
         "seconds": statistics.median(w for w, _ in before), "repeats": reps},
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
