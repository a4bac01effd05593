"""``rodsim plot`` and ``rodsim figure``: a thin layer over :func:`rodsim.plot`,
:func:`rodsim.animate` and :func:`rodsim.figure`."""

from __future__ import annotations

from pathlib import Path

import click

from rodsim.cli.common import fail

CONTEXT = {"help_option_names": ["-h", "--help"]}


def boundary_option(help_text: str):
    """``--boundary DIR`` (repeatable): rodsim boundary directories to draw."""
    return click.option(
        "--boundary",
        "boundaries",
        multiple=True,
        type=click.Path(file_okay=False, exists=True, path_type=Path),
        help=help_text + " Repeatable.",
    )


DPI_HELP = "Resolution of a PNG or GIF, in dots per inch (default 150; a PDF or SVG is vector)."


def _target(out: Path | None, default: Path, animation: bool = False, table: bool = False) -> Path:
    """The file to write: a default name inside a rodsim directory, or a checked ``-o``
    (its suffix says the format; ``table``: a tidy CSV of the same name goes beside it)."""
    from rodsim.files.markers import OutputError
    from rodsim.files.outputs import check_file_target
    from rodsim.plots.common import figure_format, is_rodsim_figure

    target = default if out is None else out
    try:
        figure_format(target, animation)
        target = check_file_target(target, is_rodsim_figure)  # a user's file is never replaced
        if table:
            check_file_target(target.with_suffix(".csv"), is_rodsim_figure)
    except (OutputError, ValueError) as err:
        fail(str(err))
    return target


def _draw(draw, *args, **kw) -> None:
    """Draw a figure; a table that cannot be read or a file that cannot be written is an
    error with the path and the reason (exit 2), not a traceback."""
    try:
        draw(*args, **kw)
    except KeyError as err:  # a table without a column the figure needs
        fail(f"{getattr(args[0], 'path', args[0])}: a table it read lacks the column {err}")
    except (ValueError, RuntimeError, FileNotFoundError) as err:
        fail(str(err).strip("'\""))
    except OSError as err:
        where = err.filename or kw.get("output") or args[-1]
        fail(f"{where}: {err.strerror or err}")


def _say_stride(run) -> None:
    """A word when the animation shows every k-th of the run's uniform times."""
    from rodsim.cli.common import note
    from rodsim.plots.run_plots import MAX_GIF_FRAMES, gif_times

    times, stride = gif_times(run)
    if stride > 1:
        note(
            f"note: {times.size} frames, every {stride}th of the run's shapes (a GIF holds at "
            f"most {MAX_GIF_FRAMES})"
        )


def _result(path: Path, run_id: int | None):
    """The run or sweep of ``path`` (``--run``: one run of a sweep)."""
    import rodsim

    try:
        result = rodsim.load(path)
    except (FileNotFoundError, ValueError) as err:
        fail(str(err))
    if run_id is None:
        return result
    if not isinstance(result, rodsim.Sweep):
        fail(f"--run {run_id}: {path} is a run, not a sweep directory")
    try:
        return result.run(run_id)
    except KeyError:
        fail(f"--run {run_id}: no such run in {path / 'results.csv'}")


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
@click.option(
    "--vs",
    "vs_key",
    default=None,
    metavar="KEY",
    help="A sweep's result (--y, default its headline: period, velocity) against one swept "
    "KEY, with the runs' error bars.",
)
@click.option(
    "--y",
    "column",
    default=None,
    metavar="COLUMN",
    help="The timeseries.csv column to draw against t (default: mid_height or distance); "
    "with --vs, the results.csv column.",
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
@click.option("--dpi", type=click.IntRange(10, 2400), default=None, help=DPI_HELP)
@boundary_option("With --map: draw the curves of a rodsim boundary directory over the map.")
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Output file (default: inside PATH): .png, .pdf or .svg, or .gif with --gif. An "
    "existing file is replaced only if rodsim wrote it.",
)
def plot(path: Path, map_keys, vs_key, column, gif, branches, run_id, dpi, boundaries, out) -> None:
    """Figures of a run or a sweep directory.

    A run: its time series (--y COLUMN), the wave of a steady ring, the shape of a static
    state, or --gif its shapes.  A sweep: every run's time series, --map X Y, --vs KEY (a
    result against one key, with error bars), or one run with --run.  A steady ring, run or
    sweep: --branches.  Each figure has a name of its own in PATH (map.png,
    map-boundary.png, period-vs-light.intensity.png, timeseries-energy.png, ...).
    """
    import rodsim
    from rodsim.api.drawing import default_name

    chosen = [
        n
        for n, on in (
            ("--map", map_keys),
            ("--vs", vs_key),
            ("--gif", gif),
            ("--branches", branches),
        )
        if on
    ]
    if len(chosen) > 1 or (column and chosen and chosen != ["--vs"]):
        fail(f"{', '.join(chosen + (['--y'] if column else []))}: choose one")
    if boundaries and not map_keys:
        fail("--boundary: draws a boundary over a map: add --map X Y")
    result = _result(path, run_id)
    where = result.path
    if vs_key:
        if not isinstance(result, rodsim.Sweep):
            fail(f"{path}: --vs needs a sweep directory (with results.csv)")
        kind, options = "vs", {"vs": vs_key, "y": column}
    elif branches:
        kind, options = "branches", {}
    elif map_keys:
        if not isinstance(result, rodsim.Sweep):
            fail(f"{path}: --map needs a sweep directory (with results.csv)")
        bounds = [_result(b, None) for b in boundaries]
        kind, options = "map", {"map": tuple(map_keys), "boundary": bounds}
    elif gif:
        if isinstance(result, rodsim.Sweep):
            fail(f"{path}: --gif animates one run: add --run RUN_ID")
        target = _target(out, where / "shapes.gif", animation=True)
        _draw(rodsim.animate, result, target, dpi=dpi)
        _say_stride(result)
        click.echo(str(target))
        return
    else:
        kind, options = None, {"y": column}
    try:
        name = default_name(
            result,
            None if kind == "vs" else kind,
            options.get("y"),
            options.get("map"),
            options.get("vs"),
            bool(options.get("boundary")),
        )
    except ValueError as err:
        fail(str(err))
    target = _target(out, where / name)
    _draw(rodsim.plot, result, kind=kind, output=target, dpi=dpi, **options)
    click.echo(str(target))


@click.command(context_settings=CONTEXT)
@click.argument("name")
@click.argument("sweep_dir", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option("--dpi", type=click.IntRange(10, 2400), default=None, help=DPI_HELP)
@boundary_option("beam-diagram, ring-diagram: a rodsim boundary directory to draw.")
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Figure to write: .png, .pdf or .svg (the tidy CSV goes next to it, as NAME.csv). An "
    "existing file is replaced only if rodsim wrote it.",
)
def figure(name: str, sweep_dir: Path, dpi, boundaries, out: Path) -> None:
    """Draw the paper figure NAME (ring-distance, ring-velocity, ring-profile,
    beam-midheight, beam-regime; beam-diagram and ring-diagram with --boundary) from
    SWEEP_DIR."""
    import rodsim

    target = _target(out, out, table=True)
    if not (sweep_dir / "results.csv").exists():
        fail(f"{sweep_dir}: no results.csv (not a sweep directory, or run the sweep first)")
    bounds = [_result(b, None) for b in boundaries]
    _draw(rodsim.figure, name, _result(sweep_dir, None), output=target, dpi=dpi, boundary=bounds)
    click.echo(str(target))
