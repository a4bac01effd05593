"""A sweep as a whole: plan the runs of a grid, reuse the finished ones, run the rest, write
the tables (``results.csv``, ``events.csv``).

``rodsim sweep`` and :func:`rodsim.sweep` are this one code path: the command line only
parses its options and reports.  The runs themselves execute in
:mod:`rodsim.sweeps.executors` (the process pool, or Dask).

A grid maps dotted config keys to their values: a list (``[0.2, 0.4]``), one value (every run
gets it), or an expression as on the command line (``"linspace(0.1, 1.4, 27)"``,
``"range(1, 5)"``, ``"1,2,3"``).  The runs are the Cartesian product of the keys, in the
grid's order, except that the keys of ``zip_keys`` advance together.

As it goes a sweep tells a :class:`Reporter` of each finished run (its ``results.csv`` row and
the line :func:`describe_row` makes of it) and, at the end, the :func:`tally_text`: the
command line prints them, :func:`rodsim.sweep` shows them on its progress bar.
"""

from __future__ import annotations

import contextlib
import math
from collections import Counter
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rodsim.core.records import EVENT_COLUMNS
from rodsim.core.status import RunStatus
from rodsim.core.table import pandas_module, pd
from rodsim.files.markers import is_run_dir
from rodsim.files.outputs import open_sweep_dir, read_config_file
from rodsim.files.writing import remove_stale_temporaries, write_file_atomically
from rodsim.runs.config import resolve
from rodsim.runs.config_rules import ConfigError
from rodsim.runs.validation import flatten
from rodsim.stepping.accuracy import NO_HEADLINE_REGIMES, format_headline
from rodsim.sweeps.executors import Task, cached_status, execute, execute_dask, run_key
from rodsim.sweeps.grid import MAX_RUNS, SweepError, expand_axes, parse_axis

__all__ = [
    "SWEEP_DEFAULTS",
    "Finished",
    "Reporter",
    "axes_of_grid",
    "describe_row",
    "finished_runs",
    "plan",
    "run_planned",
    "run_status",
    "split_cached",
    "sweep_defaults",
    "tally_text",
    "varying_keys",
    "write_tables",
]

SWEEP_DEFAULTS = {"clamped.stop_when_converged": True}
"""What a sweep sets where its config does not: a beam stops once its answer converged."""

MAX_PROBLEMS = 20
"""Config problems listed before the rest are summarised."""


def axes_of_grid(grid: Mapping[str, Any], max_runs: int = MAX_RUNS) -> list[tuple[str, list]]:
    """``[(key, values), ...]`` of a grid (see the module docstring); raises
    :class:`~rodsim.sweeps.grid.SweepError` on an expression that does not parse."""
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
    say: Callable[[str], None] | None = None,
) -> tuple[list[Task], list[str]]:
    """The sweep's tasks (resolved configs with their keys) and the swept keys.  Points that
    resolve to the same config are one run (``say`` is told which).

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
    return _one_run_each(tasks, say), keys


def _one_run_each(tasks: list[Task], say: Callable[[str], None] | None) -> list[Task]:
    """The tasks with repeated configs dropped (``light.intensity=10,10,10.0,1e1`` is one
    run: the same resolved config has the same key, and runs once), and a word of each."""
    seen: dict[str, Task] = {}
    repeats: dict[str, list[Task]] = {}
    for t in tasks:
        if t.key in seen:
            repeats.setdefault(t.key, []).append(t)
        else:
            seen[t.key] = t
    if say is not None:
        for key, extra in repeats.items():
            first = seen[key]
            ids = ", ".join(str(t.run_id) for t in extra)
            say(
                f"note: run{'s' if len(extra) > 1 else ''} {ids} repeat the config of run "
                f"{first.run_id} ({_fmt(first.params)}): run once"
            )
    return list(seen.values())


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


@dataclass(frozen=True)
class Finished:
    """A finished run as a sweep reports it."""

    row: dict[str, Any]  # its results.csv row (the swept keys, status, error, summary)
    text: str  # the line of :func:`describe_row`
    cached: bool  # reused from an earlier sweep, not run now


@dataclass(frozen=True)
class Reporter:
    """What a sweep says as it goes (the ``on_done`` of :func:`run_planned`).

    ``on_run(Finished)`` hears of each run as it finishes and, with ``show_cached``, first of
    each run reused from an earlier sweep; ``on_tally(text)`` of the :func:`tally_text` once
    the tables are written.
    """

    on_run: Callable[[Finished], None]
    on_tally: Callable[[str], None] | None = None
    show_cached: bool = True


def run_planned(
    out: Path,
    tasks: list[Task],
    keys: list[str],
    todo: list[Task],
    status: dict[int, tuple[str, str]],
    workers: int = 2,
    dask: tuple[Any, Any] = (None, None),
    on_done: Reporter | Callable[[Task, str, str], None] | None = None,
) -> tuple[list[str], KeyboardInterrupt | None]:
    """Run ``todo`` in the sweep directory ``out`` (locked meanwhile) and write its tables.

    ``on_done`` is a :class:`Reporter`, or ``on_done(task, status, error)`` called as each run
    finishes.  Returns each run's status as ``results.csv`` says, and the interruption that
    stopped the runs, if one did (the tables are written all the same: the same call again
    resumes).
    """
    pandas_module()  # now, before any run: a Ctrl-C inside pandas' import must not come
    # later, when the tables of an interrupted sweep are written with it (a half-imported
    # pandas cannot be imported again)
    reporter = on_done if isinstance(on_done, Reporter) else None
    cached = {t.run_id for t in tasks if t.run_id in status}
    named = varying_keys(tasks, keys)
    seen: dict[int, tuple] = {}  # the rows read as the runs finished, for the tables
    with open_sweep_dir(out):
        remove_stale_temporaries(out / "runs")
        if reporter is not None and reporter.show_cached:
            for t in tasks:
                if t.run_id in cached:
                    reporter.on_run(_finished(out, t, keys, named, *status[t.run_id], True, seen))
        callback = _callback(out, keys, named, reporter, seen) if reporter is not None else on_done
        stop = _execute(todo, out, dask, workers, callback, status)
        rows = _write_tables(out, tasks, keys, status, seen)
    if reporter is not None and reporter.on_tally is not None:
        reporter.on_tally(tally_text(rows, cached))
    return [str(r["status"]) for r in rows], stop


def varying_keys(tasks: Sequence[Task], keys: Sequence[str]) -> list[str]:
    """The swept keys whose value is not the same in every run (those that tell the runs
    apart: an axis of one value sets a key for all); all of them if none varies."""
    out = [k for k in keys if len({repr(t.params.get(k)) for t in tasks}) > 1]
    return out or list(keys)


def _finished(
    out: Path,
    t: Task,
    keys: list[str],
    named: list[str],
    st: str,
    err: str,
    cached: bool,
    seen: dict[int, tuple] | None = None,
) -> Finished:
    """The run as the sweep reports it; its row and its columns' kinds are kept in ``seen``
    (by run id, with the status they were read for), so that the tables need not read the
    run's summary again."""
    kinds: dict = {}
    row = _row(out, t, keys, st, err, kinds, events=False)[0]
    if seen is not None:
        seen[t.run_id] = ((st, err), dict(row), kinds)
    return Finished(row, describe_row(row, named, cached), cached)


def _callback(
    out: Path, keys: list[str], named: list[str], reporter: Reporter, seen: dict | None = None
) -> Callable[[Task, str, str], None]:
    """The executors' ``on_done(task, status, error)`` that tells ``reporter``."""

    def on_done(task: Task, st: str, err: str) -> None:
        reporter.on_run(_finished(out, task, keys, named, st, err, False, seen))

    return on_done


# ----------------------------------------------------------------------------- what it says


def run_status(row: Mapping[str, Any]) -> str:
    """The run's own status (``ok``, ``inaccurate``, ``incomplete``, ...) of a ``results.csv``
    row, whose ``status`` says ``failed`` for every finished run that is not ok (its ``error``
    ``run status <status>`` says which); the sweep's own (``error``, ``killed``,
    ``not-run``) for a run without a result."""
    st, err = str(row.get("status", "")), row.get("error")
    prefix = "run status "
    if st == "failed" and isinstance(err, str) and err.startswith(prefix):
        return err[len(prefix) :]
    return st


def _param(v: Any) -> str:
    """A swept value as a line shows it (``0.785398``, ``-6``, ``rk23``)."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _reason(row: Mapping[str, Any]) -> str:
    reason = row.get("reason")
    if isinstance(reason, str) and reason:
        return reason
    err = row.get("error")
    return err if isinstance(err, str) and err else "(no reason given)"


def describe_row(row: Mapping[str, Any], swept_keys: Sequence[str], cached: bool = False) -> str:
    """The line of a finished run: its parameters, status, regime, headline and error.

    ``run 3 light.theta_I=0.2 light.intensity=-6: ok, regime periodic, 5 snaps, first snap
    1.0214 tau (error 0.0026 tau, relative 0.26%), ... [runs/<key>]``
    (:func:`rodsim.stepping.accuracy.format_headline`).  A run that is not ok, or whose regime has
    no headline (:data:`~rodsim.stepping.accuracy.NO_HEADLINE_REGIMES`), ends with its reason
    instead:
    ``...: ok, regime no-wave: no steady wave at theta_I = 0.9: ...``; a cached run says
    ``cached``.

    Parameters
    ----------
    row : mapping
        Its ``results.csv`` row.
    swept_keys : sequence of str
        The sweep's keys, whose values name the run.
    cached : bool
        Reused from an earlier sweep.
    """
    st = run_status(row)
    params = " ".join(f"{k}={_param(row.get(k))}" for k in swept_keys)
    parts = [st]
    regime = row.get("regime")
    if isinstance(regime, str) and regime not in ("", "-"):
        parts.append(f"regime {regime}")
    if st in (RunStatus.OK.value, RunStatus.INACCURATE.value):
        headline = format_headline({**row, "status": st})
        parts += [headline] if headline else []
    text = f"run {row.get('run_id')} {params}".rstrip() + ": " + ", ".join(parts)
    if st != RunStatus.OK.value or regime in NO_HEADLINE_REGIMES:
        text += f": {_reason(row)}"
    where = f"runs/{row.get('key')}"
    return f"{text} [{'cached, ' if cached else ''}{where}]"


TALLY_ORDER = (
    *(s.value for s in RunStatus),
    "error",
    "killed",
    "not-run",
)
"""The statuses of a tally, in this order: the runs' own, then the sweep's."""


def tally_text(results: pd.DataFrame | Iterable[Mapping[str, Any]], cached: Collection = ()) -> str:
    """``tally: 8 runs: 6 ok, 1 inaccurate, 0 failed, 1 unstable; regimes: 5 rolling, 2
    no-wave, 1 unstable-wave; 3 cached``.

    The runs' own statuses (:func:`run_status`): ``ok``, ``inaccurate`` and ``failed`` always,
    every other one present; the regimes present, most frequent first (a run without a
    regime, ``-``, is not counted there); the runs reused (``cached``: their ``run_id``).
    """
    rows = results.to_dict("records") if isinstance(results, pd.DataFrame) else list(results)
    counts = Counter(run_status(r) for r in rows)
    shown = ["ok", "inaccurate", "failed"]
    shown += [s for s in TALLY_ORDER if s in counts and s not in shown]
    shown += sorted(s for s in counts if s not in shown)
    text = f"tally: {len(rows)} runs: " + ", ".join(f"{counts.get(s, 0)} {s}" for s in shown)
    named = [r.get("regime") for r in rows]
    regimes = Counter(g for g in named if isinstance(g, str) and g not in ("", "-"))
    if regimes:
        text += "; regimes: " + ", ".join(f"{n} {k}" for k, n in regimes.most_common())
    n_cached = sum(1 for r in rows if r.get("run_id") in cached)
    return text + (f"; {n_cached} cached" if n_cached else "")


def _row(out: Path, t: Task, keys: list[str], st: str, err: str, kinds: dict, events=True):
    """One results.csv row, and the run's events (or None; not read unless ``events``);
    ``kinds`` collects the dtype kind of each summary column."""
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
            ev = _events(out, t) if events else None
        except (OSError, ValueError, IndexError, _Unreadable) as exc:
            row.update(status="error", error=f"cannot read the run's tables: {exc}")
            return row, None
        for c in table.columns:
            kinds.setdefault(c, set()).add(table[c].dtype.kind)
        row.update({k: v for k, v in summ.items() if k not in flat and k != "status"})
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
    return [str(r["status"]) for r in _write_tables(out, tasks, keys, status)]


def _events(out: Path, t: Task):
    """A finished run's events with its ``run_id`` (None when it has none: a file of its
    header line alone is not parsed); :class:`_Unreadable` when the file cannot be read as a
    table (missing, emptied, not CSV)."""
    path = out / "runs" / t.key / "events.csv"
    try:
        text = path.read_text()
        if text.count("\n") == 1 and text.endswith("\n") and text.strip():
            return None
        ev = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise _Unreadable(str(exc)) from None
    if not len(ev):
        return None
    ev.insert(0, "run_id", t.run_id)
    return ev


class _Unreadable(Exception):
    """A run's table that cannot be read."""


def _write_tables(
    out: Path,
    tasks: list[Task],
    keys: list[str],
    status: dict[int, tuple[str, str]],
    seen: dict[int, tuple] | None = None,
) -> list[dict[str, Any]]:
    """Write ``results.csv`` and ``events.csv``; returns their rows.  A run in ``seen`` (its
    row read as it finished, for the same status) is not read again but for its events."""
    rows, events, kinds = [], [], {}
    seen = seen or {}
    for t in tasks:
        st, err = status.get(t.run_id, ("not-run", "interrupted before it finished"))
        known = seen.get(t.run_id)
        if known is not None and known[0] == (st, err) and known[1]["status"] == st:
            row = dict(known[1])
            for c, k in known[2].items():
                kinds.setdefault(c, set()).update(k)
            try:
                ev = _events(out, t) if st in ("ok", "failed") else None
            except _Unreadable as exc:
                row.update(status="error", error=f"cannot read the run's tables: {exc}")
                ev = None
        else:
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
    return rows


def finished_runs(path: Path, results: pd.DataFrame) -> pd.DataFrame:
    """The runs finished in ``path / "runs"`` that ``results.csv`` does not list (a sweep
    killed, or interrupted, before it wrote its tables), as rows of the same form: ``key``,
    the config keys that differ between them, ``status`` and the summary's columns."""
    runs = path / "runs"
    listed = set(results["key"].astype(str)) if "key" in results else set()
    rows = []
    with contextlib.suppress(OSError):
        for d in sorted(p for p in runs.iterdir() if p.name not in listed):
            row = _run_row(d)
            if row is not None:
                rows.append(row)
    if not rows:
        return pd.DataFrame()
    found = pd.DataFrame(rows)
    config = [c for c in found.columns if "." in c]
    fixed = [c for c in config if found[c].nunique(dropna=False) <= 1 and c not in results]
    return found.drop(columns=fixed)


def _run_row(d: Path) -> dict | None:
    """A results row of one finished run directory, or None if it is not one."""
    if not (is_run_dir(d) and (d / "summary.csv").is_file()):
        return None
    try:
        summary = pd.read_csv(d / "summary.csv")
        cfg = read_config_file(d / "config.yaml")
    except (OSError, ValueError, yaml.YAMLError):
        return None
    if not len(summary) or not isinstance(cfg, dict):
        return None
    row = {k: v for k, v in summary.iloc[0].to_dict().items() if "." not in k}
    return {"run_id": math.nan, "key": d.name, **flatten(cfg), **row}
