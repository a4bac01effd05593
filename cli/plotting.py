"""``rodsim plot`` and ``rodsim figure``: figures from run and sweep directories."""

from __future__ import annotations

from pathlib import Path

import click

from rodsim.cli.common import fail

CONTEXT = {"help_option_names": ["-h", "--help"]}


def _target(out: Path | None, default: Path, animation: bool = False, table: bool = False) -> Path:
    """The file to write: a default name inside a rodsim directory, or a checked ``-o``
    (its suffix says the format; ``table``: a tidy CSV of the same name goes beside it)."""
    from rodsim.outputs import OutputError, check_file_target
    from rodsim.plots import figure_format, is_rodsim_figure

    target = default if out is None else out
    try:
        figure_format(target, animation)
        target = check_file_target(target, is_rodsim_figure)  # a user's file is never replaced
        if table:
            check_file_target(target.with_suffix(".csv"), is_rodsim_figure)
    except (OutputError, ValueError) as err:
        fail(str(err))
    return target


def _draw(draw, *args) -> None:
    """Draw a figure; a table that cannot be read or a file that cannot be written is an
    error with the path and the reason (exit 2), not a traceback."""
    try:
        draw(*args)
    except (ValueError, RuntimeError, KeyError) as err:
        fail(str(err))
    except OSError as err:
        where = err.filename or args[-1]
        fail(f"{where}: {err.strerror or err}")


def _run_dir(path: Path, run_id: int | None) -> Path:
    import pandas as pd

    if run_id is None:
        return path
    res = pd.read_csv(path / "results.csv") if (path / "results.csv").exists() else None
    if res is None or run_id not in set(res["run_id"]):
        fail(f"--run {run_id}: no such run in {path / 'results.csv'}")
    return path / "runs" / res.loc[res["run_id"] == run_id, "key"].iloc[0]


@click.command(context_settings=CONTEXT)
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
    "--branches",
    is_flag=True,
    help="ring.method steady: v(theta_I) of the branches, stable and unstable.",
)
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
    help="Output file (default: inside PATH): .png, .pdf or .svg, or .gif with --gif. An "
    "existing file is replaced only if rodsim wrote it.",
)
def plot(path: Path, map_keys, gif: bool, branches: bool, run_id, out: Path | None) -> None:
    """Figures from a run directory (time series, --gif), a sweep directory (--map X Y) or
    either of steady rings (--branches)."""
    from rodsim import plots

    path = _run_dir(path, run_id)
    if sum([bool(map_keys), gif, branches]) > 1:
        fail("--map, --gif and --branches: choose one")
    if branches:
        target = _target(out, path / "branches.png")
        _draw(plots.plot_branches, path, target)
    elif map_keys:
        if not (path / "results.csv").exists():
            fail(f"{path}: no results.csv (not a sweep directory)")
        target = _target(out, path / "map.png")
        _draw(plots.plot_map, path, map_keys[0], map_keys[1], target)
    else:
        needs = ["timeseries.csv", "events.csv"] if not gif else ["shapes.csv"]
        missing = [n for n in needs if not (path / n).is_file()]
        if missing:
            fail(f"{path}: no {', '.join(missing)} (not a complete run directory)")
        target = _target(out, path / ("shapes.gif" if gif else "timeseries.png"), animation=gif)
        _draw(plots.animate_shapes if gif else plots.plot_timeseries, path, target)
    click.echo(str(target))


@click.command(context_settings=CONTEXT)
@click.argument("name")
@click.argument("sweep_dir", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Figure to write: .png, .pdf or .svg (the tidy CSV goes next to it, as NAME.csv). An "
    "existing file is replaced only if rodsim wrote it.",
)
def figure(name: str, sweep_dir: Path, out: Path) -> None:
    """Draw the paper figure NAME (ring-distance, ring-velocity, ring-profile,
    beam-midheight, beam-regime) from SWEEP_DIR."""
    from rodsim.figures import make_figure

    target = _target(out, out, table=True)
    _draw(make_figure, name, sweep_dir, target)
    click.echo(str(target))
