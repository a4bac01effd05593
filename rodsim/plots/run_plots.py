"""Figures of one run (and of every run of a sweep overlaid), from its tables.

* :func:`plot_result` -- what ``rodsim plot`` draws by default: the time series of a run,
  the wave of a steady ring, the shape of a static state, every run of a sweep.
* :func:`plot_timeseries` -- a time-series column (``y``) of a run, or of every ok run of a
  sweep: mid-height with snap marks (beam), distance rolled (ring) by default.
* :func:`plot_shape` -- the last recorded shape, in units of L, with the light's direction.
* :func:`plot_wave` -- a steady ring's wave: its shape, and ``kappa0 / Lambda`` around it
  beside the small-Lambda profile at the same velocity
  (:func:`rodsim.mechanics.theory.steady_profile`).
* :func:`animate_shapes` -- a run's shapes as an animated GIF at uniform times (like Movies
  S1 and S2 of the paper's supplement).

Each takes a :class:`rodsim.Run` (or a :class:`rodsim.Sweep` where said) and an optional
matplotlib ``ax``, and returns the figure (see :mod:`rodsim.plots.common`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rodsim.core.table import pd
from rodsim.files.writing import write_file_atomically
from rodsim.mechanics.theory import steady_profile
from rodsim.plots.common import (
    MAX_CURVES,
    SOFTWARE,
    check_dpi,
    close_figure,
    describe,
    is_sweep,
    label,
    light_arrow,
    new_axes,
    run_table,
    series_styles,
    snap_lines,
    style_legend,
    subplots,
    sweep_title,
    swept_keys,
    tidy,
)
from rodsim.scenes.ring_contact import centre_of_mass

__all__ = [
    "MAX_GIF_FRAMES",
    "animate_shapes",
    "gif_times",
    "plot_curves",
    "plot_onset",
    "is_steady_wave",
    "lab_angle",
    "plot_result",
    "plot_shape",
    "plot_timeseries",
    "plot_wave",
]


def is_steady_wave(run: Any) -> bool:
    """Whether ``run`` is a steady ring's wave (``ring.method: steady``), not a time series."""
    ring = run.config.get("ring", {})
    return run.config.get("scene") == "ring" and ring.get("method") == "steady"


def plot_result(result: Any, y: str | None = None, ax=None):
    """What ``rodsim plot`` draws for a result: a sweep's runs overlaid (:func:`plot_timeseries`),
    a steady ring's wave (:func:`plot_wave`), a state with no time series (``time.t_end = 0``)
    as its shape (:func:`plot_shape`), else the run's time series."""
    if is_sweep(result):
        return plot_timeseries(result, y, ax)
    tables = getattr(result, "tables", {})
    if y is None and "boundary" in tables:
        return plot_curves(result, ax)
    if y is None and "onset" in tables:
        return plot_onset(result, ax)
    if y is None and is_steady_wave(result):
        return plot_wave(result, None if ax is None else [ax])
    if y is None and result.timeseries.empty:
        return plot_shape(result, ax)
    return plot_timeseries(result, y, ax)


CURVE_MARKS = {"onset": "o-", "return": "s--", "end-of-rolling": "o-"}


def plot_curves(run: Any, ax=None):
    """A boundary result's curves (``rodsim boundary``): each threshold against the varied
    key (the onset's Lambda against theta_I), each point with its own error bar (Newton and
    mesh); points that are not ``ok`` are grey crosses."""
    tb = run.tables["boundary"]
    if tb.empty:
        raise ValueError("the boundary has no points (boundary.csv is empty)")
    fig, ax = new_axes(ax, (6.4, 3.8))
    for i, (curve, g) in enumerate(tb.groupby("curve", sort=False)):
        g = g.sort_values("varied")
        good = g[g["status"] == "ok"]
        mark = CURVE_MARKS.get(curve, "o-")
        ax.errorbar(good["varied"], good["threshold"], yerr=good["error"], capsize=2,
                    fmt=mark, ms=3, lw=1, color=f"C{i}", label=curve)  # fmt: skip
        bad = g[g["status"] != "ok"]
        if len(bad):
            ax.plot(bad["varied"], bad["threshold"], "x", color="0.5", label=f"{curve}: not ok")
    ax.set_xlabel(label(str(tb["varied_key"].iloc[0])))
    ax.set_ylabel(label(str(tb["threshold_key"].iloc[0])) + " (bars: each point's error)")
    ax.legend(fontsize=7)
    s = run.summary
    ax.set_title(f"boundary along {s.get('along', '')}: {s.get('curves', '')}", fontsize=8)
    return fig


def plot_onset(run: Any, ax=None):
    """An onset search (``rodsim onset``): each probe's Lambda, static or snapping, and the
    onset with its error band."""
    probes = run.tables["onset"]
    fig, ax = new_axes(ax, (6.4, 2.8))
    snapped = probes["snaps"].astype(str) == "True"
    ax.plot(probes.loc[~snapped, "intensity"], np.zeros((~snapped).sum()), "o",
            color="#0072B2", label="static")  # fmt: skip
    ax.plot(probes.loc[snapped, "intensity"], np.ones(snapped.sum()), "s", color="#E69F00",
            label="snaps")  # fmt: skip
    lam = float(run.summary.get("onset_intensity", np.nan))
    err = float(run.summary.get("onset_error", np.nan))
    if np.isfinite(lam):
        ax.axvline(lam, color="k", lw=1, label=f"onset {tidy(lam, err, 6)}")
        if np.isfinite(err):
            ax.axvspan(lam - err, lam + err, color="0.8", zorder=0)
    ax.set_yticks([0, 1], ["static", "snaps"])
    ax.set_ylim(-0.5, 1.5)
    ax.set_xlabel(label("light.intensity"))
    ax.legend(fontsize=7, loc="center left")
    ax.set_title("onset of snapping: the probes", fontsize=9)
    return fig


def _default_column(columns: Sequence[str]) -> str:
    return "mid_height" if "mid_height" in columns else "distance"


def _check_column(y: str, columns: Sequence[str], where: str) -> None:
    if y not in columns or y == "t":
        choices = ", ".join(c for c in columns if c != "t") or "none: the time series is empty"
        raise ValueError(f"--y {y}: not a column of {where} (columns: {choices})")


def plot_timeseries(result: Any, y: str | None = None, ax=None):
    """Time series ``y`` against ``t`` of a run, or of every ok run of a sweep (one curve
    each, labelled by the swept keys).

    Parameters
    ----------
    result : Run or Sweep
    y : str, optional
        A column of ``timeseries.csv``; default ``mid_height`` (beam, with its snaps marked:
        :data:`rodsim.plots.common.SNAP_CAPTION`) or ``distance`` (ring).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if is_sweep(result):
        return _sweep_timeseries(result, y, ax)
    ts = result.timeseries
    y = y or _default_column(ts.columns)
    _check_column(y, list(ts.columns), "the run's timeseries.csv")
    fig, ax = new_axes(ax, (7, 3.2))
    ax.plot(ts["t"], ts[y], lw=1.2, color="C0")
    if y == "mid_height":
        snap_lines(ax, result.events)
        n = len(result.events)
        if result.events.empty:
            ax.text(0.98, 0.92, "static: no snaps", transform=ax.transAxes, ha="right")
            ax.set_title("clamped beam: no snaps", fontsize=9)
        else:
            ax.set_title(f"clamped beam: {n} snap{'' if n == 1 else 's'}", fontsize=9)
    elif y == "distance":
        ax.set_title("rolling ring (distance counted once the ring is no longer round)")
    ax.set_xlabel(label("t"))
    ax.set_ylabel(label(y))
    return fig


def _sweep_timeseries(sweep: Any, y: str | None, ax):
    res = sweep.results
    has = [(Path(sweep.path) / "runs" / str(k) / "timeseries.csv").is_file() for k in res["key"]]
    runs = res[np.array(has, dtype=bool)]  # any run that recorded one, its status said
    if runs.empty:
        raise ValueError(f"{sweep.path}: no run has a time series; nothing to draw")
    if len(runs) > MAX_CURVES:
        raise ValueError(
            f"{sweep.path}: {len(runs)} runs are too many curves for one axes (at most "
            f"{MAX_CURVES}): draw a map (--map X Y), one run (--run ID) or a figure of panels"
        )
    keys = swept_keys(sweep.results) or [c for c in runs.columns if "." in c][:1]
    runs = runs.sort_values(keys) if keys else runs
    fig, ax = new_axes(ax, (6.8, 3.8))
    styles = series_styles(runs, keys)
    for (_, r), style in zip(runs.iterrows(), styles, strict=True):
        ts = run_table(sweep, r["key"], "timeseries")
        col = y or _default_column(ts.columns)
        _check_column(col, list(ts.columns), f"{sweep.path}/runs/{r['key']}/timeseries.csv")
        status = "" if r["status"] == "ok" else f" ({r['status']})"
        ax.plot(ts["t"], ts[col], lw=1.1, label=describe(r, keys) + status, **style)
    ax.set_xlabel(label("t"))
    ax.set_ylabel(label(col))
    style_legend(ax, runs, keys, styles)
    bad = runs["status"] != "ok"
    why = f"\n{int(bad.sum())} of {len(runs)} runs not ok (see results.csv)" if bad.any() else ""
    ax.set_title(sweep_title(sweep, set(keys)) + why, fontsize=8)
    return fig


def _last_frame(shapes: pd.DataFrame) -> pd.DataFrame:
    if shapes.empty:
        raise ValueError("the run recorded no shapes (shapes.csv is empty)")
    return shapes[shapes["t"] == shapes["t"].max()]


def lab_angle(xy: np.ndarray, contact_x: float | None = None) -> np.ndarray:
    """Angle of each node around a ring's centre of mass, counter-clockwise from the contact
    (rad, in [0, 2 pi)).  The contact is the ground point under the centre of mass, or the
    point ``(contact_x, 0)`` where given."""
    c = centre_of_mass(xy)
    angle = np.arctan2(xy[:, 0] - c[0], -(xy[:, 1] - c[1]))
    if contact_x is not None:
        angle = angle - np.arctan2(contact_x - c[0], c[1])
    return np.mod(angle, 2 * np.pi)


def _draw_shape(ax, frame: pd.DataFrame, config: dict, ring: bool) -> None:
    x, y = frame["x"].to_numpy(), frame["y"].to_numpy()
    if ring:
        x, y = np.append(x, x[0]), np.append(y, y[0])
    ax.plot(x, y, lw=2, color="#0072B2")
    if ring:  # node 0, a material point
        ax.plot([x[0]], [y[0]], "o", color="#D55E00", ms=4)
    pad = 0.08
    x0, x1, y0, y1 = x.min() - pad, x.max() + pad, min(y.min(), 0.0) - pad, y.max() + 3 * pad
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    light_arrow(ax, config, (x0, y1), max(0.1, 0.3 * (y1 - y0)))


def plot_shape(run: Any, ax=None):
    """The last recorded shape of a run (the static state of a run with ``time.t_end = 0``),
    in units of L, with the light's direction."""
    frame = _last_frame(run.shapes)
    ring = run.config.get("scene") == "ring"
    fig, ax = new_axes(ax, (6.0, 3.4))
    _draw_shape(ax, frame, run.config, ring)
    t = float(frame["t"].iloc[0])
    what = "static state (time.t_end = 0)" if run.timeseries.empty else f"shape at t = {t:.3g} τ"
    regime = run.summary.get("regime", "")
    regime = f", regime {regime}" if isinstance(regime, str) and regime not in ("", "-") else ""
    ax.set_title(f"{'ring' if ring else 'clamped beam'}: {what}{regime}", fontsize=9)
    return fig


def plot_wave(run: Any, axes: Sequence | None = None):
    """A steady ring's travelling wave (``ring.method: steady``): its shape, and the natural
    curvature ``kappa0 / Lambda`` against the angle from the contact, beside the small-Lambda
    steady profile at the wave's velocity (:func:`rodsim.mechanics.theory.steady_profile`).

    ``axes``: two matplotlib Axes (shape, profile), or one (the profile only).
    """
    frame = _last_frame(run.shapes)
    if axes is None:
        fig, axes = subplots(1, 2, figsize=(9.0, 3.6), width_ratios=[1, 1.5])
    axes = list(axes)
    fig = axes[0].figure
    light = run.config["light"]
    v = float(run.summary.get("steady_velocity", math.nan))
    err = float(run.summary.get("steady_velocity_error", math.nan))
    if len(axes) > 1:
        _draw_shape(axes[0], frame, run.config, ring=True)
        axes[0].set_title(f"wave: v τ/L = {tidy(v, err, 5)}", fontsize=9)
    ax = axes[-1]
    xy = frame[["x", "y"]].to_numpy()
    psi = lab_angle(xy)
    order = np.argsort(psi)
    lam = float(light["intensity"])
    ax.plot(psi[order], frame["kappa0"].to_numpy()[order] / lam, "o-", ms=2, lw=1, label="wave")
    if math.isfinite(v):
        grid = np.linspace(0, 2 * np.pi, 400)
        prof = steady_profile(grid, float(light["theta_I"]), v)
        ax.plot(grid, prof, "k--", lw=1.2, label="small-Λ steady profile at the same v")
    ax.set_xlabel("ψ: angle from the contact, counter-clockwise (rad)")
    ax.set_ylabel(r"$\kappa_0 / \Lambda$")
    ax.legend(fontsize=7)
    ax.set_title(
        rf"$\theta_I$ = {float(light['theta_I']):.3g}, $\Lambda L$ = {lam:g}, "
        f"regime {run.summary.get('regime', '')}",
        fontsize=9,
    )
    return fig


MAX_GIF_FRAMES = 1000
"""The most frames a GIF holds (100 s at 10 fps; each frame a byte per pixel in memory as it
is written, some 0.3 MB): a run recorded at more uniform times is shown at every k-th
(:func:`gif_times`)."""


def gif_times(run: Any) -> tuple[np.ndarray, int]:
    """The times an animation of ``run`` shows, and the stride ``k`` (1: every uniform
    time; more when the run recorded over :data:`MAX_GIF_FRAMES` of them)."""
    cfg = run.config
    times = _uniform_frames(run.shapes, float(cfg.get("output", {}).get("shape_every", 0.0)))
    stride = max(1, -(-times.size // MAX_GIF_FRAMES))
    return times[::stride], stride


def animate_shapes(run: Any, out: Path, fps: int = 10, dpi: int | None = None) -> Path:
    """Write a run's shapes as an animated GIF at uniform times (the ``output.shape_every``
    grid, at most :data:`MAX_GIF_FRAMES` of them), axes in units of L, the light's
    direction, a material mark on a ring."""
    sh = run.shapes
    if sh.empty:
        raise ValueError("the run recorded no shapes (shapes.csv is empty)")
    check_dpi(out, dpi)
    cfg = run.config
    times, _ = gif_times(run)
    ring = cfg.get("scene") == "ring"
    pad = 0.08
    x0, x1 = sh["x"].min() - pad, sh["x"].max() + pad
    y0, y1 = min(sh["y"].min(), 0.0) - pad, sh["y"].max() + 3 * pad
    height = float(np.clip(6.0 * (y1 - y0) / (x1 - x0), 1.2, 4.5)) + 1.0
    fig, ax = subplots(figsize=(6.5, height), dpi=dpi or 90)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.axhline(0.0, color="0.6", lw=0.8)
    light_arrow(ax, cfg, (x0, y1), max(0.1, 0.3 * (y1 - y0)))
    (line,) = ax.plot([], [], lw=2, color="#0072B2")
    (mark,) = ax.plot([], [], "o", color="#D55E00", ms=5)
    title = ax.set_title("")

    def draw(i):
        f = sh[sh["t"] == times[i]]
        line.set_data(f["x"], f["y"])
        if ring:  # node 0, a material point: it turns as the ring rolls
            mark.set_data([f["x"].iloc[0]], [f["y"].iloc[0]])
        title.set_text(f"t = {times[i]:.2f} \N{GREEK SMALL LETTER TAU}")  # no mathtext per frame

    _save_gif(fig, draw, len(times), out, fps, animated=(line, mark, title))
    close_figure(fig)
    return Path(out)


def _save_gif(fig, draw, n_frames: int, out: Path, fps: int, animated=()) -> None:
    """Render ``draw(i)`` for each frame on the Agg canvas and write an animated GIF
    (atomically, with the :data:`SOFTWARE` comment).

    The figure without its ``animated`` artists (axes, ticks, labels: most of the drawing)
    is drawn once; each frame restores it and draws only those artists on it (blitting)."""
    from PIL import Image

    fig.tight_layout()
    for artist in animated:
        artist.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)

    def frame(i: int):
        draw(i)
        fig.canvas.restore_region(background)
        for artist in animated:
            fig.draw_artist(artist)
        return Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())

    palette = _palette([frame(i) for i in sorted({0, n_frames // 2, n_frames - 1})])
    # each frame on the palette as it is drawn: a byte a pixel, not three, held to the end
    frames = [frame(i).quantize(palette=palette, dither=Image.Dither.NONE) for i in range(n_frames)]
    write_file_atomically(
        out,
        lambda p: frames[0].save(
            p,
            format="GIF",
            save_all=True,
            append_images=frames[1:],
            duration=int(1000 / fps),
            loop=0,
            comment=SOFTWARE.encode(),
        ),
    )


def _palette(picks: list, colors: int = 64):
    """One palette of ``colors``, chosen (median cut) from the first, middle and last frames
    together: the GIF's global colour table (the frames go on it without dithering)."""
    from PIL import Image

    w, h = picks[0].size
    strip = Image.new("RGB", (w, h * len(picks)))
    for k, frame in enumerate(picks):
        strip.paste(frame, (0, k * h))
    return strip.quantize(colors=colors)


def _uniform_frames(shapes: pd.DataFrame, every: float) -> np.ndarray:
    """For each time ``k * every``, the recorded frame nearest to it (extra frames recorded at
    snaps are not used, so the animation runs at a uniform pace)."""
    times = np.unique(shapes["t"].to_numpy())
    if every <= 0:
        raise ValueError(
            "shapes.csv holds frames only at the start, the end and the snaps; rerun with "
            "output.shape_every > 0 (e.g. 0.1) for an animation at uniform times"
        )
    grid = np.arange(0.0, times[-1] + 0.5 * every, every)
    idx = np.clip(np.searchsorted(times, grid), 1, times.size - 1)
    nearest = np.where(grid - times[idx - 1] <= times[idx] - grid, idx - 1, idx)
    if times.size == 1:
        nearest = np.zeros(grid.size, dtype=int)
    return times[np.unique(nearest)]
