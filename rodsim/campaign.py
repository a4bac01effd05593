"""A sweep as a whole: plan the runs of a grid, reuse the finished ones, run the rest, write
the tables (``results.csv``, ``events.csv``).

``rodsim sweep`` and :func:`rodsim.sweep` are this one code path: the command line only
parses its options and reports.  The runs themselves execute in
:mod:`rodsim.executors` (the process pool, or Dask).

A grid maps dotted config keys to their values: a list (``[0.2, 0.4]``), one value (every run
gets it), or an expression as on the command line (``"linspace(0.1, 1.4, 27)"``,
``"range(1, 5)"``, ``"1,2,3"``).  The runs are the Cartesian product of the keys, in the
grid's order, except that the keys of ``zip_keys`` advance together.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rodsim.config import ConfigError, flatten, resolve
from rodsim.executors import (
    MAX_RUNS,
    SweepError,
    Task,
    cached_status,
    execute,
    execute_dask,
    expand_axes,
    parse_axis,
    run_key,
)
from rodsim.outputs import open_sweep_dir, remove_stale_temporaries, write_file_atomically
from rodsim.records import EVENT_COLUMNS

__all__ = [
    "SWEEP_DEFAULTS",
    "axes_of_grid",
    "plan",
    "run_planned",
    "split_cached",
    "sweep_defaults",
    "write_tables",
]

SWEEP_DEFAULTS = {"clamped.stop_when_converged": True}
"""What a sweep sets where its config does not: a beam stops once its answer converged."""

MAX_PROBLEMS = 20
"""Config problems listed before the rest are summarised."""


def axes_of_grid(grid: Mapping[str, Any], max_runs: int = MAX_RUNS) -> list[tuple[str, list]]:
    """``[(key, values), ...]`` of a grid (see the module docstring); raises
    :class:`~rodsim.executors.SweepError` on an expression that does not parse."""
    if not isinstance(grid, Mapping) or not grid:
        raise SweepError("a sweep needs a grid: a mapping of config keys to values")
    axes = []
    for key, values in grid.items():
        if not isinstance(key, str) or not key:
            raise SweepError(f"{key!r}: a grid key must be a dotted config key")
        if isinstance(values, str):
            axes.append(parse_axis(f"{key}={values}", max_runs))
        elif isinstance(values, (list, tuple, np.ndarray, range)):
            vals = [v.item() if isinstance(v, np.generic) else v for v in values]
            if not vals:
                raise SweepError(f"{key}: no values")
            axes.append((key, vals))
        else:
            axes.append((key, [values.item() if isinstance(values, np.generic) else values]))
    return axes


def sweep_defaults(raw: dict, point: dict) -> dict:
    """:data:`SWEEP_DEFAULTS` that apply to ``point``'s scene and that neither the config nor
    the point sets."""
    scene = point.get("scene", raw.get("scene", "clamped") if isinstance(raw, dict) else None)
    if scene != "clamped":
        return {}
    given = flatten(raw) if isinstance(raw, dict) else {}
    return {k: v for k, v in SWEEP_DEFAULTS.items() if k not in given and k not in point}


def _fmt(point: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items())


def plan(
    raw: dict,
    source: str,
    base_dir: Path | None,
    axes: list[tuple[str, list]],
    zip_keys: Iterable[str] = (),
    max_runs: int = MAX_RUNS,
    overrides: dict[str, Any] | None = None,
) -> tuple[list[Task], list[str]]:
    """The sweep's tasks (resolved configs with their keys) and the swept keys.

    Raises
    ------
    SweepError
        The grid (a key swept twice, too many runs, zipped keys of unequal lengths).
    ConfigError
        Every run whose config is invalid, named by its run number and point.
    """
    keys, points = expand_axes(axes, list(zip_keys), max_runs)
    tasks, problems = [], []
    for i, point in enumerate(points):
        try:
            values = {**(overrides or {}), **sweep_defaults(raw, point), **point}
            cfg = resolve(raw, None, source, base_dir, values=values)
        except ConfigError as err:
            problems += [f"run {i} ({_fmt(point)}): {p}" for p in err.problems]
            if len(problems) > MAX_PROBLEMS:
                problems.append("... (more problems not shown)")
                break
            continue
        tasks.append(Task(i, run_key(cfg), cfg, point))
    if problems:
        raise ConfigError(problems)
    return tasks, keys


def split_cached(
    tasks: list[Task],
    out: Path,
    force: bool = False,
    retry_failed: bool = False,
    warn: Callable[[str], None] | None = None,
) -> tuple[list[Task], dict[int, tuple[str, str]]]:
    """``(to run, {run_id: (status, error)} of the finished runs reused)``; ``warn`` hears of
    a cached run that cannot be reused."""
    todo, status = [], {}
    for t in tasks:
        prev = None if force else cached_status(out / "runs" / t.key, t.key)
        if prev is not None and prev[0] in ("unreadable", "stale"):
            if warn is not None:
                warn(f"warning: run {t.run_id}: {prev[1]}")
            prev = None
        if prev is None or (retry_failed and prev[0] != "ok"):
            todo.append(t)
        else:
            status[t.run_id] = prev
    return todo, status


def _execute(todo, out, dask, workers, on_done, status) -> KeyboardInterrupt | None:
    """Run ``todo`` into ``out``, filling ``status``; the interruption, if one came."""
    try:
        if dask[0] is not None:
            status.update(execute_dask(todo, out, dask[0], dask[1], on_done))
        else:
            status.update(execute(todo, out, workers, on_done))
    except KeyboardInterrupt as exc:
        # runs that finished before the interrupt are on disk: read their status back
        for t in todo:
            if t.run_id not in status:
                prev = cached_status(out / "runs" / t.key, t.key)
                if prev is not None and prev[0] not in ("unreadable", "stale"):
                    status[t.run_id] = prev
        return exc
    return None


def run_planned(
    out: Path,
    tasks: list[Task],
    keys: list[str],
    todo: list[Task],
    status: dict[int, tuple[str, str]],
    workers: int = 2,
    dask: tuple[Any, Any] = (None, None),
    on_done: Callable[[Task, str, str], None] | None = None,
) -> tuple[list[str], KeyboardInterrupt | None]:
    """Run ``todo`` in the sweep directory ``out`` (locked meanwhile) and write its tables.

    Returns each run's status as ``results.csv`` says, and the interruption that stopped the
    runs, if one did (the tables are written all the same: the same call again resumes).
    """
    with open_sweep_dir(out):
        remove_stale_temporaries(out / "runs")
        stop = _execute(todo, out, dask, workers, on_done, status)
        final = write_tables(out, tasks, keys, status)
    return final, stop


def _row(out: Path, t: Task, keys: list[str], st: str, err: str, kinds: dict):
    """One results.csv row, and the run's events (or None); ``kinds`` collects the dtype
    kind of each summary column."""
    flat = flatten(t.cfg)
    row = {
        "run_id": t.run_id,
        "key": t.key,
        "status": st,
        "error": err,
        # swept columns hold the resolved values (pi/4 -> 0.785...)
        **{k: flat.get(k, t.params[k]) for k in keys},
    }
    ev = None
    if st in ("ok", "failed"):
        rundir = out / "runs" / t.key
        try:
            table = pd.read_csv(rundir / "summary.csv")
            summ = table.iloc[0].to_dict()
            ev = pd.read_csv(rundir / "events.csv")
        except (OSError, ValueError, IndexError) as exc:
            row.update(status="error", error=f"cannot read the run's tables: {exc}")
            return row, None
        for c in table.columns:
            kinds.setdefault(c, set()).add(table[c].dtype.kind)
        row.update({k: v for k, v in summ.items() if k not in flat and k != "status"})
        if len(ev):
            ev.insert(0, "run_id", t.run_id)
        else:
            ev = None
    return row, ev


def _keep_integers(df: pd.DataFrame, kinds: dict) -> pd.DataFrame:
    """Integer summary columns stay integers when some runs have no value (pandas Int64)."""
    for c, k in kinds.items():
        if k == {"i"} and c in df and df[c].dtype.kind == "f":
            df[c] = df[c].astype(pd.Int64Dtype())
    return df


def write_tables(
    out: Path, tasks: list[Task], keys: list[str], status: dict[int, tuple[str, str]]
) -> list[str]:
    """Write ``results.csv`` and ``events.csv``; returns each run's status as written."""
    rows, events, kinds = [], [], {}
    for t in tasks:
        st, err = status.get(t.run_id, ("not-run", "interrupted before it finished"))
        row, ev = _row(out, t, keys, st, err, kinds)
        rows.append(row)
        if ev is not None:
            events.append(ev)
    table = _keep_integers(pd.DataFrame(rows), kinds)
    ev_table = (
        pd.concat(events, ignore_index=True)
        if events
        else pd.DataFrame(columns=["run_id", *EVENT_COLUMNS])
    )
    for name, df in (("results.csv", table), ("events.csv", ev_table)):
        text = df.to_csv(index=False)
        write_file_atomically(out / name, lambda p, text=text: p.write_text(text))
    return [str(r["status"]) for r in rows]
