"""What a headline's mesh error costs: the default run with its mesh part against the same
run without it, in one process, alternating (``docs/bench/mesh-cost.csv``); and the orders
the estimates assume, measured on the default beam (``docs/bench/mesh-orders.csv``).

The mesh part is the same run on the mesh of half the segments (rodsim.stepping.mesh_error); the
"without" is ``runner.run`` with its mesh part replaced by nothing, which is what a run cost
before the mesh error was estimated.  CPU time of this process, median of the repeats; the
machine and the date are on each row.  Usage: python benchmarks/bench_mesh.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time

from common import ROOT, write

import rodsim
from rodsim.runs import runner


def _without_mesh(cfg, summary, progress=None, extrapolate=False):
    """No coarser mesh: the run's cost before its mesh error was estimated."""
    heads = runner.SCENES[cfg["scene"]].headlines(summary)
    return runner.MeshPart({k: 0.0 for k in heads}, None, [])


COMMAND = """
import sys
from rodsim.runs import runner
if sys.argv[1] == "without":
    def _without(cfg, summary, progress=None, extrapolate=False):
        heads = runner.SCENES[cfg["scene"]].headlines(summary)
        return runner.MeshPart({k: 0.0 for k in heads}, None, [])
    runner.mesh_part = _without
from rodsim.cli.main import main
sys.argv = ["rodsim", "run", "configs/default.yaml", "-o", sys.argv[2], "--force"]
main()
"""
"""``rodsim run configs/default.yaml`` as a whole process, with or without its mesh part."""


def _whole(way: str, out: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", COMMAND, way, out], check=True, capture_output=True, cwd=ROOT
    )
    return time.perf_counter() - t0


def whole_command(reps: int) -> dict:
    """The whole command's wall time with its mesh part and without, alternating."""
    with tempfile.TemporaryDirectory() as tmp:
        _whole("with", f"{tmp}/a")
        _whole("without", f"{tmp}/b")
        a = [_whole("with", f"{tmp}/a") for _ in range(reps)]
        b = [_whole("without", f"{tmp}/b") for _ in range(reps)]
        pairs = [_whole("with", f"{tmp}/a") / _whole("without", f"{tmp}/b") for _ in range(reps)]
    return {
        "figure": "rodsim run configs/default.yaml, the whole command (wall): with its mesh "
        "error / without",
        "with_s": statistics.median(a),
        "without_s": statistics.median(b),
        "ratio": statistics.median(pairs),
        "repeats": reps,
    }


def _cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


ORDER_NODES = (21, 41, 81, 161, 321)


def orders(quick: bool) -> list[dict]:
    """The default beam's headlines on meshes of halving h (rk23 at rtol 1e-8: the time step's
    error 1e-8, well below the differences): each headline's change from the mesh before,
    the ratio of successive changes (4 for ``h^2``), and the same for Richardson's
    extrapolants from each pair (16 for a next term in ``h^4``)."""
    nodes = ORDER_NODES[:4] if quick else ORDER_NODES
    tight = {"time.integrator": "rk23", "time.rtol": 1e-8, "time.atol": 1e-10}
    vals = {}
    for n in nodes:
        cfg = rodsim.configure("configs/default.yaml", {**tight, "rod.nodes": n})
        s = runner.simulate(cfg, frames=False)["summary"]
        vals[n] = {k: s[k] for k in ("first_snap_time", "period")}
    rows = []
    for k in ("first_snap_time", "period"):
        v = [vals[n][k] for n in nodes]
        d = [b - a for a, b in zip(v, v[1:], strict=False)]  # changes from the mesh before
        r = [b + (b - a) / 3.0 for a, b in zip(v, v[1:], strict=False)]  # extrapolants
        dr = [b - a for a, b in zip(r, r[1:], strict=False)]
        for i, n in enumerate(nodes[1:], start=1):
            rows.append(
                {
                    "headline": k,
                    "N": n,
                    "change from N/2": d[i - 1],
                    "ratio of changes": d[i - 2] / d[i - 1] if i >= 2 else float("nan"),
                    "extrapolant's change": dr[i - 2] if i >= 2 else float("nan"),
                    "ratio of its changes": dr[i - 3] / dr[i - 2] if i >= 3 else float("nan"),
                }
            )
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
    rows.insert(0, whole_command(reps))
    print(rows[0], flush=True)
    write("mesh-cost", rows)
    write("mesh-orders", orders(ap.parse_args().quick))


if __name__ == "__main__":
    main()
