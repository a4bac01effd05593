"""meta.json's provenance (rodsim.core.provenance): the commit as git tells it, the versions as
importlib.metadata tells them; and a command's quick exit (rodsim.cli.entry)."""

from __future__ import annotations

import importlib.metadata
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rodsim.core import provenance

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("package", ["numpy", "scipy", "pandas", "click", "tqdm"])
def test_a_version_is_the_one_importlib_metadata_gives(package):
    assert provenance.version_of(package) == importlib.metadata.version(package)


def test_an_unknown_package_is_an_error():
    with pytest.raises(importlib.metadata.PackageNotFoundError):
        provenance.version_of("no_such_package_of_rodsim")


@pytest.mark.skipif(shutil.which("git") is None, reason="no git")
def test_the_commit_is_the_one_git_gives():
    asked = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    if asked.returncode != 0:
        pytest.skip("not a git checkout")
    assert provenance.git_commit() == asked.stdout.strip()


def test_no_commit_outside_a_checkout_or_without_git(tmp_path, monkeypatch):
    """A copy of the package outside any checkout, or a PATH without git: no commit, no error."""
    monkeypatch.setenv("PATH", str(tmp_path))  # no git on it
    provenance.git_commit.cache_clear()
    try:
        assert provenance.git_commit() is None
    finally:
        provenance.git_commit.cache_clear()


def command(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rodsim", *args], cwd=ROOT, capture_output=True, text=True, **kw
    )


def test_a_command_exits_with_its_own_status_and_all_its_output(tmp_path):
    ok = command(
        "run",
        "configs/default.yaml",
        "light.intensity=3",
        "time.t_end=8",
        "-o",
        str(tmp_path / "a"),
    )
    assert ok.returncode == 0 and ok.stdout.strip() == str(tmp_path / "a"), ok.stderr
    assert "clamped beam: status ok, regime static" in ok.stderr
    short = command("run", "configs/default.yaml", "time.t_end=0.2", "-o", str(tmp_path / "c"))
    assert short.returncode == 1 and short.stdout.strip() == str(tmp_path / "c"), short.stderr
    assert "status incomplete: no snap and no steady state by t_end = 0.2 tau" in short.stderr
    assert (tmp_path / "c" / "summary.csv").is_file()
    bad = command("run", "configs/default.yaml", "time.dt=-1", "-o", str(tmp_path / "b"))
    assert bad.returncode == 2 and "time.dt" in bad.stderr and "Traceback" not in bad.stderr
    assert not (tmp_path / "b").exists()
    shown = command("show", "configs/default.yaml")
    assert shown.returncode == 0 and "scene: clamped" in shown.stdout


def test_a_profiler_still_writes_its_profile(tmp_path):
    prof = tmp_path / "run.prof"
    done = subprocess.run(
        [sys.executable, "-m", "cProfile", "-o", str(prof), "-m", "rodsim", "show",
         "configs/default.yaml"],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert prof.is_file() and prof.stat().st_size > 0
