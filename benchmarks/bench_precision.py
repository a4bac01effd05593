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
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from common import timed, write

from rodsim.mechanics.elastica import clamped_first_mode
from rodsim.runs.config import load_config
from rodsim.runs.runner import run, simulate
from rodsim.runs.validation import validate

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
    "time": {"t_end": 20.0},
}
REFERENCES = Path(__file__).resolve().parent / "precision_references.csv"
"""The references, computed once (``--references``) and kept with the benchmark: the beam
extrapolated in N from three meshes with rk23 at a tight rtol (``time.accuracy`` 1e-8,
rodsim.runs.accuracy_plan), the ring stepped at N = 801 with rk23 at rtol 1e-9 (its swinging mesh
error is about 1e-7 of v there: no ring row below that can be checked), the static elastica
exact."""
TARGETS = {
    "beam": (1e-2, 1e-3, 1e-4, 1e-5, 1e-6),
    "elastica": (1e-2, 1e-3, 1e-4, 1e-6, 1e-8),
    "onset": (1e-4, 1e-5, 1e-6, 1e-7),
    "ring": (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8),
}
"""The target errors of each scene's rows in ``precision-best.csv``."""


def config(base: dict, n: int, integrator: str, dt: float, **extra) -> dict:
    raw = {**base, "rod": {"nodes": n, **extra.pop("rod", {})}}
    raw["time"] = {**base["time"], "integrator": integrator, "dt": dt, **extra.pop("time", {})}
    return validate({**raw, **extra})


def row(scene, method, cfg, heads, ref, seed=False):
    wall, res = timed(lambda: run(cfg), 1, time.process_time)
    s = res["summary"]
    errs = [abs(s[k] / ref[k] - 1) if np.isfinite(s.get(k, np.nan)) else np.inf for k in heads]
    return {
        "scene": scene,
        "method": method,
        "N": cfg["rod"]["nodes"],
        "dt": cfg["time"]["dt"],
        "rtol": cfg["time"]["rtol"],
        "cpu_s": wall,
        "error": max(errs),
        "estimate": s.get("headline_rel_error", np.nan),
        "status": s["status"],
        "seed_scheme": seed,
        "chosen": s.get("accuracy_plan", ""),
    }


def static_rows(quick):
    ex = clamped_first_mode(0.9).mid_height
    rows = []
    for scheme in ("second-order", "seed"):
        for n in (21, 41, 81, 161) if quick else (21, 41, 81, 161, 321):
            cfg = validate({"rod": {"nodes": n, "clamp": scheme}, "clamped": {"end_distance": 0.9}})
            wall, res = timed(lambda cfg=cfg: simulate(cfg), 3, time.process_time)
            rows.append(
                {
                    "scene": "elastica",
                    "method": f"clamps={scheme}",
                    "N": n,
                    "dt": 0,
                    "rtol": np.nan,
                    "cpu_s": wall,
                    "error": abs(res["summary"]["mid_height"] / ex - 1),
                    "estimate": np.nan,
                    "status": res["summary"]["status"],
                    "seed_scheme": scheme == "seed",
                }
            )
    for eps in (1e-6,) if quick else (1e-6, 1e-8):
        cfg = validate({"clamped": {"end_distance": 0.9}, "time": {"accuracy": eps}})
        wall, res = timed(lambda cfg=cfg: run(cfg), 3, time.process_time)
        s = res["summary"]
        rows.append(
            {
                "scene": "elastica",
                "method": f"time.accuracy={eps:g}",
                "N": cfg["rod"]["nodes"],
                "dt": 0,
                "rtol": np.nan,
                "cpu_s": wall,
                "error": abs(s["mid_height"] / ex - 1),
                "estimate": s["headline_rel_error"],
                "status": s["status"],
                "seed_scheme": False,
                "chosen": s["accuracy_plan"],
            }
        )
    return rows


def compute_references() -> None:
    """Compute the references (see :data:`REFERENCES`) and write them."""
    beam = run(config(BEAM, 101, "rk23", 0.05, time={"accuracy": 1e-8}))["summary"]
    ring = run(
        config(RING, 801, "rk23", 0.05, time={"rtol": 1e-9, "atol": 1e-11, "tolerance": 1.0})
    )["summary"]
    rows = [
        {"case": "beam", "key": k, "value": beam[k], "stated_error": beam[f"{k}_error"]}
        for k in ("first_snap_time", "period")
    ]
    rows.append(
        {
            "case": "ring",
            "key": "steady_velocity",
            "value": ring["steady_velocity"],
            "stated_error": ring["steady_velocity_error"],
        }
    )
    onset = _onset(401, 1e-8)
    rows.append(
        {
            "case": "onset",
            "key": "threshold",
            "value": float(onset["threshold"]),
            "stated_error": float(onset["error"]),
        }
    )
    pd.DataFrame(rows).to_csv(REFERENCES, index=False, float_format="%.17g")


def _onset(nodes: int, accuracy: float):
    """The static beam's onset at theta_I = pi/4 (rodsim.boundary, one point)."""
    from rodsim import boundary

    found = boundary(
        validate({**BEAM, "rod": {"nodes": nodes}}),
        along=f"light.theta_I={np.pi / 4!r}",
        curves=["onset"],
        accuracy=accuracy,
    )
    return found.tables["boundary"].iloc[0]


def onset_rows(quick) -> list[dict]:
    """The static onset (rodsim boundary --accuracy, Newton on the augmented system, no time
    step) at each request, against the kept reference."""
    ref = reference("onset")["threshold"]
    rows = []
    for eps in (1e-5,) if quick else (1e-4, 1e-5, 1e-6, 1e-7):
        t0 = time.process_time()
        pt = _onset(101, eps)
        rows.append(
            {
                "scene": "onset",
                "method": f"time.accuracy={eps:g}",
                "N": 101,
                "dt": 0,
                "rtol": np.nan,
                "cpu_s": time.process_time() - t0,
                "error": abs(pt["threshold"] / ref - 1),
                "estimate": pt["error"] / abs(pt["threshold"]),
                "status": pt["status"],
                "seed_scheme": False,
                "chosen": "extrapolated" if pt["extrapolated"] else "",
            }
        )
    return rows


def reference(case: str) -> dict[str, float]:
    """The kept reference headlines of ``case``."""
    df = pd.read_csv(REFERENCES)
    return {r.key: float(r.value) for r in df[df["case"] == case].itertuples()}


def accuracy_rows(scene: str, base: dict, n: int, heads, ref, targets) -> list[dict]:
    """Rows of ``time.accuracy`` requests: rodsim chooses the settings."""
    integ, dt = ("exponential", 0.01) if scene == "beam" else ("rk23", 0.05)
    return [
        row(scene, f"time.accuracy={eps:g}", config(base, n, integ, dt, time={"accuracy": eps}),
            heads, ref)
        for eps in targets
    ]  # fmt: skip


def ring_rows(quick):
    ref = reference("ring")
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
    rows += accuracy_rows("ring", RING, 51, heads, ref, [1e-3] if quick else [1e-3, 1e-4, 1e-5])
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
    ref = reference("beam")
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
    targets = [1e-3] if quick else [1e-3, 1e-4, 1e-5, 1e-6]
    rows += accuracy_rows("beam", BEAM, 101, heads, ref, targets)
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
        for target in TARGETS[scene]:
            ok = g[g["error"] <= target].sort_values("cpu_s")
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
                    "its cpu s": best["cpu_s"] if best is not None else np.nan,
                    "seed scheme s": seed.iloc[0]["cpu_s"] if len(seed) else np.nan,
                }
            )
    return out


def frontier(df: pd.DataFrame) -> list[dict]:
    """Each shipped config: its error, estimate and time, and what dominates it."""
    out = []
    for _, r in df[df["method"].str.startswith("config:")].iterrows():
        g = df[(df["scene"] == r["scene"]) & ~df["method"].str.startswith("config:")]
        dom = g[(g["cpu_s"] < 0.8 * r["cpu_s"]) & (g["error"] < r["error"])]
        out.append(
            {
                "config": r["method"][7:],
                "N": r["N"],
                "error": r["error"],
                "estimate": r["estimate"],
                "cpu s": r["cpu_s"],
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
    ap.add_argument("--references", action="store_true", help="compute the references anew")
    args = ap.parse_args()
    quick = args.quick
    if args.references or not REFERENCES.exists():
        compute_references()
    rows = static_rows(quick) + onset_rows(quick) + ring_rows(quick) + beam_rows(quick)
    df = pd.DataFrame(rows)
    print(df.to_string(index=False))
    write("precision", df.to_dict("records"))
    write("precision-best", cheapest(df))
    write("precision-configs", frontier(df))


if __name__ == "__main__":
    main()
