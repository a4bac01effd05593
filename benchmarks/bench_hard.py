"""Long hard cases, run by ``make bench``: each either converges or says why.

* strong light on the beam: |Lambda| up to 40 at theta_I = pi/4 (kappa0 several times the
  buckled beam's own curvature);
* the ring at large theta_I, where steady quasi-static rolling is lost;
* a fine mesh: the beam at N = 1601 in the time loop (Newton iterations per solve);
* coarse steps: dt = 1 with every integrator, on both scenes.

A case fails when a run reports ``ok`` with a non-finite headline, or a status without a
reason.  Writes ``docs/bench/hard.csv`` and exits 1 if a case failed.
Usage: python benchmarks/bench_hard.py
"""

from __future__ import annotations

import sys
import warnings

import numpy as np
from common import timed, write

from rodsim.runs.runner import run
from rodsim.runs.validation import validate

warnings.simplefilter("ignore")


def beam(intensity, theta_i=np.pi / 4, n=41, dt=0.02, integrator="exponential", t_end=12.0):
    return {
        "rod": {"nodes": n},
        "light": {"theta_I": theta_i, "intensity": intensity},
        "time": {"t_end": t_end, "dt": dt, "integrator": integrator},
    }


def ring(theta_i, intensity=1.0, n=41, dt=0.01, integrator="exponential", t_end=16.0):
    return {
        "scene": "ring",
        "rod": {"nodes": n},
        "light": {"theta_I": theta_i, "intensity": intensity},
        "time": {"t_end": t_end, "dt": dt, "integrator": integrator},
        "ring": {"window": 4.0},
    }


CASES = {
    **{f"beam strong light Lambda={lam:g}": (beam(lam), "period") for lam in (20, -20, 40, -40)},
    **{
        f"ring theta_I={th:g}": (ring(th), "steady_velocity")
        for th in (0.3, 0.6, 0.75, 0.8, 0.9, 1.2)
    },
    "beam N=1601 (2 tau)": (beam(10, n=1601, dt=0.01, t_end=2.0), "first_snap_time"),
    **{
        f"beam dt=1 {i}": (beam(10, dt=1.0, integrator=i), "period")
        for i in ("euler", "exponential", "rk23")
    },
    **{
        f"ring dt=1 {i}": (ring(0.3, dt=1.0, integrator=i), "steady_velocity")
        for i in ("euler", "exponential", "rk23")
    },
}


def main() -> int:
    rows, failed = [], []
    for name, (raw, headline) in CASES.items():
        wall, res = timed(lambda raw=raw: run(validate(raw)), 1)
        s = res["summary"]
        value = s.get(headline, np.nan)
        ok = s["status"] == "ok"
        bad = (ok and s.get("regime") in ("periodic", "rolling") and not np.isfinite(value)) or (
            not ok and not s.get("reason")
        )
        if bad:
            failed.append(name)
        rows.append(
            {
                "case": name,
                "verdict": "FAIL" if bad else "ok",
                "status": s["status"],
                "regime": s.get("regime", "-"),
                "headline": headline,
                "value": value,
                "estimate": s.get("headline_rel_error", np.nan),
                "newton its/solve": s.get("newton_iterations", 0) / max(1, s.get("solves", 1)),
                "wall s": wall,
                "reason": s.get("reason", "")[:80],
            }
        )
        print(rows[-1], flush=True)
    write("hard", rows)
    print(f"# {len(failed)} failed" + (": " + ", ".join(failed) if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
