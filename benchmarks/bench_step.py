"""Benchmark: one time step (equilibrium re-solve + kappa0 update) vs N (issue 7).

Flapping clamped beam (l_f/L = 0.95, theta_I = pi/4, Lambda = 10/L, exponential Euler,
dt = 0.01 tau, tangent predictor on), timed over the smooth part of the branch before the first
snap, without the per-step stability check (timed separately).  Median over repeats.
Usage: python benchmarks/bench_step.py
"""

from __future__ import annotations

import platform
import time

import numpy as np

from rodsim.dynamics import QuasiStatic, light_target
from rodsim.integrators import integrate
from rodsim.light import Light
from rodsim.scenes.clamped import buckled_state, clamped_problem
from rodsim.stability import lowest_modes

SIZES = (51, 101, 201, 401, 801, 1601)


def main() -> None:
    print(f"# {platform.machine()} python {platform.python_version()} numpy {np.__version__}")
    print("# one step: exponential Euler, dt = 0.01, beam l_f/L = 0.95, Lambda = 10, pi/4")
    print(f"{'N':>6} {'us/step':>9} {'its/step':>9} {'us/eig':>8}")
    steps, eigs = [], []
    for n in SIZES:
        prob = clamped_problem(n, 0.95)
        base = buckled_state(prob)
        light = Light(theta_I=np.pi / 4, intensity=10.0, faces="top")
        k0 = np.zeros(prob.rod.n_joints)
        samples, its, eig_t = [], [], []
        for _ in range(3):
            model = QuasiStatic(
                prob,
                light_target(prob.rod, light),
                base.theta,
                base.multipliers,
                k0,
                solver_options={"mode": "newton"},
            )
            t0 = time.perf_counter()
            res = integrate(model, k0, 0.0, 0.5, method="exponential", dt=0.01, eq0=base)
            samples.append((time.perf_counter() - t0) / res.steps)
            its.append(res.newton_iterations / res.steps)
            wd, off, a = prob.lagrangian_hessian(res.eq.theta, res.eq.multipliers)
            v = lowest_modes(wd, off, a).vectors[:, 0]
            t0 = time.perf_counter()
            for _ in range(20):
                lowest_modes(wd, off, a, v0=v)
            eig_t.append((time.perf_counter() - t0) / 20)
        steps.append(np.median(samples))
        eigs.append(np.median(eig_t))
        print(f"{n:6d} {steps[-1] * 1e6:9.1f} {np.median(its):9.2f} {eigs[-1] * 1e6:8.1f}")
    print(
        f"# fitted growth exponent: step {np.polyfit(np.log(SIZES), np.log(steps), 1)[0]:.2f}, "
        f"eigenvalue {np.polyfit(np.log(SIZES), np.log(eigs), 1)[0]:.2f}"
    )


if __name__ == "__main__":
    main()
