"""Sweeps under signals and contention: workers die with the sweep, SIGTERM is Ctrl-C, one
sweep per directory, state files that a full disk truncated, worker limits, huge sweeps."""

import contextlib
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

BASE = "configs/beam_static.yaml"
SLOW = [
    "time.t_end=20000",
    "light.intensity=10",
    "rod.nodes=31",
    "time.dt=0.05",
    "clamped.stop_when_converged=false",  # a sweep would stop it once its period converged
]
ROOT = Path(__file__).resolve().parents[1]


def sweep_cmd(out, *axes):
    return [sys.executable, "-m", "rodsim", "sweep", BASE, *axes, "-o", str(out)]


def workers_of(pid: int) -> list[int]:
    return sweep_workers(pid)


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_for(cond, timeout=60.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if cond():
            return True
        time.sleep(0.1)
    return False


pytestmark = pytest.mark.skipif(not Path("/proc").exists(), reason="needs /proc")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_workers_die_with_the_sweep(sig, tmp_path):
    out = tmp_path / "sw"
    proc = subprocess.Popen(
        sweep_cmd(out, *SLOW[:1], "light.intensity=10,11", *SLOW[2:]),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert wait_for(lambda: len(workers_of(proc.pid)) == 2), "workers did not start"
    kids = workers_of(proc.pid)
    time.sleep(0.5)
    proc.send_signal(sig)
    proc.wait(timeout=60)
    assert wait_for(lambda: not any(alive(k) for k in kids), timeout=15), "orphaned workers"
    if sig == signal.SIGTERM:  # handled like Ctrl-C: tables written, runs marked not-run
        assert proc.returncode == 128 + signal.SIGTERM
        res = pd.read_csv(out / "results.csv")
        assert list(res["status"]) == ["not-run", "not-run"], res.to_dict("records")
        said = proc.stderr.read().decode()
        assert "interrupted: 0 of 2 runs have a result, 2 not run" in said, said
    assert not list((out / "runs").glob(".*")) or sig == signal.SIGKILL


def test_two_sweeps_cannot_share_a_directory(tmp_path):
    out = tmp_path / "sw"
    first = subprocess.Popen(
        sweep_cmd(out, *SLOW), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        assert wait_for(lambda: len(workers_of(first.pid)) == 1)
        second = subprocess.run(
            sweep_cmd(out, *SLOW), cwd=ROOT, capture_output=True, text=True, timeout=120
        )
        assert second.returncode == 2
        assert "another rodsim sweep is running" in second.stderr
        assert f"pid {first.pid}" in second.stderr and "Traceback" not in second.stderr
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=60)
    assert first.returncode == 130


def test_a_truncated_state_file_means_not_run(tmp_path):
    out = tmp_path / "sw"
    args = ["sweep", BASE, "light.intensity=1,2", "rod.nodes=31", "time.t_end=10"]
    args += ["time.dt=0.05", "-o", str(out)]
    assert CliRunner().invoke(main, args).exit_code == 0
    runs = sorted((out / "runs").iterdir())
    (runs[0] / "meta.json").write_text("")  # what a full disk leaves behind
    (runs[1] / "failed.json").write_text('{"status": "er')
    dry = CliRunner().invoke(main, [*args, "--dry-run"])
    assert dry.exit_code == 0 and "Traceback" not in dry.output
    assert dry.output.count("empty or corrupt") == 1 and " no" in dry.output
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 0, again.output
    assert list(pd.read_csv(out / "results.csv")["status"]) == ["ok", "ok"]


def test_worker_counts(tmp_path):
    args = ["sweep", BASE, "light.intensity=1", "rod.nodes=31", "time.t_end=10"]
    for n in ("0", "-3"):
        r = CliRunner().invoke(main, [*args, "--workers", n, "-o", str(tmp_path / n)])
        assert r.exit_code == 2 and "at least 1" in r.output
        assert not (tmp_path / n).exists()
    r = CliRunner().invoke(main, [*args, "--workers", "64", "-o", str(tmp_path / "64")])
    assert r.exit_code == 0 and "runs at most" in r.output


@pytest.mark.parametrize(
    ("axes", "needle"),
    [
        (["light.intensity=range(0,1e9,1)"], "1e+09 values"),
        (["light.intensity=linspace(0,1,1000)", "light.theta_I=linspace(0,1,1000)"], "1000000"),
    ],
)
def test_huge_sweeps_are_refused_before_anything_is_built(axes, needle, tmp_path):
    t0 = time.process_time()
    r = CliRunner().invoke(main, ["sweep", BASE, *axes, "--dry-run", "-o", str(tmp_path / "s")])
    assert r.exit_code == 2 and needle in r.output and "--max-runs" in r.output
    assert time.process_time() - t0 < 5


def test_max_runs_can_be_raised(tmp_path):
    args = ["sweep", BASE, "light.intensity=linspace(0,1,30)", "--dry-run"]
    assert CliRunner().invoke(main, [*args, "--max-runs", "20"]).exit_code == 2
    r = CliRunner().invoke(main, [*args, "--max-runs", "30", "-o", str(tmp_path / "s")])
    assert r.exit_code == 0 and r.output.count(" no") == 30


def test_an_unreachable_dask_scheduler_is_a_clear_error(tmp_path):
    pytest.importorskip("dask.distributed")
    r = CliRunner().invoke(
        main,
        [
            "sweep",
            BASE,
            "light.intensity=1",
            "--executor",
            "dask",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "-o",
            str(tmp_path / "s"),
        ],
    )
    assert r.exit_code == 2 and "cannot reach a Dask scheduler" in r.output
    assert "Traceback" not in r.output


def test_a_figure_of_the_wrong_scene(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "beam"
    args = ["sweep", BASE, "light.intensity=1", "light.theta_I=0.3", "rod.nodes=31"]
    assert CliRunner().invoke(main, [*args, "time.t_end=10", "-o", str(out)]).exit_code == 0
    r = CliRunner().invoke(
        main, ["figure", "ring-velocity", str(out), "-o", str(tmp_path / "f.png")]
    )
    assert r.exit_code == 2 and "needs a ring sweep" in r.output
    assert not (tmp_path / "f.png").exists()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_long_run_shows_progress_on_a_terminal_and_stops_cleanly(sig, tmp_path):
    import pty

    out = tmp_path / "run"
    master, slave = pty.openpty()
    cmd = [sys.executable, "-m", "rodsim", "run", "configs/default.yaml", "rod.nodes=31"]
    proc = subprocess.Popen(
        [*cmd, "time.t_end=20000", "time.dt=0.05", "-o", str(out)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=slave,
    )
    os.close(slave)
    seen = b""
    deadline = time.time() + 60
    while b"%|" not in seen and time.time() < deadline:
        try:
            seen += os.read(master, 4096)
        except OSError:  # the run ended and closed the terminal
            break
    import threading

    def drain():  # keep reading: a full terminal would block the bar's writes, and the exit
        with contextlib.suppress(OSError):
            while os.read(master, 4096):
                pass

    threading.Thread(target=drain, daemon=True).start()
    time.sleep(0.3)
    proc.send_signal(sig)
    proc.wait(timeout=60)
    os.close(master)
    assert b"%|" in seen  # a tqdm bar on the terminal
    assert proc.returncode == 128 + sig
    assert not out.exists() and not list(tmp_path.glob(".*"))  # nothing half-written


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_onset_search_writes_nothing(sig, tmp_path):
    """A signal that lands in compiled code mid-probe ends the search cleanly: its exit
    code, a word, no traceback, no directory."""
    out = tmp_path / "onset"
    cmd = [sys.executable, "-m", "rodsim", "onset", "configs/default.yaml", "rod.nodes=801"]
    proc = subprocess.Popen(
        [*cmd, "--tol", "1e-9", "-o", str(out)], cwd=ROOT, stderr=subprocess.PIPE
    )
    first = proc.stderr.readline()  # the first probe is done: the search is under way
    time.sleep(0.5)
    proc.send_signal(sig)
    said = first + proc.stderr.read()
    proc.wait(timeout=60)
    assert b"probe Lambda L = " in first, said
    assert proc.returncode == 128 + sig, said
    assert b"interrupted: nothing written" in said and b"Traceback" not in said
    assert not out.exists() and not list(tmp_path.glob(".*"))


def test_ctrl_c_while_starting_exits_130(tmp_path):
    """Ctrl-C before a command handles signals (loading modules and the config) is an
    interruption too: exit 130 and a word, not click's "Aborted!" and exit 1."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "rodsim", "run", "configs/default.yaml", "-o", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    said = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, said
    assert b"interrupted" in said and b"Aborted" not in said and b"Traceback" not in said
    assert not out.exists()


def test_concurrent_runs_into_one_directory_leave_one_complete_run(tmp_path):
    from rodsim.files.markers import is_run_dir

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "rodsim", "run", "configs/beam_static_elastica.yaml"]
    procs = [
        subprocess.Popen(
            [*cmd, f"rod.nodes={n}", "-o", str(out), "--force"],  # each may replace another's
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for n in (31, 41, 51, 61)
    ]
    codes = [p.wait(timeout=120) for p in procs]
    assert codes == [0, 0, 0, 0], [p.stderr.read() for p in procs]
    assert is_run_dir(out) and sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert len(pd.read_csv(out / "shapes.csv")) in (31, 41, 51, 61)


def test_an_interruption_inside_a_c_extension_import_is_an_interruption():
    """Ctrl-C while pandas or numpy initialise surfaces as the ImportError or SystemError it
    caused; the command line finds the interruption in the chain (exit 130), and only there."""
    from rodsim.cli.signals import Terminated, interruption_in

    def caused(inner):
        try:
            try:
                raise inner
            except BaseException as exc:
                raise ImportError('PyCapsule_Import could not import module "pandas"') from exc
        except ImportError as outer:
            return outer

    assert interruption_in(caused(KeyboardInterrupt())) == 130
    assert interruption_in(caused(Terminated(signal.SIGTERM))) == 143
    assert interruption_in(caused(ValueError("a real import error"))) is None
    assert interruption_in(ImportError("no module named nope")) is None


@pytest.mark.parametrize("delay", [0.1, 0.2, 0.3, 0.45, 0.6, 0.8])
def test_ctrl_c_at_any_moment_of_the_start_exits_130(tmp_path, delay):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "rodsim", "run", "configs/default.yaml", "time.t_end=200"]
    cmd += ["-o", str(out)]  # a run of seconds: the last Ctrl-C lands before its end
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    said = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, said
    assert b"Traceback" not in said and not out.exists()
