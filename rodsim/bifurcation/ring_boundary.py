"""The end of the ring's steady rolling as a curve ``theta_H(p)`` (``rodsim boundary`` of a
ring config).

Along a branch of steady waves in ``theta_I`` (:func:`rodsim.bifurcation.continuation.follow`)
rolling ends at an event: today a Hopf point (the rightmost eigenvalue of the rolling dynamics,
:func:`rodsim.bifurcation.travelling.stability`, a complex pair, crosses the imaginary axis); a
fold, a real instability or the contact's rest margin changing sign where one appears.  The curve
(:func:`end_of_rolling`) finds it once by a branch at the first value of
``light.intensity``, then at each further value solves the wave and its critical eigenvalue
together: the secant method in ``theta_I`` on the real part of the
rightmost eigenvalue (on the rest margin for ``tumbling``), each evaluation one Newton solve
of the wave warm started from the curve's last point (its ``kappa0`` scaled by the ratio of
the intensities) -- not a branch.  A point is accepted only if the wave just before it
(``theta_I`` closer to 0 by ``1e-4`` rad) rolls (stable, resting on its contact);
otherwise, or when the secant fails, a branch at that value finds the end afresh.

Errors of ``theta_H``: the secant's last step, plus the eigenvalue's own error converted by
the slope of its real part, plus the mesh's (``MESH_SAFETY`` times the largest difference to
the curve on three meshes about twice as coarse, over ``2^p - 1``,
:data:`rodsim.bifurcation.wave_solve.MESH_ORDER`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rodsim.bifurcation.continuation import follow, start_wave
from rodsim.bifurcation.regime_boundary import curve_result
from rodsim.bifurcation.travelling import Wave, WaveModel, stability
from rodsim.bifurcation.wave_solve import MESH_ORDER, MESH_SAFETY, solve_wave
from rodsim.kernels.backend import choose
from rodsim.scenes.ring_contact import ring_problem

__all__ = [
    "RING_KEYS",
    "RingCurve",
    "RingPoint",
    "check_ring",
    "end_of_rolling",
    "mesh_errors",
    "point_from_branch",
    "ring_result",
    "ring_rows",
]

RING_KEYS = ("light.intensity",)
"""The keys the ring's end of rolling can be traced along (the wave model is of a uniform
profile: ``light.width`` has no wave to vary)."""

SECANT_TOL = 1e-8
"""The secant stops when ``theta_I`` changes by less than this (rad)."""


def check_ring(cfg: dict[str, Any], along: str, values: Sequence[float]) -> list[str]:
    """The reasons the ring's end of rolling cannot be traced for ``cfg`` (empty: it can)."""
    out = []
    light = cfg.get("light", {})
    if cfg.get("drive") != "light":
        out.append("drive: the end of rolling is the light's: set drive: light")
    if along not in RING_KEYS:
        out.append(f"--along {along}: a ring boundary is traced along {' or '.join(RING_KEYS)}")
    if along == "light.intensity" and any(v == 0 for v in values):
        out.append("--along light.intensity: no steady rolling without light (a value is 0)")
    if light.get("shadowing") != "local" or light.get("profile") != "uniform":
        out.append("light.shadowing local and light.profile uniform only (the wave model)")
    if not len(values):
        out.append(f"--along {along}: no values")
    return out


@dataclass
class RingPoint:
    """A point of the end-of-rolling curve: the varied value, ``theta_H`` (rad), its event,
    the wave there, and the solve's record (``evaluations``: wave solves)."""

    param: float
    theta: float
    kind: str
    wave: Wave | None
    converged: bool
    step: float
    eig_error: float = 0.0
    evaluations: int = 0
    from_branch: bool = False
    products: int = 0
    slope: float = math.nan  # d(indicator)/d theta_I at the point (1/tau per rad)
    rolled_before: bool = False  # a wave solved on the way, just before it, rolls


def _model(cfg: dict, nodes: int) -> WaveModel:
    r = cfg["rod"]
    problem = ring_problem(nodes, r["length"], r["stiffness"])
    return WaveModel(problem, cfg["light"]["faces"], choose(cfg["solver"]["backend"]))


def _setting(cfg: dict, along: str, value: float) -> tuple[dict, float]:
    """The config at ``value`` and its intensity."""
    c = copy.deepcopy(cfg)
    section, key = along.split(".")
    c[section][key] = value
    return c, float(c["light"]["intensity"])


def _from_branch(model: WaveModel, cfg: dict, along: str, value: float) -> RingPoint:
    """The end of rolling at ``value`` from a branch in ``theta_I`` from 0."""
    _, lam = _setting(cfg, along, value)
    side = -1.0 if cfg["light"]["theta_I"] < 0 else 1.0
    j0 = model.jvps
    start = start_wave(model, 0.0, lam)
    if not start.success:
        return RingPoint(value, math.nan, "", None, False, math.inf, from_branch=True)
    branch = follow(model, "theta_I", start, [0.0, side * 0.01], to_end=True)
    pt = point_from_branch(branch, value)
    pt.products = model.jvps - j0
    return pt


def point_from_branch(branch, value: float) -> RingPoint:
    """The end of rolling of a branch in ``theta_I`` followed to its end
    (:func:`rodsim.bifurcation.continuation.follow`, ``to_end``), as the point at ``value`` of the
    varied key; unconverged when the branch has no end."""
    end = branch.end
    if end is None:
        return RingPoint(value, math.nan, "", None, False, math.inf, from_branch=True)
    near = min(branch.path, key=lambda bp: abs(bp.param - end.param))
    pt = RingPoint(value, end.param, end.kind, near.wave, True, 0.0, from_branch=True)
    pt.eig_error = float(near.rightmost_error) if math.isfinite(near.rightmost_error) else 0.0
    return pt


def _indicator(model: WaveModel, kind: str, wave: Wave) -> tuple[float, float, complex]:
    """``(indicator, its error, rightmost eigenvalue)``: the real part of the rightmost
    eigenvalue (``hopf``, ``unstable``) or minus the rest margin (``tumbling``)."""
    _, top, err = stability(model, wave, wave.point)
    if kind == "tumbling":
        return -float(wave.margin), 0.0, top
    return float(top.real), float(err), top


def _solve_at(model, theta, lam, near: Wave) -> Wave:
    scale = lam / near.intensity if near.intensity else 1.0
    guess = (near.eq.theta, near.eq.multipliers) if near.eq is not None else None
    return solve_wave(model, theta, lam, near.K * scale, near.v, guess)


def _secant(model: WaveModel, kind: str, lam: float, th0: float, prev: RingPoint, value: float):
    """The indicator's root in ``theta_I`` from ``th0``: Newton steps ``-g / s`` with the
    slope ``s`` of the previous point (a chord method: the slope changes little along the
    curve), updated by the secant of each step whose change of the indicator stands clear of
    the indicator's error (a hundred times the two evaluations' errors); without a slope, a
    first step of ``1e-3`` rad toward 0 measures it.  It stops when the next step would be
    below :data:`SECANT_TOL`, and reports that step as its error."""
    side = 1.0 if th0 >= 0 else -1.0
    evals, j0 = 0, model.jvps
    slope = prev.slope if math.isfinite(prev.slope) and prev.slope else None
    th, near, g, th_old, err_old = th0, prev.wave, None, th0, 0.0
    seen = []  # (theta, indicator, rest margin) of each wave solved
    for _ in range(25):
        w = _solve_at(model, th, lam, near)
        evals += 1
        if not w.success:
            break
        g_new, err, _ = _indicator(model, kind, w)
        seen.append((th, g_new, float(w.margin)))
        if g is not None and th != th_old and abs(g_new - g) > 100 * (err + err_old) + 1e-13:
            slope = (g_new - g) / (th - th_old)
        g, near, th_old, err_old = g_new, w, th, err
        if slope is None or not math.isfinite(slope) or slope == 0:
            th = th - side * 1e-3
            continue
        step = -g / slope
        if abs(step) < SECANT_TOL:
            eig = err / abs(slope)
            pt = RingPoint(value, th, kind, w, True, abs(step), eig, evals,
                           products=model.jvps - j0, slope=slope)  # fmt: skip
            pt.rolled_before = any(
                0 < side * (th - t) <= 1e-3 and gt < 0 and m > 0 for t, gt, m in seen
            )
            return pt
        th = th + float(np.clip(step, -0.05, 0.05))
    return RingPoint(value, th, kind, near, False, math.inf, evaluations=evals)


def _rolls_before(model: WaveModel, pt: RingPoint, lam: float) -> bool:
    """The wave ``1e-4`` rad before ``theta_H`` (toward 0) rolls: stable and resting."""
    side = 1.0 if pt.theta >= 0 else -1.0
    w = _solve_at(model, pt.theta - side * 1e-4, lam, pt.wave)
    if not w.success:
        return False
    stable, _, _ = stability(model, w, w.point)
    return bool(stable and w.margin > 0)


@dataclass
class RingCurve:
    """The points of one mesh's curve, why it stopped, and the work."""

    points: list[RingPoint] = field(default_factory=list)
    reason: str = ""
    branches: int = 0
    evaluations: int = 0
    products: int = 0


def _predict(pts: list[RingPoint], value: float) -> float:
    """``theta_H`` at ``value``: the polynomial in the varied value through the last three
    points of the same kind (two, one).  In the value itself, not its logarithm: ``theta_H``
    is close to linear in ``Lambda`` over decades (its rise from the weak-light limit is
    proportional to ``Lambda``), which a polynomial in ``log Lambda`` misses by a fraction of
    each increment (measured: 56 wave solves against 40 for the 20 points of
    ``benchmarks/bench_boundary.py``)."""
    last = [q for q in pts[-3:] if q.kind == pts[-1].kind]
    xs = [q.param for q in last]
    if len(set(xs)) < len(xs):
        return pts[-1].theta
    coef = np.polyfit(xs, [q.theta for q in last], len(last) - 1)
    return float(np.polyval(coef, value))


def end_of_rolling(cfg: dict, along: str, values: Sequence[float], nodes: int) -> RingCurve:
    """The end of steady rolling at each of ``values`` of ``along`` on a mesh of ``nodes``.

    Each point after the first starts its secant a little short of the predicted
    ``theta_H`` (toward 0, by twice the last prediction's miss), so that its first wave is
    normally a rolling one within ``1e-3`` rad of the end: the check that the wave just
    before the end rolls then costs no solve of its own."""
    model = _model(cfg, nodes)
    out, miss = RingCurve(), 1e-4
    for value in values:
        _, lam = _setting(cfg, along, value)
        pt = None
        if out.points and out.points[-1].kind in ("hopf", "unstable", "tumbling"):
            prev = out.points[-1]
            guess = _predict(out.points, value)
            side = 1.0 if guess >= 0 else -1.0
            start = guess - side * min(2 * miss + 1e-7, 5e-4)
            pt = _secant(model, prev.kind, lam, start, prev, value)
            out.evaluations += pt.evaluations
            out.products += pt.products
            if pt.converged and not pt.rolled_before:
                out.evaluations += 1
                if not _rolls_before(model, pt, lam):
                    pt = None
            if pt is not None and pt.converged:
                miss = abs(guess - pt.theta)
        if pt is None or not pt.converged:
            pt = _from_branch(model, cfg, along, value)
            out.branches += 1
            out.products += pt.products
        if not pt.converged:
            out.reason = f"end of rolling at {along} = {value:.6g}: no end found on its branch"
            return out
        out.points.append(pt)
    return out


def mesh_errors(cfg: dict, along: str, fine: RingCurve, nodes: int) -> dict[float, float]:
    """The mesh error of each point: :data:`MESH_SAFETY` times the largest Richardson
    estimate ``|theta_N - theta_N'| / (r^p - 1)`` (``r = (N - 1) / (N' - 1)``) over three
    meshes ``N'`` about twice as coarse (the lit edges fall at three places between joints)."""
    values = [p.param for p in fine.points]
    half = (nodes + 1) // 2
    coarse = {n: end_of_rolling(cfg, along, values, n) for n in (half - 1, half, half + 1)}
    err = {}
    for i, p in enumerate(fine.points):
        est = [
            abs(p.theta - c.points[i].theta) / (((nodes - 1) / (n - 1)) ** MESH_ORDER - 1)
            for n, c in coarse.items()
            if i < len(c.points)
        ]
        err[p.param] = MESH_SAFETY * max(est) if est else math.nan
    return err


def ring_rows(cfg: dict, along: str, fine: RingCurve, mesh: dict[float, float], rtol: float):
    """The rows of :data:`rodsim.bifurcation.regime_boundary.BOUNDARY_COLUMNS` of a ring's curve."""
    rows = []
    for p in fine.points:
        m = mesh.get(p.param, math.nan)
        err = p.step + p.eig_error + m
        ok = math.isfinite(err) and err <= rtol * max(abs(p.theta), 1e-3)
        rows.append(
            {
                "varied_key": along,
                "varied": p.param,
                "threshold_key": "light.theta_I",
                "threshold": p.theta,
                "error": err,
                "newton_error": p.step + p.eig_error,
                "mesh_error": m,
                "extrapolated": False,
                "curve": "end-of-rolling",
                "kind": p.kind,
                "status": "ok" if ok else "inaccurate",
                "newton_iterations": p.evaluations,
                "jacobians": 0,
                "solves": p.evaluations,
            }
        )
    return rows


def ring_result(cfg: dict, along: str, values: Sequence[float], rtol: float) -> dict[str, Any]:
    """The ring's end-of-rolling curve in the form of :func:`rodsim.runs.runner.run`'s result."""
    nodes = int(cfg["rod"]["nodes"])
    fine = end_of_rolling(cfg, along, values, nodes)
    mesh = mesh_errors(cfg, along, fine, nodes) if fine.points and nodes >= 21 else {}
    rows = ring_rows(cfg, along, fine, mesh, rtol)
    counts = {
        "branches": fine.branches,
        "wave_solves": fine.evaluations,
        "jacobian_products": fine.products,
    }
    reached = {"end-of-rolling": (len(fine.points), fine.reason)}
    return curve_result(rows, along, len(values), reached, counts, rtol)
