"""Where a run's code came from, for its ``meta.json``: the git commit of the loaded code and
the versions of the libraries, read from files.

A run on the compiled kernels imports neither scipy nor pandas, and a ``git rev-parse`` or
:mod:`importlib.metadata` would cost it more than its tables do (a process and 4 ms for git;
15 to 30 ms for the metadata machinery, ``docs/bench/startup.csv``).  So:

* :func:`git_commit` reads ``.git`` as git lays it out (``HEAD``, a loose ref, then
  ``packed-refs``; a ``.git`` file of a worktree or a submodule is followed, with its
  ``commondir``); anything else (a reftable, a file it cannot read) asks ``git rev-parse HEAD``.
* :func:`version_of` reads the ``Version:`` of the package's ``*.dist-info/METADATA`` beside
  it (the wheel layout, PEP 427 and 566); anything else asks :mod:`importlib.metadata`.

Both are asked once per process (a sweep's worker server asks before it forks the runs).
"""

from __future__ import annotations

import functools
import os
import re
from importlib.util import find_spec
from pathlib import Path

__all__ = ["git_commit", "process_umask", "version_of"]

_SHA = re.compile(r"^[0-9a-f]{40}([0-9a-f]{24})?$")


def _git_dir(start: Path) -> Path | None:
    """The git directory of the checkout holding ``start`` (a ``.git`` file followed)."""
    for folder in (start, *start.parents):
        dot = folder / ".git"
        if dot.is_dir():
            return dot
        if dot.is_file():
            text = dot.read_text().strip()
            if not text.startswith("gitdir:"):
                return None
            return (folder / text.removeprefix("gitdir:").strip()).resolve()
    return None


def _common_dir(git: Path) -> Path:
    """Where the refs of ``git`` live (a worktree's ``commondir``, else itself)."""
    common = git / "commondir"
    return (git / common.read_text().strip()).resolve() if common.is_file() else git


def _packed(common: Path, ref: str) -> str | None:
    packed = common / "packed-refs"
    if not packed.is_file():
        return None
    for line in packed.read_text().splitlines():
        sha, _, name = line.partition(" ")
        if name == ref:
            return sha
    return None


def read_head(git: Path) -> str | None:
    """The commit ``HEAD`` of the git directory ``git`` names, from its files; None where
    they do not say (no such ref, a ref store other than files)."""
    head = (git / "HEAD").read_text().strip()
    if not head.startswith("ref:"):
        return head if _SHA.match(head) else None
    ref = head.removeprefix("ref:").strip()
    common = _common_dir(git)
    for base in (git, common):
        loose = base / ref
        if loose.is_file():
            sha = loose.read_text().strip()
            return sha if _SHA.match(sha) else None
    sha = _packed(common, ref)
    return sha if sha and _SHA.match(sha) else None


def _rev_parse(where: Path) -> str | None:
    import subprocess  # deferred: a checkout whose files do not say (see the module)

    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=where, timeout=5
        )
        return res.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


@functools.cache
def git_commit() -> str | None:
    """The commit of the code this process loaded (rodsim's checkout), or None outside one."""
    here = Path(__file__).resolve().parent
    try:
        git = _git_dir(here)
        if git is None:
            return None
        sha = read_head(git)
    except (OSError, UnicodeDecodeError):
        sha = None
    return sha or _rev_parse(here)


def _metadata_version(folder: Path, package: str) -> str | None:
    """The ``Version:`` of ``package``'s ``*.dist-info`` in ``folder``, if exactly one."""
    wanted = re.sub(r"[-_.]+", "_", package).lower()
    found = [
        d
        for d in os.listdir(folder)
        if d.endswith(".dist-info") and d.partition("-")[0].lower().replace(".", "_") == wanted
    ]
    if len(found) != 1:
        return None
    with open(folder / found[0] / "METADATA", encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("Version:"):
                return line.removeprefix("Version:").strip()
            if not line.strip():  # the headers end here
                break
    return None


@functools.cache
def version_of(package: str) -> str:
    """The installed version of ``package`` (a distribution imported by its own name: numpy,
    scipy, pandas), without importing it.

    Raises
    ------
    importlib.metadata.PackageNotFoundError
        Where neither its files nor :mod:`importlib.metadata` know it.
    """
    spec = find_spec(package)
    if spec is not None and spec.origin:
        origin = Path(spec.origin)
        folder = origin.parent.parent if spec.submodule_search_locations else origin.parent
        try:
            version = _metadata_version(folder, package)
        except (OSError, UnicodeDecodeError):
            version = None
        if version:
            return version
    import importlib.metadata as metadata  # deferred: no wheel layout beside it (the module)

    return metadata.version(package)


@functools.cache
def process_umask() -> int:
    """The process's umask, read once (the files rodsim writes get the usual permissions;
    reading it sets it, so it is read before any thread starts writing)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
