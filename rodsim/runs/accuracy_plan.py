"""Accuracy on request (``time.accuracy``, ``rodsim run --accuracy``): the settings that reach
a requested relative error of the headline at the least cost.

A run's headline error has a time-step part and a mesh part (:mod:`rodsim.stepping.accuracy`,
:mod:`rodsim.stepping.mesh_error`); the request ``eps`` gives each a third of it, and the last third
is the margin of the estimates themselves.  A plan is a set of overrides of the config
(:class:`Plan`) and is made in rounds:

1. **A priori** (:func:`first_plan`).  The time scheme: below ``eps = 1e-3`` a fixed-step
   scheme of order one would need ``dt ~ eps``, so the plan takes ``rk23`` at ``rtol = eps /
   10`` (:data:`RTOL_SHARE`), and ``atol = rtol / 100`` (``kappa0`` is of order ``Lambda``, 1 to 100
   / L); at or above it the config's own scheme is kept.  The beam's snaps are located to ``eps /
   100`` of a tau (``clamped.snap_xtol``).  The mesh: the config's own ``rod.nodes``; the beam,
   whose mesh error is a clean power series, is extrapolated from three meshes, the finest of at
   least :data:`START_NODES` segments scaled to the request.
2. **From the estimates** (:func:`next_plan`).  When a round's stated error exceeds
   ``eps``, each part over its third is scaled by its order: ``dt`` by ``(eps_t /
   e_t)^(1/p)``, ``rtol`` in proportion, ``h`` by ``(eps_m / e_m)^(1/2)`` or, extrapolated,
   ``(eps_m / e_m)^(1/4)`` (the extrapolant's order, :mod:`rodsim.stepping.mesh_error`); a headline
   whose own measurement (the spread of the beam's last cycles, the change of the ring's
   velocity windows) exceeds its third runs twice as long.  At most :data:`MAX_ROUNDS`
   rounds.
3. **Refusals.**  A request below :data:`FLOOR` (round-off: the headlines come out of solves
   converged to 1e-10 or better) is refused by the config before any work; a plan that would
   need more than ``time.max_steps`` fixed steps or more than :data:`MAX_NODES` nodes stops
   with the round it has and says why (status ``inaccurate``).

The run is ``ok`` only when its stated error, time step and mesh, is within ``eps``; it
says what it chose in ``accuracy_plan`` and in ``meta.json``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

from rodsim.runs.config_rules import ACCURACY_FLOOR
from rodsim.stepping.mesh_error import nodes_for
from rodsim.stepping.steppers import STEPPERS

__all__ = [
    "FLOOR",
    "MAX_NODES",
    "MAX_ROUNDS",
    "Plan",
    "first_plan",
    "next_plan",
]

FLOOR = ACCURACY_FLOOR
"""The smallest relative error a run may be asked for: the headlines' solves converge to
``1e-10`` to ``1e-12``, and nothing below this is a digit of the answer."""

MAX_NODES = 100_001
"""The most nodes a plan may choose (``rod.nodes``' own limit)."""

MAX_ROUNDS = 3
"""Runs a request may take: the a priori plan and two corrections."""

START_NODES, START_ACCURACY = 160, 1e-6
"""The first mesh of an extrapolated request ``eps``: ``1 + 160 (1e-6 / eps)^(1/4)`` segments
at least (the extrapolant's order is 4), where the default beam's extrapolant from three
meshes is within about 4e-7 at ``eps = 1e-6``; the rounds correct it for other beams."""

FIXED_STEP_LIMIT = 1e-3
"""Below this request a plan takes the adaptive ``rk23`` rather than a fixed step."""

SHARE = 1.0 / 3.0
"""The part of the request each of the time step and the mesh may take."""

RTOL_SHARE = 0.1
"""The a priori ``rtol`` of a request ``eps``: ``eps / 10``, where rk23's stated headline error
(its companion's, :data:`rodsim.stepping.accuracy.ADAPTIVE_ORDER`) is about ``rtol`` on the default
beam (``docs/accuracy.md``), a third of the request with room to spare."""


@dataclass
class Plan:
    """The settings of one round: config overrides, and whether to extrapolate in N."""

    target: float
    overrides: dict[str, Any] = field(default_factory=dict)
    extrapolate: bool = False
    round: int = 1
    note: str = ""  # why a plan could not go further, if it could not

    def config(self, cfg: dict[str, Any]) -> dict[str, Any]:
        """``cfg`` with this plan's overrides (its headline is judged by the request,
        ``time.accuracy``, in place of ``time.tolerance``)."""
        c = copy.deepcopy(cfg)
        for dotted, value in self.overrides.items():
            sec, key = dotted.split(".")
            c[sec][key] = value
        return c

    def describe(self, cfg: dict[str, Any]) -> str:
        """``rod.nodes=161 (extrapolated from 81, 41), rk23 rtol=3.3e-07 atol=3.3e-09``."""
        c = self.config(cfg)
        n = c["rod"]["nodes"]
        mesh = f"rod.nodes={n}"
        if self.extrapolate:
            mesh += f" (extrapolated from {(n + 1) // 2}, {((n + 1) // 2 + 1) // 2})"
        t = c["time"]
        if cfg["drive"] == "prescribed" or t["t_end"] == 0 or _steady(cfg):
            return mesh
        if STEPPERS[t["integrator"]].adaptive:
            return f"{mesh}, {t['integrator']} rtol={t['rtol']:.2g} atol={t['atol']:.2g}"
        return f"{mesh}, {t['integrator']} dt={t['dt']:.2g}"

    def as_dict(self, cfg: dict[str, Any]) -> dict[str, Any]:
        """What ``meta.json`` says of the plan."""
        return {
            "requested": self.target,
            "rounds": self.round,
            "chosen": self.describe(cfg),
            "overrides": dict(self.overrides),
            "extrapolated": self.extrapolate,
            "note": self.note,
        }


def _steady(cfg: dict[str, Any]) -> bool:
    return cfg.get("scene") == "ring" and cfg["ring"]["method"] == "steady"


def _timed(cfg: dict[str, Any]) -> bool:
    """Whether the run has a time-step error to plan for."""
    return cfg["drive"] != "prescribed" and cfg["time"]["t_end"] > 0 and not _steady(cfg)


def first_plan(cfg: dict[str, Any], extrapolates: bool) -> Plan:
    """The a priori plan for ``cfg["time"]["accuracy"]`` (see the module).

    ``extrapolates``: whether the scene's mesh error is a clean power series
    (:attr:`rodsim.scenes.base.Scene.MESH_EXTRAPOLATES`).
    """
    eps = float(cfg["time"]["accuracy"])
    plan = Plan(eps, extrapolate=extrapolates)
    t = cfg["time"]
    if _timed(cfg) and (eps < FIXED_STEP_LIMIT or STEPPERS[t["integrator"]].adaptive):
        rtol = RTOL_SHARE * eps
        rtol = min(t["rtol"], rtol) if STEPPERS[t["integrator"]].adaptive else rtol
        plan.overrides.update({"time.integrator": "rk23", "time.rtol": rtol})
        plan.overrides["time.atol"] = min(t["atol"], rtol / 100.0)
    if extrapolates:  # a finer first mesh costs little (the step's cost is flat below a
        # few hundred nodes, bench_step) and saves a round
        n0 = _halvable(1 + math.ceil(START_NODES * (START_ACCURACY / eps) ** 0.25))
        n = int(cfg["rod"]["nodes"])
        if n0 > n or _halvable(n) != n:
            plan.overrides["rod.nodes"] = min(max(n0, _halvable(n)), MAX_NODES)
    if cfg["scene"] == "clamped" and _timed(cfg):
        xtol = float(cfg["clamped"]["snap_xtol"])
        plan.overrides["clamped.snap_xtol"] = min(xtol, max(1e-12, eps / 100.0))
    return plan


def next_plan(
    cfg: dict[str, Any],
    plan: Plan,
    rel_time: float,
    rel_mesh: float,
    rel_measured: float = 0.0,
) -> Plan | None:
    """The next round after ``plan`` stated relative errors ``rel_time`` and ``rel_mesh``
    (``rel_measured`` of the time part is the headline's own measurement: the spread of the
    beam's last cycles, the change of the ring's windows, which a longer run narrows), or
    None when no further round can help (the note of ``plan`` then says why)."""
    if plan.round >= MAX_ROUNDS:
        plan.note = f"not reached in {MAX_ROUNDS} rounds"
        return None
    budget = SHARE * plan.target
    c = plan.config(cfg)
    nxt = Plan(plan.target, dict(plan.overrides), plan.extrapolate, plan.round + 1)
    if _timed(cfg) and rel_measured > budget:  # the measurement: twice as long a run
        t = c["time"]
        if not STEPPERS[t["integrator"]].adaptive and 2 * t["t_end"] / t["dt"] > t["max_steps"]:
            plan.note = (
                f"the headline's own measurement error, {rel_measured:.2g} relative, needs a "
                "longer time.t_end, beyond time.max_steps"
            )
            return None
        nxt.overrides["time.t_end"] = 2 * t["t_end"]
        rel_time = max(0.0, rel_time - rel_measured)
    if _timed(cfg) and not rel_time <= budget:
        why = _refine_time(c, nxt, rel_time, budget)
        if why:
            plan.note = why
            return None
    if not rel_mesh <= budget:
        order = 4 if plan.extrapolate else 2
        n = nodes_for(c["rod"]["nodes"], rel_mesh, budget, order)
        if n > MAX_NODES:
            plan.note = f"the mesh would need rod.nodes={n}, beyond {MAX_NODES}"
            return None
        n = max(n, c["rod"]["nodes"] + 2)
        nxt.overrides["rod.nodes"] = _halvable(n) if plan.extrapolate else n
    if nxt.overrides == plan.overrides:
        plan.note = "its errors are within their shares but not their sum"
        nxt.overrides["rod.nodes"] = 2 * c["rod"]["nodes"] - 1
    return nxt


def _halvable(nodes: int) -> int:
    """The least ``N >= nodes`` with ``N = 1 mod 4``: ``N``, ``(N + 1) / 2`` and ``(N + 3) /
    4`` are then all odd, each mesh half the next
    (:func:`rodsim.stepping.mesh_error.coarse_nodes`)."""
    return nodes + (1 - nodes) % 4


def _refine_time(c: dict[str, Any], nxt: Plan, rel_time: float, budget: float) -> str:
    """Scale the step or the tolerance of ``nxt`` for a time-step error ``rel_time``; the
    reason it cannot, or ``""``."""
    t = c["time"]
    step = STEPPERS[t["integrator"]]
    if not math.isfinite(rel_time):
        f = 0.01
    else:
        f = budget / rel_time
    if step.adaptive:
        nxt.overrides["time.rtol"] = t["rtol"] * max(f, 1e-3)
        nxt.overrides["time.atol"] = t["atol"] * max(f, 1e-3)
        return ""
    dt = t["dt"] * max(f, 1e-6) ** (1.0 / step.order)
    if t["t_end"] / dt > t["max_steps"]:
        rtol = SHARE * budget
        nxt.overrides.update(
            {"time.integrator": "rk23", "time.rtol": rtol, "time.atol": rtol / 100}
        )
        return ""
    nxt.overrides["time.dt"] = dt
    return ""
