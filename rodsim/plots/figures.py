"""The paper's figures, from sweeps.  :func:`draw_figure` returns a recipe's figure and the
tidy table of exactly what it plots; :func:`make_figure` writes both (``NAME.png`` or
``.pdf`` or ``.svg``, and ``NAME.csv``).

* ``ring-distance`` -- distance rolled vs time for every run of a ring sweep (the transients
  of Movie S1 of the supplement).
* ``ring-velocity`` -- steady velocity vs theta_I, one curve per Lambda, with the small-Lambda
  linear theory (:func:`rodsim.mechanics.theory.linear_theory_velocity`) overlaid; for
  ``ring.method: steady`` sweeps, the branches of steady waves through the points, stable and
  unstable, where steady rolling ends, and each branch's departure from the theory.
* ``ring-profile`` -- the final natural curvature ``kappa0 / Lambda`` vs the angle around the
  ring from the contact, one curve per Lambda, with the analytic steady profile
  (:func:`rodsim.mechanics.theory.steady_profile`); below, each run's departure from that profile at
  its own velocity, which tells the (nearly coincident) curves apart.
* ``beam-midheight`` -- mid-height vs time with snap marks for every run of a beam sweep, one
  panel per run on one height scale, each labelled by every swept key (Movie S2).
* ``beam-regime`` -- regime map (and periods) over theta_I x Lambda.
* ``beam-diagram`` -- that map with the onset and return curves of ``rodsim boundary`` over
  it (the grid as the curves' cross-check).
* ``ring-diagram`` -- the ring's steady-velocity map with its end-of-rolling curve over it.

Each recipe takes a :class:`rodsim.Sweep` (see :mod:`rodsim.plots.common`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from rodsim.core.table import pd
from rodsim.files.writing import write_file_atomically
from rodsim.mechanics.theory import linear_theory_velocity, steady_profile
from rodsim.plots.common import (
    SNAP_CAPTION,
    colours,
    describe,
    ok_runs,
    run_table,
    save_figure,
    snap_lines,
    subplots,
    sweep_title,
    swept_keys,
)
from rodsim.plots.run_plots import lab_angle, plot_timeseries
from rodsim.plots.sweep_plots import (
    boundary_table,
    branch_tables,
    draw_branches,
    plot_map,
    rolling_rows,
)

__all__ = [
    "RECIPES",
    "WITH_BOUNDARIES",
    "draw_figure",
    "make_figure",
    "table_stamp",
    "write_figure",
]


def ring_distance(sweep: Any):
    fig = plot_timeseries(sweep, "distance")
    ax = fig.axes[0]
    ax.set_title(f"rolling ring: distance vs time\n{ax.get_title()}", fontsize=9)
    rows = []
    for _, r in ok_runs(sweep).iterrows():
        ts = run_table(sweep, r["key"], "timeseries")
        rows.append(
            pd.DataFrame(
                {
                    "theta_I": r["light.theta_I"],
                    "Lambda": r["light.intensity"],
                    "t": ts["t"],
                    "distance": ts["distance"],
                }
            )
        )
    return fig, pd.concat(rows, ignore_index=True)


def ring_velocity(sweep: Any):
    res = sweep.results
    steady = "wave_velocity" in res
    if steady:  # ring.method steady: the branches through the points, and their departure
        fig, (ax, dev) = subplots(2, 1, figsize=(6.5, 6.4), sharex=True)
        tables = branch_tables(sweep)
        draw_branches(ax, tables)
        nodes = int(run_table(sweep, res["key"].iloc[0], "summary")["rod.nodes"].iloc[0])
        _departure(dev, tables, nodes)
    else:
        fig, ax = subplots(figsize=(6.5, 3.8))
    groups = list(res.groupby("light.intensity"))
    for colour, (intensity, g) in zip(colours(len(groups)), groups, strict=True):
        g = g.sort_values("light.theta_I")
        style = dict(ls="none", color=colour) if steady else dict(ls="-", lw=1, color=colour)
        lab = None if steady else f"ΛL = {intensity:g}"
        ax.plot(g["light.theta_I"], g["steady_velocity"], marker="o", ms=3, label=lab, **style)
    th = np.linspace(res["light.theta_I"].min(), res["light.theta_I"].max(), 60)
    theory = [linear_theory_velocity(t) for t in th]
    ax.plot(th, theory, "k:", lw=1.8, label="small-Λ theory")
    fig.axes[-1].set_xlabel(r"$\theta_I$ (rad)")
    ax.set_ylabel("steady velocity vτ/L\n(> 0: away from the source)")
    ax.legend(fontsize=7)
    fixed = sweep_title(sweep, {"light.theta_I", "light.intensity"})
    ax.set_title(f"rolling ring: steady velocity\n{fixed}", fontsize=9)
    table = res[
        ["light.theta_I", "light.intensity", "steady", "steady_velocity", "steady_velocity_error"]
    ].rename(columns={"light.theta_I": "theta_I", "light.intensity": "Lambda"})
    table["theory_velocity"] = [linear_theory_velocity(t) for t in table["theta_I"]]
    return fig, table


def _departure(ax, tables: list[pd.DataFrame], nodes: int) -> None:
    """``v / v_lin - 1`` along each branch's rolling part, where the linear theory has a
    solution: what the curves of the velocity panel, nearly on top of each other, differ by.
    Its ripples of about 1e-3 at N = 51 are the mesh's (the lit part of the ring changes by
    whole nodes); they are gone at N = 201."""
    tables = sorted(tables, key=lambda t: float(t["intensity"].iloc[0]))
    for colour, tb in zip(colours(len(tables)), tables, strict=True):
        good = tb[rolling_rows(tb) & (tb["theta_I"].abs() > 0.02)]
        lin = np.array([linear_theory_velocity(t) for t in good["theta_I"]])
        rel = good["wave_velocity"].to_numpy(float) / lin - 1.0
        lam = float(tb["intensity"].iloc[0])
        ax.plot(good["theta_I"], rel, "-", color=colour, lw=1.2, label=f"ΛL = {lam:g}")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_ylabel("v / v_lin − 1 (stable waves)")
    ax.set_title(
        f"departure from the small-Λ theory (N = {nodes}: ripples are the mesh's)", fontsize=9
    )


def _final_profile(sweep: Any, r: pd.Series) -> tuple[np.ndarray, np.ndarray]:
    """``(psi, kappa0 / Lambda)`` of a ring run's last shape, ordered by ``psi``, the angle
    from the contact (the ground point the ring rolled to), counter-clockwise."""
    sh = run_table(sweep, r["key"], "shapes")
    last = sh[sh["t"] == sh["t"].max()]
    contact_x = float(run_table(sweep, r["key"], "timeseries")["distance"].iloc[-1])
    psi = lab_angle(last[["x", "y"]].to_numpy(), contact_x)
    k = last["kappa0"].to_numpy() / r["light.intensity"]
    order = np.argsort(psi)
    return psi[order], k[order]


def ring_profile(sweep: Any):
    fig, (ax, dev) = subplots(
        2, 1, figsize=(6.5, 5.6), sharex=True, gridspec_kw={"height_ratios": [3, 2]}
    )
    runs = ok_runs(sweep).sort_values("light.intensity")
    th = float(runs["light.theta_I"].iloc[0])
    rows, styles = [], ["-", "--", "-.", ":"]
    for i, (colour, (_, r)) in enumerate(zip(colours(len(runs)), runs.iterrows(), strict=True)):
        psi, k = _final_profile(sweep, r)
        v = float(r["steady_velocity"])
        lam = r["light.intensity"]
        lab = f"ΛL = {lam:g} (v τ/L = {v:.4g})"
        ax.plot(psi, k, styles[i % 4], color=colour, lw=2.2 - 0.3 * (i % 4), label=lab)
        dk = k - steady_profile(psi, th, v)
        dev.plot(psi, dk, styles[i % 4], color=colour, lw=1.2)
        rows.append(
            pd.DataFrame({"Lambda": lam, "psi": psi, "kappa0_over_Lambda": k, "kind": "simulation"})
        )
    v0 = float(runs["steady_velocity"].iloc[0])
    grid = np.linspace(0, 2 * np.pi, 400)
    prof = steady_profile(grid, th, v0)
    ax.plot(
        grid, prof, "k", lw=0.8, alpha=0.7, label=f"analytic steady profile at v τ/L = {v0:.4g}"
    )
    rows.append(
        pd.DataFrame({"Lambda": 0.0, "psi": grid, "kappa0_over_Lambda": prof, "kind": "analytic"})
    )
    ax.set_ylabel("κ0 / Λ")
    fixed = sweep_title(sweep, set(swept_keys(sweep.results)))
    ax.set_title(f"rolling ring: steady natural curvature\n{fixed}", fontsize=9)
    ax.legend(fontsize=7)
    dev.axhline(0.0, color="0.7", lw=0.6)
    dev.set_ylabel("κ0/Λ − analytic\n(at each run's v)")
    dev.set_xlabel("ψ: lab angle from the contact, counter-clockwise (rad)")
    return fig, pd.concat(rows, ignore_index=True)


def beam_midheight(sweep: Any):
    keys = swept_keys(sweep.results) or ["light.intensity"]
    runs = ok_runs(sweep).sort_values(keys)
    per = 1.3 if len(runs) <= 8 else 0.9
    fig, axes = subplots(
        len(runs),
        1,
        figsize=(6.5, per * len(runs) + 0.8),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    rows = []
    for ax, (_, r) in zip(axes[:, 0], runs.iterrows(), strict=True):
        ts = run_table(sweep, r["key"], "timeseries")
        ev = run_table(sweep, r["key"], "events")
        ax.plot(ts["t"], ts["mid_height"], lw=1)
        snap_lines(ax, ev, legend=False)
        if ev.empty:
            ax.text(0.99, 0.1, "static: no snaps", transform=ax.transAxes, ha="right", fontsize=8)
        ax.text(
            0.01, 0.95, describe(r, keys), transform=ax.transAxes, fontsize=7, va="top",
            bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.9, "pad": 1.5},
        )  # fmt: skip
        rows.append(
            pd.DataFrame(
                {
                    **{k.split(".")[-1]: r[k] for k in keys},
                    "t": ts["t"],
                    "mid_height": ts["mid_height"],
                }
            )
        )
    axes[-1, 0].set_xlabel("t / τ")
    fig.supylabel("mid-height / L (one scale)", fontsize=9)
    axes[0, 0].set_title(
        f"flapping beam (snaps: {SNAP_CAPTION})\n{sweep_title(sweep, set(keys))}", fontsize=9
    )
    return fig, pd.concat(rows, ignore_index=True)


def _diagram(sweep: Any, boundaries: list, name: str):
    """A sweep's map with boundary curves over it; the table: the cells and the points."""
    if not boundaries:
        raise ValueError(f"figure {name} draws boundaries over the map: give --boundary DIR")
    fig = plot_map(sweep, "light.theta_I", "light.intensity", boundaries=boundaries)
    cells = sweep.results[["light.theta_I", "light.intensity", "status", "regime"]]
    plotted = ["varied_key", "varied", "threshold_key", "threshold", "error", "curve", "kind"]
    curves = pd.concat([boundary_table(b)[plotted] for b in boundaries], ignore_index=True)
    return fig, pd.concat(
        [cells.assign(source="grid"), curves.assign(source="boundary")], ignore_index=True
    )


def beam_diagram(sweep: Any, boundaries: list):
    return _diagram(sweep, boundaries, "beam-diagram")


def ring_diagram(sweep: Any, boundaries: list):
    return _diagram(sweep, boundaries, "ring-diagram")


def beam_regime(sweep: Any):
    fig = plot_map(sweep, "light.theta_I", "light.intensity")
    res = sweep.results
    return fig, res[
        ["light.theta_I", "light.intensity", "regime", "n_snaps", "period", "period_std"]
    ].rename(columns={"light.theta_I": "theta_I", "light.intensity": "Lambda"})


RECIPES = {
    "ring-distance": ring_distance,
    "ring-velocity": ring_velocity,
    "ring-profile": ring_profile,
    "beam-midheight": beam_midheight,
    "beam-regime": beam_regime,
    "beam-diagram": beam_diagram,
    "ring-diagram": ring_diagram,
}

WITH_BOUNDARIES = ("beam-diagram", "ring-diagram")
"""The recipes that draw boundary results over their map."""

_NEEDS = {  # recipe prefix -> (scene, a results.csv column only that scene writes)
    "ring": ("ring", "steady_velocity"),
    "beam": ("clamped-beam", "n_snaps"),
}


def _check_sweep(name: str, sweep: Any) -> None:
    """The sweep must be of the recipe's scene, sweep its axes and have ok runs."""
    if not hasattr(sweep, "results"):
        raise ValueError(f"figure {name} is drawn from a sweep, not from a single run")
    cols = set(sweep.results.columns)
    scene, marker = _NEEDS[name.split("-")[0]]
    axes = ["light.theta_I", "light.intensity"]
    missing = [c for c in [marker, *axes] if c not in cols]
    if marker in missing:
        raise ValueError(f"figure {name} needs a {scene} sweep; {sweep.path} is not one")
    if missing:
        raise ValueError(
            f"figure {name} needs a sweep over {' and '.join(axes)}; {sweep.path} does not "
            "sweep " + ", ".join(missing)
        )
    if ok_runs(sweep).empty:
        raise ValueError(f"{sweep.path}: no run finished ok; nothing to draw")


def draw_figure(name: str, sweep: Any, boundaries: list | tuple = ()):
    """The paper figure ``name`` of ``sweep`` (a :class:`rodsim.Sweep`): ``(figure, table)``,
    the table holding exactly what the figure plots (``boundaries``: the boundary results a
    ``*-diagram`` draws over its map)."""
    if name not in RECIPES:
        raise ValueError(f"unknown figure {name!r}: expected one of {sorted(RECIPES)}")
    _check_sweep(name, sweep)
    if name in WITH_BOUNDARIES:
        return RECIPES[name](sweep, list(boundaries))
    if boundaries:
        raise ValueError(f"figure {name} draws no boundaries (those do: {WITH_BOUNDARIES})")
    return RECIPES[name](sweep)


def write_figure(
    fig: Any, table: pd.DataFrame, out: Path, dpi: int | None = None, close: bool = True
) -> Path:
    """Write a drawn figure into ``out`` (its suffix says the format) and its table into
    ``out.with_suffix('.csv')``, each atomically."""
    text = table.to_csv(index=False)
    save_figure(fig, Path(out), dpi, close, table_stamp(text))
    write_file_atomically(Path(out).with_suffix(".csv"), lambda p: p.write_text(text))
    return Path(out)


def table_stamp(csv_text: str) -> str:
    """What a figure's metadata says of the table it was drawn from (``table sha256 ...``
    of its CSV text): a figure and the CSV beside it can be checked to belong together."""
    return "table sha256 " + hashlib.sha256(csv_text.encode()).hexdigest()


def make_figure(
    name: str, sweep: Any, out: Path, dpi: int | None = None, boundaries: list | tuple = ()
) -> Path:
    """Draw :func:`draw_figure` and write it (:func:`write_figure`)."""
    return write_figure(*draw_figure(name, sweep, boundaries), Path(out), dpi)
