"""The paper's figures, from sweep directories.  Each recipe writes a PNG and the tidy CSV of
exactly what it plots (same name, ``.csv``).

* ``ring-distance`` -- distance rolled vs time for every run of a ring sweep.
* ``ring-velocity`` -- steady velocity vs theta_I, one curve per Lambda, with the small-Lambda
  linear theory (:func:`rodsim.theory.linear_theory_velocity`) overlaid; for
  ``ring.method: steady`` sweeps, the branches of steady waves through the points, stable and
  unstable, and where steady rolling ends.
* ``ring-profile`` -- the final natural curvature ``kappa0 / Lambda`` vs lab angle around the
  ring (from the contact, counter-clockwise), one curve per Lambda, with the analytic steady
  profile (:func:`rodsim.theory.steady_profile`) at the measured velocity.
* ``beam-midheight`` -- mid-height vs time with snap marks for every run of a beam sweep
  (one shared height scale).
* ``beam-regime`` -- regime map (and periods) over theta_I x Lambda.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from rodsim import plots
from rodsim.outputs import write_file_atomically
from rodsim.plots import (
    branch_tables,
    draw_branches,
    label,
    plot_map,
    read_table,
    rolling_rows,
    snap_lines,
)
from rodsim.ring_geometry import centre_of_mass
from rodsim.theory import linear_theory_velocity, steady_profile

__all__ = ["RECIPES", "make_figure"]


def _runs(sweep: Path) -> pd.DataFrame:
    res = read_table(sweep / "results.csv")
    return res[res["status"] == "ok"]


def ring_distance(sweep: Path, out: Path) -> pd.DataFrame:
    plt = plots.pyplot()
    rows = []
    fig, ax = plt.subplots(figsize=(6.5, 3.6), dpi=110)
    for _, r in _runs(sweep).iterrows():
        ts = read_table(sweep / "runs" / r["key"] / "timeseries.csv")
        lab = f"θI = {r['light.theta_I']:.2f}, ΛL = {r['light.intensity']:g}"
        ax.plot(ts["t"], ts["distance"], lw=1.1, label=lab)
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
    ax.set_xlabel("t / τ")
    ax.set_ylabel("distance rolled / L")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("rolling ring: distance vs time")
    plots.save_figure(fig, out)
    return pd.concat(rows, ignore_index=True)


def ring_velocity(sweep: Path, out: Path) -> pd.DataFrame:
    plt = plots.pyplot()
    res = read_table(sweep / "results.csv")
    steady = "wave_velocity" in res
    if steady:  # ring.method steady: the branches through the points, and their departure
        fig, (ax, dev) = plt.subplots(2, 1, figsize=(6.5, 6.4), dpi=110, sharex=True)
        tables = branch_tables(sweep)
        draw_branches(ax, tables)
        first = sweep / "runs" / str(res["key"].iloc[0]) / "summary.csv"
        _departure(dev, tables, int(read_table(first)["rod.nodes"].iloc[0]))
    else:
        fig, ax = plt.subplots(figsize=(6.5, 3.8), dpi=110)
    for i, (intensity, g) in enumerate(res.groupby("light.intensity")):
        g = g.sort_values("light.theta_I")
        style = dict(ls="none", color=f"C{i % 10}") if steady else dict(ls="-", lw=1)
        lab = None if steady else f"ΛL = {intensity:g}"
        ax.plot(g["light.theta_I"], g["steady_velocity"], marker="o", ms=3, label=lab, **style)
    th = np.linspace(res["light.theta_I"].min(), res["light.theta_I"].max(), 60)
    theory = [linear_theory_velocity(t) for t in th]
    ax.plot(th, theory, "k:", lw=1.8, label="small-Λ theory")
    fig.axes[-1].set_xlabel(label("light.theta_I"))
    ax.set_ylabel("steady velocity vτ/L\n(> 0: away from the source)")
    ax.legend(fontsize=7)
    ax.set_title("rolling ring: steady velocity")
    plots.save_figure(fig, out)
    table = res[
        ["light.theta_I", "light.intensity", "steady", "steady_velocity", "steady_velocity_error"]
    ].rename(columns={"light.theta_I": "theta_I", "light.intensity": "Lambda"})
    table["theory_velocity"] = [linear_theory_velocity(t) for t in table["theta_I"]]
    return table


def _departure(ax, tables: list[pd.DataFrame], nodes: int) -> None:
    """``v / v_lin - 1`` along each branch's rolling part, where the linear theory has a
    solution: what the curves of the velocity panel, nearly on top of each other, differ by.
    Its ripples of about 1e-3 at N = 51 are the mesh's (the lit part of the ring changes by
    whole nodes); they are gone at N = 201."""
    for i, tb in enumerate(sorted(tables, key=lambda t: float(t["intensity"].iloc[0]))):
        good = tb[rolling_rows(tb) & (tb["theta_I"].abs() > 0.02)]
        lin = np.array([linear_theory_velocity(t) for t in good["theta_I"]])
        rel = good["wave_velocity"].to_numpy(float) / lin - 1.0
        lam = float(tb["intensity"].iloc[0])
        ax.plot(good["theta_I"], rel, "-", color=f"C{i % 10}", lw=1.2, label=f"ΛL = {lam:g}")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_ylabel("v / v_lin − 1 (stable waves)")
    ax.set_title(
        f"departure from the small-Λ theory (N = {nodes}: ripples are the mesh's)", fontsize=9
    )


def ring_profile(sweep: Path, out: Path) -> pd.DataFrame:
    plt = plots.pyplot()
    rows = []
    fig, ax = plt.subplots(figsize=(6.5, 3.6), dpi=110)
    runs = _runs(sweep)
    for _, r in runs.iterrows():
        sh = read_table(sweep / "runs" / r["key"] / "shapes.csv")
        last = sh[sh["t"] == sh["t"].max()]
        xy = last[["x", "y"]].to_numpy()
        c = centre_of_mass(xy)
        contact_x = float(
            read_table(sweep / "runs" / r["key"] / "timeseries.csv")["distance"].iloc[-1]
        )
        psi = np.mod(
            np.arctan2(xy[:, 0] - c[0], -(xy[:, 1] - c[1]))
            - np.arctan2(contact_x - c[0], -(0.0 - c[1])),
            2 * np.pi,
        )
        k = last["kappa0"].to_numpy() / r["light.intensity"]
        order = np.argsort(psi)
        ax.plot(psi[order], k[order], lw=1.1, label=f"ΛL = {r['light.intensity']:g}")
        rows.append(
            pd.DataFrame(
                {
                    "Lambda": r["light.intensity"],
                    "psi": psi[order],
                    "kappa0_over_Lambda": k[order],
                    "kind": "simulation",
                }
            )
        )
    th = float(runs["light.theta_I"].iloc[0])
    v = float(runs.sort_values("light.intensity")["steady_velocity"].iloc[0])
    grid = np.linspace(0, 2 * np.pi, 400)
    prof = steady_profile(grid, th, v)
    ax.plot(grid, prof, "k--", lw=1.5, label="analytic steady profile")
    rows.append(
        pd.DataFrame({"Lambda": 0.0, "psi": grid, "kappa0_over_Lambda": prof, "kind": "analytic"})
    )
    ax.set_xlabel("ψ: lab angle from the contact, counter-clockwise (rad)")
    ax.set_ylabel("κ0 / Λ")
    ax.set_title(f"rolling ring: steady natural curvature, θI = {th:.2f}")
    ax.legend(fontsize=7)
    plots.save_figure(fig, out)
    return pd.concat(rows, ignore_index=True)


def beam_midheight(sweep: Path, out: Path) -> pd.DataFrame:
    plt = plots.pyplot()
    runs = _runs(sweep).sort_values("light.intensity")
    fig, axes = plt.subplots(
        len(runs),
        1,
        figsize=(6.5, 1.3 * len(runs) + 0.6),
        dpi=110,
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    rows = []
    for ax, (_, r) in zip(axes[:, 0], runs.iterrows(), strict=False):
        ts = read_table(sweep / "runs" / r["key"] / "timeseries.csv")
        ev = read_table(sweep / "runs" / r["key"] / "events.csv")
        ax.plot(ts["t"], ts["mid_height"], lw=1)
        snap_lines(ax, ev)
        if ev.empty:
            ax.text(0.99, 0.1, "static: no snaps", transform=ax.transAxes, ha="right", fontsize=8)
        ax.set_ylabel(f"ΛL = {r['light.intensity']:g}", fontsize=8)
        rows.append(
            pd.DataFrame(
                {"Lambda": r["light.intensity"], "t": ts["t"], "mid_height": ts["mid_height"]}
            )
        )
    axes[-1, 0].set_xlabel("t / τ")
    th = runs["light.theta_I"].iloc[0] if len(runs) else float("nan")
    axes[0, 0].set_title(
        f"flapping beam, θI = {th:.3g}: mid-height / L, one scale (red ↓, green ↑ snaps)",
        fontsize=9,
    )
    plots.save_figure(fig, out)
    return pd.concat(rows, ignore_index=True)


def beam_regime(sweep: Path, out: Path) -> pd.DataFrame:
    plot_map(sweep, "light.theta_I", "light.intensity", out)
    res = read_table(sweep / "results.csv")
    return res[
        ["light.theta_I", "light.intensity", "regime", "n_snaps", "period", "period_std"]
    ].rename(columns={"light.theta_I": "theta_I", "light.intensity": "Lambda"})


RECIPES = {
    "ring-distance": ring_distance,
    "ring-velocity": ring_velocity,
    "ring-profile": ring_profile,
    "beam-midheight": beam_midheight,
    "beam-regime": beam_regime,
}

_NEEDS = {  # recipe prefix -> (scene, a results.csv column only that scene writes)
    "ring": ("ring", "steady_velocity"),
    "beam": ("clamped-beam", "n_snaps"),
}


def _check_sweep(name: str, sweep: Path) -> None:
    """The sweep must exist, be of the recipe's scene, sweep its axes and have ok runs."""
    if not (sweep / "results.csv").exists():
        raise ValueError(f"{sweep}: no results.csv (not a sweep directory, or run the sweep first)")
    cols = set(read_table(sweep / "results.csv", nrows=0).columns)
    scene, marker = _NEEDS[name.split("-")[0]]
    axes = ["light.theta_I", "light.intensity"]
    missing = [c for c in [marker, *axes] if c not in cols]
    if marker in missing:
        raise ValueError(f"figure {name} needs a {scene} sweep; {sweep} is not one")
    if missing:
        raise ValueError(
            f"figure {name} needs a sweep over {' and '.join(axes)}; {sweep} does not sweep "
            + ", ".join(missing)
        )
    if _runs(sweep).empty:
        raise ValueError(f"{sweep}: no run finished ok; nothing to draw")


def make_figure(name: str, sweep: Path, out: Path) -> Path:
    """Draw recipe ``name`` from ``sweep`` into ``out`` (PNG) and ``out.with_suffix('.csv')``."""
    if name not in RECIPES:
        raise ValueError(f"unknown figure {name!r}: expected one of {sorted(RECIPES)}")
    _check_sweep(name, sweep)
    table = RECIPES[name](sweep, out)
    text = table.to_csv(index=False)
    write_file_atomically(out.with_suffix(".csv"), lambda p: p.write_text(text))
    return out
