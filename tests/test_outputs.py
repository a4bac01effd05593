"""rodsim deletes or replaces only what it wrote, atomically, and checks -o before computing."""

import errno
import os
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from rodsim.cli.main import main
from rodsim.files import writing

STATIC = "configs/beam_static_elastica.yaml"
QUICK = ["rod.nodes=31"]


def run(*args):
    return CliRunner().invoke(main, ["run", *args])


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if anything is simulated."""

    def boom(*a, **k):
        raise AssertionError("simulated although the output path is unusable")

    monkeypatch.setattr("rodsim.runs.runner.simulate", boom)


def tree(path: Path) -> dict:
    return {str(p.relative_to(path)): p.read_bytes() for p in path.rglob("*") if p.is_file()}


def test_a_users_directory_is_refused_and_left_intact(tmp_path, no_simulation):
    user = tmp_path / "mine"
    (user / "sub").mkdir(parents=True)
    (user / "notes.txt").write_text("precious")
    (user / "sub" / "data.csv").write_text("1,2")
    before = tree(user)
    r = run(STATIC, "-o", str(user))
    assert r.exit_code == 2 and "not a rodsim run directory" in r.output
    assert "Traceback" not in r.output
    assert tree(user) == before


def test_the_parent_of_runs_is_refused(tmp_path):
    base = tmp_path / "outputs"
    assert run(STATIC, *QUICK, "-o", str(base / "a")).exit_code == 0
    before = tree(base)
    r = run(STATIC, *QUICK, "-o", str(base))  # the folder that holds earlier runs
    assert r.exit_code == 2 and "not a rodsim run directory" in r.output
    assert tree(base) == before


def test_the_current_directory_is_refused(tmp_path, monkeypatch, no_simulation):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "keep.txt").write_text("x")
    r = run(str(Path.cwd().parent / "nothing.yaml"), "-o", ".")
    assert r.exit_code == 2  # the missing config is reported first
    cfg = Path(__file__).resolve().parents[1] / STATIC
    r = run(str(cfg), "-o", ".")
    assert r.exit_code == 2 and "current directory" in r.output
    assert (tmp_path / "keep.txt").read_text() == "x"


@pytest.mark.parametrize("kind", ["file", "below-file"])
def test_unusable_output_paths_exit_2_before_computing(kind, tmp_path, no_simulation):
    f = tmp_path / "afile"
    f.write_text("data")
    target = f if kind == "file" else f / "run"
    r = run("configs/default.yaml", "-o", str(target))
    assert r.exit_code == 2 and str(f) in r.output and "Traceback" not in r.output
    assert f.read_text() == "data"


def test_a_run_directory_with_foreign_files_is_not_replaced(tmp_path):
    out = tmp_path / "run"
    assert run(STATIC, *QUICK, "-o", str(out)).exit_code == 0
    (out / "my-notes.txt").write_text("mine")
    r = run(STATIC, *QUICK, "-o", str(out))
    assert r.exit_code == 2 and "my-notes.txt" in r.output
    assert (out / "my-notes.txt").read_text() == "mine"


def test_rerun_replaces_the_run_atomically(tmp_path):
    out = tmp_path / "run"
    assert run(STATIC, *QUICK, "-o", str(out)).exit_code == 0
    meta1 = (out / "meta.json").read_text()
    assert run(STATIC, "rod.nodes=41", "-o", str(out), "--force").exit_code == 0
    assert (out / "meta.json").read_text() != meta1
    assert "41" in (out / "config.yaml").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporaries left


def test_outputs_get_the_usual_permissions(tmp_path):
    """Run directories, tables and figures are as readable as the user's other files (the
    umask), not private like the temporaries they start as."""
    mask = writing._UMASK
    out = tmp_path / "run"
    assert run(STATIC, *QUICK, "-o", str(out)).exit_code == 0
    assert out.stat().st_mode & 0o777 == 0o777 & ~mask
    assert (out / "summary.csv").stat().st_mode & 0o777 == 0o666 & ~mask
    table = tmp_path / "t.csv"
    writing.write_file_atomically(table, lambda p: p.write_text("a\n"))
    assert table.stat().st_mode & 0o777 == 0o666 & ~mask


def test_a_full_disk_mid_write_leaves_the_old_run_intact(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert run(STATIC, *QUICK, "-o", str(out)).exit_code == 0
    before = tree(out)
    real_fsync = os.fsync
    calls = {"n": 0}

    def fsync(fd):
        calls["n"] += 1
        if calls["n"] == 3:  # the third file of the new run hits a full disk
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_fsync(fd)

    monkeypatch.setattr(writing.os, "fsync", fsync)
    r = run(STATIC, "rod.nodes=41", "-o", str(out), "--force")
    assert r.exit_code == 1 and "No space left on device" in r.output
    assert "Traceback" not in r.output
    assert tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def _mount(path: Path, options: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True
    )
    return res.returncode == 0


@pytest.fixture
def small_disk(tmp_path):
    mnt = tmp_path / "disk"
    if not _mount(mnt, "size=96k"):
        pytest.skip("cannot mount a tmpfs here")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_real_full_disk(small_disk):
    out = small_disk / "run"
    # the static beam's tables fit in 96 kB at N = 31 ...
    assert run(STATIC, *QUICK, "-o", str(out)).exit_code == 0
    before = tree(out)
    # ... a long flapping run's do not: the old run must survive the failed replacement
    r = run("configs/default.yaml", "rod.nodes=31", "time.t_end=3", "-o", str(out), "--force")
    assert r.exit_code == 1 and "No space left on device" in r.output, r.output
    assert tree(out) == before
    assert sorted(p.name for p in small_disk.iterdir()) == ["run"]


def test_a_read_only_mount_fails_before_computing(tmp_path, no_simulation):
    mnt = tmp_path / "ro"
    if not _mount(mnt, "ro,size=64k"):
        pytest.skip("cannot mount a tmpfs here")
    try:
        r = run("configs/default.yaml", "-o", str(mnt / "run"))
        assert r.exit_code == 2 and "Read-only file system" in r.output
        s = CliRunner().invoke(main, ["sweep", STATIC, "rod.nodes=31,41", "-o", str(mnt / "sw")])
        assert s.exit_code == 2 and "Read-only file system" in s.output
        assert "Traceback" not in s.output
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_sweep_refuses_a_directory_that_is_not_a_sweep(tmp_path, no_simulation):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "x.txt").write_text("x")
    r = CliRunner().invoke(main, ["sweep", STATIC, "rod.nodes=31,41", "-o", str(user)])
    assert r.exit_code == 2 and "not a rodsim sweep directory" in r.output
    assert [p.name for p in user.iterdir()] == ["x.txt"]


def test_figures_do_not_overwrite_foreign_files(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "run"
    assert run(STATIC, *QUICK, "-o", str(out)).exit_code == 0
    mine = tmp_path / "mine.png"
    mine.write_bytes(b"\x89PNG not rodsim's")
    r = CliRunner().invoke(main, ["plot", str(out), "-o", str(mine)])
    assert r.exit_code == 2 and "not written by rodsim" in r.output
    assert mine.read_bytes() == b"\x89PNG not rodsim's"
    ours = tmp_path / "ours.png"
    for _ in range(2):  # its own figure it may replace
        assert CliRunner().invoke(main, ["plot", str(out), "-o", str(ours)]).exit_code == 0
