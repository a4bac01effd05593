"""The ring's steady method (``ring.method: steady``): configs -> a branch of travelling waves
-> run results.

A run follows the branch of steady waves (:mod:`rodsim.bifurcation.travelling`) at its ``Lambda`` in
``theta_I``, from the symmetric resting ring at ``theta_I = 0``
(:func:`rodsim.bifurcation.continuation.start_wave`) through its own ``theta_I`` and on to where
steady rolling ends (:func:`rodsim.bifurcation.continuation.follow` with ``to_end``): a fold, a Hopf
bifurcation, a real instability, or the contact ceasing to be a resting minimum.  So a run's
answer, its ``end_theta_I`` included, does not depend on the other runs of a sweep; a sweep
solves the runs that differ only in ``theta_I`` along one branch (:func:`branch_key`).

Each result has the form of :func:`rodsim.runs.runner.simulate`'s.  Its headline error,
``steady_velocity_error``, is the error of ``v`` against the continuum: the Newton correction
that remains on ``v`` plus the mesh error, ``steady_velocity_mesh_error``
(:func:`rodsim.bifurcation.wave_solve.mesh_error`: the same wave solved on nine meshes about twice
as coarse, :func:`rodsim.bifurcation.wave_solve.probe_nodes`); ``error_companion`` says ``newton,
rod.nodes 22..30`` at N = 51.  The run is ``inaccurate`` when that error exceeds
``time.tolerance`` of ``|v|``, as the time method's when its time-step error does.
"""

from __future__ import annotations

import copy
import functools
import json
import math
from typing import Any

import numpy as np

from rodsim.bifurcation.continuation import Branch, BranchPoint, follow, start_wave
from rodsim.bifurcation.travelling import Wave, WaveModel
from rodsim.bifurcation.wave_solve import MESH_ORDER, mesh_error, probe_nodes
from rodsim.core.records import EVENT_COLUMNS, SHAPE_COLUMNS, shape_block, shape_log
from rodsim.core.status import RingRegime
from rodsim.core.table import pd
from rodsim.kernels.backend import choose
from rodsim.scenes.ring import RingScene, is_steady
from rodsim.scenes.ring_contact import ring_problem
from rodsim.stepping.accuracy import judged_by

__all__ = ["BRANCH_COLUMNS", "branch_key", "branch_table", "is_steady", "solve_branch"]

RESTING_V = 1e-9
"""``|v|`` (L/tau) below which a stable wave is ``resting``."""


def branch_key(cfg: dict[str, Any]) -> str | None:
    """Configs with the same key lie on one branch (they differ at most in ``theta_I``, on
    the same side of 0); None if ``cfg`` is not a steady ring."""
    if not is_steady(cfg):
        return None
    c = copy.deepcopy(cfg)
    c["light"]["theta_I"] = "negative" if cfg["light"]["theta_I"] < 0 else "positive"
    return json.dumps(c, sort_keys=True, default=str)


def _model(cfg: dict[str, Any], nodes: int | None = None) -> WaveModel:
    """The wave model of ``cfg`` (on a mesh of ``nodes`` instead of ``rod.nodes``)."""
    r = cfg["rod"]
    problem = ring_problem(nodes or r["nodes"], r["length"], r["stiffness"])
    return WaveModel(problem, cfg["light"]["faces"], choose(cfg["solver"]["backend"]))


def solve_branch(cfgs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The results of steady ring configs that share a :func:`branch_key`, in order."""
    keys = {branch_key(c) for c in cfgs}
    if len(keys) != 1 or None in keys:
        raise ValueError("solve_branch: the configs must be steady rings on one branch")
    model = _model(cfgs[0])
    lam = float(cfgs[0]["light"]["intensity"])
    thetas = [float(c["light"]["theta_I"]) for c in cfgs]
    if lam == 0.0:
        return [_result(c, model, None, None, "no light") for c in cfgs]
    start = start_wave(model, 0.0, lam)
    if not start.success:
        msg = f"no steady wave at theta_I = 0 to start the branch from: {start.message}"
        return [_result(c, model, None, None, msg) for c in cfgs]
    branch = follow(model, "theta_I", start, [0.0, *thetas], to_end=True)
    table = branch_table(branch, lam)  # one table, shared by the runs of the branch
    probes = [_model(cfgs[0], n) for n in probe_nodes(model.rod.n_nodes)]
    out = []
    end = end_errors(cfgs[0], branch)
    for c, th in zip(cfgs, thetas, strict=True):
        bp = branch.at.get(th) or branch.beyond.get(th)
        out.append(_result(c, model, branch, bp, branch.message, table, probes))
        out[-1]["summary"].update(end)
    return out


def end_errors(cfg: dict[str, Any], branch: Branch) -> dict[str, float]:
    """The error of where steady rolling ends, ``end_theta_I`` (rad): the branch's end as
    the boundary takes it (:func:`rodsim.bifurcation.ring_boundary.point_from_branch`), its
    eigenvalue's error, and its mesh error on three coarser meshes
    (:func:`rodsim.bifurcation.ring_boundary.mesh_errors`); NaN where the branch has no end of these
    kinds."""
    from rodsim.bifurcation import ring_boundary  # deferred: see tests/test_layers.py DEFERRABLE

    out = {"end_theta_I_error": math.nan, "end_theta_I_mesh_error": math.nan}
    end = branch.end
    if end is None or end.kind not in ("hopf", "unstable", "tumbling"):
        return out
    nodes, lam = int(cfg["rod"]["nodes"]), float(cfg["light"]["intensity"])
    p = ring_boundary.point_from_branch(branch, lam)
    fine = ring_boundary.RingCurve(points=[p])
    mesh = ring_boundary.mesh_errors(cfg, "light.intensity", fine, nodes) if nodes >= 21 else {}
    m = mesh.get(lam, math.inf)
    out["end_theta_I_mesh_error"] = m
    out["end_theta_I_error"] = p.step + p.eig_error + m
    return out


def _classify(bp: BranchPoint) -> tuple[str, str]:
    """``(regime, reason)`` of a wave."""
    w = bp.wave
    if w.margin <= 0:
        return RingRegime.TUMBLING.value, (
            f"the steady wave's contact is not a resting minimum (margin {w.margin:.3g}): "
            "the ring tips over"
        )
    if bp.stable is False:
        kind = "oscillatory" if abs(bp.rightmost.imag) > 1e-9 else "monotonic"
        return RingRegime.UNSTABLE_WAVE.value, (
            f"the steady wave is unstable ({kind}: growth rate {bp.rightmost.real:.3g}/tau, "
            f"frequency {abs(bp.rightmost.imag):.3g} rad/tau); the ring does not roll steadily"
        )
    why = "" if bp.stable is not None else "stability not checked"
    if abs(w.v) <= RESTING_V:
        return RingRegime.RESTING.value, why
    return RingRegime.ROLLING.value, why


def _base(cfg: dict[str, Any], branch: Branch | None, model: WaveModel) -> dict[str, Any]:
    """The columns every steady result has, with the branch's end and its work."""
    end = branch.end if branch is not None else None
    return {
        "status": "ok",
        "reason": "",
        "regime": RingRegime.NONE.value,
        "steady": False,
        "steady_velocity": math.nan,
        "window_change": math.nan,
        "window_scatter": math.nan,
        "time_to_steady": math.nan,
        "direction": 0,
        "wave_velocity": math.nan,
        "stable": pd.NA,
        "growth_rate": math.nan,
        "growth_rate_error": math.nan,
        "frequency": math.nan,
        "rest_margin": math.nan,
        "branch": pd.NA,
        "end_theta_I": end.param if end is not None else math.nan,
        "end_reason": end.kind if end is not None else "",
        "continuation_steps": branch.steps if branch is not None else 0,
        "jacobian_products": model.jvps,
        "solves": model.solves,
        "steady_velocity_error": math.nan,
        "steady_velocity_mesh_error": math.nan,
        "headline_rel_error": math.nan,
        "error_companion": "newton",
    }


def _result(
    cfg,
    model: WaveModel,
    branch: Branch | None,
    bp: BranchPoint | None,
    msg: str,
    table: pd.DataFrame | None = None,
    probes: list[WaveModel] | None = None,
):
    """One run's result from its branch point (None: no wave there); ``table``: the branch's
    :func:`branch_table`, if already built; ``probes``: the coarser models of its mesh error
    (:func:`rodsim.bifurcation.wave_solve.probe_nodes`)."""
    s = _base(cfg, branch, model)
    shapes = None
    if bp is None and msg == "no light":
        s.update(regime=RingRegime.RESTING.value, steady=True, steady_velocity=0.0)
        s.update(wave_velocity=0.0, stable=True, steady_velocity_error=0.0)
        s.update(steady_velocity_mesh_error=0.0, headline_rel_error=0.0)
        s.update(reason="no light (intensity 0): the ring rests")
    elif bp is None:
        ended = branch is not None and ("|v| >" in msg or "fold" in msg)
        s.update(status="ok" if ended else "failed", regime=RingRegime.NO_WAVE.value)
        s["reason"] = f"no steady wave at theta_I = {cfg['light']['theta_I']:.6g}: {msg}"
    else:
        _fill(s, cfg, bp, model, probes or [])
        shapes = _shape(model, bp)
    return {
        "summary": s,
        "timeseries": _empty(tuple(_timeseries_columns())),
        "events": _empty(tuple(EVENT_COLUMNS)),
        "shapes": shapes if shapes is not None else _empty(tuple(SHAPE_COLUMNS)),
        "branch": table
        if table is not None
        else branch_table(branch, float(cfg["light"]["intensity"])),
        "ok": s["status"] == "ok",
    }


BRANCH_COLUMNS = [
    "theta_I",
    "intensity",
    "wave_velocity",
    "stable",
    "branch",
    "rest_margin",
    "growth_rate",
    "growth_rate_error",
    "frequency",
    "event",
]
"""The columns of a steady run's ``branch.csv``: the points of its branch in path order."""


def branch_table(branch: Branch | None, intensity: float) -> pd.DataFrame:
    """The path of ``branch`` as a table (:data:`BRANCH_COLUMNS`)."""
    rows = [
        {
            "theta_I": p.param,
            "intensity": intensity,
            "wave_velocity": p.wave.v,
            "stable": pd.NA if p.stable is None else bool(p.stable),
            "branch": p.branch,
            "rest_margin": p.wave.margin,
            "growth_rate": p.rightmost.real,
            "growth_rate_error": p.rightmost_error,
            "frequency": abs(p.rightmost.imag),
            "event": p.event,
        }
        for p in (branch.path if branch is not None else [])
    ]
    return pd.DataFrame(rows, columns=BRANCH_COLUMNS)


def _fill(s: dict, cfg: dict, bp: BranchPoint, model: WaveModel, probes: list[WaveModel]) -> None:
    w = bp.wave
    regime, why = _classify(bp)
    steady = regime in (RingRegime.ROLLING.value, RingRegime.RESTING.value)
    s.update(regime=regime, reason=why, steady=steady, wave_velocity=float(w.v))
    s.update(stable=pd.NA if bp.stable is None else bool(bp.stable), branch=bp.branch)
    s.update(growth_rate=bp.rightmost.real, frequency=abs(bp.rightmost.imag))
    s.update(growth_rate_error=bp.rightmost_error, rest_margin=float(w.margin))
    if steady:
        s.update(steady_velocity=float(w.v))
        s["direction"] = int(np.sign(w.v)) if regime == RingRegime.ROLLING.value else 0
        _velocity_error(s, cfg, model, probes, w)
    if bp.stable is not None and not abs(bp.rightmost.real) > bp.rightmost_error:
        s.update(
            status="inaccurate",
            reason=(
                f"stability undecided: growth rate {bp.rightmost.real:.3g} +- "
                f"{bp.rightmost_error:.2g}/tau (at the edge of steady rolling)"
            ),
        )


def _velocity_error(s: dict, cfg: dict, model: WaveModel, probes: list[WaveModel], w: Wave) -> None:
    """The steady velocity's error, Newton's and the mesh's (:func:`mesh_error`), and the
    verdict on it: ``inaccurate`` when it exceeds ``time.tolerance`` of ``|v|`` (of 1 L/tau
    for a resting ring, whose ``v`` is 0)."""
    mesh = mesh_error(model, probes, w)
    err = float(w.v_error) + mesh.error
    rel = err / abs(w.v) if abs(w.v) > RESTING_V else err
    s.update(steady_velocity_error=err, steady_velocity_mesh_error=mesh.error)
    s.update(headline_rel_error=rel)
    if mesh.nodes:
        s["error_companion"] = f"newton, rod.nodes {mesh.nodes[0]}..{mesh.nodes[-1]}"
    key, tol = judged_by(cfg["time"])
    if rel <= tol:
        return
    n = model.rod.n_nodes
    if not math.isfinite(mesh.error):
        lost = [k for k, v in zip(mesh.nodes, mesh.velocities, strict=True) if math.isnan(v)]
        why = (
            f"the mesh error of v is unknown: no steady wave near this one on the coarser "
            f"mesh{'es' if len(lost) > 1 else ''} of rod.nodes {', '.join(map(str, lost))}"
            if mesh.nodes
            else f"the mesh error of v is unknown: rod.nodes {n} has no coarser mesh to probe"
        )
        s.update(status="inaccurate", reason=why)
        return
    mesh_rel = mesh.error * rel / err  # its part of the relative error
    why = (
        f"estimated relative error of v {rel:.2g} exceeds {key} {tol:g} (mesh "
        f"{mesh.error:.2g} L/tau, Newton {w.v_error:.2g} L/tau)"
    )
    if mesh_rel > 0.5 * tol:  # the error is C h^p: aim at half the tolerance
        f = (mesh_rel / (0.5 * tol)) ** (1.0 / MESH_ORDER)
        why += f": raise rod.nodes to about {int(math.ceil((n - 1) * f)) + 1}"
    s.update(status="inaccurate", reason=why)


@functools.cache
def _empty_frame(columns: tuple[str, ...]) -> pd.DataFrame:
    return pd.DataFrame(columns=list(columns))


def _empty(columns: tuple[str, ...]) -> pd.DataFrame:
    """An empty table with ``columns`` (a copy of one built once: building is slow)."""
    return _empty_frame(columns).copy()


def _shape(model: WaveModel, bp: BranchPoint) -> pd.DataFrame:
    w = bp.wave
    p = (
        w.point
        if w.point is not None
        else model.evaluate(w.K, w.v, w.theta_I, w.intensity, (w.eq.theta, w.eq.multipliers))
    )
    lab, tangents = model.pose(p)
    shapes = shape_log()
    shapes.extend(shape_block(0.0, model.h, lab, tangents, model.rod.kappa0_at_nodes(w.K)))
    return shapes.table().to_frame()


def _timeseries_columns() -> list[str]:
    return RingScene.TIMESERIES_COLUMNS
