"""Benchmark: the marginal time step of a real run against the step alone, measured in one
process (issue of a run's cost, last target: within 1.5x).

The beam of ``configs/default.yaml`` (N = 101, exponential Euler, dt = 0.01) lit below its
onset (Lambda = 3 / L: no snap, so that every step is an ordinary one), timed as the
difference of two runs (1 and 6 tau: 500 steps, tens of milliseconds, so that the set-up drops
out and the machine's noise does not dominate; the flapping beam snaps after 1 tau, and a
difference of 70 steps before it was a few milliseconds, within the noise), medians of
repeats, interleaved:

* the step alone: :func:`rodsim.runner.simulate`, the time loop with its records (what
  ``bench_step.py`` times);
* the step of a real run: :func:`rodsim.run`, which adds the companion run of the headline
  error estimate (at twice the step) and the tables;
* the same, with the run's files written (``Run.save``).

Writes ``docs/bench/marginal.csv``.  Usage: python benchmarks/bench_marginal.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from common import write

import rodsim
from rodsim.runner import simulate

T0, T1, DT = 1.0, 6.0, 0.01
BELOW_ONSET = 3.0  # 1/L: the default's onset is at 6.4


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    reps = 3 if ap.parse_args().quick else 9
    cfgs = {
        t: rodsim.configure(
            "configs/default.yaml", {"time": {"t_end": t}, "light": {"intensity": BELOW_ONSET}}
        )
        for t in (T0, T1)
    }
    steps = round((T1 - T0) / DT)
    tmp = tempfile.TemporaryDirectory()
    ways = {
        "the step alone (runner.simulate: the loop and its records)": lambda c: simulate(
            c, frames=False
        ),
        "the step of a real run (rodsim.run: with its error companion and tables)": (
            lambda c: rodsim.run(c)
        ),
        "the same, the run's files written (Run.save)": lambda c: rodsim.run(c).save(
            tempfile.mkdtemp(dir=tmp.name)
        ),
    }
    for fn in ways.values():  # the kernels loaded, the first calls paid
        fn(cfgs[T0])
    samples = {name: [] for name in ways}
    for _ in range(reps):
        for name, fn in ways.items():
            dt = _timed(lambda fn=fn: fn(cfgs[T1])) - _timed(lambda fn=fn: fn(cfgs[T0]))
            samples[name].append(dt / steps * 1e6)
    rows = []
    alone = statistics.median(samples[next(iter(ways))])
    for name, values in samples.items():
        us = statistics.median(values)
        rows.append({"figure": name, "us_per_step": us, "ratio_to_alone": us / alone})
    rows[2]["target"] = 1.5  # a real run: the companion, the tables and a CSV row per step
    tmp.cleanup()
    for r in rows:
        print(f"{r['figure']:76s} {r['us_per_step']:8.1f} us  {r['ratio_to_alone']:5.2f}x")
    write("marginal", rows)


if __name__ == "__main__":
    main()
