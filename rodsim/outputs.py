"""Where rodsim writes, and how (records -> tables -> files).  No numerics here.

rodsim deletes or replaces only what it wrote itself:

* A **run directory** is recognised by its ``meta.json`` (which carries ``"rodsim_run"`` and
  the list of files the run wrote).  ``-o DIR`` may name a new path, an empty directory or an
  existing run directory; anything else is refused before any simulation starts
  (:func:`check_run_dir`).  A run directory that holds files rodsim did not write is refused
  too, rather than having them deleted.
* A run is written into a temporary sibling directory and then swapped into place: with
  Linux's ``renameat2(RENAME_EXCHANGE)`` the swap is one atomic step, elsewhere two renames.
  A crash, a signal or a full disk while writing leaves the previous run intact
  (:func:`write_atomically`).
* A **sweep directory** is recognised by its ``.rodsim-sweep`` marker (or, for sweeps made
  before the marker existed, by ``results.csv`` beside ``runs/``); the marker is also the
  sweep's lock (:func:`open_sweep_dir`), so two sweeps never share a directory.
* Single files (tables, figures) are written to a temporary name in the same directory and
  renamed into place (:func:`write_file_atomically`); a figure refuses to replace a file it
  cannot recognise as its own (:func:`check_file_target`).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import functools
import json
import os
import platform
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "OutputError",
    "RUN_FILES",
    "check_file_target",
    "check_run_dir",
    "check_sweep_dir",
    "is_run_dir",
    "open_sweep_dir",
    "read_json",
    "remove_stale_temporaries",
    "run_files",
    "write_atomically",
    "write_file_atomically",
    "write_run",
]

RUN_FILES = (
    "summary.csv",
    "timeseries.csv",
    "events.csv",
    "shapes.csv",
    "config.yaml",
    "meta.json",
)
"""The files of a run directory (``meta.json`` last: it marks a complete run)."""

DERIVED_RUN_FILES = ("timeseries.png", "shapes.gif", "failed.json")
"""Files rodsim itself may add to a run directory later (plots, a sweep's failure record)."""

SWEEP_MARKER = ".rodsim-sweep"


class OutputError(ValueError):
    """An output path rodsim may not or cannot write (the message names it and says why)."""


def read_json(path: Path) -> dict | None:
    """A JSON object from ``path``; None if it is missing, empty, truncated or not an object."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


def is_run_dir(path: Path) -> bool:
    """True if ``path`` is a directory with a rodsim ``meta.json``, or with a damaged
    ``meta.json`` (a full disk) beside nothing but the files a run writes."""
    meta = read_json(path / "meta.json")
    if meta is not None:
        return "rodsim_run" in meta or "rodsim_version" in meta
    if not (path / "meta.json").is_file():
        return False
    known = set(RUN_FILES) | set(DERIVED_RUN_FILES)
    return all(p.name in known for p in path.iterdir())


def _foreign_entries(path: Path) -> list[str]:
    """Entries of a run directory that rodsim did not write."""
    meta = read_json(path / "meta.json") or {}
    own = set(meta.get("files", RUN_FILES)) | set(RUN_FILES) | set(DERIVED_RUN_FILES)
    return sorted(p.name for p in path.iterdir() if p.name not in own)


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_writable_parent(path: Path) -> None:
    """The nearest existing ancestor of ``path`` must be a directory we can create files in."""
    anc = _nearest_existing(path.parent)
    if not anc.is_dir():
        raise OutputError(f"{path}: {anc} is a file, not a directory")
    try:
        probe = tempfile.mkdtemp(prefix=".rodsim-probe-", dir=anc)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write in {anc} ({exc.strerror})") from None
    os.rmdir(probe)


def _check_not_cwd(path: Path) -> None:
    cwd = Path.cwd().resolve()
    if path == cwd or path in cwd.parents:
        raise OutputError(
            f"{path}: is the current directory or contains it; give a new directory, e.g. "
            f"-o {path / 'run'}"
        )


def check_run_dir(path: Path) -> Path:
    """Check that a run may be written to ``path``, before anything is computed.

    Returns the resolved path.  Raises :class:`OutputError` for a file, a path below a file,
    an unwritable place, the current directory, or an existing directory that is not empty
    and not a rodsim run directory (or holds files rodsim did not write).
    """
    path = Path(path).expanduser().resolve()
    _check_not_cwd(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{path}: exists and is a file, not a run directory")
        entries = list(path.iterdir())
        if entries and not is_run_dir(path):
            names = ", ".join(sorted(p.name for p in entries)[:3])
            raise OutputError(
                f"{path}: exists and is not a rodsim run directory (it holds {len(entries)} "
                f"entries: {names}{', ...' if len(entries) > 3 else ''}); rodsim only replaces "
                "its own runs: choose a new or empty directory"
            )
        if entries:
            foreign = _foreign_entries(path)
            if foreign:
                raise OutputError(
                    f"{path}: this run directory holds files rodsim did not write "
                    f"({', '.join(foreign[:3])}); move them, or choose another directory"
                )
    _check_writable_parent(path)
    return path


def check_sweep_dir(path: Path) -> Path:
    """Like :func:`check_run_dir` for a sweep directory (resumed if it is one already)."""
    path = Path(path).expanduser().resolve()
    _check_not_cwd(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{path}: exists and is a file, not a sweep directory")
        entries = list(path.iterdir())
        legacy = (path / "results.csv").is_file() and (path / "runs").is_dir()
        if entries and not ((path / SWEEP_MARKER).is_file() or legacy):
            raise OutputError(
                f"{path}: exists and is not a rodsim sweep directory (no {SWEEP_MARKER}); "
                "choose a new or empty directory"
            )
    _check_writable_parent(path)
    return path


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux ``renameat2``); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
    renameat2.argtypes += [ctypes.c_uint]
    rc = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def write_atomically(out: Path, files: dict[str, str]) -> None:
    """Write ``files`` (name -> text) as the directory ``out``, replacing a previous run.

    The files go to a temporary sibling of ``out`` (fsynced, the last one last), which is then
    swapped with ``out``; the previous run is deleted only after the swap.  On any error the
    temporary directory is removed and ``out`` is as it was.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    tmp.chmod(0o777 & ~_UMASK)  # mkdtemp makes it private; a run is as readable as any file
    try:
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        _fsync_dir(tmp)
        tmp = _swap_in(tmp, out)
        _fsync_dir(out.parent)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _swap_in(new: Path, out: Path) -> Path | None:
    """Put the directory ``new`` at ``out``; returns what is left to delete (the old run)."""
    for _ in range(3):  # another rodsim run may create ``out`` between the test and the rename
        if not out.exists():
            try:
                os.rename(new, out)
                return None
            except OSError as exc:
                if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                    raise
                continue
        if out.is_dir() and any(out.iterdir()) and not is_run_dir(out):
            raise OutputError(f"{out}: is no longer a rodsim run directory; not replaced")
        if _exchange(new, out):
            return new  # now holds the previous run
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.rename(out, old / "run")
        os.rename(new, out)
        return old
    raise OutputError(f"{out}: changed while rodsim was writing it; try again")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _umask()
"""The process's umask, read once (files and run directories get the usual permissions)."""


def write_file_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    tmp.chmod(0o666 & ~_UMASK)  # mkstemp makes it private; the table is an ordinary file
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def check_file_target(path: Path, is_ours: Callable[[Path], bool]) -> Path:
    """A file rodsim may write: new, or recognised by ``is_ours`` as rodsim's own."""
    path = Path(path).expanduser().resolve()
    if path.exists():
        if path.is_dir():
            raise OutputError(f"{path}: is a directory; give a file name")
        if not is_ours(path):
            raise OutputError(
                f"{path}: exists and was not written by rodsim; not overwritten (choose "
                "another name or remove it)"
            )
    _check_writable_parent(path)
    return path


_TEMP_MARKS = (".new-", ".old-")


def remove_stale_temporaries(path: Path) -> list[str]:
    """Remove what interrupted writes of rodsim left in ``path`` (``.NAME.new-*`` and
    ``.NAME.old-*`` directories, ``.rodsim-probe-*``); call it only under the sweep lock.
    Returns the names removed."""
    removed = []
    for p in Path(path).glob(".*"):
        ours = p.name.startswith(".rodsim-probe-") or any(m in p.name for m in _TEMP_MARKS)
        if ours and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p.name)
    return removed


@contextlib.contextmanager
def open_sweep_dir(path: Path) -> Iterator[Path]:
    """Create (or reopen) the sweep directory ``path`` and hold its lock while in the block.

    The lock is an ``flock`` on the ``.rodsim-sweep`` marker, released by the kernel even if
    the process is killed.  Raises :class:`OutputError` if another sweep holds it.
    """
    import fcntl

    path = check_sweep_dir(path)
    (path / "runs").mkdir(parents=True, exist_ok=True)
    fh = open(path / SWEEP_MARKER, "a+")  # noqa: SIM115 - held for the whole sweep
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip()
            raise OutputError(
                f"{path}: another rodsim sweep is running in this directory"
                + (f" ({holder})" if holder else "")
                + "; wait for it to finish or use another -o"
            ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}\n")
        fh.flush()
        yield path
    finally:
        fh.close()  # releases the lock


@functools.cache
def _git_commit() -> str | None:
    """The commit of the code this process loaded (asked once: a sweep's worker server asks it
    before it forks the runs)."""
    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parent,
            timeout=5,
        )
        return res.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


EXTRA_TABLES = ("branch", "onset")
"""Tables some results add to a run directory, as ``<name>.csv``: a steady ring's branch
(:mod:`rodsim.steady`), a flapping onset's probes (:mod:`rodsim.onset`)."""


def run_files(cfg: dict[str, Any], result: dict[str, Any], wall: float) -> dict[str, str]:
    """The text of each file of a run directory (``meta.json`` last)."""
    import numpy as np
    import pandas as pd
    import scipy
    import yaml

    import rodsim
    from rodsim.config import flatten

    summary = pd.DataFrame([{**flatten(cfg), **result["summary"]}])
    meta = {
        "rodsim_run": 1,
        "rodsim_version": rodsim.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pandas": pd.__version__,
        "git_commit": _git_commit(),
        "wall_time_s": wall,
        "status": result["summary"]["status"],
        "solver": {
            k: result["summary"][k]
            for k in ("solves", "newton_iterations")
            if k in result["summary"]
        },
        "files": list(RUN_FILES) + [f"{k}.csv" for k in EXTRA_TABLES if k in result],
    }
    extra = {f"{k}.csv": result[k].to_csv(index=False) for k in EXTRA_TABLES if k in result}
    return {
        **extra,
        "summary.csv": summary.to_csv(index=False),
        "timeseries.csv": result["timeseries"].to_csv(index=False),
        "events.csv": result["events"].to_csv(index=False),
        "shapes.csv": result["shapes"].to_csv(index=False),
        "config.yaml": yaml.safe_dump(cfg, sort_keys=True),
        "meta.json": json.dumps(meta, indent=2) + "\n",
    }


def write_steady_runs(outs: list[Path], cfgs: list[dict[str, Any]]) -> None:
    """Solve steady rings of one branch together (:func:`rodsim.steady.solve_branch`) and
    write each run atomically; a run's ``wall_time_s`` is its share of the branch's."""
    import time

    from rodsim.steady import solve_branch

    t0 = time.perf_counter()
    results = solve_branch(cfgs)
    wall = (time.perf_counter() - t0) / len(cfgs)
    for out, cfg, result in zip(outs, cfgs, results, strict=True):
        write_atomically(out, run_files(cfg, result, wall))


def write_run(out: Path, cfg: dict[str, Any], progress: Callable | None = None) -> dict[str, Any]:
    """Run ``cfg`` and write its outputs atomically into ``out``; returns the runner's result.

    ``progress(t, t_end)``, if given, is called as the simulation advances.
    """
    import time

    from rodsim.runner import run as run_config

    t0 = time.perf_counter()
    result = run_config(cfg, progress=progress)
    wall = time.perf_counter() - t0
    write_atomically(out, run_files(cfg, result, wall))
    return result
