"""Trust at the edges (issue 20): no empty ``ok``, nothing of a user's overwritten, deleted or
mistaken for a run, a cached result is the result of this input, and every loop is bounded,
every failure named (exit 2 for bad input, no traceback, nothing half-written)."""

import json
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
from rodsim.files import writing

ROOT = Path(__file__).resolve().parents[1]
STATIC = str(ROOT / "configs/beam_static_elastica.yaml")
RING = str(ROOT / "configs/ring_map.yaml")


def cli(*args, input=None):
    return CliRunner().invoke(main, [str(a) for a in args], input=input)


def tree(path: Path) -> dict:
    return {str(p.relative_to(path)): p.read_bytes() for p in path.rglob("*") if p.is_file()}


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture
def no_simulation(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("simulated although the input is refused")

    monkeypatch.setattr("rodsim.runs.runner.simulate", boom)


# -- 2. an answer that was not computed is not ok ------------------------------------------


def test_a_ring_without_a_time_span_runs_long_enough_for_its_velocity(tmp_path):
    cfg = write(
        tmp_path / "ring.yaml",
        "scene: ring\nrod: {nodes: 31}\nlight: {theta_I: 0.2, intensity: 1}\n"
        "time: {integrator: rk23, rtol: 1.0e-3, atol: 1.0e-5, dt: 0.05}\n",
    )
    r = cli("run", cfg, "-o", tmp_path / "r")
    assert r.exit_code == 0, r.output
    s = pd.read_csv(tmp_path / "r" / "summary.csv").iloc[0]
    assert s["time.t_end"] == 30 and s["status"] == "ok" and s["regime"] == "rolling"
    assert s["steady_velocity"] > 0 and "velocity" in r.output


def test_a_ring_without_its_velocity_is_not_ok(tmp_path):
    r = cli("run", RING, "rod.nodes=31", "light.intensity=1", "time.t_end=2", "-o", tmp_path / "r")
    assert r.exit_code == 1
    s = pd.read_csv(tmp_path / "r" / "summary.csv").iloc[0]
    assert s["status"] == "incomplete" and pd.isna(s["steady_velocity"])
    assert "status incomplete" in r.output and "time.t_end" in r.output
    assert "estimated error" not in r.output


def test_a_lit_beam_without_a_time_span_is_refused(tmp_path, no_simulation):
    cfg = write(tmp_path / "b.yaml", "light: {theta_I: pi/4, intensity: 10}\n")
    r = cli("run", cfg, "-o", tmp_path / "r")
    assert r.exit_code == 2 and "time.t_end" in r.output and "light.intensity" in r.output
    assert not (tmp_path / "r").exists()
    r = cli("run", STATIC, "drive=prescribed", "-o", tmp_path / "r")
    assert r.exit_code == 2 and "time.t_end" in r.output


@pytest.mark.parametrize("text", ["{}\n", "", "# nothing\n"])
def test_an_empty_config_is_refused(text, tmp_path, no_simulation):
    r = cli("run", write(tmp_path / "e.yaml", text), "-o", tmp_path / "r")
    assert r.exit_code == 2 and "empty" in r.output and not (tmp_path / "r").exists()


def test_an_ok_run_of_regime_other_says_why(tmp_path):
    r = cli(
        "run",
        ROOT / "configs/default.yaml",
        "rod.nodes=31",
        "light.t_off=4",
        "time.t_end=15",
        "-o",
        tmp_path / "r",
    )
    s = pd.read_csv(tmp_path / "r" / "summary.csv").iloc[0]
    assert s["regime"] == "other", s
    assert f"regime other: {s['reason']}" in r.output


# -- 3. nothing of a user's is overwritten, deleted or mistaken for a run -------------------


def test_a_sweep_never_takes_a_users_results_for_its_own(tmp_path, no_simulation):
    proj = tmp_path / "proj"
    (proj / "runs").mkdir(parents=True)
    write(proj / "results.csv", "subject,score\n")
    write(proj / "events.csv", "mine\n")
    before = tree(proj)
    r = cli("sweep", STATIC, "rod.nodes=41,43", "-o", proj)
    assert r.exit_code == 2 and "not a rodsim sweep directory" in r.output
    assert tree(proj) == before


@pytest.mark.parametrize("meta", ["", "[1, 2]", '{"rodsim_version": "0.1.0"}'])
def test_a_directory_with_a_meta_json_not_ours_is_not_a_run(meta, tmp_path, no_simulation):
    d = tmp_path / "d"
    d.mkdir()
    write(d / "meta.json", meta)
    write(d / "summary.csv", "a,b\n1,2\n")
    before = tree(d)
    r = cli("run", STATIC, "-o", d)
    assert r.exit_code == 2 and "not a rodsim run directory" in r.output
    assert tree(d) == before


def test_a_figure_never_overwrites_a_users_table_or_writes_png_into_svg(tmp_path):
    pytest.importorskip("matplotlib")
    run = tmp_path / "run"
    assert cli("run", STATIC, "rod.nodes=31", "-o", run).exit_code == 0
    data = write(tmp_path / "data.csv", "subject,score\n")
    for target in ("data.svg", "data.pdf", "data.png", "data"):
        r = cli("figure", "beam-regime", run, "-o", tmp_path / target)
        assert r.exit_code == 2, (target, r.output)
        assert not (tmp_path / target).exists() or target == "data"
    assert data.read_text() == "subject,score\n"
    for suffix, magic in ((".pdf", b"%PDF"), (".svg", b"<?xml"), (".png", b"\x89PNG")):
        out = tmp_path / f"ts{suffix}"
        for _ in range(2):  # its own figure it may replace
            assert cli("plot", run, "-o", out).exit_code == 0
        assert out.read_bytes().startswith(magic)
    for bad in ("x.gif", "x.jpeg", "x"):
        r = cli("plot", run, "-o", tmp_path / bad)
        assert r.exit_code == 2 and not (tmp_path / bad).exists()
    r = cli("plot", run, "--gif", "-o", tmp_path / "anim.mp4")
    assert r.exit_code == 2 and "GIF" in r.output


def test_files_that_appear_while_a_run_computes_are_kept(tmp_path, monkeypatch):
    out = tmp_path / "run1"
    assert cli("run", STATIC, "rod.nodes=31", "-o", out).exit_code == 0
    import rodsim.runs.runner

    real = rodsim.runs.runner.simulate

    def user_writes_notes(cfg, *a, **k):
        write(out / "notes.txt", "notes")  # the user, while the run computes
        return real(cfg, *a, **k)

    monkeypatch.setattr(rodsim.runs.runner, "simulate", user_writes_notes)
    r = cli("run", STATIC, "rod.nodes=41", "-o", out, "--force")
    assert r.exit_code == 0, r.output
    assert (out / "notes.txt").read_text() == "notes"
    assert "41" in (out / "config.yaml").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run1"]


def test_a_run_of_another_config_is_replaced_only_with_force(tmp_path, monkeypatch):
    out = tmp_path / "ring"
    assert cli("run", STATIC, "rod.nodes=31", "-o", out).exit_code == 0
    before = tree(out)
    r = cli("run", STATIC, "rod.nodes=41", "-o", out)
    assert r.exit_code == 2 and "rod.nodes: 31 -> 41" in r.output and "--force" in r.output
    assert tree(out) == before
    monkeypatch.setattr("rodsim.runs.runner.simulate", lambda *a, **k: 1 / 0)
    r = cli("run", STATIC, "rod.nodes=31", "-o", out)  # the same config: already computed
    assert r.exit_code == 0 and "already computed" in r.output and str(out) in r.output
    assert tree(out) == before


def test_the_same_config_by_another_model_is_recomputed(tmp_path):
    out = tmp_path / "r"
    assert cli("run", STATIC, "rod.nodes=31", "-o", out).exit_code == 0
    marker = json.loads((out / ".rodsim-run").read_text())
    write(out / ".rodsim-run", json.dumps({**marker, "config_key": "0" * 16}))
    r = cli("run", STATIC, "rod.nodes=31", "-o", out)
    assert r.exit_code == 0 and "recomputed" in r.output
    assert json.loads((out / ".rodsim-run").read_text()) == marker


def test_temporaries_of_a_dead_process_are_removed_and_a_live_ones_kept(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    stale = tmp_path / f".r.new-{dead}-abcd1234"
    live = tmp_path / f".r.new-{os.getpid()}-abcd1234"
    other = tmp_path / f".q.new-{dead}-abcd1234"
    users = tmp_path / f".r.new-{dead}-mine0000"  # named like one, but not marked as ours
    for d in (stale, live, other, users):
        d.mkdir()
        if d != users:
            (d / writing.TEMP_MARKER).touch()
    write(users / "keep.txt", "mine")
    assert cli("run", STATIC, "rod.nodes=31", "-o", tmp_path / "r").exit_code == 0
    assert not stale.exists() and live.exists() and other.exists()
    assert (users / "keep.txt").read_text() == "mine"
    assert not list((tmp_path / "r").glob(".rodsim-temp*"))


def test_a_failed_write_leaves_no_new_parent_directories(tmp_path, monkeypatch):
    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writing.os, "fsync", full)
    r = cli("run", STATIC, "rod.nodes=31", "-o", tmp_path / "a" / "b" / "run")
    assert r.exit_code == 1 and "No space left" in r.output
    assert list(tmp_path.iterdir()) == []


# -- 4. a cached result is the result of this input -----------------------------------------


def _table(path: Path, amplitude: float) -> Path:
    rows = ["t,s,kappa0"] + [
        f"{t},{s},{amplitude * s * (1 - s)}" for t in (0, 5) for s in (0, 0.25, 0.5, 0.75, 1)
    ]
    return write(path, "\n".join(rows) + "\n")


def test_an_edited_table_is_a_new_run(tmp_path):
    _table(tmp_path / "k.csv", 4.0)
    cfg = write(
        tmp_path / "c.yaml",
        "drive: prescribed\nprescribed: {program: table, file: k.csv}\nrod: {nodes: 31}\n"
        "time: {t_end: 1, dt: 0.1}\n",
    )
    sw = tmp_path / "sw"
    assert cli("sweep", cfg, "clamped.end_distance=0.9,0.95", "-o", sw).exit_code == 0
    first = pd.read_csv(sw / "results.csv")
    _table(tmp_path / "k.csv", 8.0)
    r = cli("sweep", cfg, "clamped.end_distance=0.9,0.95", "-o", sw)
    assert r.exit_code == 0 and "all cached" not in r.output
    again = pd.read_csv(sw / "results.csv")
    assert set(again["key"]).isdisjoint(first["key"])


def test_a_sweep_checks_what_its_run_directories_hold(tmp_path):
    sw = tmp_path / "sw"
    assert cli("sweep", STATIC, "rod.nodes=31,41", "-o", sw).exit_code == 0
    res = pd.read_csv(sw / "results.csv")
    a, b = (sw / "runs" / k for k in res["key"])
    # a run of another config put in place of run 0
    (a / "summary.csv").write_bytes((b / "summary.csv").read_bytes())
    (a / "config.yaml").write_bytes((b / "config.yaml").read_bytes())
    (a / ".rodsim-run").write_bytes((b / ".rodsim-run").read_bytes())
    r = cli("sweep", STATIC, "rod.nodes=31,41", "-o", sw)
    assert r.exit_code == 0 and "another config" in r.output, r.output
    assert "31" in (a / "config.yaml").read_text().split("nodes:")[1][:5]
    # a run that lost its meta.json, or its summary.csv, is redone (with and without --force)
    (a / "meta.json").unlink()
    (b / "summary.csv").unlink()
    r = cli("sweep", STATIC, "rod.nodes=31,41", "-o", sw)
    assert r.exit_code == 0, r.output
    assert (a / "meta.json").exists() and (b / "summary.csv").exists()
    (a / "meta.json").unlink()
    assert cli("sweep", STATIC, "rod.nodes=31,41", "-o", sw, "--force").exit_code == 0
    assert (pd.read_csv(sw / "results.csv")["status"] == "ok").all()


# -- 5. ok stays honest outside the usual settings ------------------------------------------


def test_node_shift_contact_at_a_coarse_step_is_not_ok():
    """Node-shift contact jumps at step ends: at dt = 0.05 the rolling locks onto the step
    grid (0.0500 L/tau against 0.0527), which neither the companion at 2 dt nor the windows'
    scatter sees; the jump-time resolution v^2 dt / h does."""
    from rodsim.runs.config import load_config
    from rodsim.runs.runner import run

    over = ["time.t_end=20", "light.theta_I=0.3", "light.intensity=1"]
    over += ["ring.contact=node-shift", "time.integrator=exponential", "time.dt=0.05"]
    s = run(load_config(RING, over))["summary"]
    assert s["status"] != "ok", s
    true = abs(s["steady_velocity"] - 0.0527)
    assert true <= 3 * s["steady_velocity_error"], s


# -- 6. every loop is bounded, every failure named -----------------------------------------


def test_tolerances_below_round_off_are_refused(tmp_path, no_simulation):
    r = cli("run", ROOT / "configs/default.yaml", "clamped.snap_xtol=1e-300", "-o", tmp_path / "r")
    assert r.exit_code == 2 and "clamped.snap_xtol" in r.output
    r = cli("onset", ROOT / "configs/default.yaml", "--tol", "1e-17", "-o", tmp_path / "o")
    assert r.exit_code == 2 and "resolution" in r.output
    assert list(tmp_path.iterdir()) == []


def test_a_bisection_ends_at_the_resolution_of_time():
    """The snap bracket halves until no time lies inside it, whatever the tolerance."""
    from types import SimpleNamespace

    from rodsim.stepping.timeloop import MAX_BISECTIONS, bracket

    probes = []

    class Model:
        def accept(self, *a):
            pass

    class Stepper:
        model = Model()

        def partial(self, state, tau, step):
            probes.append(tau)
            return SimpleNamespace(t=state.t + tau, y=None, eq=None), 0.0

    class Hooks:
        def check(self, end, ref):
            return end.t < 1.0 + 1e-3, None  # the branch ends at t = 1.001

    ctx = SimpleNamespace(
        stepper=Stepper(),
        dt=0.01,
        state=SimpleNamespace(t=1.0, y=None, eq=None),
        check=None,
        log=SimpleNamespace(current=0.0),
        step=SimpleNamespace(dense=True),
    )
    b = bracket(ctx, Hooks(), 0.0)
    assert len(probes) < MAX_BISECTIONS and 1.0 + b.lo < 1.001 <= 1.0 + b.hi
    assert (1.0 + b.hi) - (1.0 + b.lo) <= 2 * 2.3e-16


def test_an_adaptive_ring_that_would_run_for_ever_is_refused(tmp_path, no_simulation):
    r = cli("run", RING, "time.t_end=1e6", "-o", tmp_path / "r")
    assert r.exit_code == 2 and "time.max_steps" in r.output


def test_endless_or_huge_input_is_refused(tmp_path):
    big = b"a: 1\n" * 300_000
    for cmd in (["run", "-"], ["show", "-"]):
        proc = subprocess.run(
            [sys.executable, "-m", "rodsim", *cmd], input=big, capture_output=True, timeout=60
        )
        assert proc.returncode == 2 and b"MiB" in proc.stderr, proc.stderr[-300:]
    r = cli("run", "/dev/zero", "-o", tmp_path / "r")
    assert r.exit_code == 2 and "MiB" in r.output


@pytest.mark.parametrize(
    "axis",
    [
        "light.theta_I=range(-1e308,1e308,1)",
        "light.theta_I=range(0,1,1e-320)",
        "light.theta_I=pi/0,1",
    ],
)
def test_expressions_that_cannot_be_evaluated_are_named(axis, tmp_path, no_simulation):
    r = cli("sweep", STATIC, axis, "-o", tmp_path / "sw")
    assert r.exit_code == 2 and "light.theta_I" in r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)
    r = cli("run", STATIC, "light.theta_I=pi/0", "-o", tmp_path / "r")
    assert r.exit_code == 2 and "not a number" in r.output


def test_output_paths_that_cannot_exist_are_named(tmp_path, no_simulation):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    for target in (tmp_path / "a", tmp_path / "a" / "x", tmp_path / ("x" * 300)):
        for cmd in (["run", STATIC], ["sweep", STATIC, "rod.nodes=31"]):
            r = cli(*cmd, "-o", target)
            assert r.exit_code == 2, (cmd, target, r.output)
            assert r.exception is None or isinstance(r.exception, SystemExit)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b"]


def test_plot_of_a_damaged_run_is_an_error(tmp_path):
    pytest.importorskip("matplotlib")
    run = tmp_path / "run"
    assert cli("run", STATIC, "rod.nodes=31", "-o", run).exit_code == 0
    (run / "events.csv").unlink()
    r = cli("plot", run)
    assert r.exit_code == 2 and "events.csv" in r.output
    (run / "shapes.csv").unlink()
    r = cli("plot", run, "--gif")
    assert r.exit_code == 2 and "shapes.csv" in r.output


def dask_sweep(scheduler: str, out: Path):
    pytest.importorskip("dask.distributed")
    return cli(
        "sweep", STATIC, "rod.nodes=31", "--executor", "dask", "--scheduler", scheduler, "-o", out
    )


def test_a_bad_scheduler_address_is_named(tmp_path):
    r = dask_sweep("not-an-address", tmp_path / "sw")
    assert r.exit_code == 2 and "not-an-address" in r.output
    assert not (tmp_path / "sw").exists()


def test_a_scheduler_address_where_something_else_listens_fails_in_time(tmp_path):
    """An HTTP server accepts the connection and never answers as a scheduler would."""
    import http.server
    import threading

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    server.daemon_threads = True  # the handler of the client's connection waits for ever
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        t0 = time.monotonic()
        r = dask_sweep(f"tcp://127.0.0.1:{server.server_port}", tmp_path / "sw")
        assert r.exit_code == 2 and "cannot reach a Dask scheduler" in r.output
        assert time.monotonic() - t0 < 30
    finally:
        server.shutdown()
        server.server_close()
    assert not (tmp_path / "sw").exists()


def _forkserver_of(pid: int) -> int | None:
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = (d / "cmdline").read_bytes()
        except (OSError, IndexError):
            continue
        if ppid == pid and b"forkserver" in cmd:
            return int(d.name)
    return None


@pytest.mark.skipif(not Path("/proc").exists(), reason="needs /proc")
def test_a_worker_server_killed_mid_sweep(tmp_path):
    """As an out-of-memory killer would: the sweep ends by itself, marks every run, and a
    rerun completes."""
    out = tmp_path / "sw"
    axes = [
        "rod.nodes=31,33,35,37",
        "time.t_end=150",
        "light.intensity=10",
        "clamped.stop_when_converged=false",
    ]
    cmd = [
        sys.executable,
        "-m",
        "rodsim",
        "sweep",
        str(ROOT / "configs/beam_static.yaml"),
        *axes,
        "-o",
        str(out),
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    server = None
    while time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
        server = _forkserver_of(proc.pid)
        if server is not None and sweep_workers(proc.pid):
            break  # runs are under way
    assert server is not None, "no worker server"
    os.kill(server, signal.SIGKILL)
    said = proc.communicate(timeout=240)[1]
    assert proc.returncode == 1, said
    assert b"Traceback" not in said and b"Aborted" not in said
    res = pd.read_csv(out / "results.csv")
    assert len(res) == 4 and set(res["status"]) <= {"ok", "killed", "error"}
    assert (res["status"] != "ok").any(), said
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, timeout=240)
    assert again.returncode == 0, again.stderr
    assert (pd.read_csv(out / "results.csv")["status"] == "ok").all()


@pytest.mark.skipif(not Path("/proc").exists(), reason="needs /proc")
@pytest.mark.parametrize("delay", [0.8, 1.2, 1.6, 2.0])
def test_ctrl_c_while_the_worker_server_starts(delay, tmp_path):
    out = tmp_path / "sw"
    cmd = [sys.executable, "-m", "rodsim", "sweep", STATIC, "rod.nodes=31,41", "-o", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE, start_new_session=True)
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C: the whole process group
    said = proc.communicate(timeout=60)[1]
    assert proc.returncode in (0, 130), said
    assert b"Traceback" not in said and b"KeyboardInterrupt" not in said, said


def test_plot_on_a_read_only_mount_is_an_error(tmp_path):
    """The default target of rodsim plot lies inside the run directory: on a read-only mount it
    cannot be written, which is said (exit 2), not a traceback."""
    pytest.importorskip("matplotlib")
    run = tmp_path / "run"
    assert cli("run", STATIC, "rod.nodes=31", "-o", run).exit_code == 0
    mnt = tmp_path / "ro"
    mnt.mkdir()
    res = subprocess.run(["mount", "--bind", "-o", "ro", str(run), str(mnt)], capture_output=True)
    if res.returncode != 0:
        pytest.skip("cannot bind-mount read-only here")
    try:
        subprocess.run(["mount", "-o", "remount,ro,bind", str(mnt)], capture_output=True)
        r = cli("plot", mnt)
        assert r.exit_code == 2 and "Read-only file system" in r.output, r.output
        assert r.exception is None or isinstance(r.exception, SystemExit)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)
