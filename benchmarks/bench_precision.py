"""Work-precision benchmark: error against wall time, per scene and method.

* static elastica: the buckled beam's mid-height (l_f/L = 0.9) against the exact elastica,
  for the second-order and the seed clamps;
* ring: the steady velocity (theta_I = 0.2, Lambda = 1) against a reference run (N = 201, rk23,
  rtol 1e-7), for the continuous contact with euler / exponential / rk23 and for the seed's
  scheme (node-shift contact, forward Euler);
* beam: the first snap time and the period (theta_I = pi/4, Lambda = 10, l_f/L = 0.95)
  against a reference run (N = 161, rk23, rtol 1e-7); the error is the larger of the two.

Each dynamic row carries the run's own headline error estimate (``run``: the companion run
included in the time) so the estimate can be checked against the true error.  Rows
``config:<name>`` are the shipped configs' own settings on the same case, checked against the
efficient frontier (is another method both faster, by more than 20% timing noise, and more
accurate?).  Writes ``docs/bench/precision.csv`` (every row), ``precision-best.csv`` (the
cheapest method per target error) and ``precision-configs.csv`` (the configs' verdicts).
Usage: python benchmarks/bench_precision.py [--quick]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
import pandas as pd
from common import timed, write

from rodsim.config import load_config, validate
from rodsim.elastica import clamped_first_mode
from rodsim.runner import run, simulate

warnings.simplefilter("ignore")
RING = {
    "scene": "ring",
    "light": {"theta_I": 0.2, "intensity": 1.0},
    "time": {"t_end": 25.0},
    "ring": {"window": 5.0},
}
BEAM = {
    "light": {"theta_I": np.pi / 4, "intensity": 10.0},
    "clamped": {"end_distance": 0.95},
    "time": {"t_end": 12.0},
}


def config(base: dict, n: int, integrator: str, dt: float, **extra) -> dict:
    raw = {**base, "rod": {"nodes": n, **extra.pop("rod", {})}}
    raw["time"] = {**base["time"], "integrator": integrator, "dt": dt, **extra.pop("time", {})}
    return validate({**raw, **extra})


def row(scene, method, cfg, heads, ref, seed=False):
    wall, res = timed(lambda: run(cfg), 1)
    s = res["summary"]
    errs = [abs(s[k] / ref[k] - 1) if np.isfinite(s.get(k, np.nan)) else np.inf for k in heads]
    return {
        "scene": scene,
        "method": method,
        "N": cfg["rod"]["nodes"],
        "dt": cfg["time"]["dt"],
        "rtol": cfg["time"]["rtol"],
        "wall_s": wall,
        "error": max(errs),
        "estimate": s.get("headline_rel_error", np.nan),
        "status": s["status"],
        "seed_scheme": seed,
    }


def static_rows(quick):
    ex = clamped_first_mode(0.9).mid_height
    rows = []
    for scheme in ("second-order", "seed"):
        for n in (21, 41, 81, 161) if quick else (21, 41, 81, 161, 321):
            cfg = validate({"rod": {"nodes": n, "clamp": scheme}, "clamped": {"end_distance": 0.9}})
            wall, res = timed(lambda cfg=cfg: simulate(cfg), 3)
            rows.append(
                {
                    "scene": "elastica",
                    "method": f"clamps={scheme}",
                    "N": n,
                    "dt": 0,
                    "rtol": np.nan,
                    "wall_s": wall,
                    "error": abs(res["summary"]["mid_height"] / ex - 1),
                    "estimate": np.nan,
                    "status": res["summary"]["status"],
                    "seed_scheme": scheme == "seed",
                }
            )
    return rows


def ring_rows(quick):
    ref_cfg = config(RING, 201, "rk23", 0.05, time={"rtol": 1e-7, "atol": 1e-9})
    ref = simulate(ref_cfg)["summary"]
    heads, rows = ["steady_velocity"], []
    grid = [(51, 0.05)] if quick else [(51, 0.1), (51, 0.05), (101, 0.05), (101, 0.025)]
    for contact, integ in [
        ("continuous", "exponential"),
        ("continuous", "euler"),
        ("node-shift", "euler"),
    ]:
        for n, dt in grid:
            cfg = config(
                RING,
                n,
                integ,
                dt,
                ring={"window": 5.0, "contact": contact},
                time={"tolerance": 10.0},
            )
            rows.append(
                row(
                    "ring",
                    f"{contact}+{integ}",
                    cfg,
                    heads,
                    ref,
                    seed=contact == "node-shift" and integ == "euler",
                )
            )
    for n, rtol in [(51, 1e-3)] if quick else [(31, 1e-4), (51, 1e-3), (51, 1e-4), (101, 1e-6)]:
        cfg = config(
            RING, n, "rk23", 0.05, time={"rtol": rtol, "atol": rtol * 1e-2, "tolerance": 10.0}
        )
        rows.append(row("ring", f"continuous+rk23 rtol={rtol:g}", cfg, heads, ref))
    for name in [] if quick else ("ring_rolling", "fig_ring", "ring_map"):
        shipped = load_config(f"configs/{name}.yaml")
        cfg = config(
            RING,
            shipped["rod"]["nodes"],
            shipped["time"]["integrator"],
            shipped["time"]["dt"],
            time={"rtol": shipped["time"]["rtol"], "atol": shipped["time"]["atol"]},
        )
        rows.append(row("ring", f"config:{name}", cfg, heads, ref))
    return rows


def beam_rows(quick):
    ref = simulate(config(BEAM, 161, "rk23", 0.05, time={"rtol": 1e-7, "atol": 1e-9}))["summary"]
    heads, rows = ["first_snap_time", "period"], []
    grid = [(41, 0.02)] if quick else [(41, 0.02), (41, 0.01), (81, 0.01), (81, 0.005)]
    for clamp, integ in [("second-order", "exponential"), ("seed", "euler")]:
        for n, dt in grid:
            cfg = config(BEAM, n, integ, dt, rod={"clamp": clamp}, time={"tolerance": 10.0})
            rows.append(
                row("beam", f"clamps={clamp}+{integ}", cfg, heads, ref, seed=clamp == "seed")
            )
    for n, rtol in [(41, 1e-3)] if quick else [(41, 1e-3), (41, 1e-4), (81, 1e-5), (101, 1e-4)]:
        cfg = config(
            BEAM, n, "rk23", 0.05, time={"rtol": rtol, "atol": rtol * 1e-2, "tolerance": 10.0}
        )
        rows.append(row("beam", f"clamps=second-order+rk23 rtol={rtol:g}", cfg, heads, ref))
    for name in [] if quick else ("default", "fig_beam", "beam_periodic"):
        shipped = load_config(f"configs/{name}.yaml")
        t = shipped["time"]
        cfg = config(
            BEAM,
            shipped["rod"]["nodes"],
            t["integrator"],
            t["dt"],
            time={"rtol": t["rtol"], "atol": t["atol"]},
        )
        rows.append(row("beam", f"config:{name}", cfg, heads, ref))
    return rows


def cheapest(df: pd.DataFrame) -> list[dict]:
    """Per scene and target error, the cheapest method (and the seed scheme's time)."""
    out = []
    methods = df[~df["method"].str.startswith("config:")]
    for scene, g in methods.groupby("scene"):
        for target in (1e-2, 1e-3, 1e-4):
            ok = g[g["error"] <= target].sort_values("wall_s")
            seed = ok[ok["seed_scheme"]]
            best = ok.iloc[0] if len(ok) else None
            out.append(
                {
                    "scene": scene,
                    "target": target,
                    "cheapest": (
                        f"{best['method']}, N = {best['N']}"
                        + (f", dt = {best['dt']:g}" if best["dt"] else "")
                    )
                    if best is not None
                    else "not reached",
                    "its time s": best["wall_s"] if best is not None else np.nan,
                    "seed scheme s": seed.iloc[0]["wall_s"] if len(seed) else np.nan,
                }
            )
    return out


def frontier(df: pd.DataFrame) -> list[dict]:
    """Each shipped config: its error, estimate and time, and what dominates it."""
    out = []
    for _, r in df[df["method"].str.startswith("config:")].iterrows():
        g = df[(df["scene"] == r["scene"]) & ~df["method"].str.startswith("config:")]
        dom = g[(g["wall_s"] < 0.8 * r["wall_s"]) & (g["error"] < r["error"])]
        out.append(
            {
                "config": r["method"][7:],
                "N": r["N"],
                "error": r["error"],
                "estimate": r["estimate"],
                "time s": r["wall_s"],
                "verdict": "on the frontier"
                if dom.empty
                else "dominated by "
                + ", ".join(f"{m} N={n}" for m, n in zip(dom["method"], dom["N"], strict=True)),
            }
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="a few points only (smoke test)")
    quick = ap.parse_args().quick
    df = pd.DataFrame(static_rows(quick) + ring_rows(quick) + beam_rows(quick))
    print(df.to_string(index=False))
    write("precision", df.to_dict("records"))
    write("precision-best", cheapest(df))
    write("precision-configs", frontier(df))


if __name__ == "__main__":
    main()
