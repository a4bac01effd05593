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
seconds long).  Dynamic rows also carry the run's own a posteriori estimate
(``kappa_rel_error``, see ``rodsim.integrators.integrate``), so the estimate can be checked
against the true error.  The beam's error is the larger of the first-snap-time and period
errors.  Rows ``config:<name>`` are the shipped configs' own settings on the same case; each
is checked against the efficient frontier (is any method both faster, by more than 20 %
timing noise, and more accurate?).  Writes ``outputs/bench/precision.csv`` and
``precision.png`` and prints, per scene and target error, the cheapest method and the seed
scheme's cheapest time.
Usage: python benchmarks/bench_precision.py [--quick]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.config import load_config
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
                    "estimate": res.summary.get("kappa_rel_error", np.nan),
                    "seed_scheme": contact == "node-shift" and integ == "euler",
                }
            )
    for n, rtol in [] if quick else [(31, 1e-4), (51, 1e-3), (51, 1e-4), (51, 1e-6), (101, 1e-6)]:
        wall, res = timed(
            lambda n=n, r=rtol: simulate_ring(
                n, light, dt=0.05, integrator="rk23", rtol=r, atol=r * 1e-2, **kw
            )
        )
        v = res.summary["steady_velocity"]
        rows.append(
            {
                "scene": "ring",
                "method": f"continuous+rk23 rtol={rtol:g}",
                "N": n,
                "dt": 0.05,
                "wall_s": wall,
                "error": abs(v / ref - 1) if np.isfinite(v) else np.nan,
                "estimate": res.summary.get("kappa_rel_error", np.nan),
                "seed_scheme": False,
            }
        )
    # the shipped configs' settings (rod.nodes, time.*) on this case
    for name in [] if quick else ("ring_rolling", "fig_ring", "ring_map"):
        c = load_config(f"configs/{name}.yaml")
        wall, res = timed(
            lambda c=c: simulate_ring(
                c["rod"]["nodes"],
                light,
                dt=c["time"]["dt"],
                integrator=c["time"]["integrator"],
                rtol=c["time"]["rtol"],
                atol=c["time"]["atol"],
                contact=c["ring"]["contact"],
                **kw,
            )
        )
        v = res.summary["steady_velocity"]
        rows.append(
            {
                "scene": "ring",
                "method": f"config:{name}",
                "N": c["rod"]["nodes"],
                "dt": c["time"]["dt"],
                "wall_s": wall,
                "error": abs(v / ref - 1) if np.isfinite(v) else np.nan,
                "estimate": res.summary.get("kappa_rel_error", np.nan),
                "seed_scheme": False,
            }
        )
    return rows


def beam_rows(quick):
    light = Light(theta_I=np.pi / 4, intensity=10.0, faces="top")

    def period(n, dt, integ, scheme, rtol=1e-5, atol=None):
        run = simulate_clamped(
            clamped_problem(n, 0.95, scheme=scheme),
            drive="light",
            light=light,
            t_end=12.0,
            dt=dt,
            integrator=integ,
            rtol=rtol,
            atol=rtol * 1e-2 if atol is None else atol,
        )
        s = run.summary
        return np.array([s["first_snap_time"], s["period"]]), s.get("kappa_rel_error", np.nan)

    ref, _ = period(161, 0.05, "rk23", "second-order", rtol=1e-7)

    def row(method, n, dt, wall, obs, est, seed=False):
        err = np.abs(obs / ref - 1)
        return {
            "scene": "beam",
            "method": method,
            "N": n,
            "dt": dt,
            "wall_s": wall,
            "error": float(np.max(err)) if np.all(np.isfinite(err)) else np.nan,
            "error_first_snap": float(err[0]),
            "error_period": float(err[1]),
            "estimate": est,
            "seed_scheme": seed,
        }

    rows = []
    grid = [(41, 0.02)] if quick else [(41, 0.02), (41, 0.01), (81, 0.01), (81, 0.005)]
    methods = [("second-order", "exponential"), ("second-order", "rk23"), ("seed", "euler")]
    for scheme, integ in methods:
        for n, dt in grid:
            if integ == "rk23" and dt < 0.02:
                continue
            wall, (obs, est) = timed(lambda n=n, dt=dt, i=integ, s=scheme: period(n, dt, i, s))
            seed = scheme == "seed" and integ == "euler"
            rows.append(row(f"clamps={scheme}+{integ}", n, dt, wall, obs, est, seed))
    for n, rtol in [] if quick else [(41, 1e-3), (41, 1e-4), (81, 1e-5), (101, 1e-4)]:
        wall, (obs, est) = timed(
            lambda n=n, r=rtol: period(n, 0.05, "rk23", "second-order", rtol=r)
        )
        rows.append(row(f"clamps=second-order+rk23 rtol={rtol:g}", n, 0.05, wall, obs, est))
    for name in [] if quick else ("default", "fig_beam", "beam_periodic"):
        c = load_config(f"configs/{name}.yaml")
        tm = c["time"]
        wall, (obs, est) = timed(
            lambda c=c, tm=tm: period(
                c["rod"]["nodes"],
                tm["dt"],
                tm["integrator"],
                c["rod"]["clamp"],
                rtol=tm["rtol"],
                atol=tm["atol"],
            )
        )
        rows.append(row(f"config:{name}", c["rod"]["nodes"], tm["dt"], wall, obs, est))
    return rows


def frontier_check(df):
    """For each ``config:`` row: the faster-and-more-accurate rows that dominate it."""
    out = []
    for _, r in df[df["method"].str.startswith("config:")].iterrows():
        g = df[(df["scene"] == r["scene"]) & ~df["method"].str.startswith("config:")]
        dom = g[(g["wall_s"] < 0.8 * r["wall_s"]) & (g["error"] < r["error"])]
        out.append((r, dom.sort_values("wall_s")))
    return out


def cheapest(df, target):
    df = df[~df["method"].str.startswith("config:")]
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
    print("\n# shipped configs against the efficient frontier (same case, same run)")
    for r, dom in frontier_check(df):
        verdict = (
            "on the frontier"
            if dom.empty
            else "dominated by "
            + ", ".join(f"{m} N={n}" for m, n in zip(dom["method"], dom["N"], strict=True))
        )
        print(
            f"{r['scene']:6s} {r['method']:22s} N={r['N']} dt={r['dt']} error {r['error']:.2g} "
            f"(estimate {r['estimate']:.2g}) {r['wall_s']:.3g}s: {verdict}"
        )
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
