"""What a headline's mesh error costs: the default run with its mesh part against the same
run without it, in one process, alternating (``docs/bench/mesh-cost.csv``); and the orders
the estimates assume, measured on the default beam (``docs/bench/mesh-orders.csv``).

The mesh part is the same run on the mesh of half the segments (rodsim.mesh_error); the
"without" is ``runner.run`` with its mesh part replaced by nothing, which is what a run cost
before the mesh error was estimated.  CPU time of this process, median of the repeats; the
machine and the date are on each row.  Usage: python benchmarks/bench_mesh.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import time

from common import write

import rodsim
from rodsim import runner


def _without_mesh(cfg, summary, progress=None, extrapolate=False):
    """No coarser mesh: the run's cost before its mesh error was estimated."""
    heads = runner.SCENES[cfg["scene"]].headlines(summary)
    return runner.MeshPart({k: 0.0 for k in heads}, None, [])


def _cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


ORDER_NODES = (21, 41, 81, 161, 321)


def orders(quick: bool) -> list[dict]:
    """The default beam's headlines on meshes of halving h (rk23 at rtol 1e-8: the time step's
    error 1e-8, well below the differences), the ratios of their successive differences
    (4 for ``h^2``), and Richardson's extrapolants from each pair (how fast they converge
    is the order of the next term)."""
    nodes = ORDER_NODES[:3] if quick else ORDER_NODES
    tight = {"time.integrator": "rk23", "time.rtol": 1e-8, "time.atol": 1e-10}
    vals = {}
    for n in nodes:
        cfg = rodsim.configure("configs/default.yaml", {**tight, "rod.nodes": n})
        s = runner.simulate(cfg, frames=False)["summary"]
        vals[n] = (s["first_snap_time"], s["period"])
    rows = []
    for i, n in enumerate(nodes):
        row = {"N": n}
        for j, k in enumerate(("first_snap_time", "period")):
            row[k] = vals[n][j]
            if i >= 1:
                d = vals[n][j] - vals[nodes[i - 1]][j]
                row[f"{k} extrapolated"] = vals[n][j] + d / 3.0
            if i >= 2:
                prev = vals[nodes[i - 1]][j] - vals[nodes[i - 2]][j]
                row[f"{k} ratio"] = prev / (vals[n][j] - vals[nodes[i - 1]][j])
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    reps = 3 if ap.parse_args().quick else 7
    rows = []
    for name in ("default", "ring_rolling"):
        cfg = rodsim.configure(f"configs/{name}.yaml")
        real = runner.mesh_part
        with_mesh, without = [], []
        runner.run(cfg, frames=False)  # warm
        for _ in range(reps):
            with_mesh.append(_cpu(lambda cfg=cfg: runner.run(cfg, frames=False)))
            runner.mesh_part = _without_mesh
            try:
                without.append(_cpu(lambda cfg=cfg: runner.run(cfg, frames=False)))
            finally:
                runner.mesh_part = real
        a, b = statistics.median(with_mesh), statistics.median(without)
        n = cfg["rod"]["nodes"]
        t = cfg["time"]
        rows.append(
            {
                "figure": f"{name}: a run with its mesh error / without (N = {n}, "
                f"{t['integrator']}, dt = {t['dt']:g})",
                "with_s": a,
                "without_s": b,
                "ratio": a / b,
                "repeats": reps,
            }
        )
        print(rows[-1], flush=True)
    write("mesh-cost", rows)
    write("mesh-orders", orders(ap.parse_args().quick))


if __name__ == "__main__":
    main()
