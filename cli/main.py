"""``rodsim`` command line: a thin click layer over the library (config, outputs, sweep)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import click
import pandas as pd
import yaml

import rodsim
from rodsim.config import DEFAULTS, RULES, ConfigError, load_config
from rodsim.outputs import flat_params, write_run
from rodsim.runner import EVENT_COLUMNS
from rodsim.sweep import (
    SweepError,
    Task,
    cached_status,
    execute,
    execute_dask,
    expand,
    run_key,
)


def _fail(lines: list[str]) -> None:
    for line in lines:
        click.echo(f"error: {line}", err=True)
    sys.exit(2)


@click.group()
@click.version_option(rodsim.__version__, prog_name="rodsim")
def main() -> None:
    """Discrete elastic rod simulations of light-driven strips."""


@main.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("overrides", nargs=-1)
@click.option(
    "-o",
    "--output",
    "outdir",
    type=click.Path(path_type=Path),
    default=None,
    help="Output directory (default: outputs/<config stem>).",
)
def run(config: Path, overrides: tuple[str, ...], outdir: Path | None) -> None:
    """Run one simulation from CONFIG with optional KEY=VALUE overrides."""
    try:
        cfg = load_config(config, list(overrides))
    except ConfigError as err:
        _fail(err.problems)
    out = outdir or Path("outputs") / config.stem
    try:
        result = write_run(out, cfg)
    except Exception as exc:  # a failed run writes nothing and says why, without a traceback
        click.echo(f"error: run failed: {type(exc).__name__}: {exc}", err=True)
        sys.exit(1)
    click.echo(str(out))
    if not result["ok"]:
        summ = result.get("summary", {})
        click.echo(f"status {summ.get('status', '?')}: {summ.get('reason', '')}", err=True)
    sys.exit(0 if result["ok"] else 1)


@main.command()
def schema() -> None:
    """Print the JSON schema of a config."""
    props: dict = {}
    for key, rule in RULES.items():
        node = props
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(
                p, {"type": "object", "properties": {}, "additionalProperties": False}
            )["properties"]
        entry: dict = {
            "integer": {"type": "integer"},
            "float": {"type": "number"},
            "str": {"type": "string"},
            "bool": {"type": "boolean"},
        }.get(rule.kind, {"enum": list(rule.choices)})
        if rule.kind in ("int", "float"):
            entry = {"type": "integer" if rule.kind == "int" else "number"}
            if rule.lo is not None:
                entry["exclusiveMinimum" if rule.lo_open else "minimum"] = rule.lo
            if rule.hi is not None:
                entry["exclusiveMaximum" if rule.hi_open else "maximum"] = rule.hi
        default = DEFAULTS
        for p in parts:
            default = default.get(p) if isinstance(default, dict) else None
        if default is not None and not (isinstance(default, float) and default == float("inf")):
            entry["default"] = default
        node[parts[-1]] = entry
    doc = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "rodsim config",
        "type": "object",
        "properties": props,
        "additionalProperties": False,
    }
    click.echo(json.dumps(doc, indent=2))


@main.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("overrides", nargs=-1)
def show(config: Path, overrides: tuple[str, ...]) -> None:
    """Print the resolved config (defaults filled in, overrides applied) as YAML."""
    try:
        cfg = load_config(config, list(overrides))
    except ConfigError as err:
        _fail(err.problems)
    click.echo(yaml.safe_dump(cfg, sort_keys=False), nl=False)


@main.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("axes", nargs=-1)
@click.option("--zip", "zip_keys", default="", help="Comma-separated swept keys to zip.")
@click.option("--workers", type=int, default=None, help="Processes (default min(2, cores)).")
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
    "-o",
    "--output",
    "outdir",
    type=click.Path(path_type=Path),
    default=None,
    help="Sweep directory (default: outputs/<config stem>-sweep).",
)
def sweep(
    config, axes, zip_keys, workers, executor, scheduler, dry_run, force, retry_failed, outdir
):
    """Run CONFIG over KEY=a,b,c / KEY=range(a,b,s) / KEY=linspace(a,b,n) axes.

    Writes results.csv (one row per run: run_id, key, status, error, swept parameters,
    summary columns), events.csv (all snap events with run_id) and runs/<key>/ folders.
    Exit code 0: all runs ok; 1: some failed (tables still written); 2: bad input; 130:
    interrupted.
    """
    if not axes:
        _fail(["sweep: give at least one KEY=VALUES axis"])
    try:
        keys, points = expand(list(axes), [k for k in zip_keys.split(",") if k])
    except SweepError as err:
        _fail([str(err)])
    tasks, problems = [], []
    for i, point in enumerate(points):
        try:
            cfg = load_config(
                config,
                [
                    f"{k}={yaml.safe_dump(v).strip().removesuffix('...')}".strip()
                    for k, v in point.items()
                ],
            )
        except ConfigError as err:
            problems += [f"run {i} ({_fmt(point)}): {p}" for p in err.problems]
            continue
        tasks.append(Task(i, run_key(cfg), cfg, point))
    if problems:
        _fail(problems)
    out = outdir or Path("outputs") / f"{config.stem}-sweep"
    todo, status = [], {}
    for t in tasks:
        prev = None if force else cached_status(out / "runs" / t.key)
        if prev is None or (retry_failed and prev[0] != "ok"):
            todo.append(t)
        else:
            status[t.run_id] = prev
    if dry_run:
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
    nworkers = workers or min(2, os.cpu_count() or 1)
    bar = None
    if sys.stderr.isatty() and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), file=sys.stderr, unit="run")

    def on_done(task, st, err):
        if bar is not None:
            bar.update(1)
        click.echo(f"run {task.run_id} {task.key} {st}{': ' + err if err else ''}", err=True)

    interrupted = False
    if scheduler and executor != "dask":
        _fail(["--scheduler: only with --executor dask"])
    try:
        if executor == "dask" and todo:
            status.update(execute_dask(todo, out, scheduler, nworkers, on_done))
        else:
            status.update(execute(todo, out, nworkers, on_done))
    except KeyboardInterrupt:
        interrupted = True
        # runs that finished before the interrupt are on disk: read their status back
        for t in todo:
            if t.run_id not in status:
                prev = cached_status(out / "runs" / t.key)
                if prev is not None:
                    status[t.run_id] = prev
    except SweepError as err:
        _fail([str(err)])
    finally:
        if bar is not None:
            bar.close()
    _write_tables(out, tasks, keys, status)
    click.echo(str(out))
    if interrupted:
        sys.exit(130)
    sys.exit(0 if all(status.get(t.run_id, ("", ""))[0] == "ok" for t in tasks) else 1)


@main.command()
@click.argument("path", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option(
    "--map",
    "map_keys",
    nargs=2,
    default=None,
    metavar="X Y",
    help="A sweep's map over two swept keys (regime or steady velocity).",
)
@click.option("--gif", is_flag=True, help="Animated GIF of a run's shapes.")
@click.option(
    "--run",
    "run_id",
    type=int,
    default=None,
    help="With a sweep directory: plot run RUN_ID of the sweep.",
)
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Output file (default: inside PATH).",
)
def plot(path: Path, map_keys, gif: bool, run_id: int | None, out: Path | None) -> None:
    """Figures from a run directory (time series, --gif) or a sweep directory (--map X Y)."""
    from rodsim import plots

    if run_id is not None:
        res = pd.read_csv(path / "results.csv") if (path / "results.csv").exists() else None
        if res is None or run_id not in set(res["run_id"]):
            _fail([f"--run {run_id}: no such run in {path / 'results.csv'}"])
        path = path / "runs" / res.loc[res["run_id"] == run_id, "key"].iloc[0]
    try:
        if map_keys:
            if not (path / "results.csv").exists():
                _fail([f"{path}: no results.csv (not a sweep directory)"])
            target = out or path / "map.png"
            plots.plot_map(path, map_keys[0], map_keys[1], target)
        else:
            if not (path / "timeseries.csv").exists():
                _fail([f"{path}: no timeseries.csv (not a run directory)"])
            target = out or path / ("shapes.gif" if gif else "timeseries.png")
            (plots.animate_shapes if gif else plots.plot_timeseries)(path, target)
    except (ValueError, RuntimeError) as err:
        _fail([str(err)])
    click.echo(str(target))


@main.command()
@click.argument("name")
@click.argument("sweep_dir", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="PNG to write (the tidy CSV goes next to it).",
)
def figure(name: str, sweep_dir: Path, out: Path) -> None:
    """Draw the paper figure NAME (ring-distance, ring-velocity, ring-profile,
    beam-midheight, beam-regime) from SWEEP_DIR."""
    from rodsim.figures import make_figure

    try:
        make_figure(name, sweep_dir, out)
    except (ValueError, RuntimeError) as err:
        _fail([str(err)])
    click.echo(str(out))


def _fmt(point: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items())


def _write_tables(out: Path, tasks: list[Task], keys: list[str], status: dict) -> None:
    rows, events = [], []
    for t in tasks:
        st, err = status.get(t.run_id, ("not-run", "interrupted before it finished"))
        row = {
            "run_id": t.run_id,
            "key": t.key,
            "status": st,
            "error": err,
            # swept columns hold the resolved values (pi/4 -> 0.785...)
            **{k: flat_params(t.cfg).get(k, t.params[k]) for k in keys},
        }
        rundir = out / "runs" / t.key
        if st == "ok" or st == "failed":
            summ = pd.read_csv(rundir / "summary.csv").iloc[0].to_dict()
            params = set(flat_params(t.cfg))
            row.update({k: v for k, v in summ.items() if k not in params and k != "status"})
            ev = pd.read_csv(rundir / "events.csv")
            if len(ev):
                ev.insert(0, "run_id", t.run_id)
                events.append(ev)
        rows.append(row)
    table = pd.DataFrame(rows)
    ev_table = (
        pd.concat(events, ignore_index=True)
        if events
        else pd.DataFrame(columns=["run_id", *EVENT_COLUMNS])
    )
    out.mkdir(parents=True, exist_ok=True)
    for name, df in (("results.csv", table), ("events.csv", ev_table)):
        tmp = out / f".{name}.tmp"
        tmp.write_text(df.to_csv(index=False))
        os.replace(tmp, out / name)


if __name__ == "__main__":  # pragma: no cover
    main()
