"""A run or sweep directory read back: :func:`load` (``rodsim plot`` and a notebook's
``rodsim.load``), with what is missing said.
"""

from __future__ import annotations

from pathlib import Path

from rodsim.api.runs import Run, load_run
from rodsim.api.sweeps import Sweep
from rodsim.files.markers import is_run_dir, is_sweep_dir
from rodsim.runs.arguments import (
    check_path,
)

__all__ = [
    "load",
]


def load(directory: str | Path) -> Run | Sweep:
    """Read a run directory (-> :class:`Run`) or a sweep directory (-> :class:`Sweep`) back.

    Raises
    ------
    FileNotFoundError
        If ``directory`` is neither, or a run directory lacks a file its meta.json lists.
    ValueError
        If one of its tables is not a table rodsim wrote (emptied, truncated).
    """
    path = check_path("directory", directory, optional=False)
    if is_sweep_dir(path):
        return Sweep(path)
    if is_run_dir(path):
        return load_run(path)
    raise FileNotFoundError(f"{path}: not a rodsim run or sweep directory")
