"""A sweep from Python: :func:`sweep` (``rodsim sweep``) and its result, :class:`Sweep`; the
local pool's size and the progress a sweep reports.
"""

from __future__ import annotations

import numbers
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rodsim.api.configs import config_source, split_overrides, with_accuracy
from rodsim.api.runs import Run, load_run, read_table
from rodsim.core.table import pd, swept_keys
from rodsim.files.outputs import (
    check_sweep_dir,
)
from rodsim.plots.notebook import sweep_html
from rodsim.runs.arguments import (
    check_count,
    check_flag,
    check_keys,
    check_mapping,
    check_path,
    check_progress,
)
from rodsim.runs.config import (
    parse_overrides,
)
from rodsim.sweeps.grid import MAX_RUNS, SweepError

if TYPE_CHECKING:
    from rodsim.sweeps.campaign import Reporter

__all__ = [
    "LOCAL_WORKER_LIMIT",
    "Sweep",
    "local_workers",
    "plan_sweep",
    "reporter_of",
    "sweep",
    "warn",
]


LOCAL_WORKER_LIMIT = 2
"""The local pool runs at most this many workers (and at most one per core)."""


class Sweep:
    """A sweep directory: ``results`` (one row per run), ``events`` (every snap, with its
    ``run_id``), and each run by :meth:`run`."""

    def __init__(self, path: Path, interrupted: bool = False) -> None:
        self.path = Path(path)
        self.interrupted = interrupted
        self.results = read_table(self.path / "results.csv")
        self.events = read_table(self.path / "events.csv")
        self.recovered = 0  # runs read from runs/ that results.csv does not list
        from rodsim.sweeps.campaign import finished_runs  # deferred: see the imports

        found = finished_runs(self.path, self.results)
        if len(found):
            self.recovered = len(found)
            self.results = pd.concat([self.results, found], ignore_index=True)

    @property
    def ok(self) -> bool:
        """True when every run is ``ok``."""
        return bool(len(self.results)) and bool((self.results["status"] == "ok").all())

    @property
    def tally(self) -> dict[str, int]:
        """How many runs have each status."""
        if not len(self.results):
            return {}
        return {str(k): int(v) for k, v in self.results["status"].value_counts().items()}

    def run(self, which: int | str) -> Run:
        """A run of the sweep, by ``run_id`` or ``key``."""
        res = self.results
        rows = res[res["run_id"] == which] if isinstance(which, int) else res[res["key"] == which]
        if not len(rows):
            raise KeyError(f"{self.path}: no run {which!r}")
        return load_run(self.path / "runs" / str(rows.iloc[0]["key"]))

    def __len__(self) -> int:
        return len(self.results)

    def _repr_html_(self) -> str:
        """A notebook's view: the tally, and each run's swept values, status, regime and
        headlines with their errors (the first :data:`rodsim.plots.notebook.MAX_ROWS`)."""
        from rodsim.sweeps.campaign import run_status, tally_text  # deferred: see the imports

        rows = [{**r, "run_status": run_status(r)} for r in self.results.to_dict("records")]
        title = tally_text(self.results).removeprefix("tally: ") if rows else "no runs"
        return sweep_html(title, rows, swept_keys(self.results), self.path)

    def __repr__(self) -> str:
        """``<rodsim.Sweep DIR: 8 runs: 6 ok, 1 inaccurate, 0 failed, 1 unstable; regimes:
        ...>`` (:func:`rodsim.sweeps.campaign.tally_text`)."""
        from rodsim.sweeps.campaign import tally_text  # deferred: see the imports

        tally = tally_text(self.results).removeprefix("tally: ")
        tally = tally if len(self.results) else "no runs"
        note = ", interrupted" if self.interrupted else ""
        if self.recovered:
            note += f"; {self.recovered} finished runs read from runs/ (not in results.csv)"
        return f"<rodsim.Sweep {self.path}: {tally}{note}>"


def local_workers(requested: int | None) -> int:
    """The workers of the local pool: ``requested`` capped at ``min(2, cores)``."""
    cap = max(1, min(LOCAL_WORKER_LIMIT, os.cpu_count() or 1))
    if requested is None:
        return cap
    if isinstance(requested, bool) or not isinstance(requested, numbers.Integral):
        raise SweepError(f"workers {requested!r}: a whole number of processes")
    if requested < 1:
        raise SweepError(f"workers {requested}: must be at least 1")
    return min(int(requested), cap)


def sweep(
    config: Any,
    grid: Mapping[str, Any],
    *,
    overrides: Any = None,
    workers: int | None = None,
    output: str | Path | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    zip_keys: Sequence[str] = (),
    force: bool = False,
    retry_failed: bool = False,
    max_runs: int = MAX_RUNS,
    progress: bool | Callable = True,
    accuracy: float | None = None,
) -> Sweep:
    """Run ``config`` over a grid of parameters, each run in its own process.

    A script that calls it needs no ``if __name__ == "__main__":`` guard: the workers are
    started without the script (they run plain configs), so its top level runs once.

    Parameters
    ----------
    config, overrides
        As :func:`configure` (the overrides apply to every run).
    grid : dict
        Dotted keys -> values: a list, one value, or an expression as on the command line
        (``"linspace(0.1, 1.4, 27)"``).
    workers : int, optional
        Processes of the local pool (default and limit: ``min(2, cores)``).
    output : str or Path, optional
        The sweep directory (default ``outputs/<config stem>-sweep``); an earlier sweep there
        is resumed: its finished runs are not run again.
    executor : {"local", "dask"}
        The local process pool, or a Dask cluster (``scheduler``: its address; default a
        local cluster).
    zip_keys : list of str
        Swept keys that advance together instead of in a product.
    force, retry_failed : bool
        Rerun every run / the runs that failed before.
    max_runs : int
        Refuse grids of more runs.
    progress : bool or callable
        A progress bar (a notebook's or a terminal's), or ``on_done(task, status, error)``.
    accuracy : float, optional
        ``time.accuracy`` for every run (see :func:`run`).

    Returns
    -------
    Sweep
        Also when interrupted (``Sweep.interrupted``): what finished is kept.
    """
    check_mapping("grid", grid)
    output = check_path("output", output)
    zip_keys = check_keys("zip_keys", zip_keys)
    force, retry_failed = check_flag("force", force), check_flag("retry_failed", retry_failed)
    max_runs = check_count("max_runs", max_runs, 1, 10**8)
    progress = check_progress("progress", progress)
    if not isinstance(executor, str) or executor not in ("local", "dask"):
        raise SweepError(f"executor {executor!r}: expected local or dask")
    if scheduler and executor != "dask":
        raise SweepError("scheduler: only with executor dask")
    from rodsim.sweeps import campaign  # deferred: see the imports
    from rodsim.sweeps.executors import connect_dask  # deferred: see the imports

    overrides = with_accuracy(overrides, accuracy)
    tasks, keys, out = plan_sweep(config, grid, overrides, zip_keys, max_runs, output)
    nworkers = local_workers(workers)
    todo, status = campaign.split_cached(tasks, out, force, retry_failed, warn)
    dask = connect_dask(scheduler, nworkers) if executor == "dask" and todo else (None, None)
    bar, on_done = reporter_of(progress, len(todo))
    try:
        _, stop = campaign.run_planned(out, tasks, keys, todo, status, nworkers, dask, on_done)
    finally:
        if bar is not None:
            bar.close()
    return Sweep(out, interrupted=stop is not None)


def plan_sweep(config, grid, overrides=None, zip_keys=(), max_runs=MAX_RUNS, output=None):
    """``(tasks, swept keys, checked sweep directory)`` of a sweep, before anything runs."""
    from rodsim.sweeps import campaign  # deferred: see the imports

    strings, values = split_overrides(overrides)
    raw, source, base = config_source(config)
    values = {**parse_overrides(strings), **values}
    axes = grid if isinstance(grid, list) else campaign.axes_of_grid(grid, max_runs)
    tasks, keys = campaign.plan(raw, source, base, axes, zip_keys, max_runs, values, warn)
    stem = Path(source).stem if source not in ("config", "<string>") else "sweep"
    out = check_sweep_dir(Path(output) if output is not None else Path("outputs") / f"{stem}-sweep")
    return tasks, keys, out


def warn(text: str) -> None:
    print(text, file=sys.stderr)


def reporter_of(progress: bool | Callable | Reporter, total: int):
    """``(bar, on_done)`` of a sweep's progress.

    ``progress`` is True (a tqdm bar, a notebook's or a terminal's, whose postfix is the line
    of the last run finished, :func:`rodsim.sweeps.campaign.describe_row`, then the tally,
    :func:`rodsim.sweeps.campaign.tally_text`), False, a :class:`rodsim.sweeps.campaign.Reporter`
    (its ``on_run`` is given each run's ``results.csv`` row and line as a
    :class:`~rodsim.sweeps.campaign.Finished`, the cached runs' first) or a callable
    ``on_done(task, status, error)``.
    """
    from rodsim.sweeps.campaign import Finished, Reporter  # deferred: see the imports

    if isinstance(progress, Reporter) or callable(progress):
        return None, progress
    if not progress or not total:
        return None, None
    from tqdm.auto import tqdm  # deferred: tqdm.auto imports asyncio (0.1 s), a run none

    bar = tqdm(total=total, desc="runs")

    def on_run(done: Finished) -> None:
        bar.set_postfix_str(done.text, refresh=False)
        bar.update(1)

    return bar, Reporter(on_run, bar.set_postfix_str, show_cached=False)
