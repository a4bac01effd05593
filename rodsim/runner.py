"""Run one resolved config: config -> scene -> solver -> records (plain dicts / DataFrames).

No printing and no files here; :mod:`rodsim.cli` writes the records.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from rodsim import rod as rodmod
from rodsim.elastica import clamped_first_mode
from rodsim.scenes.clamped import buckled_state, clamped_problem, mid_height

__all__ = ["run"]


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
        "message": res.message,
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


def run(cfg: dict[str, Any]) -> dict[str, Any]:
    """Run a validated config; returns ``{"summary": dict, "shapes": DataFrame, "ok": bool}``."""
    if cfg["scene"] == "clamped":
        return _run_clamped_static(cfg)
    raise ValueError(f"scene {cfg['scene']!r} is not implemented")
