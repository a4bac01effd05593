"""Benchmark: one equilibrium re-solve after a small kappa0 change, vs N (issue 2).

Clamped buckled beam, l_f/L = 0.95, second-order clamps; the natural curvature is nudged by
a smooth patch of amplitude 1e-3 / L between calls and the solve is warm started (as in a time
step).  Prints the median time per re-solve over repeats and the fitted growth exponent.
Usage: python benchmarks/bench_resolve.py [--repeats R]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from rodsim.equilibrium import solve_equilibrium
from rodsim.scenes.clamped import buckled_state, clamped_problem

SIZES = (51, 101, 201, 401, 801, 1601)


def time_resolve(n: int, repeats: int, check_stability: bool) -> tuple[float, float]:
    prob = clamped_problem(n, 0.95)
    base = buckled_state(prob)
    s = prob.rod.joint_s
    patch = np.exp(-(((s - 0.3) / 0.1) ** 2))
    theta, lam = base.theta, base.multipliers
    samples, nits = [], []
    for r in range(repeats):
        k0 = 1e-3 * (r + 1) * patch
        t0 = time.perf_counter()
        res = solve_equilibrium(prob, k0, theta, lam, check_stability=check_stability)
        samples.append(time.perf_counter() - t0)
        nits.append(res.nit)
        assert res.success, res.message
        theta, lam = res.theta, res.multipliers
    return float(np.median(samples)), float(np.median(nits))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    print(
        f"# machine: {platform.machine()} {platform.processor() or ''} python "
        f"{platform.python_version()} numpy {np.__version__}"
    )
    for check in (False, True):
        label = "with inertia check" if check else "no stability check"
        times = []
        print(
            f"# re-solve after a 1e-3 kappa0 nudge, l_f/L=0.95, median of {args.repeats} ({label})"
        )
        print(f"{'N':>6} {'us/solve':>10} {'newton its':>10}")
        for n in SIZES:
            t, nit = time_resolve(
                n, args.repeats if n <= 401 else max(20, args.repeats // 4), check
            )
            times.append(t)
            print(f"{n:6d} {t * 1e6:10.1f} {nit:10.1f}")
        slope = np.polyfit(np.log(SIZES), np.log(times), 1)[0]
        print(f"# fitted growth exponent: {slope:.2f}")


if __name__ == "__main__":
    main()
