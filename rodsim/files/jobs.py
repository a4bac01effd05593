"""A job: run a config and write its run directory (runs -> files).

The runner computes (:mod:`rodsim.runs.runner`, :mod:`rodsim.bifurcation.steady_ring`) and
:mod:`rodsim.files.outputs` writes; a job does one and then the other, so that neither layer does
both.  ``rodsim run`` and each run of a sweep are jobs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rodsim.files.outputs import run_files
from rodsim.files.writing import write_atomically
from rodsim.runs.runner import run

__all__ = ["run_and_write", "steady_runs_and_write"]


def run_and_write(
    out: Path,
    cfg: dict[str, Any],
    progress: Callable | None = None,
    may_replace: Callable[[Path], Any] | None = None,
) -> dict[str, Any]:
    """Run ``cfg`` (:func:`rodsim.runs.runner.run`) and write its outputs atomically into ``out``;
    returns the runner's result, its tables as :class:`rodsim.core.table.Table` (no pandas).

    ``progress(fraction)``, if given, is called as the run advances; ``may_replace``, the
    check of what ``out`` holds just before the swap (:func:`rodsim.files.outputs.replaceable`).
    """
    t0 = time.perf_counter()
    result = run(cfg, progress=progress, frames=False)
    wall = time.perf_counter() - t0
    write_atomically(out, run_files(cfg, result, wall), may_replace)
    return result


def steady_runs_and_write(outs: list[Path], cfgs: list[dict[str, Any]]) -> None:
    """Solve steady rings of one branch together (:func:`rodsim.steady.solve_branch`) and
    write each run atomically; a run's ``wall_time_s`` is its share of the branch's."""
    from rodsim.bifurcation.steady_ring import solve_branch  # deferred: a sweep's steady rings only

    t0 = time.perf_counter()
    results = solve_branch(cfgs)
    wall = (time.perf_counter() - t0) / len(cfgs)
    for out, cfg, result in zip(outs, cfgs, results, strict=True):
        write_atomically(out, run_files(cfg, result, wall))
