"""Benchmark: regime boundaries traced as curves against the searches they replace, measured
in one run.

* The beam's onset at theta_I = pi/4 to 1e-6 relative: ``rodsim.boundary`` (continuation in
  Lambda, then the elastic point by its augmented system) against ``rodsim.onset`` (bisection
  of time-stepping runs, ``tol`` = 1e-6 of the onset): equilibrium solves and wall time.
* The onset curve, 30 points over theta_I in [0.05, 1.5]: ``rodsim.boundary`` (its points
  to 1e-11 by Newton, with their mesh errors from a second curve on a coarser mesh) against
  the time-stepping onset at three of its points (bisected to 1e-6 of the onset), scaled
  to 30.
* The ring's end of rolling, 20 points over Lambda L in [0.01, 50]: the curve against two
  branches of steady waves (``rodsim.steady``) at Lambda L = 1 and 5.

The boundary's wall times are medians of 3 calls (the ring's, and its two branches', of 5);
each time-stepping search is timed once (it takes a minute).  Configs:
``configs/default.yaml`` (N = 41, exponential, dt = 0.01) and ``configs/ring_rolling.yaml``
(N = 51). Writes ``docs/bench/boundary.csv``.
Usage: python benchmarks/bench_boundary.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from common import ROOT, timed, write

import rodsim
from rodsim.bifurcation.regime_boundary import beam_boundary

BEAM = str(ROOT / "configs/default.yaml")
RING = str(ROOT / "configs/ring_rolling.yaml")
BEAM_OVER = {"rod.nodes": 41, "time.dt": 0.01, "time.t_end": 30}


def _wall(fn, repeats: int = 1):
    """Median wall time of ``repeats`` calls, and the last result."""
    return timed(fn, repeats)


def onset_point() -> list[dict]:
    """The onset at pi/4 to 1e-6 relative, both ways."""
    t_b, b = _wall(
        lambda: rodsim.boundary(
            BEAM, BEAM_OVER, along={"light.theta_I": [math.pi / 4]}, curves=["onset"]
        )  # fmt: skip
    )
    row = b.tables["boundary"].iloc[0]
    lam = float(row["threshold"])
    t_o, o = _wall(
        lambda: rodsim.onset(BEAM, BEAM_OVER, tol=1e-6 * lam, max_intensity=1.6 * lam, scan=4)
    )
    solves_b = int(b.summary["solves"])
    solves_o = int(o.summary["solves"])
    what = "onset at theta_I = pi/4 to 1e-6 relative (N = 41)"
    return [
        {"case": what, "figure": "boundary: Lambda", "value": lam, "unit": "1/L"},
        {
            "case": what,
            "figure": "onset (time stepping): Lambda",
            "value": o.headline["onset_intensity"],
            "unit": "1/L",
        },  # fmt: skip
        {
            "case": what,
            "figure": "boundary: linear solves (dense)",
            "value": solves_b,
            "unit": "solves",
        },  # fmt: skip
        {"case": what, "figure": "onset: equilibrium solves", "value": solves_o, "unit": "solves"},
        {
            "case": what,
            "figure": "solves: onset / boundary",
            "value": solves_o / solves_b,
            "unit": "ratio",
        },  # fmt: skip
        {"case": what, "figure": "wall: onset / boundary", "value": t_o / t_b, "unit": "ratio"},
    ]


def onset_curve(quick: bool) -> list[dict]:
    """30 curve points against time-stepping onsets at three of them, scaled to 30."""
    values = list(np.linspace(0.05, 1.5, 30))
    t_b, b = _wall(lambda: rodsim.boundary(BEAM, BEAM_OVER, along={"light.theta_I": values},
                                           curves=["onset"]), 3)  # fmt: skip
    cfg = rodsim.configure(BEAM, BEAM_OVER)
    t_f, _ = _wall(lambda: beam_boundary(cfg, "light.theta_I", values, curves=["onset"],
                                         mesh_error=False), 3)  # fmt: skip
    tb = b.tables["boundary"]
    probes = [0.5, 0.8, 1.1] if not quick else [0.8]
    t_o = 0.0
    for th in probes:
        lam = float(np.interp(th, tb["varied"], tb["threshold"]))
        over = {**BEAM_OVER, "light.theta_I": th}
        t0 = time.perf_counter()
        rodsim.onset(BEAM, over, tol=1e-6 * lam, max_intensity=1.6 * lam, scan=4)
        dt = time.perf_counter() - t0
        t_o += dt
    sweep = t_o / len(probes) * 30
    what = "onset curve, 30 points over theta_I in [0.05, 1.5] (N = 41)"
    return [
        {"case": what, "figure": "boundary: wall", "value": t_b, "unit": "s"},
        {
            "case": what,
            "figure": f"time-stepping onsets: wall (to 1e-6, {len(probes)} of 30 "
            "measured, scaled to 30)",
            "value": sweep,
            "unit": "s",
        },  # fmt: skip
        {
            "case": what,
            "figure": "wall: time stepping / boundary",
            "value": sweep / t_b,
            "unit": "ratio",
        },  # fmt: skip
        {
            "case": what,
            "figure": "the curve alone (no mesh error): wall",
            "value": t_f,
            "unit": "s",
        },  # fmt: skip
        {
            "case": what,
            "figure": "wall: time stepping / the curve alone",
            "value": sweep / t_f,
            "unit": "ratio",
        },  # fmt: skip
        {
            "case": what,
            "figure": "points ok",
            "value": int((tb["status"] == "ok").sum()),
            "unit": "points",
        },  # fmt: skip
    ]


def ring_curve() -> list[dict]:
    """The end-of-rolling curve against two branches, warmed first."""
    from rodsim.bifurcation.ring_boundary import end_of_rolling

    over = {"rod.nodes": 51, "ring.method": "steady"}
    cfg = rodsim.configure(RING, over)
    values = list(np.geomspace(0.01, 50, 20))
    rodsim.steady(RING, {**over, "light.intensity": 2.0})  # load the kernels
    t_c, c = _wall(lambda: end_of_rolling(cfg, "light.intensity", values, 51), 5)
    t_2, _ = _wall(
        lambda: [rodsim.steady(RING, {**over, "light.intensity": v}) for v in (1.0, 5.0)], 5
    )
    t_e, _ = _wall(lambda: rodsim.boundary(cfg, along={"light.intensity": values}), 3)
    what = "ring: end of rolling, 20 points over Lambda L in [0.01, 50] (N = 51)"
    return [
        {"case": what, "figure": "curve: wall", "value": t_c, "unit": "s"},
        {"case": what, "figure": "two branches (rodsim.steady): wall", "value": t_2, "unit": "s"},
        {"case": what, "figure": "curve / two branches", "value": t_c / t_2, "unit": "ratio"},
        {
            "case": what,
            "figure": "wave solves of the curve",
            "value": c.evaluations,
            "unit": "solves",
        },  # fmt: skip
        {
            "case": what,
            "figure": "branches the curve needed",
            "value": c.branches,
            "unit": "branches",
        },  # fmt: skip
        {
            "case": what,
            "figure": "rodsim.boundary (with the mesh error): wall",
            "value": t_e,
            "unit": "s",
        },  # fmt: skip
    ]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    quick = ap.parse_args().quick
    rows = onset_point() + onset_curve(quick) + ring_curve()
    for r in rows:
        print(f"{r['case'][:40]:40s} {r['figure']:60s} {r['value']:12.6g} {r['unit']}")
    write("boundary", rows)


if __name__ == "__main__":
    main()
