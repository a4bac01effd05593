"""Long hard cases (issue 7), run by ``make bench``: each either converges or says why.

* strong light on the beam: |Lambda| up to 40 at theta_I = pi/4 (kappa0 several times the
  buckled beam's own curvature);
* the ring at large theta_I, where steady quasi-static rolling is lost;
* a fine mesh: the beam at N = 1601 in the time loop (Newton iterations per step);
* coarse steps: dt = 1 with every integrator, on both scenes.

A case fails when a run reports ``ok`` with a non-finite headline number, or a status without
a reason.  Prints one line per case and exits 1 if any failed.
Usage: python benchmarks/bench_hard.py
"""

from __future__ import annotations

import platform
import sys
import time

import numpy as np

from rodsim.light import Light
from rodsim.scenes.clamped import buckled_state, clamped_problem, simulate_clamped
from rodsim.scenes.ring import simulate_ring

FAILED: list[str] = []


def check(name: str, summary: dict, headline: str, wall: float, extra: str = "") -> None:
    ok_status = summary["status"] == "ok"
    value = summary.get(headline, np.nan)
    bad = (
        ok_status and summary.get("regime") in ("periodic", "rolling") and not np.isfinite(value)
    ) or (not ok_status and not summary.get("reason"))
    if bad:
        FAILED.append(name)
    print(
        f"{'FAIL' if bad else 'ok  '} {name:38s} status={summary['status']:11s} "
        f"regime={summary.get('regime', '-'):11s} {headline}={value:.5g} "
        f"est={summary.get('kappa_rel_error', np.nan):.2g} {wall:6.1f}s {extra}"
        + (f"\n       reason: {summary['reason']}" if summary.get("reason") else "")
    )


def beam(lam, theta_i, n=41, dt=0.02, integrator="exponential", t_end=12.0):
    t0 = time.perf_counter()
    run = simulate_clamped(
        clamped_problem(n, 0.95),
        drive="light",
        light=Light(theta_I=theta_i, intensity=lam, faces="top"),
        t_end=t_end,
        dt=dt,
        integrator=integrator,
    )
    return run, time.perf_counter() - t0


def ring(theta_i, lam=1.0, n=41, dt=0.01, integrator="exponential", t_end=16.0):
    t0 = time.perf_counter()
    run = simulate_ring(
        n,
        Light(theta_I=theta_i, intensity=lam, faces="outer"),
        t_end=t_end,
        dt=dt,
        integrator=integrator,
        window=4,
    )
    return run, time.perf_counter() - t0


def main() -> None:
    print(f"# {platform.machine()} python {platform.python_version()} {time.strftime('%Y-%m-%d')}")
    base = buckled_state(clamped_problem(41, 0.95))
    k_beam = float(np.max(np.abs(np.diff(np.r_[0.0, base.theta, 0.0])))) * 40  # 1/L
    print(f"# buckled beam's largest curvature: {k_beam:.3g} / L")
    for lam in (20.0, -20.0, 40.0, -40.0):
        run, wall = beam(lam, np.pi / 4)
        kmax = max(abs(r["mean_kappa0"]) for r in run.timeseries)
        check(
            f"beam strong light Lambda={lam:g}",
            run.summary,
            "period",
            wall,
            f"|mean kappa0|max/k_beam={kmax / k_beam:.2g}",
        )
    for th in (0.3, 0.6, 0.75, 0.8, 0.9, 1.2):
        run, wall = ring(th)
        check(
            f"ring theta_I={th:g}",
            run.summary,
            "steady_velocity",
            wall,
            f"jumps={run.summary['contact_jumps']}",
        )
    t0 = time.perf_counter()
    run = simulate_clamped(
        clamped_problem(1601, 0.95),
        drive="light",
        light=Light(theta_I=np.pi / 4, intensity=10.0, faces="top"),
        t_end=2.0,
        dt=0.01,
    )
    s = run.summary
    its = s["newton_iterations"] / max(1, s["solves"])
    check(
        "beam N=1601 (2 tau)",
        s,
        "first_snap_time",
        time.perf_counter() - t0,
        f"newton its/solve={its:.2f}",
    )
    for integ in ("euler", "exponential", "rk23"):
        run, wall = beam(10.0, np.pi / 4, dt=1.0, integrator=integ)
        check(f"beam dt=1 {integ}", run.summary, "period", wall)
        run, wall = ring(0.3, dt=1.0, integrator=integ)
        check(f"ring dt=1 {integ}", run.summary, "steady_velocity", wall)
    print(f"# {len(FAILED)} failed" + (": " + ", ".join(FAILED) if FAILED else ""))
    sys.exit(1 if FAILED else 0)


if __name__ == "__main__":
    main()
