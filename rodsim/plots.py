"""Figures from the tables a run or a sweep wrote (matplotlib, Agg backend; optional extra).

* :func:`plot_timeseries` -- a run: mid-height vs time with snap marks (clamped beam), or
  distance rolled vs time (ring).
* :func:`animate_shapes` -- a run's ``shapes.csv`` as an animated GIF (like Movies S1/S2).
* :func:`plot_map` -- a sweep's ``results.csv`` over two swept keys: the regime (clamped beam)
  or the steady velocity (ring), as a coloured grid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["animate_shapes", "is_rodsim_figure", "plot_map", "plot_timeseries"]

REGIMES = ["static", "single-snap", "periodic", "other"]


def _plt():
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - optional extra
        raise RuntimeError("plots need matplotlib: pip install 'rodsim[plot]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


SOFTWARE = "rodsim"
"""Written into every figure rodsim makes (PNG ``Software`` text, GIF comment), so that a
later run recognises the file as its own and may replace it."""


def is_rodsim_figure(path: Path) -> bool:
    """True for a PNG or GIF that rodsim wrote (see :data:`SOFTWARE`); a figure's tidy CSV
    counts as rodsim's when its PNG twin does."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        twin = path.with_suffix(".png")
        return twin.exists() and is_rodsim_figure(twin)
    try:
        with open(path, "rb") as fh:
            head = fh.read(65536)
    except OSError:
        return False
    if head.startswith(b"\x89PNG"):
        return b"tEXtSoftware\x00" + SOFTWARE.encode() in head
    if head.startswith(b"GIF8"):
        return SOFTWARE.encode() in head
    return False


def _save(fig, out: Path) -> Path:
    """Lay out, write (atomically, stamped with :data:`SOFTWARE`) and close a figure."""
    from rodsim.outputs import write_file_atomically

    fig.tight_layout()
    write_file_atomically(
        out, lambda p: fig.savefig(p, format="png", metadata={"Software": SOFTWARE})
    )
    _plt().close(fig)
    return out


def plot_timeseries(run_dir: Path, out: Path) -> Path:
    """Time-series figure of one run directory; returns the PNG path."""
    plt = _plt()
    ts = pd.read_csv(run_dir / "timeseries.csv")
    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=110)
    if "mid_height" in ts:
        ax.plot(ts["t"], ts["mid_height"], lw=1.2, color="C0")
        ev = pd.read_csv(run_dir / "events.csv")
        for _, e in ev.iterrows():
            ax.axvline(
                e["t"], color="C3" if e["direction"] == "up-to-down" else "C2", lw=0.8, alpha=0.7
            )
        ax.set_ylabel("mid-height / L")
        ax.set_title(f"clamped beam: {len(ev)} snaps (red: up-to-down, green: down-to-up)")
    else:
        ax.plot(ts["t"], ts["distance"], lw=1.2)
        ax.set_ylabel("distance rolled / L")
        ax.set_title("rolling ring")
    ax.set_xlabel(r"t / $\tau$")
    return _save(fig, out)


def animate_shapes(run_dir: Path, out: Path, fps: int = 10) -> Path:
    """Animated GIF of ``shapes.csv`` (one frame per recorded time)."""
    plt = _plt()
    sh = pd.read_csv(run_dir / "shapes.csv")
    times = np.unique(sh["t"].to_numpy())
    if times.size == 0:
        raise ValueError(f"{run_dir / 'shapes.csv'}: no shapes recorded")
    fig, ax = plt.subplots(figsize=(5, 3.2), dpi=90)
    pad = 0.05
    ax.set_xlim(sh["x"].min() - pad, sh["x"].max() + pad)
    ax.set_ylim(min(sh["y"].min(), 0.0) - pad, sh["y"].max() + pad)
    ax.set_aspect("equal")
    ax.axhline(0.0, color="0.6", lw=0.8)
    (line,) = ax.plot([], [], lw=2)
    label = ax.set_title("")

    def frame(i):
        f = sh[sh["t"] == times[i]]
        line.set_data(f["x"], f["y"])
        label.set_text(f"t = {times[i]:.2f} tau")
        return (line,)

    _save_gif(fig, frame, len(times), out, fps)
    plt.close(fig)
    return out


def _save_gif(fig, draw, n_frames: int, out: Path, fps: int) -> None:
    """Render ``draw(i)`` for each frame on the Agg canvas and write an animated GIF
    (atomically, with the :data:`SOFTWARE` comment)."""
    from PIL import Image

    from rodsim.outputs import write_file_atomically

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


def plot_map(sweep_dir: Path, x: str, y: str, out: Path) -> Path:
    """Regime (clamped) or steady velocity (ring) over two swept keys."""
    plt = _plt()
    res = pd.read_csv(sweep_dir / "results.csv")
    for k in (x, y):
        if k not in res:
            raise ValueError(f"{k}: not a column of {sweep_dir / 'results.csv'}")
    xs, ys = np.unique(res[x]), np.unique(res[y])
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    if "regime" in res:
        grid = np.full((ys.size, xs.size), np.nan)
        for _, r in res.iterrows():
            reg = r.get("regime")
            if isinstance(reg, str) and reg in REGIMES:
                grid[np.searchsorted(ys, r[y]), np.searchsorted(xs, r[x])] = REGIMES.index(reg)
        im = ax.pcolormesh(_edges(xs), _edges(ys), grid, cmap="viridis", vmin=0, vmax=3)
        cb = fig.colorbar(im, ax=ax, ticks=range(4))
        cb.ax.set_yticklabels(REGIMES)
        for _, r in res.iterrows():
            if r.get("regime") == "periodic":
                ax.text(
                    r[x],
                    r[y],
                    f"{r['period']:.2f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="w",
                )
        ax.set_title("regime (numbers: period / tau)")
    else:
        grid = np.full((ys.size, xs.size), np.nan)
        for _, r in res.iterrows():
            grid[np.searchsorted(ys, r[y]), np.searchsorted(xs, r[x])] = r["steady_velocity"]
        im = ax.pcolormesh(_edges(xs), _edges(ys), grid, cmap="coolwarm")
        fig.colorbar(im, ax=ax, label=r"steady velocity / (L/$\tau$)")
        ax.set_title("steady velocity (blank: no steady state)")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    return _save(fig, out)


def _edges(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[:-1] + v[1:])
    return np.concatenate(([v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]))
