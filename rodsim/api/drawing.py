"""rodsim's figures from Python: :func:`plot`, :func:`figure`, :func:`animate`,
:func:`savefig`, and the figure kinds behind them.

Each takes a result -- a :class:`rodsim.Run`, a :class:`rodsim.Sweep`, or the path of a run
or sweep directory -- and an optional matplotlib ``ax``, and returns the matplotlib figure,
so a notebook can restyle it, add to it or lay several out.  Given ``output``, the figure is
also written, in the format of the suffix (``.pdf`` and ``.svg`` as vectors, ``.png`` at
``dpi``), atomically and stamped as rodsim's; a file rodsim did not write is never replaced
(:class:`rodsim.OutputError`).  ``rodsim plot`` and ``rodsim figure`` are these functions.

>>> import rodsim
>>> fig = rodsim.plot(rodsim.run("configs/default.yaml"))          # doctest: +SKIP
>>> fig, table = rodsim.figure("beam-regime", "outputs/beam-map")  # doctest: +SKIP
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rodsim.api import Run, Sweep, load
from rodsim.core.table import pd
from rodsim.files.outputs import check_file_target
from rodsim.plots.common import check_dpi, figure_format, is_rodsim_figure, save_figure
from rodsim.plots.figures import RECIPES, draw_figure, write_figure
from rodsim.plots.run_plots import (
    animate_shapes,
    is_steady_wave,
    plot_result,
    plot_shape,
    plot_timeseries,
    plot_wave,
)
from rodsim.plots.sweep_plots import check_vs_key, plot_branches, plot_map, plot_vs, vs_column
from rodsim.runs.arguments import check_count, check_path
from rodsim.runs.config_rules import ConfigError

__all__ = [
    "FIGURES",
    "animate",
    "figure",
    "plot",
    "plot_branches",
    "plot_map",
    "plot_shape",
    "plot_timeseries",
    "plot_vs",
    "plot_wave",
    "savefig",
]

FIGURES = tuple(RECIPES)
"""The names of the paper's figures (:func:`figure`)."""


def _result(result: Any, name: str = "result") -> Any:
    """A run or sweep, read from its directory when given a path."""
    if isinstance(result, (str, os.PathLike)):
        return load(result)
    if (
        isinstance(result, (Run, Sweep))
        or all(hasattr(result, a) for a in ("config", "summary", "timeseries"))
        or all(hasattr(result, a) for a in ("path", "results"))
    ):
        return result
    raise ConfigError(
        [f"{name}: {type(result).__name__} given; expected a rodsim.Run, a rodsim.Sweep or "
         "the path of a run or sweep directory"]
    )  # fmt: skip


def _check_axes(ax: Any) -> None:
    if ax is not None and not (hasattr(ax, "figure") and hasattr(ax, "plot")):
        raise ConfigError([f"ax: {type(ax).__name__} given; expected a matplotlib Axes"])


def _check_dpi_arg(dpi: Any) -> None:
    if dpi is not None:
        check_count("dpi", dpi, 10, 2400)


def savefig(fig: Any, output: str | Path, dpi: int | None = None) -> Path:
    """Write ``fig`` to ``output`` in the format of its suffix (``.png`` at ``dpi``, default
    150; ``.pdf`` and ``.svg`` as vectors), atomically, stamped as rodsim's.  An existing
    file is replaced only if rodsim wrote it (:class:`rodsim.OutputError` otherwise)."""
    out = Path(output)
    figure_format(out)
    check_dpi(out, dpi)
    out = check_file_target(out, is_rodsim_figure)
    return save_figure(fig, out, dpi, close=False)


def _kind(
    result: Any,
    kind: str | None,
    y: str | None,
    map: tuple[str, str] | None,
    boundary=(),
    vs: str | None = None,
) -> Callable:
    kinds: dict[str, Callable] = {
        "timeseries": lambda r, ax: plot_timeseries(r, y, ax),
        "shape": plot_shape,
        "wave": lambda r, ax: plot_wave(r, None if ax is None else [ax]),
        "branches": plot_branches,
        "map": lambda r, ax: plot_map(r, *map, ax=ax, boundaries=boundary),
        "vs": lambda r, ax: plot_vs(r, vs, y, ax),
    }
    if vs is not None:
        if kind not in (None, "vs") or map is not None:
            raise ValueError("vs= draws a result against one key: not with a map or a kind")
        return kinds["vs"]
    if kind == "vs":
        raise ValueError("kind 'vs': give vs=KEY, the swept key to draw against")
    if map is not None and kind in (None, "map"):
        if len(map) != 2:
            raise ValueError(f"map={map!r}: give two swept keys (x, y)")
        return kinds["map"]
    if kind is None:
        return lambda r, ax: plot_result(r, y, ax)
    if kind not in kinds:
        raise ValueError(f"kind {kind!r}: expected one of {', '.join(kinds)}")
    if kind == "map":
        raise ValueError("kind 'map': give map=(x, y), the two swept keys")
    return kinds[kind]


def plot(
    result: Any,
    kind: str | None = None,
    *,
    y: str | None = None,
    map: tuple[str, str] | None = None,
    vs: str | None = None,
    ax: Any = None,
    output: str | Path | None = None,
    dpi: int | None = None,
    boundary: Any = (),
) -> Any:
    """Draw a run or a sweep; returns the matplotlib figure.

    Parameters
    ----------
    result : Run, Sweep, str or Path
        A result, or the directory of one.
    kind : {None, "timeseries", "shape", "wave", "branches", "map", "vs"}
        None: what suits the result (a run's time series, a steady ring's wave, a static
        state's shape, a sweep's runs overlaid).  ``"map"`` needs ``map``, ``"vs"`` ``vs``.
    y : str, optional
        The ``timeseries`` column to draw against t (default mid-height or distance); with
        ``vs``, the sweep's result column (default its headline: the period, the velocity).
    map : (str, str), optional
        The two swept keys of a sweep's map (the beam's regimes, the ring's velocities).
    vs : str, optional
        A swept key: the sweep's result ``y`` against it, with the runs' error bars
        (:func:`rodsim.plots.sweep_plots.plot_vs`; ``rodsim plot DIR --vs KEY``).
    boundary : Run, path, or a list of them
        Boundary results (:func:`rodsim.boundary`) drawn over the map.
    ax : matplotlib Axes, optional
        Draw there instead of on a new figure.
    output, dpi
        Also write the figure (:func:`savefig`).

    Raises
    ------
    ValueError
        For a result that has nothing of that kind (a column it does not have, a map of a
        run, a map over a key the sweep does not vary, branches of a time-stepping run).
    """
    result = _result(result)
    _check_axes(ax)
    _check_dpi_arg(dpi)
    output = check_path("output", output)
    for name, v in (("kind", kind), ("y", y), ("vs", vs)):
        if v is not None and not isinstance(v, str):
            raise ConfigError([f"{name}: {type(v).__name__} given; expected a string"])
    if map is not None and not (
        isinstance(map, (tuple, list)) and len(map) == 2 and all(isinstance(k, str) for k in map)
    ):
        raise ConfigError([f"map: {map!r}; give two swept keys, (x, y)"])
    if output is not None:  # refuse a bad target before drawing
        figure_format(Path(output))
        check_dpi(Path(output), dpi)
    if (map is not None or kind == "map") and not isinstance(result, Sweep):
        raise ValueError("a map is drawn from a sweep, not from a single run")
    if (vs is not None or kind == "vs") and not isinstance(result, Sweep):
        raise ValueError("vs= draws a sweep's result against a swept key, not a single run")
    if vs is not None and not isinstance(vs, str):
        raise ValueError(f"vs={vs!r}: give one swept key (a dotted name)")
    bounds = [_result(b) for b in (boundary if isinstance(boundary, (list, tuple)) else [boundary])]
    if bounds and map is None:
        raise ValueError("a boundary is drawn over a map: give map=(x, y)")
    fig = _kind(result, kind, y, map, bounds, vs)(result, ax)
    if output is not None:
        savefig(fig, output, dpi)
    return fig


def figure(
    name: str,
    sweep: Any,
    output: str | Path | None = None,
    dpi: int | None = None,
    boundary: Any = (),
) -> tuple[Any, pd.DataFrame]:
    """The paper's figure ``name`` (one of :data:`FIGURES`) of a sweep: ``(figure, table)``,
    the table holding exactly what the figure plots.  Given ``output``, both are written
    (the table as ``output`` with the suffix ``.csv``).  ``boundary``: the boundary results
    a ``*-diagram`` figure draws over its map."""
    if not isinstance(name, str):
        raise ConfigError([f"name: {type(name).__name__} given; expected one of {FIGURES}"])
    sweep = _result(sweep, "sweep")
    _check_dpi_arg(dpi)
    bounds = [
        _result(b, "boundary")
        for b in (boundary if isinstance(boundary, (list, tuple)) else [boundary])
    ]
    output = check_path("output", output)
    if output is None:
        return draw_figure(name, sweep, bounds)
    out = Path(output)
    figure_format(out)
    check_dpi(out, dpi)
    out = check_file_target(out, is_rodsim_figure)
    check_file_target(out.with_suffix(".csv"), is_rodsim_figure)
    fig, table = draw_figure(name, sweep, bounds)
    write_figure(fig, table, out, dpi, close=False)
    return fig, table


def animate(run: Any, output: str | Path, fps: int = 10, dpi: int | None = None) -> Path:
    """Write a run's shapes (recorded every ``output.shape_every``) as an animated GIF at
    ``fps`` frames per second; returns its path."""
    out = check_path("output", output, optional=False)
    fps = check_count("fps", fps, 1, 100)
    _check_dpi_arg(dpi)
    run = _result(run, "run")
    figure_format(out, animation=True)
    out = check_file_target(out, is_rodsim_figure)
    return animate_shapes(run, out, fps, dpi)


def default_name(
    result: Any,
    kind: str | None = None,
    y: str | None = None,
    map: tuple[str, str] | None = None,
    vs: str | None = None,
    boundary: bool = False,
) -> str:
    """The file ``rodsim plot`` writes a figure to inside its directory, named after what it
    draws, so that one plot never replaces another: ``map.png``, ``map-boundary.png``,
    ``period-vs-light.intensity.png``, ``branches.png``, ``wave.png``, ``shape.png``,
    ``timeseries.png`` (``timeseries-energy.png`` for ``y="energy"``)."""
    if vs is not None:
        where = Path(result.path) / "results.csv"
        check_vs_key(result.results, vs, where)
        column = y or vs_column(result.results, None, where)
        return f"{column}-vs-{vs}.png"
    if map is not None or kind == "map":
        return "map-boundary.png" if boundary else "map.png"
    if kind in ("branches", "shape", "wave"):
        return f"{kind}.png"
    if kind is None and y is None and not isinstance(result, Sweep):
        if "boundary" in result.tables:
            return "curves.png"
        if "onset" in result.tables:
            return "onset.png"
        if is_steady_wave(result):
            return "wave.png"
        if result.timeseries.empty:
            return "shape.png"
    return f"timeseries-{y}.png" if y else "timeseries.png"
