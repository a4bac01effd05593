"""``rodsim sweep``: expand axes, reuse finished runs, execute the rest, write the tables."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from rodsim.cli.common import (
    EXIT_CODES_HELP,
    accuracy_option,
    exit_code_of,
    fail,
    note,
    note_kernels,
    output_option,
    progress_bar,
    signals_as_interrupts,
)

CONTEXT = {"help_option_names": ["-h", "--help"]}


def _plan(config: str, axes: list[str], zip_keys: list[str], max_runs: int, outdir):
    """Tasks (resolved configs with keys), the swept keys and the sweep directory (checked);
    exits 2 on any problem (:func:`rodsim.api.sweeps.plan_sweep`)."""
    from rodsim.api.sweeps import plan_sweep
    from rodsim.files.markers import OutputError
    from rodsim.runs.config_rules import ConfigError
    from rodsim.sweeps.grid import SweepError, parse_axis

    try:
        parsed = [parse_axis(a, max_runs) for a in axes]
        return plan_sweep(Path(config), parsed, None, zip_keys, max_runs, outdir)
    except SweepError as err:
        fail(str(err))
    except ConfigError as err:
        fail(err.problems)
    except OutputError as err:
        fail(str(err))


def _workers(requested: int | None) -> int:
    from rodsim.api.sweeps import local_workers
    from rodsim.sweeps.grid import SweepError

    try:
        n = local_workers(requested)
    except SweepError as err:
        fail(f"--{err}")
    if requested is not None and requested > n:
        note(f"note: --workers {requested}: the local pool runs at most {n} on this machine")
    return n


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
    click.echo(pd.DataFrame(rows).to_string(index=False))
    sys.exit(0)


def _reporter(todo):
    """``(bar, reporter)``: a tqdm bar on a terminal (None otherwise), and the
    :class:`~rodsim.sweeps.campaign.Reporter` that prints one line per run on stderr (above the bar)
    and the tally at the end (:func:`rodsim.sweeps.campaign.describe_row`, :func:`tally_text`).

    When every run is cached nothing is printed but ``N runs, all cached`` (said before): the
    results are those of the earlier sweep.
    """
    from rodsim.sweeps.campaign import Reporter

    bar = progress_bar(len(todo), "runs") if todo else None

    def say(text: str) -> None:
        if bar is not None:
            bar.write(text, file=sys.stderr)
        else:
            note(text)

    def on_run(done) -> None:
        say(done.text)
        if bar is not None and not done.cached:
            bar.update(1)

    return bar, Reporter(on_run, say if todo else None, show_cached=bool(todo))


def _connect(executor: str, scheduler: str | None, nworkers: int, todo):
    """The Dask client and cluster of ``--executor dask`` (None, None otherwise), connected
    before the sweep directory is touched: exit 2 if there is no scheduler to use."""
    from rodsim.sweeps.executors import connect_dask
    from rodsim.sweeps.grid import SweepError

    if executor != "dask" or not todo:
        return None, None
    try:
        return connect_dask(scheduler, nworkers)
    except SweepError as err:
        fail(str(err))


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
@accuracy_option("each run's headline")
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
    accuracy,
):
    """Run CONFIG over the Cartesian product of axes.

    An axis is KEY=a,b,c (YAML values), KEY=range(start,stop,step) or
    KEY=linspace(a,b,n); an axis with one value sets that key for every run.  Writes
    results.csv (one row per run: run_id, key, status, error, swept parameters, summary
    columns), events.csv (all snap events with run_id) and runs/<key>/ folders.  A rerun
    skips finished runs.  stderr gets a line per run (its parameters, status, regime,
    headline with its error; reused runs marked cached) and a tally of the statuses and
    regimes; stdout only the sweep directory.
    """
    from rodsim.files.markers import OutputError
    from rodsim.sweeps.campaign import run_planned, split_cached
    from rodsim.sweeps.grid import MAX_RUNS, SweepError

    if not axes:
        fail("sweep: give at least one KEY=VALUES axis")
    if scheduler and executor != "dask":
        fail("--scheduler: only with --executor dask")
    zipped = [k for k in zip_keys.split(",") if k]
    axes = [*axes, f"time.accuracy={accuracy!r}"] if accuracy is not None else list(axes)
    tasks, keys, out = _plan(config, axes, zipped, max_runs or MAX_RUNS, outdir)
    nworkers = _workers(workers)
    todo, status = split_cached(tasks, out, force, retry_failed, note)
    if dry_run:
        _dry_run(tasks, status)
    dask = _connect(executor, scheduler, nworkers, todo)
    if not todo:
        note(f"{len(tasks)} runs, all cached")
    else:
        note_kernels()
    bar, reporter = _reporter(todo)
    try:
        with signals_as_interrupts():
            final, stop = run_planned(out, tasks, keys, todo, status, nworkers, dask, reporter)
    except SweepError as err:
        fail(str(err))
    except OutputError as err:
        fail(str(err))
    except OSError as err:
        fail(f"cannot write {out}: {err.strerror or err}", code=1)
    finally:
        if bar is not None:
            bar.close()
    interrupted = exit_code_of(stop) if stop is not None else 0
    click.echo(str(out))
    if interrupted:
        done = sum(status.get(t.run_id, ("",))[0] != "" for t in tasks)
        note(
            f"interrupted: {done} of {len(tasks)} runs have a result, {len(tasks) - done} not "
            "run (results.csv says which); the same command again resumes"
        )
        sys.exit(interrupted)
    sys.exit(0 if all(st == "ok" for st in final) else 1)  # as results.csv says
