"""Atomic writes: a directory or a file put in place whole, or not at all.

A run is written into a temporary sibling directory and then swapped into place: with Linux's
``renameat2(RENAME_EXCHANGE)`` the swap is one atomic step, elsewhere two renames, under a
lock on the parent directory, with SIGINT and SIGTERM held until the swap is done.  A crash, a
signal or a full disk while writing leaves the previous run intact
(:func:`write_atomically`); files that appeared in the directory meanwhile are moved into the
new run, not deleted; a writer that finds the target taken by another (:class:`TargetTaken`)
is refused as if it had come second.  A single file is written to a temporary name beside it
and renamed (:func:`write_file_atomically`).  Temporaries are named after the process that
made them, so a later write removes those whose process is gone.  What to write, and whether a
target may be replaced, is :mod:`rodsim.files.outputs`'.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import glob
import os
import re
import shutil
import signal
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rodsim.core.provenance import process_umask
from rodsim.files.markers import OutputError, foreign_entries, is_run_dir

__all__ = [
    "NAME_MAX",
    "TEMP_MARKER",
    "TEMP_SUFFIX_MAX",
    "TargetTaken",
    "fsync_dir",
    "make_parents",
    "parent_locked",
    "pid_alive",
    "remove_created",
    "remove_dead_temporaries",
    "remove_dead_temporary_files",
    "remove_stale_temporaries",
    "write_atomically",
    "write_file_atomically",
]

NAME_MAX = 255


TEMP_SUFFIX_MAX = 40
"""Room a temporary sibling's name needs beyond the name it stands for."""


def fsync_dir(path: Path) -> None:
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


def make_parents(path: Path) -> list[Path]:
    """Create the missing ancestors of ``path``; returns those created, deepest first (to
    remove again if the write fails: a failed run leaves nothing behind)."""
    missing = []
    p = path.parent
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    path.parent.mkdir(parents=True, exist_ok=True)
    return missing


def remove_created(dirs: list[Path]) -> None:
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
    created = make_parents(out)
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
        fsync_dir(tmp)
        with parent_locked(out), _committing(out):
            _recheck(out, may_replace)
            tmp, previous = _swap_in(tmp, out)
            if previous is not None:
                _keep_foreign(previous, out)
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
                tmp = None
            fsync_dir(out.parent)
        created = []
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        remove_created(created)


def _recheck(out: Path, may_replace: Callable[[Path], Any] | None) -> None:
    if may_replace is None or not out.exists():
        return
    try:
        may_replace(out)
    except OutputError as err:
        raise TargetTaken(f"{err} (written there by another run while this one computed)") from None


@contextlib.contextmanager
def parent_locked(out: Path) -> Iterator[None]:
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
        for name in foreign_entries(previous):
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
    created = make_parents(path)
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
        remove_created(created)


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
