"""Where rodsim writes, and how (records -> tables -> files).  No numerics here, and no runs:
:mod:`rodsim.files.jobs` runs a config and hands its result to :func:`run_files`.

rodsim deletes or replaces only what it wrote itself, and recognises what it wrote by the
markers it writes, never by file names:

* A **run directory** holds a ``.rodsim-run`` marker (JSON: the format version and the run's
  config key, :func:`rodsim.runs.config.config_key`); its ``meta.json`` carries the same (runs
  written before the marker existed are recognised by ``"rodsim_run"`` in ``meta.json``).
  ``-o DIR`` may name a new path, an empty directory or an existing run directory; anything
  else is refused before any simulation starts (:func:`check_run_dir`).  A run directory that
  holds files rodsim did not write is refused too, rather than having them deleted; one made
  from another config is replaced only when asked (``force``), and one of the same config is
  already computed.
* A run is written into a temporary sibling directory and then swapped into place: with
  Linux's ``renameat2(RENAME_EXCHANGE)`` the swap is one atomic step, elsewhere two renames.
  A crash, a signal or a full disk while writing leaves the previous run intact
  (:func:`write_atomically`).  Files that appeared in the directory while the run computed
  are moved into the new run, not deleted.  Temporaries are named after the process that made
  them, so a later write removes those whose process is gone.
* A **sweep directory** is recognised by its ``.rodsim-sweep`` marker (JSON with the format
  version); the marker is also the sweep's lock (:func:`open_sweep_dir`), so two sweeps never
  share a directory.
* Single files (tables, figures) are written to a temporary name in the same directory and
  renamed into place (:func:`write_file_atomically`); a figure refuses to replace a file it
  cannot recognise as its own (:func:`check_file_target`).
* Every path is checked before anything is computed: names too long for the file system,
  symbolic-link loops and unwritable places are refused with the path and the reason.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import glob
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rodsim.core.provenance import git_commit, process_umask, version_of
from rodsim.core.table import Table
from rodsim.core.version import __version__
from rodsim.files.table_text import csv_chunks, to_csv
from rodsim.runs.config import config_key
from rodsim.runs.validation import flatten

__all__ = [
    "OutputError",
    "TargetTaken",
    "replaceable",
    "RUN_FILES",
    "check_file_target",
    "check_run_dir",
    "check_sweep_dir",
    "is_run_dir",
    "missing_files",
    "open_sweep_dir",
    "pid_alive",
    "read_json",
    "remove_stale_temporaries",
    "read_config_file",
    "run_files",
    "write_atomically",
    "write_file_atomically",
]

SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
"""libyaml's safe dumper where PyYAML has it (the same text as ``yaml.safe_dump``, four times
faster: a sweep writes one config per run), else PyYAML's own."""

SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's safe loader where PyYAML has it, else PyYAML's own: for the ``config.yaml`` rodsim
wrote (eight times faster than ``yaml.safe_load``, and read twice before each run: is the
directory a run of this config?).  A user's config goes through :mod:`rodsim.core.safeyaml`."""


def read_config_file(path: Path) -> Any:
    """The data of a ``config.yaml`` rodsim wrote (:data:`SAFE_LOADER`)."""
    return yaml.load(path.read_text(), Loader=SAFE_LOADER)  # noqa: S506 - a safe loader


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
RUN_MARKER = ".rodsim-run"
FORMAT = 2
"""Format version of the markers and of ``meta.json`` (1: ``meta.json`` only, no key)."""
NAME_MAX = 255
TEMP_SUFFIX_MAX = 40
"""Room a temporary sibling's name needs beyond the name it stands for."""


class OutputError(ValueError):
    """An output path rodsim may not or cannot write (the message names it and says why)."""


def read_json(path: Path) -> dict | None:
    """A JSON object from ``path``; None if it is missing, empty, truncated or not an object."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


def run_marker(path: Path) -> dict | None:
    """What identifies ``path`` as a rodsim run directory: its ``.rodsim-run`` marker, or
    (runs of format 1) its ``meta.json``; None if it is not one."""
    for name in (RUN_MARKER, "meta.json"):
        data = read_json(path / name)
        if data is not None and isinstance(data.get("rodsim_run"), int):
            return data
    return None


def is_run_dir(path: Path) -> bool:
    """True if ``path`` is a directory carrying rodsim's run marker (see :func:`run_marker`)."""
    try:
        return path.is_dir() and run_marker(path) is not None
    except OSError:
        return False


def _foreign_entries(path: Path) -> list[str]:
    """Entries of a run directory that rodsim did not write."""
    meta = read_json(path / "meta.json") or {}
    files = meta.get("files") if isinstance(meta.get("files"), list) else []
    own = {str(f) for f in files} | set(RUN_FILES) | set(DERIVED_RUN_FILES) | {RUN_MARKER}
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
    try:
        cwd = Path.cwd().resolve()
    except OSError:  # the working directory was removed: an absolute path is still fine
        return
    if path == cwd or path in cwd.parents:
        raise OutputError(
            f"{path}: is the current directory or contains it; give a new directory, e.g. "
            f"-o {path / 'run'}"
        )


def _check_names(path: Path) -> None:
    """Each name of ``path`` must fit the file system, with room for rodsim's temporaries."""
    for part in path.parts:
        n = len(os.fsencode(part))
        room = TEMP_SUFFIX_MAX if part == path.name else 0
        if n + room > NAME_MAX:
            raise OutputError(
                f"{path}: the name {part[:40]}... is {n} bytes long; at most "
                f"{NAME_MAX - room} fit here (the file system allows {NAME_MAX})"
            )


def resolve_output(path: Path) -> Path:
    """``path`` made absolute, its links resolved; :class:`OutputError` for a symbolic-link
    loop, a name too long, or a path that cannot be looked at."""
    raw = Path(path).expanduser()
    _check_names(raw.absolute())
    try:
        resolved = raw.resolve()
        resolved.exists()
    except RuntimeError:  # Python < 3.13 reports a link loop so
        raise OutputError(f"{raw}: a loop of symbolic links") from None
    except OSError as exc:
        why = "a loop of symbolic links" if exc.errno == errno.ELOOP else exc.strerror
        raise OutputError(f"{raw}: cannot use this path ({why})") from None
    _check_names(resolved)
    return resolved


def _checked(check: Callable[[Path], Any], path: Path) -> Any:
    """Run a path check, turning the operating system's refusals into :class:`OutputError`."""
    try:
        return check(path)
    except OSError as exc:
        raise OutputError(f"{path}: cannot use this path ({exc.strerror or exc})") from None


@dataclass(frozen=True)
class RunTarget:
    """Where a run will be written, and what is there now.

    ``previous``: ``none`` (a new or empty directory), ``same`` (a run of this very config and
    model: already computed), ``stale`` (a run of this config by another model version, or
    whose files are incomplete: recomputed), ``other`` (a run of another config: replaced
    only with ``force``).  ``status`` is the previous run's status, ``note`` says what
    differs."""

    path: Path
    previous: str = "none"
    status: str | None = None
    note: str = ""


def _config_of(path: Path) -> dict | None:
    try:
        data = read_config_file(path / "config.yaml")
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


def config_differences(old: dict | None, new: dict, most: int = 3) -> str:
    """The keys in which two resolved configs differ, as ``key: old -> new`` (a few)."""
    if old is None:
        return "its config.yaml is missing or unreadable"
    a, b = flatten(old), flatten(new)
    keys = [k for k in sorted(set(a) | set(b)) if a.get(k, "(unset)") != b.get(k, "(unset)")]
    text = "; ".join(f"{k}: {a.get(k, '(unset)')} -> {b.get(k, '(unset)')}" for k in keys[:most])
    return text + (f"; and {len(keys) - most} more" if len(keys) > most else "")


def missing_files(path: Path, meta: dict | None) -> list[str] | None:
    """The files a run directory's ``meta.json`` lists that are not there (None when it
    lists none: a damaged or foreign ``meta.json``)."""
    files = meta.get("files") if meta else None
    if not isinstance(files, list):
        return None
    return [str(f) for f in files if not (path / str(f)).is_file()]


def previous_run(
    path: Path, cfg: dict[str, Any], options: dict[str, Any] | None = None
) -> RunTarget:
    """What the run directory ``path`` holds, compared with the run of ``cfg`` (and the
    command's ``options``, such as the onset's ``--tol``)."""
    marker, meta = run_marker(path) or {}, read_json(path / "meta.json")
    status = meta.get("status") if meta else None
    old_cfg = _config_of(path)
    if old_cfg != cfg:
        return RunTarget(path, "other", status, config_differences(old_cfg, cfg))
    old_options = marker.get("options") or {}
    if old_options != (options or {}):
        return RunTarget(path, "other", status, config_differences(old_options, options or {}))
    if marker.get("config_key") != config_key(cfg):
        return RunTarget(
            path,
            "stale",
            status,
            "made by another model version, or its prescribed table has changed",
        )
    if missing_files(path, meta) != []:
        return RunTarget(path, "stale", status, "some of its files are missing")
    return RunTarget(path, "same", status, "")


def check_run_dir(
    path: Path,
    cfg: dict[str, Any] | None = None,
    force: bool = False,
    options: dict[str, Any] | None = None,
) -> RunTarget:
    """Check that a run of ``cfg`` may be written to ``path``, before anything is computed.

    Raises :class:`OutputError` for a file, a path below a file, an unwritable place, the
    current directory, a name too long, a link loop, an existing directory that is not empty
    and not a rodsim run directory (or holds files rodsim did not write), or a run of another
    config (unless ``force``).  Returns the resolved path and what it holds
    (:class:`RunTarget`).
    """
    path = resolve_output(path)
    return _checked(lambda p: _check_run_dir(p, cfg, force, options), path)


def _check_not_inside_a_result(path: Path) -> None:
    """A run is not written inside another run's or a sweep's directory (which then holds
    files it did not write, and is refused as a run itself)."""
    for parent in path.parents:
        if is_run_dir(parent):
            raise OutputError(
                f"{path}: inside the rodsim run directory {parent}; give a directory outside it"
            )
        if is_sweep_dir(parent):
            raise OutputError(
                f"{path}: inside the rodsim sweep directory {parent} (its runs are its own, "
                "under runs/); give a directory outside it"
            )


def _check_run_dir(
    path: Path, cfg: dict[str, Any] | None, force: bool, options: dict[str, Any] | None
) -> RunTarget:
    _check_not_cwd(path)
    _check_not_inside_a_result(path)
    if path.is_dir() and os.path.ismount(path):
        raise OutputError(
            f"{path}: is a mount point; rodsim puts its output directory in place whole, "
            f"which a mount point cannot be: give a directory inside it (-o {path / 'run'})"
        )
    target = RunTarget(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{path}: exists and is a file, not a run directory")
        entries = list(path.iterdir())
        if entries and not is_run_dir(path):
            names = ", ".join(sorted(p.name for p in entries)[:3])
            raise OutputError(
                f"{path}: exists and is not a rodsim run directory (it holds {len(entries)} "
                f"{'entry' if len(entries) == 1 else 'entries'}: {names}"
                f"{', ...' if len(entries) > 3 else ''}); rodsim only replaces "
                "its own runs: choose a new or empty directory"
            )
        if entries:
            foreign = _foreign_entries(path)
            if foreign:
                raise OutputError(
                    f"{path}: this run directory holds files rodsim did not write "
                    f"({', '.join(foreign[:3])}); move them, or choose another directory"
                )
            if cfg is not None:
                target = previous_run(path, cfg, options)
        if target.previous == "other" and not force:
            raise OutputError(
                f"{path}: holds a run of another config ({target.note}); give another -o, "
                "or --force to replace it"
            )
    _check_writable_parent(path)
    return target


def check_sweep_dir(path: Path) -> Path:
    """Like :func:`check_run_dir` for a sweep directory (resumed if it is one already)."""
    path = resolve_output(path)
    return _checked(_check_sweep_dir, path)


def is_sweep_dir(path: Path) -> bool:
    """True if ``path`` carries rodsim's sweep marker: ``.rodsim-sweep`` holding the format
    version (``{"rodsim_sweep": N, ...}``), or the ``pid N`` line of format 1 (or nothing, if a
    sweep was killed as it wrote it)."""
    try:
        text = (path / SWEEP_MARKER).read_text()
    except (OSError, UnicodeDecodeError):
        return False
    if not text.strip() or re.fullmatch(r"pid \d+\s*", text):
        return True
    data = read_json(path / SWEEP_MARKER)
    return data is not None and isinstance(data.get("rodsim_sweep"), int)


def _check_sweep_dir(path: Path) -> Path:
    _check_not_cwd(path)
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{path}: exists and is a file, not a sweep directory")
        if any(path.iterdir()) and not is_sweep_dir(path):
            raise OutputError(
                f"{path}: exists and is not a rodsim sweep directory (no {SWEEP_MARKER} "
                "marker); rodsim only adds to its own sweeps: choose a new or empty directory"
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


def _make_parents(path: Path) -> list[Path]:
    """Create the missing ancestors of ``path``; returns those created, deepest first (to
    remove again if the write fails: a failed run leaves nothing behind)."""
    missing = []
    p = path.parent
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    path.parent.mkdir(parents=True, exist_ok=True)
    return missing


def _remove_created(dirs: list[Path]) -> None:
    for d in dirs:
        with contextlib.suppress(OSError):
            d.rmdir()  # only if still empty


def _temp_prefix(name: str, kind: str) -> str:
    """``.NAME.KIND-PID-``: a temporary names the process that made it."""
    return f".{name}.{kind}-{os.getpid()}-"


_TEMP = re.compile(r"^\.(?P<name>.+)\.(?:new|old)-(?P<pid>\d+)-[a-z0-9_]{8}$")
TEMP_MARKER = ".rodsim-temporary"
"""Written first into every temporary directory: what marks it as rodsim's to remove."""


def _make_temp(out: Path, kind: str) -> Path:
    """A temporary sibling of ``out`` (``.NAME.KIND-PID-XXXXXXXX``), marked as rodsim's."""
    tmp = Path(tempfile.mkdtemp(prefix=_temp_prefix(out.name, kind), dir=out.parent))
    (tmp / TEMP_MARKER).touch()
    return tmp


def pid_alive(pid: int) -> bool:
    """True if a process ``pid`` exists (one we may not signal counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def remove_dead_temporaries(parent: Path, name: str) -> list[str]:
    """Remove the temporaries of ``parent / name`` left by rodsim processes that are gone
    (an interrupted write); those of a live process are another run's, and are kept."""
    removed = []
    with contextlib.suppress(OSError):
        for p in parent.glob(f".{glob.escape(name)}.*-*-*"):
            m = _TEMP.match(p.name)
            ours = m and m["name"] == name and (p / TEMP_MARKER).is_file()
            if ours and not pid_alive(int(m["pid"])):
                shutil.rmtree(p, ignore_errors=True)
                removed.append(p.name)
    return removed


class TargetTaken(OutputError):
    """The output directory changed while the run computed: another writer put there what
    this one may not replace (a run of another config, without ``force``).  The refusal the
    run would have had, had it come second; nothing of it is written."""


def write_atomically(
    out: Path, files: dict[str, str], may_replace: Callable[[Path], Any] | None = None
) -> None:
    """Write ``files`` (name -> text) as the directory ``out``, replacing a previous run.

    The files go to a temporary sibling of ``out`` (fsynced, the last one last), which is then
    swapped with ``out``; files that appeared in the previous run directory meanwhile are
    moved into the new one, and the rest of the previous run is deleted after the swap.  On
    any error the temporary directory (and any parent directory made for it) is removed and
    ``out`` is as it was.

    Two writers of one ``out`` take turns (a lock on its parent directory, held for the
    swap), and each checks, just before its swap, that what ``out`` holds then is what it
    may replace: ``may_replace(out)`` (the check the caller made before computing, such as
    :func:`check_run_dir`) raising :class:`OutputError` becomes :class:`TargetTaken`, and
    the later writer is refused as it would have been had it started second.  From the
    swap on, the write is committed: SIGINT and SIGTERM are held until the previous run is
    removed (:func:`_committing`), so that no interrupt leaves a half-removed run behind or
    tells the caller a finished run failed.
    """
    out = Path(out)
    created = _make_parents(out)
    tmp = None
    try:
        remove_dead_temporaries(out.parent, out.name)
        tmp = _make_temp(out, "new")
        tmp.chmod(0o777 & ~_UMASK)  # mkdtemp makes it private; a run is as readable as any file
        for name, text in files.items():
            with open(tmp / name, "w", encoding="utf-8") as fh:
                for piece in [text] if isinstance(text, str) else text:  # or its pieces
                    fh.write(piece)
                fh.flush()
                os.fsync(fh.fileno())
        (tmp / TEMP_MARKER).unlink()  # the run it becomes is not a temporary
        _fsync_dir(tmp)
        with _parent_locked(out), _committing(out):
            _recheck(out, may_replace)
            tmp, previous = _swap_in(tmp, out)
            if previous is not None:
                _keep_foreign(previous, out)
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
                tmp = None
            _fsync_dir(out.parent)
        created = []
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)


def replaceable(
    cfg: dict[str, Any], force: bool, options: dict[str, Any] | None = None
) -> Callable[[Path], Any]:
    """What :func:`write_atomically` checks just before its swap: that ``out`` holds no run
    of another config that came meanwhile, unless ``force`` (the caller's own).  Files a
    user put into the previous run directory while this one computed are no reason to
    refuse: they are moved into the new run (:func:`_keep_foreign`); a directory that is no
    run at all is refused by the swap itself."""

    def check(out: Path) -> None:
        if force or not is_run_dir(out):
            return
        found = previous_run(out, cfg, options)
        if found.previous == "other":
            raise OutputError(
                f"{out}: holds a run of another config ({found.note}); give another -o, "
                "or --force to replace it"
            )

    return check


def _recheck(out: Path, may_replace: Callable[[Path], Any] | None) -> None:
    if may_replace is None or not out.exists():
        return
    try:
        may_replace(out)
    except OutputError as err:
        raise TargetTaken(f"{err} (written there by another run while this one computed)") from None


@contextlib.contextmanager
def _parent_locked(out: Path) -> Iterator[None]:
    """An exclusive lock on the directory that holds ``out`` (``flock`` of the directory
    itself: no lock file is left behind), for two writers of one ``out`` to take turns;
    nothing where directories cannot be locked."""
    try:
        import fcntl  # deferred: POSIX only
    except ImportError:  # pragma: no cover - elsewhere, the recheck alone narrows the race
        yield
        return
    try:
        fd = os.open(out.parent, os.O_RDONLY)
    except OSError:
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def _committing(out: Path) -> Iterator[None]:
    """SIGINT and SIGTERM held while a run is put in place and the previous one removed
    (in the main thread, where Python takes signals).  A SIGINT that came meanwhile is
    spent on nothing: the run it would have stopped has finished, and the caller gets it
    (with a warning); a SIGTERM is delivered again once the write is done."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    handlers = {}
    for s in (signal.SIGINT, signal.SIGTERM):
        handlers[s] = signal.signal(s, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
        if signal.SIGINT in got:
            warnings.warn(
                f"{out}: an interrupt came as the finished run was being put in place; the "
                "run is complete and kept",
                RuntimeWarning,
                stacklevel=4,
            )
        if signal.SIGTERM in got:
            os.kill(os.getpid(), signal.SIGTERM)


def _keep_foreign(previous: Path, out: Path) -> None:
    """Move what is not rodsim's from the previous run directory into the new one (files a
    user put there while the run computed)."""
    with contextlib.suppress(OSError):
        if not previous.is_dir():
            return
        for name in _foreign_entries(previous):
            dest, n = out / name, 1
            while dest.exists():
                dest, n = out / f"{name}.kept-{n}", n + 1
            os.rename(previous / name, dest)


def _swap_in(new: Path, out: Path) -> tuple[Path | None, Path | None]:
    """Put the directory ``new`` at ``out``; returns what is left to delete and, inside it,
    the previous run (None, None if there was none)."""
    for _ in range(3):  # another rodsim run may create ``out`` between the test and the rename
        if not out.exists():
            try:
                os.rename(new, out)
                return None, None
            except OSError as exc:
                if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                    raise
                continue
        if out.is_dir() and any(out.iterdir()) and not is_run_dir(out):
            raise OutputError(f"{out}: is no longer a rodsim run directory; not replaced")
        if _exchange(new, out):
            return new, new  # now holds the previous run
        old = _make_temp(out, "old")
        os.rename(out, old / "run")
        os.rename(new, out)
        return old, old / "run"
    raise OutputError(f"{out}: changed while rodsim was writing it; try again")


_UMASK = process_umask()
"""The process's umask, read once (files and run directories get the usual permissions)."""


_TEMP_FILE = re.compile(r"^\.(?P<name>.+)\.tmp-(?P<pid>\d+)-[a-z0-9_]{8}(?:\.[^.]*)?$")


def remove_dead_temporary_files(parent: Path, name: str) -> list[str]:
    """Remove the temporary files of ``parent / name`` (``.NAME.tmp-PID-XXXXXXXX``) whose
    writer is gone (killed mid-write: a 0-byte figure or table); a live writer's are kept."""
    removed = []
    with contextlib.suppress(OSError):
        for p in parent.glob(f".{glob.escape(name)}.tmp-*"):
            m = _TEMP_FILE.match(p.name)
            if m and m["name"] == name and p.is_file() and not pid_alive(int(m["pid"])):
                p.unlink(missing_ok=True)
                removed.append(p.name)
    return removed


def write_file_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it to ``path``.

    The temporary (``.NAME.tmp-PID-XXXXXXXX``) is removed on any error; one left by a writer
    that was killed is removed by the next write of ``path``."""
    path = Path(path)
    created = _make_parents(path)
    tmp = None
    try:
        remove_dead_temporary_files(path.parent, path.name)
        prefix = f".{path.name}.tmp-{os.getpid()}-"
        fd, name = tempfile.mkstemp(prefix=prefix, suffix=path.suffix, dir=path.parent)
        os.close(fd)
        tmp = Path(name)
        tmp.chmod(0o666 & ~_UMASK)  # mkstemp makes it private; the table is an ordinary file
        write(tmp)
        os.replace(tmp, path)
        created = []
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        _remove_created(created)


def check_file_target(path: Path, is_ours: Callable[[Path], bool]) -> Path:
    """A file rodsim may write: new, or recognised by ``is_ours`` as rodsim's own."""
    path = resolve_output(path)

    def check(path: Path) -> Path:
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

    return _checked(check, path)


_LEGACY_TEMP = re.compile(r"^\..+\.(?:new|old)-[a-z0-9_]{8}$")
"""The temporaries of format 1 (no pid, no marker), removed only under a sweep's lock."""


def remove_stale_temporaries(path: Path) -> list[str]:
    """Remove what interrupted writes of rodsim left in ``path`` (``.NAME.new-*`` and
    ``.NAME.old-*`` directories, ``.rodsim-probe-*``); call it only under the sweep lock.
    Returns the names removed."""
    removed = []
    for p in Path(path).glob(".*"):
        marked = _TEMP.match(p.name) and (p / TEMP_MARKER).is_file()
        ours = p.name.startswith(".rodsim-probe-") or marked or _LEGACY_TEMP.match(p.name)
        if ours and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p.name)
    return removed


def _holder(text: str) -> str:
    try:
        return f"pid {json.loads(text)['pid']}"
    except (ValueError, KeyError, TypeError):
        return text.strip()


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
            holder = _holder(fh.read())
            raise OutputError(
                f"{path}: another rodsim sweep is running in this directory"
                + (f" ({holder})" if holder else "")
                + "; wait for it to finish or use another -o"
            ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(json.dumps({"rodsim_sweep": FORMAT, "pid": os.getpid()}) + "\n")
        fh.flush()
        yield path
    finally:
        fh.close()  # releases the lock


EXTRA_TABLES = ("branch", "onset", "boundary")
"""Tables some results add to a run directory, as ``<name>.csv``: a steady ring's branch
(:mod:`rodsim.bifurcation.steady_ring`), a flapping onset's probes (:mod:`rodsim.runs.snap_onset`),
a
regime boundary's curve points (:mod:`rodsim.bifurcation.regime_boundary`)."""


def run_files(
    cfg: dict[str, Any],
    result: dict[str, Any],
    wall: float,
    options: dict[str, Any] | None = None,
) -> dict[str, str | Iterator[str]]:
    """The text of each file of a run directory (``meta.json`` last), ``shapes.csv`` as its
    pieces (:func:`rodsim.files.table_text.csv_chunks`, made as they are written); ``options``: the
    command's own settings that shaped the result (the onset's search), kept in the marker."""
    row = {**flatten(cfg), **result["summary"]}
    summary = Table.from_records([row], list(row))
    key = config_key(cfg)
    meta = {
        "rodsim_run": FORMAT,
        "config_key": key,
        "rodsim_version": __version__,
        "python": sys.version.split()[0],  # platform.python_version()
        "numpy": np.__version__,
        "scipy": version_of("scipy"),
        "pandas": version_of("pandas"),
        "git_commit": git_commit(),
        "wall_time_s": wall,
        "status": result["summary"]["status"],
        "solver": {
            k: result["summary"][k]
            for k in ("solves", "newton_iterations")
            if k in result["summary"]
        },
        "files": list(RUN_FILES) + [f"{k}.csv" for k in EXTRA_TABLES if k in result],
    }
    if "accuracy" in result:  # what time.accuracy chose (rodsim.runs.accuracy_plan)
        meta["accuracy"] = result["accuracy"]
    extra = {f"{k}.csv": to_csv(result[k]) for k in EXTRA_TABLES if k in result}
    return {
        **extra,
        "summary.csv": summary.to_csv(index=False),
        "timeseries.csv": to_csv(result["timeseries"]),
        "events.csv": to_csv(result["events"]),
        "shapes.csv": csv_chunks(result["shapes"]),  # written as it is made: it may be large
        "config.yaml": yaml.dump(cfg, Dumper=SAFE_DUMPER, sort_keys=True),
        RUN_MARKER: json.dumps(
            {"rodsim_run": FORMAT, "config_key": key, **({"options": options} if options else {})}
        )
        + "\n",
        "meta.json": json.dumps(meta, indent=2) + "\n",
    }
