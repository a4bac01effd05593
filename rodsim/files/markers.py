"""How rodsim knows what it wrote: by the markers it writes, never by file names.

A run directory holds a ``.rodsim-run`` marker (JSON: the format version and the run's config
key); its ``meta.json`` carries the same and lists the run's files, so that what a user put
there is told apart (:func:`foreign_entries`).  A sweep directory holds a ``.rodsim-sweep``
marker.  :class:`OutputError`: a target rodsim refuses to write.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

__all__ = [
    "DERIVED_RUN_FILES",
    "FORMAT",
    "OutputError",
    "RUN_FILES",
    "RUN_MARKER",
    "SWEEP_MARKER",
    "foreign_entries",
    "is_run_dir",
    "is_sweep_dir",
    "read_json",
    "run_marker",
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


RUN_MARKER = ".rodsim-run"


FORMAT = 2
"""Format version of the markers and of ``meta.json`` (1: ``meta.json`` only, no key)."""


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


def foreign_entries(path: Path) -> list[str]:
    """Entries of a run directory that rodsim did not write."""
    meta = read_json(path / "meta.json") or {}
    files = meta.get("files") if isinstance(meta.get("files"), list) else []
    own = {str(f) for f in files} | set(RUN_FILES) | set(DERIVED_RUN_FILES) | {RUN_MARKER}
    return sorted(p.name for p in path.iterdir() if p.name not in own)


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
