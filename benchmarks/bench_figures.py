"""Benchmark: ``make figures`` from scratch (every sweep, figure and GIF of the paper's
figures), into a temporary directory; wall and CPU time of the whole command.

Writes ``docs/bench/figures.csv``.  Usage: python benchmarks/bench_figures.py
"""

from __future__ import annotations

import resource
import subprocess
import tempfile
import time

from common import ROOT, write


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            ["make", "figures", f"FIG={tmp}/figures"], cwd=ROOT, check=True, capture_output=True
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rows = [
        {"figure": "make figures from scratch: wall (target 30)", "seconds": wall},
        {"figure": "make figures from scratch: CPU (all processes)", "seconds": cpu},
    ]
    for r in rows:
        print(f"{r['figure']:50s} {r['seconds']:8.1f} s")
    write("figures", rows)


if __name__ == "__main__":
    main()
