"""Sweeps: expressions, expansion, resume, dry-run, retry-failed, SIGKILL isolation."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner
from conftest import sweep_workers

from rodsim.cli.main import main
from rodsim.sweeps.grid import SweepError, expand, parse_axis

BASE = "configs/beam_static.yaml"
FAST = ["rod.nodes=31", "time.t_end=10", "time.dt=0.05"]


def test_parse_axis_forms():
    assert parse_axis("a.b=1,2.5,x") == ("a.b", [1, 2.5, "x"])
    assert parse_axis("k=range(0,1,0.25)") == ("k", [0.0, 0.25, 0.5, 0.75])
    assert parse_axis("n=range(31,52,10)") == ("n", [31, 41, 51])
    assert parse_axis("k=linspace(0,1,3)") == ("k", [0.0, 0.5, 1.0])
    for bad, msg in [
        ("k", "KEY="),
        ("k=range(1)", "range takes"),
        ("k=linspace(0,1,0)", "n"),
        ("k=range(0,1,0)", "step"),
        ("k=1,,2", "empty"),
        ("k=foo(1,2)", "parse"),
        ("k=range(0,x,1)", "not a number"),
        ("k=range(2,1,1)", "no values"),
    ]:
        with pytest.raises(SweepError, match=msg):
            parse_axis(bad)


def test_expand_product_and_zip():
    keys, pts = expand(["a=1,2", "b=x,y,z"])
    assert keys == ["a", "b"] and len(pts) == 6 and pts[0] == {"a": 1, "b": "x"}
    assert pts[1] == {"a": 1, "b": "y"}  # first axis slowest
    keys, pts = expand(["a=1,2", "b=x,y", "c=0,1"], zip_keys=["a", "b"])
    assert pts == [
        {"a": 1, "b": "x", "c": 0},
        {"a": 1, "b": "x", "c": 1},
        {"a": 2, "b": "y", "c": 0},
        {"a": 2, "b": "y", "c": 1},
    ]
    with pytest.raises(SweepError, match="equal lengths"):
        expand(["a=1,2", "b=x"], zip_keys=["a", "b"])


def invoke(*args):
    return CliRunner().invoke(main, ["sweep", *args])


def test_sweep_resume_dry_run_and_identical_tables(tmp_path):
    out = tmp_path / "sw"
    args = [BASE, "light.intensity=2,-3", *FAST, "-o", str(out)]
    r1 = invoke(*args)
    assert r1.exit_code == 0, r1.output
    res = pd.read_csv(out / "results.csv")
    assert list(res.columns[:4]) == ["run_id", "key", "status", "error"]
    assert list(res["status"]) == ["ok", "ok"] and list(res["light.intensity"]) == [2, -3]
    first = (out / "results.csv").read_bytes()
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/summary.csv")}
    r2 = invoke(*args)  # resume: nothing recomputed, and it says so
    assert r2.exit_code == 0, r2.output
    assert "2 runs, all cached" in r2.output and " ok" not in r2.output
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes
    assert (out / "results.csv").read_bytes() == first
    dry = invoke(*args, "--dry-run")
    assert dry.exit_code == 0 and dry.output.count("yes") == 2
    forced = invoke(*args, "--force")
    assert forced.exit_code == 0
    assert (out / "results.csv").read_bytes() == first  # byte-identical recomputation
    assert {p: p.stat().st_mtime_ns for p in mtimes} != mtimes


def test_failed_run_recorded_then_retried(tmp_path):
    out = tmp_path / "sw"
    # forward Euler at dt = 2.5 diverges on the ring: that run fails, the other finishes
    args = [
        "configs/ring_rolling.yaml",
        "time.dt=0.05,2.5",
        "time.integrator=euler",
        "rod.nodes=31",
        "time.t_end=100",
        "ring.window=10",
        "-o",
        str(out),
    ]
    r = invoke(*args)
    assert r.exit_code == 1
    res = pd.read_csv(out / "results.csv")
    assert list(res["status"]) == ["ok", "failed"]
    again = invoke(*args)  # without --retry-failed the failure is kept, nothing reruns
    assert again.exit_code == 1 and (out / "results.csv").exists()
    retry = invoke(*args, "--retry-failed")
    assert retry.exit_code == 1  # still diverges, but it was rerun
    assert "run 1" in (retry.stderr if hasattr(retry, "stderr") else retry.output)


def test_bad_sweep_input_exit_2(tmp_path):
    out = tmp_path / "sw"
    for args, msg in [
        ([BASE, "rod.nodes=range(1,2,0)"], "step"),
        ([BASE, "rod.nodes=5,61"], "rod.nodes"),
        ([BASE], "at least one"),
        ([BASE, "light.intensity=1,2", "--zip", "rod.nodes"], "not a swept key"),
    ]:
        r = invoke(*args, "-o", str(out))
        assert r.exit_code == 2 and msg in r.output and "Traceback" not in r.output
        assert not out.exists()


# a run long enough to be still running when three short ones have finished, and short enough
# to be recomputed by the rerun (the compiled backend is about 20x faster per step)
LONG = 1000 if os.environ.get("RODSIM_BACKEND") == "numpy" else 5000


@pytest.mark.skipif(not Path("/proc").exists(), reason="needs /proc")
def test_sigkill_costs_only_that_run(tmp_path):
    out = tmp_path / "sw"
    # run 0 is slow (long flapping run); runs 1-3 are quick
    cmd = [
        sys.executable,
        "-m",
        "rodsim.cli.main",
        "sweep",
        BASE,
        "--zip",
        "time.t_end,light.intensity",
        f"time.t_end={LONG},10,10,10",
        "light.intensity=5,1,2,3",
        "rod.nodes=31",
        "time.dt=0.05",
        "clamped.stop_when_converged=false",  # keep the long run long
        "--workers",
        "2",
        "-o",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    killed = False
    while time.time() < deadline and proc.poll() is None:
        done = len(list((out / "runs").glob("*/meta.json"))) if (out / "runs").exists() else 0
        if done >= 3:
            for pid in sweep_workers(proc.pid):
                os.kill(pid, signal.SIGKILL)
                killed = True
            if killed:
                break
        time.sleep(0.2)
    assert killed
    proc.wait(timeout=60)
    assert proc.returncode == 1
    res = pd.read_csv(out / "results.csv")
    assert list(res["status"]) == ["killed", "ok", "ok", "ok"]
    assert "signal 9" in res.loc[0, "error"]
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/summary.csv")}
    # rerun the same sweep: only the killed run is computed
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert list(pd.read_csv(out / "results.csv")["status"]) == ["ok"] * 4
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes


def test_dask_executor_gives_the_same_results(tmp_path):
    pytest.importorskip("dask.distributed")
    args = [BASE, "light.intensity=2,-3", *FAST]
    local = invoke(*args, "-o", str(tmp_path / "local"))
    dask = invoke(*args, "--executor", "dask", "--workers", "2", "-o", str(tmp_path / "dask"))
    assert local.exit_code == 0 and dask.exit_code == 0, dask.output
    assert (tmp_path / "local" / "results.csv").read_bytes() == (
        tmp_path / "dask" / "results.csv"
    ).read_bytes()


def test_ctrl_c_leaves_a_consistent_resumable_state(tmp_path):
    out = tmp_path / "sw"
    cmd = [
        sys.executable,
        "-m",
        "rodsim.cli.main",
        "sweep",
        BASE,
        "--zip",
        "time.t_end,light.intensity",
        "time.t_end=10,20000",
        "light.intensity=1,10",
        "rod.nodes=31",
        "time.dt=0.05",
        "clamped.stop_when_converged=false",  # keep the long run long
        "--workers",
        "1",
        "-o",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline:
        if (out / "runs").exists() and len(list((out / "runs").glob("*/meta.json"))) >= 1:
            break
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    assert proc.returncode == 130
    res = pd.read_csv(out / "results.csv")
    assert list(res["status"]) == ["ok", "not-run"]
    assert not list((out / "runs").glob(".*"))  # no half-written run directory


def test_plots(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "sw"
    assert (
        invoke(
            BASE,
            "light.intensity=8,10",
            "light.theta_I=0.5,0.8",
            "rod.nodes=31",
            "time.t_end=12",
            "time.dt=0.05",
            "output.shape_every=1",
            "-o",
            str(out),
        ).exit_code
        == 0
    )
    runner = CliRunner()
    m = runner.invoke(main, ["plot", str(out), "--map", "light.theta_I", "light.intensity"])
    assert m.exit_code == 0 and (out / "map.png").stat().st_size > 1000
    run_dir = next((out / "runs").iterdir())
    ts = runner.invoke(main, ["plot", str(run_dir)])
    gif = runner.invoke(main, ["plot", str(run_dir), "--gif"])
    assert ts.exit_code == 0 and (run_dir / "timeseries.png").read_bytes()[:4] == b"\x89PNG"
    assert gif.exit_code == 0 and (run_dir / "shapes.gif").read_bytes()[:3] == b"GIF"
    bad = runner.invoke(main, ["plot", str(out), "--map", "nope", "light.intensity"])
    assert bad.exit_code == 2 and "nope" in bad.output


def test_dask_executor_with_a_scheduler_address(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1"
    ) as cluster:
        r = invoke(
            BASE,
            "light.intensity=2",
            *FAST,
            "--executor",
            "dask",
            "--scheduler",
            cluster.scheduler_address,
            "-o",
            str(tmp_path / "d"),
        )
    assert r.exit_code == 0, r.output
    assert list(pd.read_csv(tmp_path / "d" / "results.csv")["status"]) == ["ok"]


def test_a_script_without_a_main_guard_runs_its_sweep_once(tmp_path):
    """The workers are started without the caller's script: its top level (here a print and
    the sweep itself) runs once, not once more in each worker, and needs no guard."""
    script = tmp_path / "noguard.py"
    script.write_text(
        "import rodsim\n"
        "print('top level')\n"
        f"sw = rodsim.sweep({str(Path('configs/default.yaml').resolve())!r}, "
        "{'light.intensity': [3, 4]}, overrides={'rod.nodes': 31, 'time.t_end': 8, "
        f"'time.dt': 0.05}}, output={str(tmp_path / 'sw')!r}, progress=False)\n"
        "print(sw.ok, len(sw))\n"
    )
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == ["top level", "True 2"], res.stdout + res.stderr
