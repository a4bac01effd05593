"""``rodsim sweep``: expand axes, reuse finished runs, execute the rest, write the tables."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click

from rodsim.cli.common import (
    EXIT_CODES_HELP,
    exit_code_of,
    fail,
    note,
    output_option,
    progress_bar,
    signals_as_interrupts,
)

CONTEXT = {"help_option_names": ["-h", "--help"]}
LOCAL_WORKER_LIMIT = 2
"""The local pool runs at most this many workers (and at most one per core)."""


def _plan(config: str, axes: list[str], zip_keys: list[str], max_runs: int):
    """Tasks (resolved configs with keys) and the swept keys; exits 2 on any problem."""
    from rodsim.config import ConfigError, read_raw, resolve
    from rodsim.sweep import SweepError, Task, expand, run_key

    try:
        keys, points = expand(axes, zip_keys, max_runs)
    except SweepError as err:
        fail(str(err))
    try:
        raw = read_raw(config)
    except ConfigError as err:
        fail(err.problems)
    tasks, problems = [], []
    for i, point in enumerate(points):
        try:
            values = {**_sweep_defaults(raw, point), **point}
            cfg = resolve(raw, None, config, Path(config).parent, values=values)
        except ConfigError as err:
            problems += [f"run {i} ({_fmt(point)}): {p}" for p in err.problems]
            if len(problems) > 20:
                problems.append("... (more problems not shown)")
                break
            continue
        tasks.append(Task(i, run_key(cfg), cfg, point))
    if problems:
        fail(problems)
    return tasks, keys


SWEEP_DEFAULTS = {"clamped.stop_when_converged": True}
"""What a sweep sets where its config does not: a beam stops once its answer converged."""


def _sweep_defaults(raw: dict, point: dict) -> dict:
    from rodsim.config import flatten

    scene = point.get("scene", raw.get("scene", "clamped") if isinstance(raw, dict) else None)
    if scene != "clamped":
        return {}
    given = flatten(raw) if isinstance(raw, dict) else {}
    return {k: v for k, v in SWEEP_DEFAULTS.items() if k not in given and k not in point}


def _workers(requested: int | None) -> int:
    cap = max(1, min(LOCAL_WORKER_LIMIT, os.cpu_count() or 1))
    if requested is None:
        return cap
    if requested < 1:
        fail(f"--workers {requested}: must be at least 1")
    if requested > cap:
        note(f"note: --workers {requested}: the local pool runs at most {cap} on this machine")
    return min(requested, cap)


def _cached(tasks, out: Path, force: bool, retry_failed: bool):
    """Split tasks into those to run and the statuses of finished ones."""
    from rodsim.sweep import cached_status

    todo, status = [], {}
    for t in tasks:
        prev = None if force else cached_status(out / "runs" / t.key, t.key)
        if prev is not None and prev[0] in ("unreadable", "stale"):
            note(f"warning: run {t.run_id}: {prev[1]}")
            prev = None
        if prev is None or (retry_failed and prev[0] != "ok"):
            todo.append(t)
        else:
            status[t.run_id] = prev
    return todo, status


def _dry_run(tasks, status) -> None:
    import pandas as pd

    rows = [
        {
            "run_id": t.run_id,
            "key": t.key,
            **t.params,
            "cached": "yes" if t.run_id in status else "no",
        }
        for t in tasks
    ]
    for row, t in zip(rows, tasks, strict=True):
        if t.run_id in status:
            row["cached"] = "yes"
    click.echo(pd.DataFrame(rows).to_string(index=False))
    sys.exit(0)


def _reporter(todo):
    """``on_done`` callback: a tqdm bar on a terminal, and one line per finished run."""
    bar = progress_bar(len(todo), "runs") if todo else None

    def on_done(task, st, err):
        line = f"run {task.run_id} {task.key} {st}{': ' + err if err else ''}"
        if bar is not None:
            bar.write(line, file=sys.stderr)
            bar.update(1)
        else:
            note(line)

    return bar, on_done


def _connect(executor: str, scheduler: str | None, nworkers: int, todo):
    """The Dask client and cluster of ``--executor dask`` (None, None otherwise), connected
    before the sweep directory is touched: exit 2 if there is no scheduler to use."""
    from rodsim.sweep import SweepError, connect_dask

    if executor != "dask" or not todo:
        return None, None
    try:
        return connect_dask(scheduler, nworkers)
    except SweepError as err:
        fail(str(err))


def _execute(todo, out, dask, nworkers, on_done, status) -> int:
    """Run ``todo``; fills ``status``; returns the exit code of an interruption, or 0."""
    from rodsim.sweep import SweepError, cached_status, execute, execute_dask

    try:
        if dask[0] is not None:
            status.update(execute_dask(todo, out, dask[0], dask[1], on_done))
        else:
            status.update(execute(todo, out, nworkers, on_done))
    except KeyboardInterrupt as exc:
        # runs that finished before the interrupt are on disk: read their status back
        for t in todo:
            if t.run_id not in status:
                prev = cached_status(out / "runs" / t.key, t.key)
                if prev is not None and prev[0] not in ("unreadable", "stale"):
                    status[t.run_id] = prev
        return exit_code_of(exc)
    except SweepError as err:
        fail(str(err))
    return 0


@click.command(context_settings=CONTEXT, epilog=EXIT_CODES_HELP)
@click.argument("config", metavar="CONFIG")
@click.argument("axes", nargs=-1, metavar="KEY=VALUES...")
@click.option("--zip", "zip_keys", default="", help="Comma-separated swept keys to zip.")
@click.option(
    "--workers", type=int, default=None, help="Processes (default and limit: min(2, cores))."
)
@click.option(
    "--executor",
    type=click.Choice(["local", "dask"]),
    default="local",
    help="local process pool, or a Dask distributed cluster.",
)
@click.option(
    "--scheduler",
    default=None,
    help="Dask scheduler address (default with --executor dask: a local cluster).",
)
@click.option("--dry-run", is_flag=True, help="Print the expanded runs and which are cached.")
@click.option("--force", is_flag=True, help="Recompute every run.")
@click.option("--retry-failed", is_flag=True, help="Rerun runs that failed before.")
@click.option(
    "--max-runs",
    type=click.IntRange(min=1),
    default=None,
    help="Refuse sweeps that expand to more runs than this (default 10000).",
)
@output_option(
    "Sweep directory (default: outputs/<config stem>-sweep); new, empty or an earlier sweep, "
    "which is resumed."
)
def sweep(
    config,
    axes,
    zip_keys,
    workers,
    executor,
    scheduler,
    dry_run,
    force,
    retry_failed,
    max_runs,
    outdir,
):
    """Run CONFIG over the Cartesian product of axes.

    An axis is KEY=a,b,c (YAML values), KEY=range(start,stop,step) or
    KEY=linspace(a,b,n); an axis with one value sets that key for every run.  Writes
    results.csv (one row per run: run_id, key, status, error, swept parameters, summary
    columns), events.csv (all snap events with run_id) and runs/<key>/ folders.  A rerun
    skips finished runs.
    """
    from rodsim.outputs import (
        OutputError,
        check_sweep_dir,
        open_sweep_dir,
        remove_stale_temporaries,
    )
    from rodsim.sweep import MAX_RUNS

    if not axes:
        fail("sweep: give at least one KEY=VALUES axis")
    if scheduler and executor != "dask":
        fail("--scheduler: only with --executor dask")
    zipped = [k for k in zip_keys.split(",") if k]
    tasks, keys = _plan(config, list(axes), zipped, max_runs or MAX_RUNS)
    nworkers = _workers(workers)
    stem = "stdin" if config == "-" else Path(config).stem
    try:
        out = check_sweep_dir(outdir or Path("outputs") / f"{stem}-sweep")
    except OutputError as err:
        fail(str(err))
    todo, status = _cached(tasks, out, force, retry_failed)
    if dry_run:
        _dry_run(tasks, status)
    dask = _connect(executor, scheduler, nworkers, todo)
    if not todo:
        note(f"{len(tasks)} runs, all cached")
    interrupted = 0
    try:
        with open_sweep_dir(out), signals_as_interrupts():
            remove_stale_temporaries(out / "runs")
            bar, on_done = _reporter(todo)
            try:
                interrupted = _execute(todo, out, dask, nworkers, on_done, status)
            finally:
                if bar is not None:
                    bar.close()
            final = _write_tables(out, tasks, keys, status)
    except OutputError as err:
        fail(str(err))
    except OSError as err:
        fail(f"cannot write {out}: {err.strerror or err}", code=1)
    click.echo(str(out))
    if interrupted:
        done = sum(status.get(t.run_id, ("",))[0] != "" for t in tasks)
        note(
            f"interrupted: {done} of {len(tasks)} runs have a result, {len(tasks) - done} not "
            "run (results.csv says which); the same command again resumes"
        )
        sys.exit(interrupted)
    sys.exit(0 if all(st == "ok" for st in final) else 1)  # as results.csv says


def _fmt(point: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items())


def _row(out: Path, t, keys: list[str], st: str, err: str, kinds: dict):
    """One results.csv row, and the run's events (or None); ``kinds`` collects the dtype
    kind of each summary column."""
    import pandas as pd

    from rodsim.config import flatten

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


def _keep_integers(df, kinds: dict):
    """Integer summary columns stay integers when some runs have no value (pandas Int64)."""
    import pandas as pd

    for c, k in kinds.items():
        if k == {"i"} and c in df and df[c].dtype.kind == "f":
            df[c] = df[c].astype(pd.Int64Dtype())
    return df


def _write_tables(out: Path, tasks, keys: list[str], status: dict) -> list[str]:
    """Write results.csv and events.csv; returns each run's status as written."""
    import pandas as pd

    from rodsim.outputs import write_file_atomically
    from rodsim.runner import EVENT_COLUMNS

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
