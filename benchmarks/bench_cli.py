"""Benchmark: what a user waits for at the command line (medians of repeated whole runs).

* ``rodsim --help`` (start-up);
* ``rodsim run configs/default.yaml`` (``make run``) and ``configs/ring_rolling.yaml``, each
  with its headline error estimate (the companion run included);
* a sweep's cost per run beyond the run itself: a sweep of static runs (``time.t_end = 0``,
  milliseconds of numerics) divided by the number of runs.

Writes ``docs/bench/cli.csv``, and ``docs/bench/make-run.csv``: what ``make run`` prints.
Usage: python benchmarks/bench_cli.py [--quick]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from common import ROOT, timed, write

RODSIM = [sys.executable, "-m", "rodsim"]


def sh(args: list[str]) -> str:
    """Run rodsim; its stderr."""
    res = subprocess.run([*RODSIM, *args], cwd=ROOT, check=False, capture_output=True, text=True)
    return res.stderr


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    quick = ap.parse_args().quick
    reps = 1 if quick else 3
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        t, _ = timed(lambda: sh(["--help"]), 5)
        rows.append({"figure": "rodsim --help", "value": t, "unit": "s", "repeats": 5})
        for cfg in ("default", "ring_rolling"):
            out = str(Path(tmp) / cfg)
            t, _ = timed(
                lambda cfg=cfg, out=out: sh(["run", f"configs/{cfg}.yaml", "-o", out]), reps
            )
            rows.append(
                {
                    "figure": f"rodsim run configs/{cfg}.yaml",
                    "value": t,
                    "unit": "s",
                    "repeats": reps,
                }
            )
        n = 8

        def sweep() -> None:
            out = str(Path(tmp) / "sweep")
            sh(
                [
                    "sweep",
                    "configs/beam_static_elastica.yaml",
                    f"rod.nodes=range(31,{31 + n})",
                    "--force",
                    "-o",
                    out,
                ]
            )

        t, _ = timed(sweep, reps)
        rows.append(
            {
                "figure": "sweep wall time per static run (2 workers)",
                "value": t / n,
                "unit": "s",
                "repeats": reps,
            }
        )
        said = sh(["run", "configs/default.yaml", "-o", str(Path(tmp) / "said")])
    for r in rows:
        print(f"{r['figure']:55s} {r['value']:8.3f} {r['unit']}")
    write("cli", rows)
    write("make-run", [{"text": line} for line in said.strip().splitlines()])


if __name__ == "__main__":
    main()
