"""Trust at the edges: two writers at once, interrupts at the commit, temporaries that
outlive their writer, the Python API's arguments, the directories a user can meet."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

import rodsim
from rodsim.files import markers, writing

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "configs" / "default.yaml"
RODSIM = Path(sys.executable).parent / "rodsim"
QUICK = ["rod.nodes=31", "time.dt=0.05", "time.t_end=8", "light.intensity=3"]


def test_two_commands_into_one_new_directory_keep_one_and_refuse_the_other(tmp_path):
    """Started together into a directory that does not exist yet: one run is kept, the
    other is refused as it would be had it come second (exit 2, the reason, --force)."""
    out = tmp_path / "o"
    procs = [
        subprocess.Popen(
            [str(RODSIM), "run", str(DEFAULT), *QUICK, f"light.theta_I={t}", "-o", str(out)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for t in (0.5, 1.0)
    ]
    done = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    codes = sorted(c for c, _ in done)
    assert codes == [0, 2], done
    loser = next(err for c, err in done if c == 2)
    assert "holds a run of another config" in loser and "--force" in loser
    kept = rodsim.load(out)
    winner = 0.5 if done[0][0] == 0 else 1.0
    assert kept.config["light"]["theta_I"] == winner
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_two_threads_into_one_directory_keep_one_and_refuse_the_other(tmp_path):
    out, got = tmp_path / "o", {}

    def one(theta):
        try:
            got[theta] = rodsim.run(
                DEFAULT,
                {"rod.nodes": 31, "time.dt": 0.05, "time.t_end": 8, "light.intensity": 3,
                 "light.theta_I": theta},
                output=out,
            )  # fmt: skip
        except rodsim.OutputError as err:
            got[theta] = err

    threads = [threading.Thread(target=one, args=(t,)) for t in (0.5, 1.0)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    runs = [v for v in got.values() if isinstance(v, rodsim.Run)]
    refusals = [v for v in got.values() if isinstance(v, rodsim.OutputError)]
    assert len(runs) == len(refusals) == 1, got
    refused = next(v for v in got.values() if isinstance(v, Exception))
    assert "holds a run of another config" in str(refused)
    kept = next(v for v in got.values() if not isinstance(v, Exception))
    assert rodsim.load(out).config["light"]["theta_I"] == kept.config["light"]["theta_I"]


def test_a_write_refused_at_its_swap_leaves_what_was_there(tmp_path):
    out = tmp_path / "r"
    writing.write_atomically(out, {"a.txt": "first\n"})

    def refuse(path):
        raise rodsim.OutputError(f"{path}: not yours")

    with pytest.raises(writing.TargetTaken, match="not yours"):
        writing.write_atomically(out, {"a.txt": "second\n"}, refuse)
    assert (out / "a.txt").read_text() == "first\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_an_interrupt_at_the_commit_finishes_the_write_and_leaves_nothing_hidden(
    tmp_path, monkeypatch
):
    """A SIGINT that lands once the new run is in place: the call returns (with a
    warning), the new run is there and the old one is gone, no .NAME.new-* is left."""
    out = tmp_path / "r"
    marker = {markers.RUN_MARKER: '{"rodsim_run": 2}'}
    writing.write_atomically(out, {"a.txt": "old\n", **marker})
    swap = writing._swap_in

    def swap_then_interrupt(new, target):
        result = swap(new, target)
        os.kill(os.getpid(), signal.SIGINT)  # lands after the swap, before the clean-up
        return result

    monkeypatch.setattr(writing, "_swap_in", swap_then_interrupt)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        writing.write_atomically(out, {"a.txt": "new\n", **marker})
    assert (out / "a.txt").read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]
    assert any("the run is complete and kept" in str(w.message) for w in said)


def test_a_killed_writers_temporary_file_is_removed_by_the_next_write(tmp_path):
    target = tmp_path / "fig.png"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()  # fmt: skip
    left = tmp_path / f".fig.png.tmp-{dead}-abcd1234.png"
    left.write_bytes(b"")  # what a SIGKILL mid-write leaves
    mine = tmp_path / f".fig.png.tmp-{os.getpid()}-abcd1234.png"
    mine.write_bytes(b"")  # a live writer's (this process): kept
    writing.write_file_atomically(target, lambda p: p.write_bytes(b"png"))
    assert target.read_bytes() == b"png" and not left.exists() and mine.exists()


def test_init_on_a_full_disk_leaves_no_empty_config(tmp_path, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        rodsim.init("ring", tmp_path / "ring.yaml")
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    assert rodsim.init("ring", tmp_path / "ring.yaml").read_text().startswith("#")
    with pytest.raises(FileExistsError):
        rodsim.init("ring", tmp_path / "ring.yaml")


def _deep(n):
    d = x = {}
    for _ in range(n):
        x["k"] = {}
        x = x["k"]
    return d


SELF: dict = {}
SELF["a"] = SELF


@pytest.mark.parametrize(
    ("call", "words"),
    [
        (lambda: rodsim.configure(SELF), "holds itself"),
        (lambda: rodsim.configure(_deep(2000)), "nested more than"),
        (lambda: rodsim.configure(DEFAULT, {"rod.nodes": 10**400}), "rod.nodes"),
        (lambda: rodsim.run(DEFAULT, output=5), "output: int 5 given"),
        (lambda: rodsim.run(DEFAULT, progress=3), "progress"),
        (lambda: rodsim.run(DEFAULT, output="x", force="no"), "force"),
        (lambda: rodsim.sweep(DEFAULT, {"light.intensity": [1]}, workers=2.5), "whole number"),
        (lambda: rodsim.sweep(DEFAULT, {"light.intensity": [1]}, workers="2"), "whole number"),
        (lambda: rodsim.sweep(DEFAULT, {"light.intensity": [1]}, max_runs="x"), "max_runs"),
        (lambda: rodsim.sweep(DEFAULT, [1, 2]), "grid: list"),
        (lambda: rodsim.sweep(DEFAULT, {"light.intensity": [1]}, zip_keys=5), "zip_keys"),
        (lambda: rodsim.sweep(DEFAULT, {"light.intensity": [1]}, progress=3), "progress"),
        (lambda: rodsim.onset(DEFAULT, tol="a"), "tol: str"),
        (lambda: rodsim.onset(DEFAULT, scan=True), "scan: bool"),
        (lambda: rodsim.boundary(DEFAULT, along="light.theta_I=0.5", curves=3), "curves"),
        (lambda: rodsim.boundary(DEFAULT, along="light.theta_I=0.5", curves=[]), "none given"),
        (lambda: rodsim.boundary(DEFAULT, along="light.theta_I=nan,0.5"), "[-pi/2, pi/2]"),
        (lambda: rodsim.boundary(DEFAULT, along="light.theta_I=5"), "[-pi/2, pi/2]"),
        (lambda: rodsim.boundary(DEFAULT, along="light.theta_I=linspace(0.3,1.3,10000)"),
         "at most 1000"),
        (lambda: rodsim.boundary(DEFAULT, {"rod.nodes": 20001}, along="light.theta_I=0.5"),
         "memory O(N^2)"),
        (lambda: rodsim.boundary("configs/ring_rolling.yaml",
                                 along="light.intensity=1,2", curves=["onset"]), "one curve"),
        (lambda: rodsim.configure("configs/ring_rolling.yaml",
                                  {"ring.method": "steady", "rod.nodes": 20001}), "at most 4001"),
        (lambda: rodsim.load(3), "directory: int 3 given"),
        (lambda: rodsim.plot(3), "expected a rodsim.Run"),
        (lambda: rodsim.animate(DEFAULT, "a.gif", fps=0), "fps: 0"),
        (lambda: rodsim.init(3), "name: int"),
    ],
)  # fmt: skip
def test_the_python_api_names_a_wrong_argument(call, words):
    with pytest.raises(ValueError) as err:
        call()
    assert words in str(err.value)
    assert isinstance(err.value, (rodsim.ConfigError, ValueError))


def test_numpy_numbers_are_numbers():
    cfg = rodsim.configure(DEFAULT, {"rod.nodes": np.int64(41), "light.intensity": np.float32(3)})
    assert cfg["rod"]["nodes"] == 41 and isinstance(cfg["rod"]["nodes"], int)
    with pytest.raises(rodsim.ConfigError, match="is a boolean"):
        rodsim.configure(DEFAULT, {"rod.nodes": np.True_})


def test_a_killed_sweeps_finished_runs_are_loaded_from_its_runs(tmp_path):
    out = tmp_path / "sw"
    grid = {"light.intensity": [3, 4]}
    over = {"rod.nodes": 31, "time.t_end": 8, "time.dt": 0.05}
    rodsim.sweep(DEFAULT, grid, overrides=over, output=out, progress=False)
    (out / "results.csv").unlink()  # what a sweep killed before its tables leaves
    (out / "events.csv").unlink()
    sw = rodsim.load(out)
    assert len(sw) == 2 and sw.recovered == 2 and "read from runs/" in repr(sw)
    assert sorted(sw.results["light.intensity"]) == [3, 4] and sw.ok
    fig = rodsim.plot(sw)
    assert len(fig.axes[0].lines) == 2


def test_a_tampered_config_is_a_clear_error(tmp_path):
    run = rodsim.run(DEFAULT, {"rod.nodes": 31, "time.t_end": 0.2}, output=tmp_path / "r")
    (run.path / "config.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="holds a list, not a config"):
        repr(rodsim.load(run.path))


def test_a_bad_backend_is_bad_input_and_a_full_stdout_is_said(tmp_path):
    env = {**os.environ, "RODSIM_BACKEND": "bogus"}
    bad = subprocess.run([str(RODSIM), "run", str(DEFAULT), "-o", str(tmp_path / "a")],
                         capture_output=True, text=True, env=env)  # fmt: skip
    assert bad.returncode == 2 and "RODSIM_BACKEND='bogus'" in bad.stderr
    assert not (tmp_path / "a").exists()
    if not Path("/dev/full").exists():
        return
    with open("/dev/full", "w") as full:
        res = subprocess.run([str(RODSIM), "run", str(DEFAULT), *QUICK, "-o", str(tmp_path / "b")],
                             stdout=full, stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert "cannot write the command's output" in res.stderr
    assert rodsim.load(tmp_path / "b").ok  # the run itself was written


def test_a_fine_ring_rolls_as_the_coarse_one_does():
    """N = 10001: the contact moves more than 80 segments in one of rk23's steps, which a
    Newton step bounded by segments alone called a jump (a tumble, status ok); it rolls at
    the coarse mesh's velocity, within the errors the runs state."""
    over = {"light.intensity": 1, "light.theta_I": 0.3}
    coarse = rodsim.run("configs/ring_map.yaml", over).summary_dict()
    fine = rodsim.run("configs/ring_map.yaml", {**over, "rod.nodes": 10001}).summary_dict()
    assert coarse["regime"] == fine["regime"] == "rolling" and fine["status"] == "ok"
    bound = coarse["steady_velocity_error"] + fine["steady_velocity_error"]
    assert abs(fine["steady_velocity"] - coarse["steady_velocity"]) <= bound


def test_a_long_animation_shows_every_kth_frame(tmp_path, monkeypatch):
    from PIL import Image

    from rodsim.plots import run_plots

    run = rodsim.run(
        DEFAULT,
        {"rod.nodes": 21, "time.t_end": 3, "time.dt": 0.05, "output.shape_every": 0.1},
        output=tmp_path / "r",
    )
    times, stride = run_plots.gif_times(run)
    assert stride == 1 and times.size == 31
    monkeypatch.setattr(run_plots, "MAX_GIF_FRAMES", 8)
    times, stride = run_plots.gif_times(run)
    assert stride == 4 and times.size == 8 and times[1] == pytest.approx(0.4)
    out = rodsim.animate(run, tmp_path / "a.gif")
    with Image.open(out) as im:
        assert im.n_frames == 8
