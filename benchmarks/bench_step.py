"""Benchmark: one time step of the flapping beam, on both backends, against N.

The step is everything the loop does per step: the exponential-Euler update, the tangent
predictor and Newton, the light target, the stability monitor (the lowest reduced eigenvalue)
and the time-series row.  It is timed as the difference of two runs (0.2 and 0.9 tau, before
the first snap, l_f/L = 0.95, theta_I = pi/4, Lambda = 10, dt = 0.01), so that the set-up
(continuation to the buckled state) drops out; medians of repeats, both backends in the same
process, after the kernels are compiled (no JIT inside a timed section).

The floor is what the step cannot avoid, measured on the same machine: the tridiagonal solves
it needs (the predictor, two Newton iterations, about three for the monitor: seven with three
right-hand sides) and the passes of trigonometric functions over the angles (three
evaluations of the constraint's sines and cosines, one of the light's cosines).

The ring's step (exponential Euler, dt = 0.05, its contact found on the periodic spline at
every solve) is timed the same way, between 4 and 8 tau.  Writes ``docs/bench/step.csv``
and ``ring-step.csv``.  Usage: python benchmarks/bench_step.py [--quick]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
from common import timed, write
from numba import njit

from rodsim.kernels import jit as kernels
from rodsim.runs.config import load_config
from rodsim.runs.runner import simulate
from rodsim.sweeps.warmup import warm

warnings.simplefilter("ignore")
SIZES = (51, 101, 201, 401, 801, 1601)
SOLVES, TRIG = 7, 7  # tridiagonal solves (3 right-hand sides) and trig passes per step


def per_step(
    n: int, backend: str, reps: int, scene: str = "default", spans=(0.2, 0.9), extra=()
) -> float:
    """Seconds per step of the loop (the difference of a short and a longer run)."""
    walls = []
    for t_end in spans:
        overrides = [f"rod.nodes={n}", f"time.t_end={t_end}", f"solver.backend={backend}"]
        cfg = load_config(f"configs/{scene}.yaml", [*overrides, *extra])
        wall, res = timed(lambda cfg=cfg: simulate(cfg), reps)
        walls.append((wall, len(res["timeseries"]) - 1))
    (w1, s1), (w2, s2) = walls
    return (w2 - w1) / (s2 - s1)


@njit
def _solves(d, off, b, times):
    """``times`` tridiagonal solves inside compiled code (no call overhead counted)."""
    acc = 0.0
    for _ in range(times):
        acc += kernels.gtsv(off, d, off, b)[0][0, 0]
    return acc


@njit
def _sines(x, times):
    acc = 0.0
    for _ in range(times):
        for v in x:
            acc += np.sin(v)
    return acc


def floor(n: int) -> float:
    """Seconds of the unavoidable arithmetic of one step (see the module docstring)."""
    rng = np.random.default_rng(0)
    d, off, b = 4 + rng.random(n - 2), rng.random(n - 3), rng.random((n - 2, 3))
    x = rng.random(n)
    t_solve, _ = timed(lambda: _solves(d, off, b, 200), 5)
    t_trig, _ = timed(lambda: _sines(x, 200), 5)
    return (SOLVES * t_solve + TRIG * t_trig) / 200


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    quick = ap.parse_args().quick
    reps = 1 if quick else 5
    warm()  # the kernels compiled (or loaded) before anything is timed
    rows = []
    for n in (51, 101) if quick else SIZES:
        t_np, t_c = per_step(n, "numpy", reps), per_step(n, "compiled", reps)
        rows.append(
            {
                "N": n,
                "numpy us/step": t_np * 1e6,
                "compiled us/step": t_c * 1e6,
                "speed-up": t_np / t_c,
                "floor us/step": floor(n) * 1e6,
                "compiled / floor": t_c / floor(n),
            }
        )
        print(rows[-1], flush=True)
    by_n = {r["N"]: r["compiled us/step"] for r in rows}
    if 1601 in by_n:
        for r in rows:
            r["compiled / N=101"] = r["compiled us/step"] / by_n[101]
    write("step", rows)
    ring = []
    for n in (51, 101) if quick else (51, 101, 201, 401):
        args = (reps, "ring_rolling", (4.0, 8.0), ["time.integrator=exponential", "ring.window=1"])
        t_np, t_c = per_step(n, "numpy", *args), per_step(n, "compiled", *args)
        ring.append(
            {
                "N": n,
                "numpy us/step": t_np * 1e6,
                "compiled us/step": t_c * 1e6,
                "speed-up": t_np / t_c,
            }
        )
        print(ring[-1], flush=True)
    write("ring-step", ring)


if __name__ == "__main__":
    main()
