"""Figures of a sweep: maps over two swept keys and the branches of steady waves.

* :func:`plot_map` -- the beam's regime or the ring's steady velocity in each sampled cell.
* :func:`plot_branches` -- ``v(theta_I)`` of the branches of steady waves (``ring.method:
  steady``), stable and unstable, with the end of steady rolling marked.
* :func:`plot_vs` -- a result (the period, the velocity) against one swept key, with the
  runs' error bars.

Each takes a :class:`rodsim.Sweep` (:func:`plot_branches` also a steady :class:`rodsim.Run`)
and an optional matplotlib ``ax``, and returns the figure (see :mod:`rodsim.plots.common`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rodsim.core.table import pd
from rodsim.plots.common import (
    REGIME_COLOURS,
    SYMBOLS,
    colormap,
    colours,
    describe,
    is_sweep,
    label,
    new_axes,
    note,
    ok_runs,
    read_table,
    sweep_title,
    swept_keys,
    tidy,
)

__all__ = [
    "boundary_table",
    "branch_tables",
    "draw_boundary",
    "draw_branches",
    "plot_branches",
    "plot_map",
    "plot_vs",
    "check_vs_key",
    "rolling_rows",
    "vs_column",
]


def _numeric(values: pd.Series) -> bool:
    return bool(pd.api.types.is_numeric_dtype(values)) and not pd.api.types.is_bool_dtype(values)


class _Axis:
    """One axis of a map: the sampled values of a key, drawn where they are when they are
    numbers, or one cell per value, in order, when they are not (an integrator's name).

    On a numeric axis every cell is centred on its value and as wide as the finest spacing
    of the samples, so that no cell claims ground far from a sample (``Lambda L = -10, -6,
    6, 10`` leaves the unsampled ``|Lambda L| < 4`` blank); values spaced by a constant
    ratio over more than a decade (``geomspace``) go on a logarithmic axis, their cells as
    wide in the logarithm."""

    def __init__(self, values: pd.Series) -> None:
        self.numeric = _numeric(values)
        self.log = False
        if self.numeric:
            self.values = v = np.unique(values.to_numpy(float))
            if v.size >= 3 and v[0] > 0 and v[-1] / v[0] > 10:
                steps = np.diff(np.log(v))
                self.log = bool(np.ptp(steps) <= 1e-6 * steps.mean())
            u = np.log(v) if self.log else v
            half = 0.5 * (np.diff(u).min() if u.size > 1 else max(abs(u[0]), 1.0))
            lo, hi = u - half, u + half
            self.lo, self.hi = (np.exp(lo), np.exp(hi)) if self.log else (lo, hi)
        else:
            self.values = np.array(sorted(values.astype(str).unique()), dtype=object)
            self.lo = np.arange(self.values.size) - 0.5
            self.hi = self.lo + 1.0

    def cell(self, value: Any) -> tuple[float, float]:
        """The extent ``(lo, hi)`` of the cell of ``value``."""
        if self.numeric:
            i = int(np.searchsorted(self.values, float(value)))
        else:
            i = int(np.flatnonzero(self.values == str(value))[0])
        return float(self.lo[i]), float(self.hi[i])

    def limits(self) -> tuple[float, float]:
        return float(self.lo.min()), float(self.hi.max())

    def dress(self, ax, key: str, which: str) -> None:
        """Limits, label and ticks: round numbers on a numeric axis (the sampled values as
        minor ticks), the values themselves on the other."""
        setlim, setticks, setlabel = (
            (ax.set_xlim, ax.set_xticks, ax.set_xlabel)
            if which == "x"
            else (ax.set_ylim, ax.set_yticks, ax.set_ylabel)
        )
        if self.log:
            (ax.set_xscale if which == "x" else ax.set_yscale)("log")
        setlim(*self.limits())
        if self.numeric:
            setticks(self.values, minor=True)
            setlabel(label(key))
        else:
            setticks(range(self.values.size), list(self.values))
            setlabel(label(key))


def _cells(res: pd.DataFrame, x: str, y: str):
    """The map's two axes, and each row's cell ``(x0, y0, width, height)``."""
    ax_x, ax_y = _Axis(res[x]), _Axis(res[y])
    cells = []
    for vx, vy in zip(res[x], res[y], strict=True):
        (x0, x1), (y0, y1) = ax_x.cell(vx), ax_y.cell(vy)
        cells.append((x0, y0, x1 - x0, y1 - y0))
    return ax_x, ax_y, cells


def _centre(cell) -> tuple[float, float]:
    x0, y0, w, h = cell
    return x0 + 0.5 * w, y0 + 0.5 * h


def _regime_of(row: pd.Series) -> str:
    if row.get("status") != "ok" or not isinstance(row.get("regime"), str):
        return "not ok"
    return row["regime"]


LABEL_Z = 5
"""Cells' labels are drawn above the boundary curves (``zorder`` 3), so no curve hides one."""


def _regime_map(ax, res: pd.DataFrame, x: str, y: str) -> None:
    from matplotlib.patches import Patch, Rectangle

    ax_x, ax_y, cells = _cells(res, x, y)
    present = []
    for (_, r), cell in zip(res.iterrows(), cells, strict=True):
        reg = _regime_of(r)
        colour = REGIME_COLOURS.get(reg, REGIME_COLOURS["other"])
        hatch = "//" if reg == "not ok" else None
        x0, y0, w, h = cell
        ax.add_patch(
            Rectangle((x0, y0), w, h, facecolor=colour, hatch=hatch, edgecolor="white", lw=1)
        )
        if reg == "periodic" and np.isfinite(r.get("period", np.nan)):
            ax.text(*_centre(cell), f"{r['period']:.2f}", ha="center", va="center", fontsize=7,
                    color="w", zorder=LABEL_Z)  # fmt: skip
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
    ax_x.dress(ax, x, "x")
    ax_y.dress(ax, y, "y")


def _velocity_map(fig, ax, res: pd.DataFrame, x: str, y: str) -> None:
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Rectangle

    ax_x, ax_y, cells = _cells(res, x, y)
    shown = []
    for (_, r), cell in zip(res.iterrows(), cells, strict=True):
        if r.get("status") == "ok" and r.get("regime") in ("rolling", "resting"):
            v, err = r["steady_velocity"], r.get("steady_velocity_error", math.nan)
            shown.append((cell, 0.0 if tidy(v, err) == "0" else float(v)))
            digits, size = (2, 6) if ax_x.values.size > 12 else (3, 7)
            ax.text(*_centre(cell), tidy(v, err, digits), ha="center", va="center",
                    fontsize=size, zorder=LABEL_Z)  # fmt: skip
        else:
            text = "not ok" if r.get("status") != "ok" else str(r.get("regime"))
            ax.text(*_centre(cell), text, ha="center", va="center", fontsize=6, color="0.3",
                    rotation=30, zorder=LABEL_Z)  # fmt: skip
    vmax = max((abs(v) for _, v in shown), default=0.0)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-vmax or -1.0, vmax=vmax or 1.0)
    cmap = colormap("RdBu_r")
    for (x0, y0, w, h), v in shown:
        ax.add_patch(Rectangle((x0, y0), w, h, facecolor=cmap(norm(v)), edgecolor="white", lw=1))
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax,
                 label=r"steady velocity $v\,\tau / L$ (> 0: toward +x)")  # fmt: skip
    ax_x.dress(ax, x, "x")
    ax_y.dress(ax, y, "y")


def _check_map_keys(sweep: Any, x: str, y: str) -> pd.DataFrame:
    res = sweep.results
    where = Path(sweep.path) / "results.csv"
    if x == y:
        raise ValueError(f"--map {x} {y}: a map needs two different keys")
    swept = swept_keys(res)
    for k in (x, y):
        if k not in res:
            raise ValueError(f"{k}: not a column of {where}")
        if "." not in k:  # a result column, not a config key of the grid
            raise ValueError(
                f"--map {x} {y}: {k} is a result, not a swept key of {where} (swept: "
                f"{', '.join(swept) or 'none'}); a result against one swept key is "
                "rodsim plot DIR --vs KEY --y COLUMN"
            )
    other = [k for k in swept if k not in (x, y)]
    if other:
        raise ValueError(
            f"--map {x} {y}: the sweep also varies {', '.join(other)}; one map cannot show it "
            "(plot a sweep over two keys, or one value of the others)"
        )
    return res


def plot_map(sweep: Any, x: str, y: str, ax=None, boundaries: Sequence[Any] = ()):
    """A sweep over the keys ``x`` and ``y``: the regime of each beam run (categories with a
    legend, the period in each periodic cell), or the steady velocity of each ring run.
    The axes are numeric where the keys are (each cell centred on its sampled value and
    half as wide as the gap to its nearer neighbour, so no cell claims ground far from a
    sample, and the sampled values as minor ticks); a key that is not a number gets one cell
    per value.  A key that is not swept, or a sweep that varies a third key, is refused.

    ``boundaries``: boundary results (:func:`rodsim.boundary`, or their ``boundary`` tables)
    drawn over the cells (:func:`draw_boundary`)."""
    res = _check_map_keys(sweep, x, y)
    fig, ax = new_axes(ax, (max(7.0, 2.5 + 0.42 * res[x].nunique()), 4.2))
    fixed = sweep_title(sweep, {x, y})
    if "steady_velocity" in res:
        _velocity_map(fig, ax, res, x, y)
        ax.set_title(f"rolling ring: steady velocity\n{fixed}", fontsize=9)
    elif "n_snaps" in res:
        _regime_map(ax, res, x, y)
        ax.set_title(rf"clamped beam: regime (numbers: period / $\tau$)" f"\n{fixed}", fontsize=9)
    else:
        raise ValueError(f"{sweep.path}: its results.csv has neither regimes nor velocities")
    if boundaries:
        ax_x, ax_y, _ = _cells(res, x, y)
        if not (ax_x.numeric and ax_y.numeric):
            raise ValueError(f"--map {x} {y}: boundaries are drawn over numeric keys only")
        draw_boundary(ax, [boundary_table(b) for b in boundaries], x, y, ax_x, ax_y)
    return fig


def boundary_table(result: Any) -> pd.DataFrame:
    """The ``boundary`` table of a boundary result (or the table itself)."""
    if isinstance(result, pd.DataFrame):
        return result
    tables = getattr(result, "tables", {})
    if "boundary" not in tables:
        raise ValueError(f"{getattr(result, 'path', result)}: not a rodsim boundary result")
    return tables["boundary"]


CURVE_STYLES = {"onset": "-", "return": "--", "end-of-rolling": "-"}


def draw_boundary(ax, tables: Sequence[pd.DataFrame], x: str, y: str, ax_x, ax_y) -> None:
    """Boundary curves over a map, where their values are: each curve (onset solid, return
    dashed) in black over a white halo, its points marked by kind (``o`` elastic, ``^``
    hopf, ``s`` fold); a part beyond the map's extent is cut at its edge, and the legend
    says so."""
    from matplotlib import patheffects

    halo = [patheffects.withStroke(linewidth=3.5, foreground="white")]
    marks = {"elastic": "o", "hopf": "^", "fold": "s", "unstable": "v", "tumbling": "D"}
    (x0, x1), (y0, y1) = ax_x.limits(), ax_y.limits()
    drawn, clipped = set(), False
    for tb in tables:
        for (curve, _), g in tb.groupby(["curve", "threshold_key"], sort=False):
            cols = {g["varied_key"].iloc[0]: "varied", g["threshold_key"].iloc[0]: "threshold"}
            if x not in cols or y not in cols:
                raise ValueError(
                    f"a boundary along {set(cols)} cannot be drawn on a map of {x}, {y}"
                )
            g = g.sort_values("varied")
            px, py = g[cols[x]].to_numpy(float), g[cols[y]].to_numpy(float)
            inside = (px >= x0) & (px <= x1) & (py >= y0) & (py <= y1)
            clipped |= bool((~inside).any())
            label = curve if curve not in drawn else None
            ax.plot(px, py, CURVE_STYLES.get(curve, "-"), color="k", lw=1.4, label=label,
                    path_effects=halo, zorder=3)  # fmt: skip
            drawn.add(curve)
            for kind, k in g.groupby("kind"):
                ax.plot(k[cols[x]].to_numpy(float), k[cols[y]].to_numpy(float),
                        marks.get(kind, "."), color="k", ms=3, mfc="white", ls="none",
                        zorder=3)  # fmt: skip
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    marks = {k: m for k, m in marks.items() if _has_kind(tables, k)}
    _boundary_legend(ax, drawn, marks, clipped, _one_sign(tables, x, y, ax_x, ax_y))


def _one_sign(tables: Sequence[pd.DataFrame], x: str, y: str, ax_x, ax_y) -> str:
    """``"Lambda > 0 only"`` when the map spans both signs of its threshold key but the
    curves trace one (a boundary is traced for one ``--sign``); ``""`` otherwise."""
    for key, axis in ((y, ax_y), (x, ax_x)):
        if not (axis.numeric and axis.values.min() < 0 < axis.values.max()):
            continue
        values = [t.loc[t["threshold_key"] == key, "threshold"].to_numpy(float) for t in tables]
        values = np.concatenate(values) if values else np.array([])
        if values.size and (values > 0).all():
            return f"curves for {SYMBOLS.get(key, key)} > 0 only"
        if values.size and (values < 0).all():
            return f"curves for {SYMBOLS.get(key, key)} < 0 only"
    return ""


def _has_kind(tables: Sequence[pd.DataFrame], kind: str) -> bool:
    return any((t["kind"] == kind).any() for t in tables)


def _boundary_legend(
    ax, curves: set[str], marks: dict[str, str], clipped: bool, sign: str = ""
) -> None:
    """The map's legend (regimes) with the boundaries' curves and point kinds added."""
    from matplotlib.lines import Line2D

    old = ax.get_legend()
    handles = list(old.legend_handles) if old is not None else []
    order = [c for c in CURVE_STYLES if c in curves] + sorted(curves - set(CURVE_STYLES))
    handles += [Line2D([], [], ls=CURVE_STYLES.get(c, "-"), color="k", label=c) for c in order]
    handles += [
        Line2D([], [], marker=m, ls="none", color="k", mfc="white", label=k)
        for k, m in marks.items()
    ]
    title = "regime; boundaries"
    if sign:
        title += f"\n({sign})"
    if clipped:
        title += "\n(parts beyond the\nmap's extent cut)"
    if old is None:  # a velocity map: its colour bar holds the right side
        title = title.replace("regime; ", "").replace("\n", " ")
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=7,
                  ncol=len(handles), frameon=False, title=title, title_fontsize=7)  # fmt: skip
        return
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
              frameon=False, title=title, title_fontsize=7)  # fmt: skip


def branch_tables(result: Any) -> list[pd.DataFrame]:
    """The distinct branches of steady waves (``branch.csv``) of a steady run, or of the ok
    runs of a sweep, each once."""
    if not is_sweep(result):
        tables = [result.tables["branch"]] if "branch" in result.tables else []
    else:
        tables, seen = [], set()
        for key in ok_runs(result)["key"]:
            f = Path(result.path) / "runs" / str(key) / "branch.csv"
            text = f.read_text() if f.exists() else ""
            if text not in seen and text.count("\n") > 1:
                seen.add(text)
                tables.append(read_table(f))
    tables = [t for t in tables if len(t)]
    if not tables:
        raise ValueError("no branch of steady waves (branches come from ring.method: steady)")
    return tables


def rolling_rows(tb: pd.DataFrame) -> pd.Series:
    """The points of a ``branch.csv`` table that roll steadily: stable, resting on their
    contact."""
    return (tb["stable"].astype(str) == "True") & (tb["rest_margin"] > 0)


def draw_branches(ax, tables: list[pd.DataFrame]) -> None:
    """``v(theta_I)`` of each branch: solid where stable and resting on its contact, dashed
    where unstable (or tumbling); a cross where steady rolling ends.  The velocity axis spans
    the rolling parts (and 0); an unstable part that leaves it is clipped, and the figure says
    how far it goes."""
    lams = sorted({float(t["intensity"].iloc[0]) for t in tables})
    palette = dict(zip(lams, colours(len(lams)), strict=True))
    for tb in sorted(tables, key=lambda t: float(t["intensity"].iloc[0])):
        lam = float(tb["intensity"].iloc[0])
        good = rolling_rows(tb)
        colour = palette[lam]
        th, v = tb["theta_I"].to_numpy(float), tb["wave_velocity"].to_numpy(float)
        for mask, style in ((good.to_numpy(), "-"), (~good.to_numpy(), "--")):
            ax.plot(th, np.where(_widen(mask), v, np.nan), style, color=colour, lw=1.2)
        ends = _ends(tb)
        ax.plot(ends["theta_I"], ends["wave_velocity"], "x", color=colour, ms=7, mew=1.6)
        ax.plot([], [], "-", color=colour, label=rf"$\Lambda L$ = {lam:g}")
    ax.plot([], [], "k--", lw=1, label="unstable / tumbling")
    ax.plot([], [], "kx", label="steady rolling ends")
    _clip_to_rolling(ax, tables)


def _ends(tb: pd.DataFrame) -> pd.DataFrame:
    """The first point of a branch where steady rolling ends (fold, Hopf, tumbling)."""
    return tb[tb["event"].isin(["fold", "hopf", "unstable", "tumbling"])].head(1)


def _clip_to_rolling(ax, tables: list[pd.DataFrame]) -> None:
    """Limit the velocity axis to the rolling waves and where they end (and 0), when the
    unstable parts reach more than twice as far; say so on the figure."""
    every = np.concatenate([t["wave_velocity"].to_numpy(float) for t in tables])
    kept = np.concatenate(
        [t.loc[rolling_rows(t), "wave_velocity"].to_numpy(float) for t in tables]
        + [_ends(t)["wave_velocity"].to_numpy(float) for t in tables]
    )
    kept, every = kept[np.isfinite(kept)], every[np.isfinite(every)]
    if not kept.size:
        return
    lo, hi = min(kept.min(), 0.0), max(kept.max(), 0.0)
    span = hi - lo or 1.0
    if every.min() >= lo - span and every.max() <= hi + span:
        return
    lo, hi = lo - 0.15 * span, hi + 0.15 * span
    far = every[np.argmax(np.abs(every))]
    ax.set_ylim(lo, hi)
    note(
        ax,
        f"axis clipped to the rolling waves: an unstable branch reaches v = {far:.3g}",
        (0.5, 0.04),
        fontsize=7,
    )


def _widen(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one point each way, so that solid and dashed pieces meet."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    return out


def plot_branches(result: Any, ax=None):
    """The branches of steady waves of a steady ring run or sweep (:func:`draw_branches`)."""
    tables = branch_tables(result)
    fig, ax = new_axes(ax, (6.5, 4.0))
    draw_branches(ax, tables)
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_xlabel(label("light.theta_I"))
    ax.set_ylabel(r"wave velocity $v\,\tau / L$ (> 0: toward +x)")
    ax.legend(fontsize=7)
    ax.set_title("rolling ring: branches of steady waves", fontsize=9)
    return fig


# ----------------------------------------------------------------------------- a result vs a key

VS_DEFAULTS = ("period", "first_snap_time", "steady_velocity", "mid_height")
"""The headline :func:`plot_vs` draws when none is named: the first of these a sweep has
a value of."""

ERROR_COLUMNS = {"steady_velocity": "steady_velocity_error", "onset_intensity": "onset_error"}
"""The absolute error of a column where it is not ``<column>_error``."""


def check_vs_key(res: pd.DataFrame, key: str, where: Path) -> None:
    """Refuse a ``--vs`` key that is not one of the sweep's swept config keys."""
    if key not in res or "." not in key:
        swept = swept_keys(res)
        raise ValueError(
            f"--vs {key}: not a swept key of {where} (swept: {', '.join(swept) or 'none'})"
        )


def vs_column(res: pd.DataFrame, y: str | None, where: Path) -> str:
    """The result column :func:`plot_vs` draws: ``y`` checked, or the sweep's headline."""
    if y is None:
        for c in VS_DEFAULTS:
            if c in res and np.isfinite(pd.to_numeric(res[c], errors="coerce")).any():
                return c
        raise ValueError(f"{where}: no headline with a value ({', '.join(VS_DEFAULTS)})")
    if y not in res:
        numeric = [
            c
            for c in res.columns
            if "." not in c and c != "run_id" and _numeric(res[c]) and res[c].notna().any()
        ]
        raise ValueError(f"--y {y}: not a column of {where} (columns: {', '.join(numeric)})")
    if "." in y:
        raise ValueError(f"--y {y}: a config key; --vs draws a result (a column of a run)")
    if not _numeric(res[y]):
        raise ValueError(f"--y {y}: not a number in {where}")
    return y


def plot_vs(sweep: Any, key: str, y: str | None = None, ax=None):
    """A sweep's result ``y`` against one swept ``key``, with the runs' error bars: the
    period against Lambda, the velocity against theta_I.  ``y`` defaults to the headline the
    sweep has (:data:`VS_DEFAULTS`); its error bar is ``<y>_error`` (time step and mesh,
    :mod:`rodsim.stepping.accuracy`) where the table has one.  The sweep's other swept keys make one
    series each; runs that are not ``ok`` are drawn as grey crosses at their value, if they
    have one, and counted in the title.

    Raises
    ------
    ValueError
        ``key`` not a swept config key, ``y`` not a numeric result column, nothing to draw.
    """
    res, where = sweep.results, Path(sweep.path) / "results.csv"
    check_vs_key(res, key, where)
    swept = swept_keys(res)
    y = vs_column(res, y, where)
    err_col = ERROR_COLUMNS.get(y, f"{y}_error")
    others = [k for k in swept if k != key]
    fig, ax = new_axes(ax, (6.4, 3.8))
    ok = res[res["status"] == "ok"]
    groups = list(ok.groupby(others, sort=True)) if others else [((), ok)]
    for i, (vals, g) in enumerate(groups):
        g = g[np.isfinite(pd.to_numeric(g[y], errors="coerce"))].sort_values(key)
        if g.empty:  # none of this series has the value (static beams: no period)
            continue
        vals = vals if isinstance(vals, tuple) else (vals,)
        name = describe(dict(zip(others, vals, strict=True)), others) if others else None
        yerr = pd.to_numeric(g[err_col], errors="coerce") if err_col in g else None
        values = pd.to_numeric(g[y], errors="coerce")
        ax.errorbar(g[key].to_numpy(float), values, yerr=yerr, fmt="o-", ms=3.5, lw=1,
                    capsize=2.5, color=f"C{i % 10}", label=name)  # fmt: skip
    bad = res[res["status"] != "ok"]
    shown = bad[np.isfinite(pd.to_numeric(bad[y], errors="coerce"))] if len(bad) else bad
    if len(shown):
        ax.plot(shown[key].to_numpy(float), pd.to_numeric(shown[y]), "x", color="0.5",
                label="not ok (no error bar to trust)")  # fmt: skip
    if ok[y].notna().sum() == 0 and not len(shown):
        raise ValueError(f"{where}: no run has a value of {y}; nothing to draw")
    ax.set_xlabel(label(key))
    ax.set_ylabel(label(y) + (" (bars: the runs' own errors)" if err_col in res else ""))
    if others or len(shown):
        ax.legend(fontsize=7)
    note_bad = f"\n{len(bad)} of {len(res)} runs not ok (see results.csv)" if len(bad) else ""
    ax.set_title(sweep_title(sweep, set(swept)) + note_bad, fontsize=8)
    return fig
