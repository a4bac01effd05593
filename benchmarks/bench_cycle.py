"""Benchmark: the flapping cycle solved at once against waiting for it.

``cycle.csv``, the default config (N = 101, dt = 0.01, exponential Euler), CPU time of this
process, median of 5, warm kernels:

* time stepping from the unlit arch until the period has converged to 1e-4
  (``clamped.stop_when_converged``, ``period_rtol`` 1e-4): the run's own answer;
* the cycle's fixed point to 1e-8 (:func:`rodsim.bifurcation.cycle.fixed_point`: the same
  transient to the first snap, then the return map's iteration);
* their ratio (the target: at most 1), and the two periods' relative difference;
* the whole ``rodsim.cycle``: the fixed point, its 12 multipliers' products and the two
  companions of its errors.

Usage: python benchmarks/bench_cycle.py
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # as rodsim's runs: CPU time is one thread's

import time  # noqa: E402

from common import ROOT, timed, write  # noqa: E402

import rodsim  # noqa: E402
from rodsim.bifurcation.cycle import fixed_point  # noqa: E402
from rodsim.runs.runner import simulate  # noqa: E402

BEAM = str(ROOT / "configs" / "default.yaml")


def main() -> None:
    stepping = rodsim.configure(
        BEAM, {"clamped.stop_when_converged": True, "clamped.period_rtol": 1e-4}
    )
    cfg = rodsim.configure(BEAM)
    simulate(stepping, frames=False)  # warm: kernels loaded
    fixed_point(cfg, 1e-8)
    t_run, run = timed(lambda: simulate(stepping, frames=False), 5, clock=time.process_time)
    t_fix, fix = timed(lambda: fixed_point(cfg, 1e-8), 5, clock=time.process_time)
    t_all, whole = timed(lambda: rodsim.cycle(cfg), 3, clock=time.process_time)
    p_run, p_fix = float(run["summary"]["period"]), fix.period
    rows = [
        {
            "figure": "time stepping, period converged to 1e-4 (stop_when_converged)",
            "cpu_s": t_run,
            "period": p_run,
            "work": f"{float(run['summary']['t_final']):.4g} tau",
        },
        {
            "figure": "cycle: the fixed point, period to 1e-8",
            "cpu_s": t_fix,
            "period": p_fix,
            "work": f"{fix.convergence.maps} maps after the first snap",
        },
        {
            "figure": "cycle to 1e-8 / time stepping to 1e-4 (CPU)",
            "cpu_s": t_fix / t_run,
            "period": abs(p_fix - p_run) / p_fix,
            "work": "ratio; period: their relative difference",
        },
        {
            "figure": "rodsim.cycle: fixed point, multipliers and both error companions",
            "cpu_s": t_all,
            "period": whole.headline["period"],
            "work": f"{int(whole.summary['maps'])} maps in all, +- {whole.errors['period']:.2g}",
        },
    ]
    for r in rows:
        print(f"{r['figure']:70s} {r['cpu_s']:8.3g} {r['period']:.10g} {r['work']}")
    write("cycle", rows)


if __name__ == "__main__":
    main()
