"""Regime boundaries of a config, found as curves rather than gridded (``rodsim boundary``).

The clamped beam (:func:`beam_boundary`).  Two curves over a second parameter ``p``
(``light.theta_I`` or ``clamped.end_distance``), each point the ``Lambda`` where a lit static
state stops being stable (:mod:`rodsim.bifurcation.lit_boundary`):

* ``onset`` -- the state of the config's arch (``clamped.direction``): below it the lit beam
  stays put, beyond it the beam must snap;
* ``return`` -- the state of the opposite arch, the one the beam snaps into: beyond it that
  state is lost too, and the beam snaps back (flapping); between the curves it snaps once.

For the beam lit on its top face both end *elastically* (``kind`` ``elastic``): the lit
arch stops being an elastic minimum of its own natural curvature, a little before the
branch of steady states folds (``fold``, on the unstable side).  A ``hopf`` or ``fold``
that came first would be reported as such.

Errors.  A point's Newton error is its last correction of ``Lambda``; its mesh error the
Richardson estimate ``1.25 |Lambda_N - Lambda_{N'}| / (r^p - 1)`` (1.25: :data:`SAFETY`)
against the same point on the mesh of about half the nodes (``N' = (N + 1) // 2``,
``r = (N - 1) / (N' - 1)``, 2 for an odd ``N``), ``p`` the clamp's order (2 for
``second-order``, 1 for ``seed``; the suite checks the order).  ``error`` is their sum.
Each coarse point is one augmented solve from the fine point carried over to the coarse mesh
(:func:`restrict`: the angles interpolated in arc length, the end force as it is, since it is
a force in units of B/L^2 whatever the mesh), checked to be the first loss of stability
there; where that fails, the coarse point is found afresh by continuation.
No time step enters.

The curve's rows (:data:`BOUNDARY_COLUMNS`): the varied key and its value, the threshold
key (``light.intensity``) and value, the errors, ``curve``, ``kind`` and the work.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from rodsim.bifurcation import lit_boundary as lb
from rodsim.bifurcation import lit_state as ls
from rodsim.bifurcation import lit_systems as lsys
from rodsim.core.status import BEAM_CURVES
from rodsim.core.table import pd, table_result
from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.light import Light
from rodsim.scenes.clamped import buckled_state, clamped_problem
from rodsim.stepping.mesh_error import extrapolate as mesh_extrapolate
from rodsim.stepping.mesh_error import nodes_for

__all__ = [
    "BEAM_KEYS",
    "BOUNDARY_COLUMNS",
    "CURVES",
    "beam_result",
    "Curve",
    "beam_boundary",
    "boundary_result",
    "check_beam",
    "curve_result",
]

BEAM_KEYS = ("light.theta_I", "clamped.end_distance")
"""The keys a beam boundary can be traced along."""

CURVES = BEAM_CURVES

BOUNDARY_COLUMNS = [
    "varied_key",
    "varied",
    "threshold_key",
    "threshold",
    "error",
    "newton_error",
    "mesh_error",
    "curve",
    "kind",
    "status",
    "newton_iterations",
    "jacobians",
    "solves",
    "extrapolated",
]

SAFETY = 1.25
"""Richardson's estimate is asymptotic: on meshes still short of it, it falls a few percent
short of the true error; the factor of Roache's grid-convergence index makes it a bound."""

ORDER = {"second-order": 2, "seed": 1}
"""The convergence order in h of each clamp scheme (:mod:`rodsim.mechanics.rod`)."""


def check_beam(cfg: dict[str, Any], along: str, values: Sequence[float]) -> list[str]:
    """The reasons a beam boundary cannot be traced for ``cfg`` (empty: it can)."""
    out = []
    if cfg.get("scene") != "clamped":
        out.append(f"scene {cfg.get('scene')}: this boundary is the clamped beam's")
    if cfg.get("drive") != "light":
        out.append("drive: the boundary is in the light's intensity: set drive: light")
    light = cfg.get("light", {})
    if light.get("shadowing") != "local" or light.get("profile") != "uniform":
        out.append("light.shadowing local and light.profile uniform only (the steady model)")
    if light.get("faces") not in ("top", "bottom", "both"):
        out.append(f"light.faces {light.get('faces')}: top, bottom or both for a beam")
    if along not in BEAM_KEYS:
        out.append(f"--along {along}: a beam boundary is traced along {' or '.join(BEAM_KEYS)}")
    if not len(values):
        out.append(f"--along {along}: no values")
    length = float(cfg.get("rod", {}).get("length", 1.0))
    if along == "clamped.end_distance" and any(not 0 < v < length for v in values):
        out.append(f"--along clamped.end_distance: values must lie in (0, rod.length = {length:g})")
    if along == "light.theta_I" and any(not abs(v) <= np.pi / 2 for v in values):
        out.append("--along light.theta_I: values must lie in [-pi/2, pi/2] (radians)")
    return out


@dataclass
class Curve:
    """One boundary curve: its points, why it stopped (empty: it reached the last value)."""

    name: str
    points: list[lsys.BoundaryPoint] = field(default_factory=list)
    reason: str = ""
    work: lsys.Work = field(default_factory=lsys.Work)


def _lit(cfg: dict, nodes: int, along: str, value: float) -> ls.LitRod:
    rod, cl, light = cfg["rod"], cfg["clamped"], Light.from_config(cfg["light"])
    end = value if along == "clamped.end_distance" else cl["end_distance"]
    theta_I = value if along == "light.theta_I" else light.theta_I
    return _lit_rod(nodes, end, rod["length"], rod["stiffness"], rod["clamp"], theta_I,
                    light.faces)  # fmt: skip


@functools.lru_cache(maxsize=256)
def _lit_rod(nodes, end, length, stiffness, clamp, theta_I, faces) -> ls.LitRod:
    """The lit rod of these settings, built once (a curve asks for each several times; the
    rod's tangent map is ``O(N^2)`` to build)."""
    prob = clamped_problem(nodes, end, length, stiffness, clamp)
    return ls.LitRod(prob, theta_I, faces)


def _first_point(cfg, nodes, along, value, arch: int, sign: int, max_intensity: float):
    """``(point or None, kind, reason, work)``: the boundary at the first value, from the
    one-parameter continuation of the unlit arch."""
    lit = _lit(cfg, nodes, along, value)
    eq = buckled_state(lit.problem, direction=arch, steps=int(cfg["clamped"]["continuation_steps"]))
    if not eq.success:
        return None, "", f"the unlit arch: {eq.message}", lsys.Work()
    x0 = np.concatenate((eq.theta, eq.multipliers))
    path = lb.follow(lit, x0, sign, max_intensity)
    if path.bracket is None:
        return None, "", path.reason, path.work
    pt = _locate_first(lit, path, value)
    path.work.add(pt.work)
    if not pt.converged:
        return None, path.kind, f"the {path.kind} point did not converge", path.work
    return pt, path.kind, "", path.work


START = 0.98
"""A restart's continuation begins at this fraction of the last point's Lambda."""


def _restart_near(cfg, nodes, along, value, last: lsys.BoundaryPoint, sign, max_intensity):
    """``(point or None, work)``: the first loss of stability at ``value`` by a continuation
    from a stable state near the last point (at :data:`START` of its Lambda), not from the unlit
    state; None when that state is not stable or the path finds nothing."""
    lit = _lit(cfg, nodes, along, value)
    got = ls.solve(lit, last.x, START * last.intensity)
    work = lsys.Work(got.iterations, got.iterations)
    if not got.converged:
        return None, work
    path = lb.follow(lit, got.x, sign, max_intensity, start=START * last.intensity, ds=0.1)
    work.add(path.work)
    if path.bracket is None:
        return None, work
    pt = _locate_first(lit, path, value)
    work.add(pt.work)
    return (pt if pt.converged else None), work


def _locate_first(lit: ls.LitRod, path: lb.Followed, value: float) -> lsys.BoundaryPoint:
    """The event that ended ``path``, located."""
    a, b = path.bracket
    if path.kind in ("elastic", "fold"):
        return lsys.locate(
            lit, path.kind, b.x, b.intensity, lsys.null_guess(lit, path.kind, b), value
        )
    return lsys.with_mode(
        lit, lsys.locate_growth(lit, path.kind, a.x, a.intensity, b.intensity, value)
    )


def restrict(fine: ls.LitRod, coarse: ls.LitRod, x: np.ndarray) -> np.ndarray:
    """A state ``x = (theta, lam)`` of the rod ``fine`` carried over to the rod ``coarse``:
    the segment angles (the frozen ones included) interpolated linearly in arc length at the
    coarse segments' midpoints, the multipliers (the end force, B/L^2) unchanged."""
    fr, cr = fine.problem.rod, coarse.problem.rod
    theta, lam = fine.split(x)
    every = np.interp(cr.segment_s, fr.segment_s, rodmod.segment_angles(fr, theta))
    return np.concatenate((every[cr.free_slice], lam))


def restrict_mode(fine: ls.LitRod, coarse: ls.LitRod, mode: np.ndarray | None):
    """A mode of the natural curvature at the joints of ``fine`` carried over to those of
    ``coarse`` (interpolated in arc length, real and imaginary parts); None stays None."""
    if mode is None:
        return None
    fs, cs = fine.problem.rod.joint_s, coarse.problem.rod.joint_s
    return np.interp(cs, fs, mode.real) + 1j * np.interp(cs, fs, mode.imag)


def _coarse_point(
    cfg, nodes, along, q: lsys.BoundaryPoint, fine_nodes: int, shift: float, prev=None
):
    """``(point or None, work)``: the fine point ``q`` solved again on ``nodes``, from its
    state carried over (:func:`restrict`) and its ``Lambda`` times ``shift`` (the last
    coarse point's ratio to its fine one: a ``hopf`` point's rate is steep, and the fine
    ``Lambda`` may lie past the coarse state's end); a ``hopf`` point from the frequency and
    mode of the last coarse point ``prev`` where it is one, else of ``q`` carried over.
    None when it does not converge or is not the first loss of stability there."""
    fine, lit = _lit(cfg, fine_nodes, along, q.param), _lit(cfg, nodes, along, q.param)
    x0 = restrict(fine, lit, q.x)
    if q.kind in ("elastic", "fold"):
        null = restrict(fine, lit, q.null)
        got = lsys.locate(lit, q.kind, x0, q.intensity, null, q.param)
    elif q.kind == "hopf":
        if prev is not None and prev.kind == "hopf" and prev.mode is not None:
            near = prev
        else:
            near = replace(q, mode=restrict_mode(fine, lit, q.mode))
        got = lsys.hopf_point(lit, x0, q.intensity * shift, near, q.param)
    else:
        got = lsys.bracket_growth(lit, q.kind, x0, q.intensity * shift, q.param, q.slope)
    work = got.work
    if not got.converged or not lsys.is_first(lit, got, work):
        return None, work
    return got, work


def _coarse_curve(cfg, nodes, along, fine: Curve, fine_nodes, arch, sign, max_intensity):
    """The points of ``fine`` solved again on the coarse mesh of ``nodes`` (see the module)."""
    out, shift = Curve(fine.name), 1.0
    for q in fine.points:
        prev = out.points[-1] if out.points else None
        got, work = _coarse_point(cfg, nodes, along, q, fine_nodes, shift, prev)
        out.work.add(work)
        if got is None:
            got, _, _, work = _first_point(cfg, nodes, along, q.param, arch, sign, max_intensity)
            out.work.add(work)
        if got is not None:
            out.points.append(replace(got, param=q.param))
            shift = got.intensity / q.intensity
    return out


def _curve(cfg, nodes, along, values, arch, sign, max_intensity, name) -> Curve:
    out = Curve(name)
    pt, _, why, work = _first_point(cfg, nodes, along, values[0], arch, sign, max_intensity)
    out.work.add(work)
    if pt is None:
        out.reason = f"{name} at {along} = {values[0]:.6g}: {why}"
        return out

    def restart(p: float) -> lsys.BoundaryPoint | None:
        got, w = _restart_near(cfg, nodes, along, p, pts_so_far[-1], sign, max_intensity)
        out.work.add(w)
        if got is None:
            got, _, _, w = _first_point(cfg, nodes, along, p, arch, sign, max_intensity)
            out.work.add(w)
        return got

    pts_so_far = [pt]

    pts, why = lb.trace(lambda p: _lit(cfg, nodes, along, p), values, pt, restart, pts_so_far)
    for q in pts:
        out.work.add(q.work)
    out.points = pts
    out.reason = f"{name}: {why}" if why else ""
    return out


def _elastic_is_first(cfg, nodes, along, q: lsys.BoundaryPoint) -> bool:
    """At an ``elastic`` point the critical mode is the lowest and the only one at zero."""
    if q.kind != "elastic":
        return True
    vals = ls.elastic_modes(_lit(cfg, nodes, along, q.param), q.x)[0]
    return bool(abs(vals[0]) < 1e-6 * abs(vals[1]) and vals[1] > 0)


def beam_boundary(
    cfg: dict[str, Any],
    along: str,
    values: Sequence[float],
    sign: int = +1,
    curves: Sequence[str] = CURVES,
    max_intensity: float = 100.0,
    mesh_error: bool = True,
    extrapolate: bool = False,
    progress: Callable[[str], None] | None = None,
) -> list[tuple[Curve, ...]]:
    """The beam's ``onset`` and ``return`` curves along ``along`` at ``values``, each on the
    config's mesh and on the mesh of half the nodes (``(fine, coarse)``; coarse None when
    the mesh has too few nodes to halve, or without ``mesh_error``); with ``extrapolate``
    (second-order clamps), also on the mesh of a quarter (``(fine, coarse, coarser)``), for
    Richardson's extrapolant (:func:`rodsim.stepping.mesh_error.extrapolate`).  ``progress`` is told
    of each curve traced on each mesh (``"onset on N = 101: 30 points"``)."""
    say = progress if progress is not None else (lambda text: None)
    nodes = int(cfg["rod"]["nodes"])
    coarse = (nodes + 1) // 2 if nodes >= 11 else None
    coarser = (coarse + 1) // 2 if coarse is not None else None
    extrapolate = extrapolate and ORDER.get(cfg["rod"]["clamp"], 1) == 2 and coarser >= 6
    up = 1 if cfg["clamped"]["direction"] == "up" else -1
    out: list[tuple[Curve, ...]] = []
    for name in curves:
        arch = up if name == "onset" else -up
        fine = _curve(cfg, nodes, along, list(values), arch, sign, max_intensity, name)
        say(f"{name} on N = {nodes}: {len(fine.points)} points")
        rough = None
        if mesh_error and coarse is not None and fine.points:
            rough = _coarse_curve(cfg, coarse, along, fine, nodes, arch, sign, max_intensity)
            say(f"{name} on N = {coarse} (its mesh error): {len(rough.points)} points")
        if extrapolate and rough is not None and rough.points:
            rougher = _coarse_curve(cfg, coarser, along, rough, coarse, arch, sign, max_intensity)
            say(f"{name} on N = {coarser} (its extrapolant): {len(rougher.points)} points")
            out.append((fine, rough, rougher))
        else:
            out.append((fine, rough))
    return out


def _point_errors(
    nodes: int, order: int, q, rough: dict[float, float], rougher: dict[float, float] | None
) -> tuple[float, float, bool]:
    """``(threshold, mesh error, extrapolated)`` of a fine point ``q``: Richardson's
    estimate against the coarse mesh, or the extrapolant from three meshes where it is
    trusted and the more accurate."""
    coarse = (nodes + 1) // 2
    ratio = (nodes - 1) / (coarse - 1)  # h' / h: 2 for an odd N
    diff = abs(q.intensity - rough.get(q.param, math.nan))
    mesh = SAFETY * diff / (ratio**order - 1)
    if rougher is None or q.param not in rougher or q.param not in rough:
        return q.intensity, mesh, False
    vals = [rougher[q.param], rough[q.param], q.intensity]
    ex = mesh_extrapolate(vals, [(coarse + 1) // 2, coarse, nodes], order, SAFETY)
    if math.isfinite(ex.error) and ex.error < mesh:
        return ex.value, ex.error, True
    return q.intensity, mesh, False


def _rows(cfg, along, fine: Curve, rough: Curve | None, rougher=None, *, rtol: float) -> list[dict]:
    order = ORDER.get(cfg["rod"]["clamp"], 1)
    coarse = {p.param: p.intensity for p in (rough.points if rough else [])}
    coarser = {p.param: p.intensity for p in rougher.points} if rougher else None
    rows = []
    nodes = int(cfg["rod"]["nodes"])
    for q in fine.points:
        threshold, mesh, extrapolated = _point_errors(nodes, order, q, coarse, coarser)
        err = q.step + mesh
        first = _elastic_is_first(cfg, nodes, along, q)
        ok = first and math.isfinite(err) and err <= rtol * abs(q.intensity)
        status = "ok" if ok else ("not-first" if not first else "inaccurate")
        rows.append(
            {
                "varied_key": along,
                "varied": q.param,
                "threshold_key": "light.intensity",
                "threshold": threshold,
                "error": err,
                "newton_error": q.step,
                "mesh_error": mesh,
                "curve": fine.name,
                "kind": q.kind,
                "status": status,
                "newton_iterations": q.iterations,
                "jacobians": q.work.jacobians,
                "solves": q.work.solves,
                "extrapolated": extrapolated,
            }
        )
    return rows


def boundary_result(
    cfg: dict[str, Any],
    along: str,
    values: Sequence[float],
    curves: list[tuple[Curve, ...]],
    rtol: float,
) -> dict[str, Any]:
    """The beam's curves in the form of :func:`rodsim.runs.runner.run`'s result
    (:func:`curve_result`)."""
    rows = [r for fine, *rough in curves for r in _rows(cfg, along, fine, *rough, rtol=rtol)]
    work = lsys.Work()
    for f, *rough in curves:
        work.add(f.work)
        for r in rough:
            if r is not None:
                work.add(r.work)
    counts = {"jacobians": work.jacobians, "solves": work.solves, "continuation_steps": work.steps}
    reached = {f.name: (len(f.points), f.reason) for f, *_ in curves}
    return curve_result(rows, along, len(values), reached, counts, rtol)


def beam_result(
    cfg: dict[str, Any],
    along: str,
    values: Sequence[float],
    sign: int,
    curves: Sequence[str],
    max_intensity: float,
    rtol: float,
    extrapolate: bool = False,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The beam's curves (:func:`beam_boundary`) as a result (:func:`boundary_result`).
    With ``extrapolate`` (an accuracy asked for), a curve whose points' mesh errors exceed
    ``rtol`` is traced again once, on the mesh their error asks for (``h`` scaled by the
    square root of ``rtol / 2`` over the largest relative mesh error, the fourth root where
    the points were extrapolated, at most :data:`MAX_REFINED_NODES` nodes);
    ``refined_nodes`` in the summary says so."""
    found = beam_boundary(
        cfg, along, values, sign, curves, max_intensity, extrapolate=extrapolate, progress=progress
    )
    result = boundary_result(cfg, along, values, found, rtol)
    table = result["boundary"]
    bad = table[table["status"] == "inaccurate"]
    if not (extrapolate and len(bad)):
        return result
    rel = float((bad["mesh_error"] / bad["threshold"].abs()).max())
    nodes = int(cfg["rod"]["nodes"])
    order = 4 if bool(bad["extrapolated"].all()) else 2  # an extrapolant's error goes as h^4
    finer = min(nodes_for(nodes, rel, 0.5 * rtol, order), MAX_REFINED_NODES)
    if finer <= nodes:
        return result
    c = {**cfg, "rod": {**cfg["rod"], "nodes": finer}}
    if progress is not None:
        progress(f"refining: the curves again on N = {finer}")
    found = beam_boundary(
        c, along, values, sign, curves, max_intensity, extrapolate=True, progress=progress
    )
    refined = boundary_result(c, along, values, found, rtol)
    refined["summary"]["refined_nodes"] = finer
    return refined


MAX_REFINED_NODES = 401
"""The finest mesh an accuracy request refines a boundary to (its solves are dense below
N = 401: memory O(N^2))."""


def _not_ok(bad: pd.DataFrame, n: int, along: str, rtol: float) -> str:
    """Why points are not ok, the worst of them, and what to change."""
    rel = (bad["error"] / bad["threshold"].abs()).to_numpy(float)
    rel = np.where(np.isfinite(rel), rel, np.inf)
    worst = bad.iloc[int(np.argmax(rel))]
    mesh = float(worst["mesh_error"]) >= 0.5 * float(worst["error"])
    points = f"{len(bad)} of {n} point{'' if n == 1 else 's'}"
    return (
        f"{points} not ok: error above rtol {rtol:g} of |{worst['threshold_key']}| (the worst "
        f"{rel.max():.2g}, "
        f"{worst['curve']} at {along} = {float(worst['varied']):.6g}"
        + (", mostly the mesh" if mesh else "")
        + f"): raise rod.nodes, or ask for the accuracy (--accuracy {rtol:g}, "
        "rodsim.boundary(accuracy=...): each point extrapolated in the mesh, the curves "
        "refined), or a larger --rtol"
    )


def curve_result(
    rows: list[dict],
    along: str,
    n_values: int,
    reached: dict[str, tuple[int, str]],
    counts: dict[str, int],
    rtol: float,
) -> dict[str, Any]:
    """Boundary rows in the form of :func:`rodsim.runs.runner.run`'s result: the ``boundary``
    table, and a summary of how far each curve got (``reached``: name -> (points, why it
    stopped)) and of the work (``counts``)."""
    table = pd.DataFrame(rows, columns=BOUNDARY_COLUMNS)
    reasons = [why for _, why in reached.values() if why]
    bad = table[table["status"] != "ok"]
    if table.empty:
        status = "failed"
    elif reasons or len(bad):
        status = "inaccurate"
    else:
        status = "ok"
    summary = {
        "status": status,
        "reason": "; ".join(
            reasons + ([_not_ok(bad, len(table), along, rtol)] if len(bad) else [])
        ),
        "along": along,
        "points": len(table),
        "curves": ", ".join(f"{k}: {n} of {n_values} points" for k, (n, _) in reached.items()),
        "max_error": float(table["error"].max()) if len(table) else math.nan,
        "rtol": rtol,
        **counts,
    }
    return table_result(summary, boundary=table)
