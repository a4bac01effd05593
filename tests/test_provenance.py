"""meta.json's provenance read from files (rodsim.core.provenance): the commit as git tells it, the
versions as importlib.metadata tells them; and a command's quick exit (rodsim.cli.entry)."""

from __future__ import annotations

import importlib.metadata
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rodsim.core import provenance

ROOT = Path(__file__).resolve().parents[1]
SHA = "0123456789abcdef0123456789abcdef01234567"
OTHER = "89abcdef0123456789abcdef0123456789abcdef"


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


def make_git(path: Path, head: str, loose: dict | None = None, packed: str = "") -> Path:
    (path / "refs" / "heads").mkdir(parents=True)
    (path / "HEAD").write_text(head + "\n")
    for ref, sha in (loose or {}).items():
        (path / ref).write_text(sha + "\n")
    if packed:
        (path / "packed-refs").write_text("# pack-refs with: peeled fully-peeled sorted\n" + packed)
    return path


def test_head_from_a_loose_ref_a_packed_ref_and_a_detached_head(tmp_path):
    loose = make_git(tmp_path / "a", "ref: refs/heads/main", {"refs/heads/main": SHA})
    assert provenance.read_head(loose) == SHA
    packed = make_git(
        tmp_path / "b",
        "ref: refs/heads/main",
        packed=f"{OTHER} refs/heads/dev\n{SHA} refs/heads/main\n",
    )
    assert provenance.read_head(packed) == SHA
    assert provenance.read_head(make_git(tmp_path / "c", OTHER)) == OTHER
    # a branch with no commit yet, or a ref store git keeps elsewhere (reftable): unknown
    assert provenance.read_head(make_git(tmp_path / "d", "ref: refs/heads/none")) is None
    assert provenance.read_head(make_git(tmp_path / "e", "ref: refs/heads/.invalid")) is None


def test_a_worktree_reads_its_refs_from_the_common_directory(tmp_path):
    common = make_git(tmp_path / "repo" / ".git", SHA, {"refs/heads/feature": OTHER})
    own = tmp_path / "repo" / ".git" / "worktrees" / "wt"
    own.mkdir(parents=True)
    (own / "HEAD").write_text("ref: refs/heads/feature\n")
    (own / "commondir").write_text("../..\n")
    checkout = tmp_path / "wt"
    (checkout / "src").mkdir(parents=True)
    (checkout / ".git").write_text(f"gitdir: {own}\n")
    git = provenance._git_dir(checkout / "src")
    assert git == own.resolve()
    assert provenance.read_head(git) == OTHER
    assert provenance._common_dir(git) == common.resolve()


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
