"""What rodsim writes, and where (records -> tables -> files).  No numerics here, and no runs:
:mod:`rodsim.files.jobs` runs a config and hands its result to :func:`run_files`.

rodsim deletes or replaces only what it wrote itself, and recognises what it wrote by the
markers it writes (:mod:`rodsim.files.markers`), never by file names:

* ``-o DIR`` may name a new path, an empty directory or an existing run directory; anything
  else is refused before any simulation starts (:func:`check_run_dir`).  A run directory that
  holds files rodsim did not write is refused too, rather than having them deleted; one made
  from another config is replaced only when asked (``force``, :func:`replaceable`), and one of
  the same config is already computed.
* A **sweep directory**'s marker is also the sweep's lock (:func:`open_sweep_dir`), so two
  sweeps never share a directory.
* A figure refuses to replace a file it cannot recognise as its own
  (:func:`check_file_target`).
* Every path is checked before anything is computed: names too long for the file system,
  symbolic-link loops and unwritable places are refused with the path and the reason.

A run's files are :func:`run_files`; they are put in place whole by
:mod:`rodsim.files.writing`.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rodsim.core.provenance import git_commit, version_of
from rodsim.core.table import Table
from rodsim.core.version import __version__
from rodsim.files.markers import (
    FORMAT,
    RUN_FILES,
    RUN_MARKER,
    SWEEP_MARKER,
    OutputError,
    foreign_entries,
    is_run_dir,
    is_sweep_dir,
    read_json,
    run_marker,
)
from rodsim.files.table_text import csv_chunks, to_csv
from rodsim.files.writing import NAME_MAX, TEMP_SUFFIX_MAX
from rodsim.runs.config import config_key
from rodsim.runs.validation import flatten

__all__ = [
    "EXTRA_TABLES",
    "RunTarget",
    "SAFE_DUMPER",
    "SAFE_LOADER",
    "check_file_target",
    "check_run_dir",
    "check_sweep_dir",
    "config_differences",
    "missing_files",
    "open_sweep_dir",
    "previous_run",
    "read_config_file",
    "replaceable",
    "resolve_output",
    "run_files",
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
            foreign = foreign_entries(path)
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


EXTRA_TABLES = ("branch", "onset", "boundary", "multipliers", "cycle_branch")
"""Tables some results add to a run directory, as ``<name>.csv``: a steady ring's branch
(:mod:`rodsim.bifurcation.steady_ring`), a flapping onset's probes (:mod:`rodsim.runs.snap_onset`),
a regime boundary's curve points (:mod:`rodsim.bifurcation.regime_boundary`), a cycle's Floquet
multipliers (:mod:`rodsim.bifurcation.cycle`) and a followed cycle's points
(:mod:`rodsim.bifurcation.cycle_branch`)."""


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
