"""Run one resolved config: config -> scene -> solver -> records (plain dicts / DataFrames).

No printing and no files here; :mod:`rodsim.cli` writes the records.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd

from rodsim import accuracy
from rodsim import rod as rodmod
from rodsim.elastica import clamped_first_mode
from rodsim.light import Light
from rodsim.prescribed import Patch, Table, Travelling
from rodsim.records import SHAPE_COLUMNS
from rodsim.scenes.clamped import buckled_state, clamped_problem, mid_height, simulate_clamped
from rodsim.scenes.ring import simulate_ring

__all__ = ["HEADLINES", "run", "simulate"]


def _run_clamped_static(cfg: dict[str, Any]) -> dict[str, Any]:
    r, c = cfg["rod"], cfg["clamped"]
    prob = clamped_problem(r["nodes"], c["end_distance"], r["length"], r["stiffness"], r["clamp"])
    res = buckled_state(
        prob, steps=c["continuation_steps"], direction=+1 if c["direction"] == "up" else -1
    )
    rod = prob.rod
    k0 = np.zeros(rod.n_joints)
    x = rodmod.positions(rod, res.theta)
    m = rodmod.moments(rod, res.theta, k0)
    exact = clamped_first_mode(c["end_distance"], r["length"], r["stiffness"])
    summary = {
        "status": "ok" if res.success else "failed",
        "reason": "" if res.success else res.message,
        "mid_height": mid_height(rod, res.theta),
        "force_x": float(res.force[0]),
        "force_y": float(res.force[1]),
        "clamp_moment": float(abs(m[0])),
        "energy": res.energy,
        "stable": bool(res.stable),
        "newton_iterations": int(res.nit),
        "exact_mid_height": exact.mid_height * (1 if c["direction"] == "up" else -1),
        "exact_force_x": -exact.force,
        "exact_energy": exact.energy,
    }
    shapes = pd.DataFrame(
        {
            "t": 0.0,
            "node": np.arange(rod.n_nodes),
            "s": np.arange(rod.n_nodes) * rod.h,
            "x": x[:, 0],
            "y": x[:, 1],
            "theta": rodmod.node_tangents(rod, res.theta),
            "kappa0": 0.0,
        }
    )
    return {"summary": summary, "shapes": shapes, "ok": res.success}


TIMESERIES_COLUMNS = {
    "ring": ["t", "contact_s", "distance", "velocity", "com_x", "com_y", "energy", "mean_kappa0"],
    "clamped": [
        "t",
        "mid_height",
        "force_x",
        "force_y",
        "lowest_eigenvalue",
        "energy",
        "antisym_amplitude",
        "mean_kappa0",
    ],
}
EVENT_COLUMNS = [
    "t",
    "mid_height_before",
    "mid_height_after",
    "direction",
    "energy_released",
    "lowest_eigenvalue_before",
    "mode",
]


def make_light(cfg: dict[str, Any]) -> Light:
    lt = cfg["light"]
    return Light(
        theta_I=lt["theta_I"],
        intensity=lt["intensity"],
        faces=lt["faces"],
        shadowing=lt["shadowing"],
        profile=lt["profile"],
        center=lt["center"],
        width=lt["width"],
        t_on=lt["t_on"],
        t_off=lt["t_off"],
    )


def make_program(cfg: dict[str, Any]):
    pr = cfg["prescribed"]
    if pr["program"] == "table":
        return Table(pr["file"])
    if pr["program"] == "travelling":
        return Travelling(
            speed=pr["speed"],
            amplitude=pr["amplitude"],
            mode=pr["mode"],
            base=pr["base"],
            length=cfg["rod"]["length"],
        )
    return Patch(
        center=pr["center"],
        width=pr["width"],
        amplitude=pr["amplitude"],
        rate=pr["rate"] or None,
        shape=pr["shape"],
    )


def _run_clamped_dynamic(cfg: dict[str, Any], progress=None) -> dict[str, Any]:
    r, c, tm = cfg["rod"], cfg["clamped"], cfg["time"]
    prob = clamped_problem(r["nodes"], c["end_distance"], r["length"], r["stiffness"], r["clamp"])
    drive = cfg["drive"]
    run_ = simulate_clamped(
        prob,
        drive=drive,
        light=make_light(cfg) if drive == "light" else None,
        program=make_program(cfg) if drive == "prescribed" else None,
        t_end=tm["t_end"],
        dt=tm["dt"],
        integrator=tm["integrator"],
        rtol=tm["rtol"],
        atol=tm["atol"],
        tolerance=tm["tolerance"],
        direction=+1 if c["direction"] == "up" else -1,
        continuation_steps=c["continuation_steps"],
        shape_every=cfg["output"]["shape_every"],
        snap_xtol=c["snap_xtol"],
        progress=progress,
    )
    summary = dict(run_.summary)
    ok = summary.get("status") == "ok"
    summary["status"] = "ok" if ok else summary.get("status", "failed")
    return {
        "summary": summary,
        "timeseries": pd.DataFrame(run_.timeseries, columns=TIMESERIES_COLUMNS["clamped"]),
        "events": pd.DataFrame(run_.events, columns=EVENT_COLUMNS),
        "shapes": pd.DataFrame(run_.shapes, columns=SHAPE_COLUMNS),
        "ok": ok,
    }


def _run_ring(cfg: dict[str, Any], progress=None) -> dict[str, Any]:
    r, g, tm = cfg["rod"], cfg["ring"], cfg["time"]
    drive = cfg["drive"]
    run_ = simulate_ring(
        r["nodes"],
        make_light(cfg) if drive == "light" else None,
        program=make_program(cfg) if drive == "prescribed" else None,
        t_end=tm["t_end"],
        dt=tm["dt"],
        integrator=tm["integrator"],
        contact=g["contact"],
        length=r["length"],
        stiffness=r["stiffness"],
        window=g["window"],
        steady_rtol=g["steady_rtol"],
        shape_every=cfg["output"]["shape_every"],
        rtol=tm["rtol"],
        atol=tm["atol"],
        tolerance=tm["tolerance"],
        max_steps=tm["max_steps"],
        progress=progress,
    )
    ts = pd.DataFrame(run_.timeseries)
    if len(ts) > 1:
        ts["velocity"] = np.gradient(ts["distance"].to_numpy(), ts["t"].to_numpy())
    summary = dict(run_.summary)
    ok = summary.get("status") == "ok"
    return {
        "summary": summary,
        "timeseries": ts.reindex(columns=TIMESERIES_COLUMNS["ring"]),
        "events": pd.DataFrame(columns=EVENT_COLUMNS),
        "shapes": pd.DataFrame(run_.shapes, columns=SHAPE_COLUMNS),
        "ok": ok,
    }


HEADLINES = {"clamped": ("first_snap_time", "period"), "ring": ("steady_velocity",)}
"""The headline quantities of each scene, whose errors each run estimates
(:mod:`rodsim.accuracy`)."""


def _headlines(cfg: dict[str, Any], summary: dict[str, Any]) -> dict[str, float]:
    out = {}
    for k in HEADLINES[cfg["scene"]]:
        v = summary.get(k)
        if isinstance(v, (int, float)) and math.isfinite(v):
            out[k] = float(v)
    if cfg["scene"] == "ring" and summary.get("regime") != "rolling":
        out = {}  # a resting ring's velocity is zero: its regime is the result
    return out


def _measurement(cfg: dict[str, Any], summary: dict[str, Any]) -> dict[str, float]:
    """Each headline's own measurement error (see :mod:`rodsim.accuracy`)."""
    if cfg["scene"] == "ring":
        return {"steady_velocity": float(summary.get("window_change", 0.0))}
    xtol = float(cfg["clamped"]["snap_xtol"])
    std = summary.get("period_std", math.nan)
    return {
        "first_snap_time": xtol,
        "period": 2.0 * xtol + (float(std) if math.isfinite(std) else 0.0),
    }


def simulate(cfg: dict[str, Any], progress: Callable | None = None) -> dict[str, Any]:
    """Run a validated config *without* the headline error estimate (references,
    benchmarks, companions); ``progress(t, t_end)`` is called as time advances."""
    if cfg["scene"] == "clamped":
        if cfg["time"]["t_end"] > 0:
            return _run_clamped_dynamic(cfg, progress)
        out = _run_clamped_static(cfg)
        out["timeseries"] = pd.DataFrame(columns=TIMESERIES_COLUMNS["clamped"])
        out["events"] = pd.DataFrame(columns=EVENT_COLUMNS)
        return out
    if cfg["scene"] == "ring":
        return _run_ring(cfg, progress)
    raise ValueError(f"scene {cfg['scene']!r} is not implemented")


def _scaled(progress: Callable | None, t_end: float, lo: float, hi: float) -> Callable | None:
    """``progress(fraction)`` for the part ``[lo, hi]`` of the whole job, from ``(t, t_end)``."""
    if progress is None or t_end <= 0:
        return None
    return lambda t, _end: progress(lo + (hi - lo) * min(1.0, t / t_end))


def _estimate_headline_errors(
    cfg: dict[str, Any], result: dict[str, Any], progress: Callable | None
) -> None:
    """Add each headline's error estimate to the summary; downgrade the status when it fails."""
    s = result["summary"]
    names = HEADLINES[cfg["scene"]]
    s.update({f"{k}_error": math.nan for k in names})
    s.update(headline_rel_error=math.nan, error_companion="")
    heads = _headlines(cfg, s)
    meas = _measurement(cfg, s)
    if cfg["drive"] == "prescribed":  # kappa0 is given: no time-step error
        errs = {k: meas.get(k, 0.0) for k in heads}
        s.update({f"{k}_error": v for k, v in errs.items()})
        s["headline_rel_error"] = accuracy.relative(heads, errs)
        return
    if s.get("status") not in ("ok", "inaccurate"):
        return  # the run did not finish: there is no headline to vouch for
    comp = accuracy.companion(cfg["time"])
    ccfg = copy.deepcopy(cfg)
    # the companion is judged by its headline, not by its own (coarser) kappa0 estimate
    ccfg["time"].update(comp.overrides, tolerance=math.inf)
    other = simulate(ccfg, _scaled(progress, cfg["time"]["t_end"], 2 / 3, 1.0))["summary"]
    errs = accuracy.headline_errors(
        heads, _headlines(cfg, other), meas, comp.divisor, float(s.get("kappa_rel_error", 0.0))
    )
    rel = accuracy.relative(heads, errs)
    s.update({f"{k}_error": v for k, v in errs.items()})
    s.update(headline_rel_error=rel, error_companion=comp.label)
    verdict = accuracy.headline_verdict(
        rel,
        cfg["time"]["tolerance"],
        cfg["time"],
        comp,
        (str(s.get("regime")), str(other.get("regime"))),
        str(other.get("status")),
    )
    if verdict is not None and s["status"] == "ok":
        s["status"], s["reason"] = verdict
        result["ok"] = False


def run(cfg: dict[str, Any], progress: Callable | None = None) -> dict[str, Any]:
    """Run a validated config, with the error estimate of its headline quantities.

    ``progress(fraction)``, if given, is called as the work advances (0 to 1).

    Returns
    -------
    dict
        ``summary`` (dict), ``timeseries``, ``events``, ``shapes`` (DataFrames with stable
        columns) and ``ok`` (bool).
    """
    t_end = float(cfg["time"]["t_end"])
    result = simulate(cfg, _scaled(progress, t_end, 0.0, 2 / 3))
    if cfg["scene"] in HEADLINES and not (cfg["scene"] == "clamped" and t_end == 0):
        _estimate_headline_errors(cfg, result, progress)
    if progress is not None:
        progress(1.0)
    return result
