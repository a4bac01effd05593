"""Benchmark: answering directly -- the ring's steady wave, and beams that stop when converged.

* ``steady.csv`` -- the ring's steady velocity by Newton on the travelling wave
  (:func:`rodsim.bifurcation.wave_solve.solve_wave`, from the linear theory), CPU time (median of 5,
  this process) and its error against the same wave solved to 1e-13; a whole ``ring.method:
  steady`` run (continuation from theta_I = 0 to where steady rolling ends, stability at every
  point); and the time stepping of the same ring (``ring_rolling.yaml``) for scale.
* ``ring-map.csv`` -- the ring map of ``make figures`` (theta_I = linspace(0.05, 0.6, 12) x
  Lambda = 0.1 ... 5, N = 51) by ``rodsim sweep``, with time stepping (the figure's settings)
  and with ``ring.method=steady``: the sweep's wall time, the summed compute time of its runs
  (``meta.json``), and the largest estimated headline error.
* ``steady-solvers.csv`` -- one branch (Lambda = 1, to its end) with the Newton systems solved
  by the dense Jacobian and by GMRES on Jacobian products, against N: where
  :data:`rodsim.bifurcation.wave_solve.DENSE_JACOBIAN_MAX` sits.
* ``beam-stop.csv`` -- the default config with and without ``clamped.stop_when_converged``:
  equilibrium solves, the period and its change.

Usage: python benchmarks/bench_steady.py
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # as rodsim's runs: CPU time is one thread's

import json  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from common import ROOT, timed, write  # noqa: E402

from rodsim.bifurcation.travelling import WaveModel  # noqa: E402
from rodsim.bifurcation.wave_solve import linear_guess, solve_wave  # noqa: E402
from rodsim.runs.config import load_config, resolve  # noqa: E402
from rodsim.runs.runner import run, simulate  # noqa: E402
from rodsim.scenes.ring_contact import ring_problem  # noqa: E402

warnings.simplefilter("ignore")


def cpu(fn, repeats: int = 5):
    """Median CPU time of this process over ``repeats`` calls, and the last result."""
    return timed(fn, repeats, clock=time.process_time)


def steady_rows() -> list[dict]:
    rows = []
    for theta, lam in ((0.2, 1.0), (0.5, 1.0), (0.2, 5.0)):
        model = WaveModel(ring_problem(101), backend_name="compiled")
        guess = linear_guess(model, theta, lam)
        ref = solve_wave(model, theta, lam, *guess, tol=1e-13)
        before = model.solves
        secs, w = cpu(lambda m=model, g=guess, t=theta, la=lam: solve_wave(m, t, la, *g))
        solves = (model.solves - before) // 5
        rows.append(
            {
                "case": f"Newton on the wave, N=101, theta_I={theta}, Lambda={lam}",
                "cpu_s": secs,
                "rel_error": abs(w.v - ref.v) / abs(ref.v),
                "estimated": w.v_error / abs(w.v),
                "solves": solves,
                "jacobian_products": w.n_products,
            }
        )
    raw = {"scene": "ring", "light": {"theta_I": 0.2, "intensity": 1.0}}
    cfg = resolve({**raw, "ring": {"method": "steady"}}, None, "bench")
    secs, res = cpu(lambda: run(cfg), repeats=3)
    s = res["summary"]
    rows.append(
        {
            "case": "rodsim run, ring.method steady (branch to its end, stability), N=101",
            "cpu_s": secs,
            "rel_error": np.nan,
            "estimated": s["headline_rel_error"],
            "solves": s["solves"],
            "jacobian_products": s["jacobian_products"],
        }
    )
    tcfg = load_config(ROOT / "configs" / "ring_rolling.yaml")
    secs, res = cpu(lambda: run(tcfg), repeats=3)
    s = res["summary"]
    rows.append(
        {
            "case": "rodsim run, ring_rolling.yaml (time, rk23, with its companion), N=101",
            "cpu_s": secs,
            "rel_error": np.nan,
            "estimated": s["headline_rel_error"],
            "solves": s["solves"],
            "jacobian_products": np.nan,
        }
    )
    return rows


MAP_AXES = ["light.theta_I=linspace(0.05,0.6,12)", "light.intensity=0.1,0.3,1,2,3,5"]


def sweep(tmp: Path, name: str, extra: list[str]) -> dict:
    out = tmp / name
    cmd = [str(ROOT / ".venv" / "bin" / "rodsim"), "sweep", "configs/fig_ring.yaml"]
    t0 = time.perf_counter()
    subprocess.run([*cmd, *MAP_AXES, *extra, "-o", str(out)], cwd=ROOT, capture_output=True)
    wall = time.perf_counter() - t0
    compute = sum(json.loads(p.read_text())["wall_time_s"] for p in out.glob("runs/*/meta.json"))
    res = pd.read_csv(out / "results.csv")
    return {
        "wall_s": wall,
        "run_compute_s": compute,
        "runs_ok": int((res["status"] == "ok").sum()),
        "max_estimated_rel_error": float(res["headline_rel_error"].max()),
    }


def map_rows() -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        t = sweep(Path(tmp), "time", ["time.t_end=20", "ring.window=4"])
        s = sweep(Path(tmp), "steady", ["ring.method=steady"])
    rows = [
        {"method": "time stepping (rk23 rtol 1e-4, t_end 20)", **t},
        {"method": "steady wave (Newton, continuation)", **s},
    ]
    rows.append(
        {
            "method": "ratio time / steady",
            "wall_s": t["wall_s"] / s["wall_s"],
            "run_compute_s": t["run_compute_s"] / s["run_compute_s"],
            "runs_ok": np.nan,
            "max_estimated_rel_error": np.nan,
        }
    )
    return rows


def beam_rows() -> list[dict]:
    rows = []
    for stop in (False, True):
        cfg = load_config(
            ROOT / "configs" / "default.yaml", [f"clamped.stop_when_converged={str(stop).lower()}"]
        )
        s = simulate(cfg)["summary"]
        rows.append(
            {
                "run": f"default.yaml, stop_when_converged={stop}",
                "solves": s["solves"],
                "t_final": s["t_final"],
                "period": s["period"],
                "first_snap_time": s["first_snap_time"],
            }
        )
    full, short = rows
    rows.append(
        {
            "run": "ratio / relative change",
            "solves": full["solves"] / short["solves"],
            "t_final": short["t_final"] / full["t_final"],
            "period": abs(short["period"] - full["period"]) / full["period"],
            "first_snap_time": abs(short["first_snap_time"] - full["first_snap_time"]),
        }
    )
    return rows


def solver_rows() -> list[dict]:
    """A branch (theta_I = 0 to where steady rolling ends, 12 targets, Lambda = 1) with its
    Newton and continuation systems solved by the dense Jacobian and by GMRES."""
    from rodsim.bifurcation import travelling
    from rodsim.bifurcation.continuation import follow, start_wave

    targets = [0.0, *np.linspace(0.05, 0.6, 12)]
    rows, keep = [], travelling.DENSE_JACOBIAN_MAX
    for n in (51, 101, 201, 401):
        secs = {}
        for name, limit in (("dense", 10**9), ("gmres", 0)):
            travelling.DENSE_JACOBIAN_MAX = limit
            model = WaveModel(ring_problem(n), backend_name="compiled")
            secs[name], _ = cpu(
                lambda m=model: follow(m, "theta_I", start_wave(m, 0.0, 1.0), targets, to_end=True),
                repeats=3,
            )
        travelling.DENSE_JACOBIAN_MAX = keep
        rows.append(
            {
                "N": n,
                "dense Jacobian cpu_s": secs["dense"],
                "GMRES cpu_s": secs["gmres"],
                "GMRES / dense": secs["gmres"] / secs["dense"],
                "used": "dense" if n - 1 <= keep else "GMRES",
            }
        )
    return rows


def main() -> None:
    for name, make in (
        ("steady", steady_rows),
        ("steady-solvers", solver_rows),
        ("beam-stop", beam_rows),
        ("ring-map", map_rows),
    ):
        rows = make()
        for r in rows:
            print({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
        write(name, rows)


if __name__ == "__main__":
    main()
