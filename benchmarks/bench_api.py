"""Benchmark: repeated runs from Python pay only their compute.

In one process: the first ``rodsim.run`` of a config (imports, kernels loaded from numba's
cache, the run), then the median of later calls, against the median of the same run through
the runner alone (``rodsim.runs.runner.run`` on the resolved config: the compute).  The difference
is what the API adds to each call (resolving the config, wrapping the tables); the ratio says
how close a notebook's loop of runs is to its compute.  Also ``Run.save`` and ``rodsim.plot``.

Writes ``docs/bench/api.csv``.  Usage: python benchmarks/bench_api.py [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from common import ROOT, timed, write

CONFIGS = ("configs/default.yaml", "configs/ring_rolling.yaml")


def _what(cfg: dict) -> str:
    """Scene, N, integrator and step of a resolved config."""
    t = cfg["time"]
    step = f"rtol {t['rtol']:g}" if t["integrator"] == "rk23" else f"dt = {t['dt']:g}"
    n = cfg["rod"]["nodes"]
    return f"{cfg['scene']}, N = {n}, {t['integrator']}, {step}, t_end = {t['t_end']:g}"


def _one(path: str, reps: int, tmp: Path) -> list[dict]:
    import rodsim
    from rodsim.runs import runner

    t0 = time.perf_counter()
    first = rodsim.run(path)
    t_first = time.perf_counter() - t0
    cfg = first.config
    what = _what(cfg)
    pairs = []  # interleaved, so that the machine's noise falls on both alike
    for _ in range(reps):
        a, _ = timed(lambda: rodsim.run(path), 1)
        b, _ = timed(lambda: runner.run(cfg), 1)
        pairs.append((a, b))
    again = float(np.median([a for a, _ in pairs]))
    compute = float(np.median([b for _, b in pairs]))
    ratio = float(np.median([a / b for a, b in pairs]))
    save, _ = timed(lambda: first.save(tmp / Path(path).stem, force=True), reps)
    rows = [
        ("first rodsim.run in a process", t_first, "s"),
        ("later rodsim.run (median)", again, "s"),
        ("the same run through the runner alone (compute)", compute, "s"),
        ("what rodsim.run adds per call", again - compute, "s"),
        ("later rodsim.run / compute (median of interleaved pairs)", ratio, "ratio"),
        ("Run.save", save, "s"),
    ]
    return [
        {"case": f"{Path(path).stem} ({what})", "figure": f, "value": v, "unit": u,
         "repeats": 1 if f.startswith("first") else reps}
        for f, v, u in rows
    ]  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    reps = 1 if ap.parse_args().quick else 7
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in CONFIGS:
            rows += _one(str(ROOT / path), reps, Path(tmp))
    for r in rows:
        print(f"{r['case'][:28]:28s} {r['figure']:50s} {r['value']:8.3f} {r['unit']}")
    write("api", rows)


if __name__ == "__main__":
    main()
