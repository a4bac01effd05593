"""Benchmark: what a user waits for at the command line (medians of repeated whole runs).

* ``rodsim --help`` (start-up);
* ``rodsim run configs/default.yaml`` (``make run``) and ``configs/ring_rolling.yaml``, each
  with its headline error estimate (the companion run included);
* a sweep's cost per run beyond the run itself: sweeps of 4 and 16 static elastica runs;
  the slope of their wall times (the start-up of the sweep and of its worker server drops
  out) times the 2 workers, less the runs' own compute time (``meta.json``): the wall time a
  run's process, its files and the bookkeeping add to one worker.

Writes ``docs/bench/cli.csv``, and ``docs/bench/make-run.csv``: what ``make run`` prints.
Usage: python benchmarks/bench_cli.py [--quick]
"""

from __future__ import annotations

import argparse
import json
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
                lambda cfg=cfg, out=out: sh(["run", f"configs/{cfg}.yaml", "--force", "-o", out]),
                reps,
            )
            rows.append(
                {
                    "figure": f"rodsim run configs/{cfg}.yaml",
                    "value": t,
                    "unit": "s",
                    "repeats": reps,
                }
            )
        walls, computes = {}, {}
        for n in (4, 16):
            out = Path(tmp) / f"sweep{n}"
            args = ["sweep", "configs/beam_static_elastica.yaml", f"rod.nodes=range(31,{31 + n})"]

            def sweep(args=args, out=out) -> None:
                sh([*args, "--force", "-o", str(out)])

            walls[n], _ = timed(sweep, reps)
            computes[n] = sum(
                json.loads(m.read_text())["wall_time_s"] for m in out.glob("runs/*/meta.json")
            )
        slope = (walls[16] - walls[4]) / 12
        own = (computes[16] - computes[4]) / 12
        rows.append(
            {
                "figure": "sweep: wall time per run (2 workers, slope of 4 and 16 static runs)",
                "value": slope,
                "unit": "s",
                "repeats": reps,
            }
        )
        rows.append(
            {
                "figure": "sweep: per-run overhead beyond the run's own work (per worker)",
                "value": 2 * slope - own,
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
