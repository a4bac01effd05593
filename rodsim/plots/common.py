"""The drawing board of rodsim's figures: the canvas, the formats and how a figure is
written, the tables a figure reads, labels, legends and styles (matplotlib, Agg canvas; an
optional extra).

The figures themselves are in :mod:`rodsim.plots.run_plots` (one run),
:mod:`rodsim.plots.sweep_plots`
(a sweep) and :mod:`rodsim.plots.figures` (the paper's figures).  Every drawing function there
takes a result -- a :class:`rodsim.Run` or a :class:`rodsim.Sweep`, or anything with the same
attributes: a run's ``config``, ``summary``, ``timeseries``, ``events``, ``shapes`` and
``tables``; a sweep's ``path`` and ``results`` -- and an optional matplotlib ``ax``, draws on
it (or on a new figure) and returns the figure.  Nothing is written until
:func:`save_figure`, which writes the format of the file's suffix.

No figure claims more than its data: a title names only the parameters that are the same for
every curve, a legend names every parameter that differs, no two curves share a style
(:func:`series_styles`), and a value smaller than its own error estimate prints as 0
(:func:`tidy`).
"""

from __future__ import annotations

import functools
import itertools
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rodsim.core.table import pd, swept_keys
from rodsim.files.outputs import read_config_file
from rodsim.files.writing import write_file_atomically
from rodsim.plots.notebook import show_once

__all__ = [
    "DEFAULT_DPI",
    "FIGURE_FORMATS",
    "LABELS",
    "LINESTYLES",
    "REGIME_COLOURS",
    "SOFTWARE",
    "SNAP_CAPTION",
    "SNAP_STYLES",
    "SYMBOLS",
    "angle_text",
    "check_dpi",
    "colours",
    "describe",
    "figure_format",
    "fixed_title",
    "is_rodsim_figure",
    "is_sweep",
    "MAX_CURVES",
    "label",
    "light_arrow",
    "new_axes",
    "note",
    "ok_runs",
    "pyplot",
    "read_table",
    "run_config",
    "run_table",
    "save_figure",
    "series_styles",
    "style_legend",
    "snap_lines",
    "sweep_title",
    "swept_keys",
    "tidy",
    "value_text",
]

SOFTWARE = "rodsim"
"""Written into every figure rodsim makes (PNG ``Software``, PDF and SVG ``Creator``, GIF
comment), so that a later run recognises the file as its own and may replace it."""

DEFAULT_DPI = 150
"""Resolution of a PNG (and of a GIF's frames) when none is given."""

LABELS = {
    "light.theta_I": r"$\theta_I$ (rad)",
    "light.intensity": r"$\Lambda L$",
    "clamped.end_distance": r"$l_f / L$",
    "rod.nodes": "N (nodes)",
    "time.dt": r"$\Delta t / \tau$",
    "time.rtol": "rtol",
    "light.width": "light width / L",
    "prescribed.amplitude": r"patch amplitude $\kappa_0 L$",
    "t": r"t / $\tau$",
    "mid_height": "mid-height / L",
    "distance": "distance rolled / L",
    "velocity": r"velocity $v\,\tau / L$",
    "energy": r"bending energy $E\,L / B$",
    "period": r"period / $\tau$",
    "first_snap_time": r"first snap time / $\tau$",
    "steady_velocity": r"steady velocity $v\,\tau / L$",
    "n_snaps": "snaps",
}
"""Axis labels (symbols and units) of the usual swept keys and time-series columns."""

SYMBOLS = {
    "light.theta_I": r"$\theta_I$",
    "light.intensity": r"$\Lambda L$",
    "clamped.end_distance": r"$l_f/L$",
    "rod.nodes": "N",
}
"""Short names of config keys in legends and titles."""

REGIME_COLOURS = {  # colour-blind safe (Okabe & Ito)
    "static": "#0072B2",
    "single-snap": "#E69F00",
    "periodic": "#009E73",
    "other": "#CC79A7",
    "rolling": "#009E73",
    "resting": "#0072B2",
    "tumbling": "#D55E00",
    "not-steady": "#CC79A7",
    "unstable-wave": "#F0E442",
    "no-wave": "#999999",
    "not ok": "#BBBBBB",
}


def label(key: str) -> str:
    """Axis label of a config key or a table column: its symbol and unit where known."""
    return LABELS.get(key, key)


def tidy(value: float, error: float = math.nan, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits, or ``0`` when it is smaller than its own
    error estimate ``error`` (or than ``1e-12`` of nothing: round-off of a zero).

    A velocity of ``2e-16`` with an error of ``1e-9`` is printed ``0``: its digits are noise.
    """
    v = float(value)
    if not math.isfinite(v):
        return "-"
    floor = float(error) if math.isfinite(float(error)) else 0.0
    if abs(v) <= max(floor, 1e-12):
        return "0"
    return f"{v:.{digits}g}"


# ----------------------------------------------------------------------------- canvas, files


def _matplotlib():
    """matplotlib (optional: imported on the first figure, with a clear error where it is
    missing)."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - optional extra
        raise RuntimeError("plots need matplotlib: pip install 'rodsim[plot]'") from exc
    return matplotlib


def pyplot():
    """``matplotlib.pyplot``, on the Agg canvas unless the user chose a backend (pyplot
    already imported, or ``MPLBACKEND`` set, as a notebook does)."""
    matplotlib = _matplotlib()
    if "matplotlib.pyplot" not in sys.modules and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")  # a user's choice (a notebook's inline backend) is kept
    import matplotlib.pyplot as plt

    return plt


def _pyplot_in_use() -> bool:
    """Whether the user works with pyplot: imported already (a notebook, a script) or a
    backend chosen (``MPLBACKEND``)."""
    return "matplotlib.pyplot" in sys.modules or bool(os.environ.get("MPLBACKEND"))


def subplots(*args: Any, figsize=None, dpi=None, **kw: Any):
    """``(figure, axes)`` as ``pyplot.subplots`` makes them.  Where the user works with
    pyplot (:func:`_pyplot_in_use`) they come from pyplot, so a notebook shows them; else a
    bare ``Figure`` on the Agg canvas, drawn the same without pyplot's import (0.3 to 0.6 s,
    which ``make figures`` paid in each of its nine figure processes)."""
    if _pyplot_in_use():
        fig, axes = pyplot().subplots(*args, figsize=figsize, dpi=dpi, **kw)
        fig._ipython_display_ = functools.partial(show_once, fig)  # once in a notebook
        return fig, axes
    _matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(*args, **kw)


def close_figure(fig) -> None:
    """Release a figure: pyplot forgets it (a bare Figure holds nothing to release)."""
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close(fig)


def colormap(name: str):
    """A matplotlib colour map by name, without pyplot."""
    return _matplotlib().colormaps[name]


def new_axes(ax, figsize: tuple[float, float]):
    """``(figure, ax)``: the given axes and their figure, or a new figure of ``figsize``."""
    if ax is None:
        return subplots(figsize=figsize)
    return ax.figure, ax


FIGURE_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}
"""Still figures, by the output's suffix (a GIF is an animation: :func:`animate_shapes`)."""
_METADATA = {"png": "Software", "pdf": "Creator", "svg": "Creator"}


def figure_format(out: Path, animation: bool = False) -> str:
    """The format of a figure written to ``out``, from its suffix; ``ValueError`` for a
    suffix that is not one (``.gif`` only for an animation, and an animation only as GIF)."""
    suffix = Path(out).suffix.lower()
    if animation:
        if suffix != ".gif":
            raise ValueError(f"{out}: an animation is written as GIF: give a name ending .gif")
        return "gif"
    if suffix not in FIGURE_FORMATS:
        what = f"suffix {suffix!r}" if suffix else "no suffix"
        extra = " (.gif is for rodsim plot --gif)" if suffix == ".gif" else ""
        raise ValueError(
            f"{out}: {what}: a figure is written as {', '.join(FIGURE_FORMATS)}{extra}"
        )
    return FIGURE_FORMATS[suffix]


def _head_and_tail(path: Path, n: int = 65536) -> bytes:
    with open(path, "rb") as fh:
        head = fh.read(n)
        fh.seek(0, 2)
        size = fh.tell()
        fh.seek(max(len(head), size - n))
        return head + fh.read(n)


def is_rodsim_figure(path: Path) -> bool:
    """True for a PNG, PDF, SVG or GIF that rodsim wrote (see :data:`SOFTWARE`); a figure's
    tidy CSV counts as rodsim's when a figure of the same name beside it does."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        twins = [path.with_suffix(s) for s in FIGURE_FORMATS]
        return any(t.exists() and is_rodsim_figure(t) for t in twins)
    try:
        data = _head_and_tail(path)
    except OSError:
        return False
    mark = SOFTWARE.encode()
    if data.startswith(b"\x89PNG"):
        return b"tEXtSoftware\x00" + mark in data
    if data.startswith(b"GIF8"):
        return mark in data
    if data.startswith(b"%PDF"):
        return b"/Creator (" + mark + b")" in data
    if data.lstrip().startswith((b"<?xml", b"<svg")):
        return b"<dc:title>" + mark + b"</dc:title>" in data  # the Creator agent's name
    return False


def check_dpi(out: Path, dpi: int | None) -> None:
    """``ValueError`` for a resolution given to a vector format (it has none) or out of
    range (10 to 2400 dots per inch)."""
    if dpi is None:
        return
    fmt = figure_format(out) if Path(out).suffix.lower() != ".gif" else "gif"
    if fmt in ("pdf", "svg"):
        raise ValueError(f"{out}: dpi {dpi}: a {fmt.upper()} is vector and has no resolution")
    if not 10 <= int(dpi) <= 2400:
        raise ValueError(f"dpi {dpi}: must be between 10 and 2400")


_DESCRIPTION = {"png": "Description", "pdf": "Subject", "svg": "Description"}


def save_figure(
    fig, out: Path, dpi: int | None = None, close: bool = True, description: str | None = None
) -> Path:
    """Lay out and write a figure, atomically, in the format of the suffix of ``out`` (PNG at
    ``dpi``, default :data:`DEFAULT_DPI`; PDF and SVG as vectors), stamped with
    :data:`SOFTWARE` (and ``description`` in the file's metadata); close it unless ``close``
    is false."""
    fmt = figure_format(out)
    check_dpi(out, dpi)
    fig.tight_layout()
    res = dpi or DEFAULT_DPI if fmt == "png" else "figure"
    meta = {_METADATA[fmt]: SOFTWARE}
    if description:
        meta[_DESCRIPTION[fmt]] = description
    write_file_atomically(out, lambda p: fig.savefig(p, format=fmt, dpi=res, metadata=meta))
    if close:
        close_figure(fig)
    return Path(out)


# ----------------------------------------------------------------------------- tables


def read_table(path: Path, **kw) -> pd.DataFrame:
    """A table a run or a sweep wrote; ``ValueError`` naming the file when it is missing,
    empty or not a table (a damaged directory is an error, not a traceback)."""
    try:
        return pd.read_csv(path, **kw)
    except FileNotFoundError:
        raise ValueError(f"{path}: missing (not a complete rodsim directory)") from None
    except ValueError as exc:  # pandas' EmptyDataError, ParserError; UnicodeDecodeError
        # (no pd.errors here: naming them would import pandas again after a Ctrl-C inside
        # its first import, and a half-imported pandas fails with a traceback)
        raise ValueError(f"{path}: cannot be read as a table ({exc})") from None


def run_table(sweep: Any, key: str, name: str) -> pd.DataFrame:
    """Table ``name`` (``timeseries``, ``events``, ...) of the run ``key`` of a sweep."""
    return read_table(Path(sweep.path) / "runs" / str(key) / f"{name}.csv")


def run_config(run_dir: Path) -> dict:
    """The resolved config of a run directory (empty if it has none)."""
    try:
        return read_config_file(run_dir / "config.yaml") or {}
    except (OSError, yaml.YAMLError):
        return {}


def is_sweep(result: Any) -> bool:
    return hasattr(result, "results")


def ok_runs(sweep: Any) -> pd.DataFrame:
    """The rows of a sweep's results whose run is ``ok``."""
    res = sweep.results
    return res[res["status"] == "ok"] if "status" in res else res.iloc[0:0]


# ----------------------------------------------------------------------------- legends


ANGLE_KEYS = ("light.theta_I",)
"""Config keys that are angles: their values print as multiples of pi where they are one."""


def angle_text(value: float, digits: int = 3) -> str:
    """``π/4`` for ``0.785398...``, ``-π/3``, ``2π/3``, ``0``; other angles to ``digits``
    significant digits (``0.2``)."""
    v = float(value)
    for den in (1, 2, 3, 4, 5, 6, 8, 10, 12, 16):
        num = v * den / math.pi
        if abs(num - round(num)) < 1e-9 and round(num) != 0:
            n = int(round(num))
            top = {1: "", -1: "-"}.get(n, str(n))
            return f"{top}π" + (f"/{den}" if den != 1 else "")
    return f"{v:.{digits}g}"


def value_text(key: str, value: Any, digits: int = 3) -> str:
    """A config value as a legend or title shows it: angles as multiples of pi
    (:func:`angle_text`), numbers to ``digits`` significant digits, the rest as text."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        return str(value)
    if key in ANGLE_KEYS:
        return angle_text(value, digits)
    return f"{float(value):.{digits}g}"


def describe(row: pd.Series | dict, keys: Sequence[str]) -> str:
    """``θI = 0.2, ΛL = -6``: the values of ``keys`` in ``row``, for a legend."""
    return ", ".join(f"{SYMBOLS.get(k, k)} = {value_text(k, row[k])}" for k in keys)


LINESTYLES = ("-", "--", ":", "-.")


def colours(n: int) -> list:
    """``n`` distinct colours: the ten of the default cycle, or for more a sequential map
    (viridis), so that no two curves share a colour."""
    if n <= 10:
        return [f"C{i}" for i in range(n)]
    cmap = colormap("viridis")
    return [cmap(0.9 * i / (n - 1)) for i in range(n)]


MAX_CURVES = 40
"""The most curves one axes draws; a sweep of more runs is a map or a figure of panels."""


def series_styles(rows: pd.DataFrame, keys: Sequence[str]) -> list[dict]:
    """One matplotlib style per row, distinct for every row.

    Up to ten rows take the ten colours of the default cycle.  More rows take their colour
    from the first key (a sequential map over its values, so colour order is value order) and
    their line style and marker from the others, so no two rows share a style
    (:func:`style_legend` explains them).
    """
    n = len(rows)
    if n <= 10 or not keys:
        return [{"color": f"C{i % 10}", "ls": "-"} for i in range(n)]
    cmap = colormap("viridis")
    first = np.unique(rows[keys[0]].to_numpy())
    rest = _rest(rows, keys)
    others = sorted(set(rest), key=str)
    looks = list(itertools.product(("", "o", "s", "^", "v", "D"), LINESTYLES))
    styles = []
    for i, (_, r) in enumerate(rows.iterrows()):
        c = cmap(0.9 * np.searchsorted(first, r[keys[0]]) / max(first.size - 1, 1))
        marker, ls = looks[others.index(rest[i]) % len(looks)] if rest else ("", "-")
        styles.append({"color": c, "ls": ls, "marker": marker or None, "markevery": 0.1, "ms": 3})
    return styles


def _rest(rows: pd.DataFrame, keys: Sequence[str]) -> list[tuple]:
    if not keys[1:]:
        return []
    return [tuple(r) for r in rows[list(keys[1:])].itertuples(index=False)]


def style_legend(ax, rows: pd.DataFrame, keys: Sequence[str], styles: list[dict]) -> None:
    """The legend of :func:`series_styles`: one entry per curve up to ten curves; beyond, one
    per value of the first key (its colour) and one per value of the others (style)."""
    if len(rows) <= 10 or not keys:
        ax.legend(fontsize=7, ncol=2 if len(rows) > 5 else 1)
        return
    handles, seen = [], set()
    for (_, r), st, rest in zip(rows.iterrows(), styles, _rest(rows, keys) or [()] * len(rows),
                                strict=True):  # fmt: skip
        for part, kw in (
            ((keys[0], r[keys[0]]), {"color": st["color"], "ls": "-"}),
            (rest, {"color": "k", "ls": st["ls"], "marker": st["marker"], "ms": 3}),
        ):
            if part and part not in seen:
                seen.add(part)
                text = describe(r, [keys[0]] if part[0] == keys[0] else list(keys[1:]))
                handles.append(ax.plot([], [], label=text, **kw)[0])
    ax.legend(handles=handles, fontsize=6, ncol=2, loc="best")


def fixed_title(config: dict, swept: set[str]) -> str:
    """The main parameters the curves share (those not in ``swept``), for a title."""
    if not config:
        return ""
    t = config["time"]
    items = {"rod.nodes": ("N", config["rod"]["nodes"])}
    steady = config["scene"] == "ring" and config["ring"].get("method") == "steady"
    if config["scene"] == "clamped":
        items["clamped.end_distance"] = (r"$l_f/L$", config["clamped"]["end_distance"])
    items["light.theta_I"] = (r"$\theta_I$", config["light"]["theta_I"])
    items["light.intensity"] = (r"$\Lambda L$", config["light"]["intensity"])
    step = f"rtol {t['rtol']:g}" if t["integrator"] == "rk23" else rf"$\Delta t$ = {t['dt']:g}"
    parts = [
        f"{sym} = {value_text(key, val, 4)}"
        for key, (sym, val) in items.items()
        if key not in swept
    ]
    return ", ".join([*parts, "steady wave (Newton)" if steady else f"{t['integrator']} {step}"])


def sweep_title(sweep: Any, swept: set[str]) -> str:
    """:func:`_fixed_title` of a sweep, from the config of its first run."""
    res = sweep.results
    if not len(res):
        return ""
    return fixed_title(run_config(Path(sweep.path) / "runs" / str(res["key"].iloc[0])), swept)


SNAP_STYLES = {
    "up-to-down": {"color": "#0072B2", "ls": "-"},
    "down-to-up": {"color": "#E69F00", "ls": "--"},
}
"""The snaps' lines: blue solid up-to-down, orange dashed down-to-up (Okabe & Ito's pair
that colour-blind readers tell apart, and told apart by their dashes in grey too)."""

SNAP_CAPTION = "blue solid: up-to-down, orange dashed: down-to-up"


def snap_lines(ax, events: pd.DataFrame, legend: bool = True) -> None:
    """Vertical lines at the snaps (:data:`SNAP_STYLES`), with a legend of the directions
    drawn."""
    seen = set()
    for _, ev in events.iterrows():
        d = ev["direction"]
        style = SNAP_STYLES.get(d, SNAP_STYLES["down-to-up"])
        ax.axvline(ev["t"], lw=0.9, alpha=0.9, label=f"snap {d}" if d not in seen else None,
                   **style)  # fmt: skip
        seen.add(d)
    if legend and seen:
        ax.legend(fontsize=7, loc="upper right")


def note(ax, text: str, where=(0.5, 0.5), **kw) -> None:
    ax.text(*where, text, transform=ax.transAxes, ha="center", va="center", color="0.35", **kw)


def light_arrow(ax, cfg: dict, corner: tuple[float, float], size: float) -> None:
    """An arrow along the light's propagation, drawn in data units at ``corner`` (the axes
    have equal aspect, so its angle is the light's)."""
    light = cfg.get("light", {})
    if cfg.get("drive", "light") != "light" or not light.get("intensity"):
        return
    th = float(light.get("theta_I", 0.0))
    p = np.array([np.sin(th), -np.cos(th)])  # propagation direction
    centre = np.asarray(corner) + np.array([0.6 * size, -0.6 * size])
    ax.annotate(
        "",
        xy=centre + 0.5 * size * p,
        xytext=centre - 0.5 * size * p,
        arrowprops={"arrowstyle": "-|>", "color": "#E69F00", "lw": 2},
    )
    text = rf"light, $\Lambda L$ = {light['intensity']:g}"
    ax.text(centre[0] + 0.8 * size, centre[1], text, fontsize=8, color="#B07000", va="center")
