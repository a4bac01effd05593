"""Figures from the tables a run or a sweep wrote (matplotlib, Agg backend; optional extra).

* :func:`plot_timeseries` -- a run: mid-height vs time with snap marks (clamped beam), or
  distance rolled vs time (ring).
* :func:`animate_shapes` -- a run's shapes as an animated GIF (like Movies S1/S2): axes in
  units of L, the light's direction, a material mark on the ring, frames at uniform times.
* :func:`plot_map` -- a sweep's ``results.csv`` over two swept keys: the regime of the beam
  (categories with a legend, the period in each periodic cell) or the steady velocity of the
  ring.  Each sampled point gets one cell on an axis labelled by the sampled values, so no
  cell claims ground that was not sampled.
* :func:`plot_branches` -- the branches of steady waves of ``ring.method: steady`` runs:
  ``v(theta_I)`` per ``Lambda``, stable (solid) and unstable (dashed), with the end of steady
  rolling marked.

Every figure is stamped with :data:`SOFTWARE` and written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from rodsim.outputs import write_file_atomically

__all__ = [
    "LABELS",
    "REGIME_COLOURS",
    "animate_shapes",
    "FIGURE_FORMATS",
    "figure_format",
    "is_rodsim_figure",
    "label",
    "plot_branches",
    "plot_map",
    "plot_timeseries",
    "pyplot",
    "save_figure",
    "read_table",
]

SOFTWARE = "rodsim"
"""Written into every figure rodsim makes (PNG ``Software`` text, GIF comment), so that a
later run recognises the file as its own and may replace it."""

LABELS = {
    "light.theta_I": r"$\theta_I$ (rad)",
    "light.intensity": r"$\Lambda L$",
    "clamped.end_distance": r"$l_f / L$",
    "rod.nodes": "N (nodes)",
    "time.dt": r"$\Delta t / \tau$",
    "time.rtol": "rtol",
    "light.width": "light width / L",
    "prescribed.amplitude": r"patch amplitude $\kappa_0 L$",
}
"""Axis labels (symbols and units) of the usual swept keys."""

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
    """Axis label of a config key: its symbol and unit where known, else the key."""
    return LABELS.get(key, key)


def pyplot():
    """``matplotlib.pyplot`` on the Agg canvas (matplotlib is optional: imported here, on the
    first figure, with a clear error where it is missing)."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - optional extra
        raise RuntimeError("plots need matplotlib: pip install 'rodsim[plot]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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


def save_figure(fig, out: Path) -> Path:
    """Lay out, write (atomically, in the format of the suffix, stamped with
    :data:`SOFTWARE`) and close a figure."""
    fmt = figure_format(out)
    fig.tight_layout()
    write_file_atomically(
        out, lambda p: fig.savefig(p, format=fmt, metadata={_METADATA[fmt]: SOFTWARE})
    )
    pyplot().close(fig)
    return out


def read_table(path: Path, **kw) -> pd.DataFrame:
    """A table a run or a sweep wrote; ``ValueError`` naming the file when it is missing,
    empty or not a table (a damaged directory is an error, not a traceback)."""
    try:
        return pd.read_csv(path, **kw)
    except FileNotFoundError:
        raise ValueError(f"{path}: missing (not a complete rodsim directory)") from None
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read as a table ({exc})") from None


def run_config(run_dir: Path) -> dict:
    """The resolved config of a run directory (empty if it has none)."""
    try:
        return yaml.safe_load((run_dir / "config.yaml").read_text()) or {}
    except (OSError, yaml.YAMLError):
        return {}


def snap_lines(ax, events: pd.DataFrame) -> None:
    """Vertical lines at the snaps: red up-to-down, green down-to-up."""
    for _, ev in events.iterrows():
        colour = "#D55E00" if ev["direction"] == "up-to-down" else "#009E73"
        ax.axvline(ev["t"], color=colour, lw=0.8, alpha=0.8)


def _note(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.35")


def plot_timeseries(run_dir: Path, out: Path) -> Path:
    """Time-series figure of one run directory; returns the PNG path."""
    plt = pyplot()
    ts = read_table(run_dir / "timeseries.csv")
    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=110)
    if ts.empty:
        _note(ax, "static state: no time series (time.t_end = 0)")
    elif "mid_height" in ts:
        ax.plot(ts["t"], ts["mid_height"], lw=1.2, color="C0")
        ev = read_table(run_dir / "events.csv")
        snap_lines(ax, ev)
        if ev.empty:
            ax.text(0.98, 0.92, "static: no snaps", transform=ax.transAxes, ha="right")
        ax.set_ylabel("mid-height / L")
        ax.set_title(f"clamped beam: {len(ev)} snaps (red: up-to-down, green: down-to-up)")
    else:
        ax.plot(ts["t"], ts["distance"], lw=1.2)
        ax.set_ylabel("distance rolled / L")
        ax.set_title("rolling ring (distance counted once the ring is no longer round)")
    ax.set_xlabel(r"t / $\tau$")
    return save_figure(fig, out)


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


def _light_arrow(ax, cfg: dict, corner: tuple[float, float], size: float) -> None:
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


def animate_shapes(run_dir: Path, out: Path, fps: int = 10) -> Path:
    """Animated GIF of a run's shapes at uniform times (the ``output.shape_every`` grid)."""
    plt = pyplot()
    sh = read_table(run_dir / "shapes.csv")
    if sh.empty:
        raise ValueError(f"{run_dir / 'shapes.csv'}: no shapes recorded")
    cfg = run_config(run_dir)
    times = _uniform_frames(sh, float(cfg.get("output", {}).get("shape_every", 0.0)))
    ring = cfg.get("scene") == "ring"
    pad = 0.08
    x0, x1 = sh["x"].min() - pad, sh["x"].max() + pad
    y0, y1 = min(sh["y"].min(), 0.0) - pad, sh["y"].max() + 3 * pad
    height = float(np.clip(6.0 * (y1 - y0) / (x1 - x0), 1.2, 4.5)) + 1.0
    fig, ax = plt.subplots(figsize=(6.5, height), dpi=90)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.axhline(0.0, color="0.6", lw=0.8)
    _light_arrow(ax, cfg, (x0, y1), max(0.1, 0.3 * (y1 - y0)))
    (line,) = ax.plot([], [], lw=2, color="#0072B2")
    (mark,) = ax.plot([], [], "o", color="#D55E00", ms=5)
    title = ax.set_title("")

    def draw(i):
        f = sh[sh["t"] == times[i]]
        line.set_data(f["x"], f["y"])
        if ring:  # node 0, a material point: it turns as the ring rolls
            mark.set_data([f["x"].iloc[0]], [f["y"].iloc[0]])
        title.set_text(rf"t = {times[i]:.2f} $\tau$")

    _save_gif(fig, draw, len(times), out, fps)
    plt.close(fig)
    return out


def _save_gif(fig, draw, n_frames: int, out: Path, fps: int) -> None:
    """Render ``draw(i)`` for each frame on the Agg canvas and write an animated GIF
    (atomically, with the :data:`SOFTWARE` comment)."""
    from PIL import Image

    fig.tight_layout()
    frames = []
    for i in range(n_frames):
        draw(i)
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        frames.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64))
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


def _fixed_parameters(sweep_dir: Path, res: pd.DataFrame, swept: set[str]) -> str:
    """The main parameters the sweep did not vary, for the title."""
    cfg = run_config(sweep_dir / "runs" / str(res["key"].iloc[0])) if len(res) else {}
    if not cfg:
        return ""
    t = cfg["time"]
    items = {"rod.nodes": ("N", cfg["rod"]["nodes"])}
    steady = cfg["scene"] == "ring" and cfg["ring"].get("method") == "steady"
    if cfg["scene"] == "clamped":
        items["clamped.end_distance"] = (r"$l_f/L$", cfg["clamped"]["end_distance"])
    items["light.theta_I"] = (r"$\theta_I$", round(cfg["light"]["theta_I"], 4))
    items["light.intensity"] = (r"$\Lambda L$", cfg["light"]["intensity"])
    step = f"rtol {t['rtol']:g}" if t["integrator"] == "rk23" else rf"$\Delta t$ = {t['dt']:g}"
    parts = [f"{sym} = {val:g}" for key, (sym, val) in items.items() if key not in swept]
    return ", ".join([*parts, "steady wave (Newton)" if steady else f"{t['integrator']} {step}"])


def _cells(res: pd.DataFrame, x: str, y: str):
    """Index positions of each row on the sampled values of ``x`` and ``y``."""
    xs, ys = np.unique(res[x].to_numpy(float)), np.unique(res[y].to_numpy(float))
    ix = np.searchsorted(xs, res[x].to_numpy(float))
    iy = np.searchsorted(ys, res[y].to_numpy(float))
    return xs, ys, ix, iy


def _index_axes(ax, xs, ys, x: str, y: str) -> None:
    """Label index axes with the sampled values (the grid may be non-uniform)."""
    ax.set_xticks(range(xs.size), [f"{v:.3g}" for v in xs], rotation=45 if xs.size > 8 else 0)
    ax.set_yticks(range(ys.size), [f"{v:.3g}" for v in ys])
    ax.set_xlim(-0.5, xs.size - 0.5)
    ax.set_ylim(-0.5, ys.size - 0.5)
    ax.set_xlabel(label(x) + "  (sampled values)")
    ax.set_ylabel(label(y) + "  (sampled values)")


def _regime_of(row: pd.Series) -> str:
    if row.get("status") != "ok" or not isinstance(row.get("regime"), str):
        return "not ok"
    return row["regime"]


def _regime_map(ax, res: pd.DataFrame, x: str, y: str) -> None:
    from matplotlib.patches import Patch, Rectangle

    xs, ys, ix, iy = _cells(res, x, y)
    present = []
    for (_, r), i, j in zip(res.iterrows(), ix, iy, strict=True):
        reg = _regime_of(r)
        colour = REGIME_COLOURS.get(reg, REGIME_COLOURS["other"])
        hatch = "//" if reg == "not ok" else None
        ax.add_patch(
            Rectangle(
                (i - 0.5, j - 0.5), 1, 1, facecolor=colour, hatch=hatch, edgecolor="white", lw=1
            )
        )
        if reg == "periodic" and np.isfinite(r.get("period", np.nan)):
            ax.text(i, j, f"{r['period']:.2f}", ha="center", va="center", fontsize=7, color="w")
        present.append(reg)
    order = [k for k in REGIME_COLOURS if k in present]
    handles = [
        Patch(facecolor=REGIME_COLOURS[k], label=k, hatch="//" if k == "not ok" else None)
        for k in order
    ]
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=8,
        title="regime",
        title_fontsize=8,
        frameon=False,
    )
    _index_axes(ax, xs, ys, x, y)


def _velocity_map(fig, ax, res: pd.DataFrame, x: str, y: str) -> None:
    from matplotlib.colors import TwoSlopeNorm

    xs, ys, ix, iy = _cells(res, x, y)
    grid = np.full((ys.size, xs.size), np.nan)
    for (_, r), i, j in zip(res.iterrows(), ix, iy, strict=True):
        if r.get("status") == "ok" and r.get("regime") in ("rolling", "resting"):
            grid[j, i] = r["steady_velocity"]
            ax.text(i, j, f"{r['steady_velocity']:.3g}", ha="center", va="center", fontsize=7)
        else:
            text = "not ok" if r.get("status") != "ok" else str(r.get("regime"))
            ax.text(i, j, text, ha="center", va="center", fontsize=6, color="0.3", rotation=30)
    vmax = float(np.nanmax(np.abs(grid))) if np.isfinite(grid).any() else 1.0
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-vmax or -1.0, vmax=vmax or 1.0)
    im = ax.imshow(
        grid,
        origin="lower",
        cmap="RdBu_r",
        norm=norm,
        aspect="auto",
        extent=(-0.5, xs.size - 0.5, -0.5, ys.size - 0.5),
    )
    fig.colorbar(im, ax=ax, label=r"steady velocity $v\,\tau / L$ (> 0: toward +x)")
    _index_axes(ax, xs, ys, x, y)


def plot_map(sweep_dir: Path, x: str, y: str, out: Path) -> Path:
    """Regime map (beam) or steady-velocity map (ring) of a sweep over ``x`` and ``y``."""
    plt = pyplot()
    res = read_table(sweep_dir / "results.csv")
    for k in (x, y):
        if k not in res:
            raise ValueError(f"{k}: not a column of {sweep_dir / 'results.csv'}")
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    fixed = _fixed_parameters(sweep_dir, res, {x, y})
    if "steady_velocity" in res:
        _velocity_map(fig, ax, res, x, y)
        ax.set_title(f"rolling ring: steady velocity\n{fixed}", fontsize=9)
    elif "n_snaps" in res:
        _regime_map(ax, res, x, y)
        ax.set_title(rf"clamped beam: regime (numbers: period / $\tau$)" f"\n{fixed}", fontsize=9)
    else:
        raise ValueError(f"{sweep_dir}: its results.csv has neither regimes nor velocities")
    return save_figure(fig, out)


def branch_tables(path: Path) -> list[pd.DataFrame]:
    """The distinct branches (``branch.csv``) of a steady run directory or of the ok runs of a
    sweep directory, each once."""
    if (path / "branch.csv").exists():
        files = [path / "branch.csv"]
    elif (path / "results.csv").exists():
        res = read_table(path / "results.csv")
        ok = res[res["status"] == "ok"] if "status" in res else res.iloc[0:0]
        files = [path / "runs" / str(k) / "branch.csv" for k in ok["key"]]
    else:
        raise ValueError(f"{path}: neither a run nor a sweep directory")
    tables, seen = [], set()
    for f in files:
        if not f.exists():
            continue
        text = f.read_text()
        if text not in seen and text.count("\n") > 1:
            seen.add(text)
            tables.append(read_table(f))
    if not tables:
        raise ValueError(f"{path}: no branch.csv (branches come from ring.method: steady runs)")
    return tables


def rolling_rows(tb: pd.DataFrame) -> pd.Series:
    """The points of a ``branch.csv`` table that roll steadily: stable, resting on their
    contact."""
    return (tb["stable"].astype(str) == "True") & (tb["rest_margin"] > 0)


def draw_branches(ax, tables: list[pd.DataFrame]) -> None:
    """``v(theta_I)`` of each branch: solid where stable and resting on its contact, dashed
    where unstable (or tumbling); a cross where steady rolling ends."""
    colours = {}
    for tb in sorted(tables, key=lambda t: float(t["intensity"].iloc[0])):
        lam = float(tb["intensity"].iloc[0])
        good = rolling_rows(tb)
        colour = colours.setdefault(lam, f"C{len(colours) % 10}")
        th, v = tb["theta_I"].to_numpy(float), tb["wave_velocity"].to_numpy(float)
        for mask, style in ((good.to_numpy(), "-"), (~good.to_numpy(), "--")):
            ax.plot(th, np.where(_widen(mask), v, np.nan), style, color=colour, lw=1.2)
        ends = tb[tb["event"].isin(["fold", "hopf", "unstable", "tumbling"])].head(1)
        ax.plot(ends["theta_I"], ends["wave_velocity"], "x", color=colour, ms=7, mew=1.6)
        ax.plot([], [], "-", color=colour, label=rf"$\Lambda L$ = {lam:g}")
    ax.plot([], [], "k--", lw=1, label="unstable / tumbling")
    ax.plot([], [], "kx", label="steady rolling ends")


def _widen(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one point each way, so that solid and dashed pieces meet."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    return out


def plot_branches(path: Path, out: Path) -> Path:
    """The branches of steady waves of a run or sweep directory (:func:`draw_branches`)."""
    plt = pyplot()
    tables = branch_tables(path)
    fig, ax = plt.subplots(figsize=(6.5, 4.0), dpi=110)
    draw_branches(ax, tables)
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_xlabel(label("light.theta_I"))
    ax.set_ylabel(r"wave velocity $v\,\tau / L$ (> 0: toward +x)")
    ax.legend(fontsize=7)
    ax.set_title("rolling ring: branches of steady waves", fontsize=9)
    return save_figure(fig, out)
