"""Benchmark: the marginal time step of a real run against the step alone, measured in one
process (issue of a run's cost, last target: within 1.5x).

The beam of ``configs/default.yaml`` (N = 101, exponential Euler, dt = 0.01) lit below its
onset (Lambda = 3 / L: no snap, so that every step is an ordinary one), timed as the
difference of two runs (1 and 6 tau: 500 steps, tens of milliseconds, so that the set-up
drops out and the machine's noise does not dominate; the flapping beam snaps after 1 tau, and a
difference of 70 steps before it was a few milliseconds, within the noise), medians of
repeats, interleaved:

* the bare step: :func:`rodsim.runs.runner.simulate` with ``time.error_estimate: companion``, the
  time loop and its records, no error carried;
* the step with its embedded error estimate (:mod:`rodsim.stepping.global_error`: one more tangent
  solve a step), what a run's kernel now computes; the ratios are to this step, and also
  given to the bare one;
* before: a real run the way it was, its headline error from a companion run at twice the
  step (``time.error_estimate: companion``), its files written (``Run.save``) by Python's
  ``repr``;
* after: a real run with its embedded estimate, without, then with its files, these written
  by Python's ``repr`` and by the CSV kernel (:mod:`rodsim.files.table_text`, the default);
* the ring of ``configs/ring_rolling.yaml`` (N = 101, rk23 at rtol 1e-5), per tau (the
  difference of runs to 10 and 30 tau): its bare run (:func:`rodsim.runs.runner.simulate`: rk23
  with its own local error control) and a real run with its files, whose headline error
  still comes from a companion run at ten times the tolerance (no embedded global estimate
  for the ring: not a target of the issue, measured so that it shows).

Writes ``docs/bench/marginal.csv``.  Usage: python benchmarks/bench_marginal.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from common import write

import rodsim
import rodsim.files.table_text
from rodsim.runs.runner import simulate

T0, T1, DT = 1.0, 6.0, 0.01
BELOW_ONSET = 3.0  # 1/L: the default's onset is at 6.4
BARE = "the bare step (runner.simulate: the loop, its records, no error carried)"
KERNEL = "the step with its embedded error estimate (runner.simulate)"


class _NoKernels:
    """In place of :mod:`rodsim.kernels.aot` for :mod:`rodsim.files.table_text`: no kernels
    built."""

    @staticmethod
    def load():
        return None


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


RING_T0, RING_T1 = 10.0, 30.0


def _ring(reps: int, tmp: str) -> list[dict]:
    """The ring's rows: us per tau of its bare run and of a real run with its files."""
    cfgs = {
        t: rodsim.configure("configs/ring_rolling.yaml", {"time": {"t_end": t}})
        for t in (RING_T0, RING_T1)
    }
    ways = {
        "ring, rk23: the bare run (runner.simulate), per tau": lambda c: simulate(c, frames=False),
        "ring, rk23: a real run with a companion run, its files written, per tau": lambda c: (
            rodsim.run(c).save(tempfile.mkdtemp(dir=tmp))
        ),
    }
    for fn in ways.values():
        fn(cfgs[RING_T0])
    samples = {name: [] for name in ways}
    for _ in range(max(3, reps // 2)):
        for name, fn in ways.items():
            dt = _timed(lambda fn=fn: fn(cfgs[RING_T1])) - _timed(lambda fn=fn: fn(cfgs[RING_T0]))
            samples[name].append(dt / (RING_T1 - RING_T0) * 1e6)
    med = [statistics.median(v) for v in samples.values()]
    return [
        {"figure": name, "us_per_step": us, "ratio_to_kernel": us / med[0],
         "ratio_to_bare_step": us / med[0]}
        for name, us in zip(ways, med, strict=True)
    ]  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    reps = 3 if ap.parse_args().quick else 9
    cfgs = {
        (t, mode): rodsim.configure(
            "configs/default.yaml",
            {"time": {"t_end": t, "error_estimate": mode}, "light": {"intensity": BELOW_ONSET}},
        )
        for t in (T0, T1)
        for mode in ("auto", "companion")
    }
    steps = round((T1 - T0) / DT)
    tmp = tempfile.TemporaryDirectory()

    def saved(c):
        rodsim.run(c).save(tempfile.mkdtemp(dir=tmp.name))

    def saved_by_python(c):  # the tables' text by Python's repr, as before the CSV kernel
        kernels, rodsim.files.table_text.aot = rodsim.files.table_text.aot, _NoKernels
        try:
            saved(c)
        finally:
            rodsim.files.table_text.aot = kernels

    ways = {
        BARE: ("companion", lambda c: simulate(c, frames=False)),
        KERNEL: ("auto", lambda c: simulate(c, frames=False)),
        "before: a real run with a companion run, its files written by Python's repr": (
            "companion",
            saved_by_python,
        ),
        "after: a real run with its embedded estimate (rodsim.run)": ("auto", rodsim.run),
        "after: the same, its files written by Python's repr": ("auto", saved_by_python),
        "after: the same, its files written (Run.save: the CSV kernel)": ("auto", saved),
    }
    for mode, fn in ways.values():  # the kernels loaded, the first calls paid
        fn(cfgs[T0, mode])
    samples = {name: [] for name in ways}
    for _ in range(reps):
        for name, (mode, fn) in ways.items():
            dt = _timed(lambda fn=fn, m=mode: fn(cfgs[T1, m])) - _timed(
                lambda fn=fn, m=mode: fn(cfgs[T0, m])
            )
            samples[name].append(dt / steps * 1e6)
    med = {name: statistics.median(v) for name, v in samples.items()}
    rows = [
        {
            "figure": name,
            "us_per_step": us,
            "ratio_to_kernel": us / med[KERNEL],
            "ratio_to_bare_step": us / med[BARE],
        }
        for name, us in med.items()
    ]
    rows[-1]["target"] = 1.5  # a real run: its estimate, its tables and a CSV row per step
    rows += _ring(reps, tmp.name)
    tmp.cleanup()
    for r in rows:
        print(
            f"{r['figure']:70s} {r['us_per_step']:7.1f} us  {r['ratio_to_kernel']:5.2f}x"
            f"  {r['ratio_to_bare_step']:5.2f}x"
        )
    write("marginal", rows)


if __name__ == "__main__":
    main()
