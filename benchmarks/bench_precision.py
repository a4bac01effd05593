"""Work-precision benchmark (issue 7): error against wall time, per scene and method.

* static elastica: mid-height of the buckled beam (l_f/L = 0.9) vs the exact elastica, for
  the second-order and the seed clamps, N = 21 .. 321;
* ring: steady velocity (theta_I = 0.2, Lambda = 1) vs a reference run (N = 201, rk23,
  rtol 1e-7), for continuous contact with euler / exponential / rk23 and for the seed's
  scheme (node-shift contact, forward Euler);
* beam: flapping period (theta_I = pi/4, Lambda = 10, l_f/L = 0.95) vs a reference run
  (N = 161, rk23, rtol 1e-7), for second-order clamps with exponential / rk23 and the seed's
  scheme (seed clamps, forward Euler).

Wall times are medians of repeats (3 for the static case, 1 for the dynamic ones: each is
seconds long).  Writes ``outputs/bench/precision.csv`` and ``precision.png`` and prints, per
scene and target error, the cheapest method and the seed scheme's cheapest time.
Usage: python benchmarks/bench_precision.py [--quick]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.elastica import clamped_first_mode
from rodsim.light import Light
from rodsim.scenes.clamped import buckled_state, clamped_problem, mid_height, simulate_clamped
from rodsim.scenes.ring import simulate_ring


def timed(fn, repeats=1):
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def static_rows(quick):
    ex = clamped_first_mode(0.9).mid_height
    rows = []
    for scheme in ("second-order", "seed"):
        for n in (21, 41, 81, 161) if quick else (21, 41, 81, 161, 321):

            def f(n=n, scheme=scheme):
                prob = clamped_problem(n, 0.9, scheme=scheme)
                return mid_height(prob.rod, buckled_state(prob).theta)

            wall, h = timed(f, 3)
            rows.append(
                {
                    "scene": "elastica",
                    "method": f"clamps={scheme}",
                    "N": n,
                    "dt": 0,
                    "wall_s": wall,
                    "error": abs(h / ex - 1),
                    "seed_scheme": scheme == "seed",
                }
            )
    return rows


def ring_rows(quick):
    light = Light(theta_I=0.2, intensity=1.0, faces="outer")
    kw = {"t_end": 25.0, "window": 5.0}
    ref = simulate_ring(201, light, dt=0.05, integrator="rk23", rtol=1e-7, atol=1e-9, **kw).summary[
        "steady_velocity"
    ]
    rows = []
    grid = (
        [(51, 0.05)] if quick else [(51, 0.1), (51, 0.05), (101, 0.05), (101, 0.025), (201, 0.0125)]
    )
    methods = [
        ("continuous", "exponential"),
        ("continuous", "rk23"),
        ("continuous", "euler"),
        ("node-shift", "euler"),
    ]
    for contact, integ in methods:
        for n, dt in grid:
            if integ == "rk23" and dt < 0.05:
                continue
            wall, res = timed(
                lambda n=n, dt=dt, c=contact, i=integ: simulate_ring(
                    n, light, dt=dt, integrator=i, contact=c, **kw
                )
            )
            v = res.summary["steady_velocity"]
            rows.append(
                {
                    "scene": "ring",
                    "method": f"{contact}+{integ}",
                    "N": n,
                    "dt": dt,
                    "wall_s": wall,
                    "error": abs(v / ref - 1) if np.isfinite(v) else np.nan,
                    "seed_scheme": contact == "node-shift" and integ == "euler",
                }
            )
    return rows


def beam_rows(quick):
    light = Light(theta_I=np.pi / 4, intensity=10.0, faces="top")

    def period(n, dt, integ, scheme, rtol=1e-5):
        run = simulate_clamped(
            clamped_problem(n, 0.95, scheme=scheme),
            drive="light",
            light=light,
            t_end=12.0,
            dt=dt,
            integrator=integ,
            rtol=rtol,
            atol=rtol * 1e-2,
        )
        return run.summary["period"]

    ref = period(161, 0.05, "rk23", "second-order", rtol=1e-7)
    rows = []
    grid = [(41, 0.02)] if quick else [(41, 0.02), (41, 0.01), (81, 0.01), (81, 0.005)]
    methods = [("second-order", "exponential"), ("second-order", "rk23"), ("seed", "euler")]
    for scheme, integ in methods:
        for n, dt in grid:
            if integ == "rk23" and dt < 0.02:
                continue
            wall, p = timed(lambda n=n, dt=dt, i=integ, s=scheme: period(n, dt, i, s))
            rows.append(
                {
                    "scene": "beam",
                    "method": f"clamps={scheme}+{integ}",
                    "N": n,
                    "dt": dt,
                    "wall_s": wall,
                    "error": abs(p / ref - 1) if np.isfinite(p) else np.nan,
                    "seed_scheme": scheme == "seed" and integ == "euler",
                }
            )
    return rows


def cheapest(df, target):
    ok = df[df["error"] <= target]
    best = ok.sort_values("wall_s").head(1)
    seed = ok[ok["seed_scheme"]].sort_values("wall_s").head(1)
    return best, seed


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="a few points only (smoke test)")
    ap.add_argument("-o", "--out", default="outputs/bench")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = static_rows(args.quick) + ring_rows(args.quick) + beam_rows(args.quick)
    df = pd.DataFrame(rows)
    df.to_csv(out / "precision.csv", index=False)
    print(f"# {platform.machine()} python {platform.python_version()}, {time.strftime('%Y-%m-%d')}")
    print(df.to_string(index=False))
    print("\n# cheapest method per target error (and the seed scheme's cheapest)")
    for scene, g in df.groupby("scene"):
        for target in (1e-2, 1e-3, 1e-4):
            best, seed = cheapest(g, target)
            b = (
                (
                    f"{best['method'].iloc[0]} N={best['N'].iloc[0]} dt={best['dt'].iloc[0]} "
                    f"{best['wall_s'].iloc[0]:.3g}s"
                )
                if len(best)
                else "none reached"
            )
            s = f"{seed['wall_s'].iloc[0]:.3g}s" if len(seed) else "not reached"
            print(f"{scene:9s} {target:7.0e}  best: {b:55s} seed scheme: {s}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 3, figsize=(13, 4), dpi=100)
        for ax, (scene, g) in zip(axes, df.groupby("scene"), strict=False):
            for m, gm in g.groupby("method"):
                gm = gm.sort_values("wall_s")
                ax.loglog(gm["wall_s"], gm["error"], "o-", label=m, ms=4)
            ax.set_title(scene)
            ax.set_xlabel("wall time (s)")
            ax.set_ylabel("relative error")
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "precision.png")
    except ImportError:
        pass


if __name__ == "__main__":
    main()
