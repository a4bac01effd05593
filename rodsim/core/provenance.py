"""Where a run's code came from, for its ``meta.json``: the git commit of the loaded code and
the versions of the libraries.

* :func:`git_commit` asks git (``git rev-parse HEAD`` in the package's folder): 2 ms once per
  process, which a user never feels, so rodsim does not read ``.git`` itself
  (``docs/bench/libraries.csv``).  No git, or no checkout: None.
* :func:`version_of` reads the ``Version:`` of the package's ``*.dist-info/METADATA`` beside
  it (the wheel layout, PEP 427 and 566); anything else asks :mod:`importlib.metadata`, whose
  import costs a fresh process some 70 ms (``docs/bench/libraries.csv``): a run imports
  neither scipy nor pandas, and should not pay that to name their versions.

Both are asked once per process (a sweep's worker server asks before it forks the runs).
"""

from __future__ import annotations

import functools
import os
import re
from importlib.util import find_spec
from pathlib import Path

__all__ = ["git_commit", "process_umask", "version_of"]


@functools.cache
def git_commit() -> str | None:
    """The commit of the code this process loaded (rodsim's checkout), as ``git rev-parse HEAD``
    in its folder says; None outside a checkout or without git."""
    import subprocess  # deferred: once per process, for meta.json

    here = Path(__file__).resolve().parent
    cmd = ["git", "-c", f"safe.directory={here.parents[1]}", "rev-parse", "HEAD"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=here, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    sha = res.stdout.strip()
    return sha if res.returncode == 0 and _SHA.match(sha) else None


_SHA = re.compile(r"^[0-9a-f]{40}([0-9a-f]{24})?$")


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
