"""Build the compiled kernels ahead of time (:mod:`rodsim.kernels.aot`): ``python -m
rodsim.kernels.build``.

Each group of :data:`~rodsim.kernels.signatures.GROUPS` is compiled by numba's ``pycc`` in a
process of its own, two at a time, into ``<build dir>/_kernels_<group>_<digest><ext>``: first
to a temporary file beside it, then renamed, so that a build killed at any moment or two
builds at once never leave a half-written module where the loader looks.  Modules of an older
digest in the build directory (rodsim's own products, by their names) are removed.

Usage: ``python -m rodsim.kernels.build [--jobs N] [--quiet]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from rodsim.kernels import aot
from rodsim.kernels.signatures import ENTRIES, GROUPS, Spec

__all__ = ["build", "build_group", "numba_type"]

_NAMES = {"f8": "float64", "i8": "int64", "b1": "boolean"}


def numba_type(spec: Spec):
    """The numba type of ``spec`` (:mod:`rodsim.kernels.signatures`)."""
    from numba import types  # deferred: numba only where the kernels are built

    if isinstance(spec, tuple):
        return types.Tuple(tuple(numba_type(s) for s in spec))
    if spec in _NAMES:
        return getattr(types, _NAMES[spec])
    dtype = {"I": types.int64, "U": types.uint8}.get(spec[0], types.float64)
    layout = "A" if spec.endswith("a") else "C"
    return types.Array(dtype, int(spec[1]), layout, readonly=spec.endswith("r"))


def build_group(group: str) -> Path:
    """Compile the entry points of ``group`` into its module; returns its path."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending deprecation
        from numba.pycc import CC  # deferred: numba only where the kernels are built

        from rodsim.kernels import jit as kernels  # deferred: numba

    target = aot.module_path(group)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".building-") as tmp:
        cc = CC(aot.module_name(group), source_module=kernels)
        cc.output_dir = tmp
        cc.verbose = False
        for name in GROUPS[group]:
            args, result = ENTRIES[name]
            signature = numba_type(result)(*(numba_type(a) for a in args))
            cc.export(name, signature)(getattr(kernels, name).py_func)
        cc.compile()
        os.replace(Path(tmp) / target.name, target)
    return target


def _remove_stale(directory: Path) -> None:
    """Remove the modules of other digests, and what killed builds left (under the lock, no
    other build is running)."""
    current = {aot.module_path(g).name for g in GROUPS}
    for path in directory.glob("_kernels_*"):
        if path.name not in current and path.is_file():
            path.unlink(missing_ok=True)
    for path in directory.glob(".building-*"):
        shutil.rmtree(path, ignore_errors=True)


def build(jobs: int = 2, quiet: bool = False) -> list[Path]:
    """Build every group's module that is not built for the current source, ``jobs`` at a time
    (one process each); returns the modules' paths.  A second build of the same directory
    waits for the first (a lock file), then finds the modules built."""
    directory = aot.build_dir()
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / ".lock", "a") as lock:
        _lock(lock)
        return _build(jobs, quiet)


def _lock(handle) -> None:
    try:
        import fcntl  # deferred: POSIX only
    except ImportError:  # pragma: no cover - elsewhere, concurrent builds only repeat work
        return
    fcntl.flock(handle.fileno(), fcntl.LOCK_EX)


def _build(jobs: int, quiet: bool) -> list[Path]:
    todo = [g for g in GROUPS if aot.load_module(g) is None]  # missing, or damaged
    total = len(todo)
    if todo and not quiet:
        print(
            f"compiling the kernels ahead of time, {total} groups, once for this source (a "
            f"minute or two on two idle cores, longer on a busy machine): {', '.join(todo)}",
            flush=True,
        )
    running: list[tuple[str, subprocess.Popen]] = []
    failed = []
    started, start = bool(todo), time.perf_counter()
    while todo or running:
        while todo and len(running) < max(1, jobs):
            group = todo.pop(0)
            cmd = [sys.executable, "-m", "rodsim.kernels.build", "--group", group]
            running.append((group, subprocess.Popen(cmd)))
        finished = [(g, p) for g, p in running if p.poll() is not None]
        if not finished:  # the next group starts when any one ends, not the first started
            time.sleep(0.05)
            continue
        for group, proc in finished:
            running.remove((group, proc))
            if proc.returncode != 0:
                failed.append(group)
            elif not quiet:
                done = total - len(todo) - len(running)
                print(
                    f"  built {group} ({done} of {total}, {time.perf_counter() - start:.0f} s)",
                    flush=True,
                )
    if failed:
        raise RuntimeError(f"building the kernels failed for: {', '.join(failed)}")
    _remove_stale(aot.build_dir())
    if started and not quiet:
        print(f"kernels built in {time.perf_counter() - start:.0f} s: {aot.build_dir()}")
    return [aot.module_path(g) for g in GROUPS]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rodsim.kernels.build", description=__doc__)
    parser.add_argument("--jobs", type=int, default=2, help="processes at once (default 2)")
    parser.add_argument("--group", choices=sorted(GROUPS), help=argparse.SUPPRESS)
    parser.add_argument("--quiet", action="store_true")
    opts = parser.parse_args(argv)
    if opts.group:
        build_group(opts.group)
        return 0
    try:
        build(opts.jobs, opts.quiet)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(
            f"error: cannot build the kernels in {aot.build_dir()}: {exc.strerror or exc} "
            f"(set {aot.DIR_ENV} to a writable directory)",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
