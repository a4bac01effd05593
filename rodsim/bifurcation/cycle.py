"""The flapping cycle as the fixed point of its return map: period, stability, errors.

A flapping cycle is a fixed point ``y* = P(y*)`` of the return map
(:mod:`rodsim.bifurcation.cycle_map`: the natural curvature ``y`` at a snap, 1/L, to the
same at the next snap in the same direction).  Its period ``T`` is the map's time, and its
stability the spectrum of ``M = dP(y*)``: ``M`` has the eigenvalue 0 along the flow at the
section, and its other eigenvalues are the cycle's Floquet multipliers (the cycle is stable
when they all lie inside the unit circle; a transient decays by the leading one per period).

**The fixed point** (:func:`fixed_point`) is found by a Newton-Picard iteration (Lust,
Roose, Spence & Champneys, SIAM J. Sci. Comput. 19, 1188, 1998): the map relaxes the natural
curvature by about ``e^{-T}`` per cycle, so that Picard's iteration ``y <- P(y)`` converges at
the rate of the leading multiplier and costs one map a step; where that rate is slow (a
multiplier near the unit circle: a cycle near its fold or its end) or the iteration
diverges (an unstable cycle), a Newton step solves ``(I - M) d = P(y) - y`` by GMRES, each
product ``M v`` the map's directional difference quotient (Newton-Krylov, Kelley, *Solving
nonlinear equations with Newton's method*, SIAM 2003, chapter 3).

**The multipliers** (:func:`multipliers`) are the Ritz values of ``M`` on a Krylov space of
:data:`KRYLOV` products (Arnoldi; Saad, *Numerical methods for large eigenvalue problems*,
SIAM 2011, chapter 6), with the residual of each Ritz pair, ``|h_{m+1,m} e_m^T s|``, the
bound of its error.

**The errors** of the period are those of every headline (:mod:`rodsim.stepping.accuracy`,
:mod:`rodsim.stepping.mesh_error`): the cycle of the same beam at twice the step (Richardson,
the scheme's order) and on the coarser mesh (Richardson in ``h^2``, Roache's factor), and the
iteration's own convergence.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse.linalg import LinearOperator, gmres

from rodsim.bifurcation.cycle_map import MAP_XTOL, MapImage, return_map, start_state
from rodsim.core.table import pd
from rodsim.stepping.accuracy import companion
from rodsim.stepping.mesh_error import coarse_nodes, mesh_errors

__all__ = [
    "KRYLOV",
    "Convergence",
    "FixedPoint",
    "fixed_point",
    "multipliers",
]

COARSE_XTOL = 1e-7
"""The snaps' bracket (tau) of the maps far from the fixed point: their images move by
``y' dt``, far below their distance to it, for half the work of :data:`MAP_XTOL`'s."""

COARSE_UNTIL = 1e-4
"""The maps take :data:`COARSE_XTOL` while the residual ``|P(y) - y|`` exceeds this
fraction of ``max(1, |y|)``; the fixed point is judged only on maps at :data:`MAP_XTOL`."""

PICARD_RATE = 0.5
"""Picard's iteration is kept while it contracts the residual by at least this per step."""

KRYLOV = 12
"""Products ``M v`` of the Arnoldi process behind the multipliers."""

FD_STEP = 1e-4
"""The relative step of a difference quotient of the map, ``eps = FD_STEP max(1, |y|)``:
large against the map's noise (the snap's bracket moves the image by about 1e-8 of ``y``),
small against its curvature."""


@dataclass
class Convergence:
    """How the fixed point was reached: ``maps`` evaluated, ``steps`` (``picard`` or
    ``newton``, with the residual ``|P(y) - y|`` and the period after each), and the
    estimate of the period's distance to the exact fixed point (``error``, tau; at least the
    width of the two snaps' brackets, ``2 MAP_XTOL``, which the period cannot resolve)."""

    maps: int = 0
    steps: list[tuple[str, float, float]] = field(default_factory=list)
    error: float = math.inf


@dataclass
class FixedPoint:
    """A cycle: ``y`` at the section (1/L) with the equilibrium there (``eq``, just after the
    section's snap), the image of ``y`` (its snaps, period, half), how it converged and,
    when it did not, why."""

    y: np.ndarray | None
    eq: Any
    image: MapImage | None
    convergence: Convergence
    why: str = ""

    @property
    def ok(self) -> bool:
        return not self.why

    @property
    def period(self) -> float:
        return self.image.period if self.ok else math.nan


class _Map:
    """``P`` and its directional derivative at a base point, counting maps."""

    def __init__(self, cfg: dict[str, Any], t_max: float) -> None:
        self.cfg, self.t_max, self.count = cfg, t_max, 0

    def __call__(self, y: np.ndarray, eq, eq_at=None, xtol: float = MAP_XTOL) -> MapImage:
        self.count += 1
        return return_map(self.cfg, y, eq, self.t_max, eq_at=eq_at, xtol=xtol)

    def jvp(self, y: np.ndarray, eq, base: MapImage, v: np.ndarray) -> np.ndarray | None:
        """``M v`` by the forward difference ``(P(y + eps v) - P(y)) / eps``, or None when the
        shifted map does not complete (the cycle ends within ``eps``)."""
        norm = float(np.linalg.norm(v))
        if norm == 0.0:
            return np.zeros_like(v)
        eps = FD_STEP * max(1.0, float(np.max(np.abs(y)))) / norm
        img = self(y + eps * v, eq, None)
        if not img.ok:
            return None
        return (img.y - base.y) / eps


def fixed_point(
    cfg: dict[str, Any],
    tol: float = 1e-8,
    max_maps: int = 60,
    t_max: float | None = None,
    start: tuple[np.ndarray, Any] | None = None,
) -> FixedPoint:
    """The cycle of the beam of ``cfg`` by Newton-Picard on its return map (see the module).

    Parameters
    ----------
    cfg : dict
        A validated clamped, light-driven config with a fixed-step integrator.
    tol : float
        The period's relative convergence: the iteration ends when the estimate of the
        period's distance to the fixed point is at most ``tol T``.
    max_maps : int
        The most maps (each a cycle's time stepping) to spend.
    t_max : float, optional
        The longest map (tau); default ``max(10, 4 t_end)``.
    start : (y, eq), optional
        A state just after a snap to start from (a nearby cycle's); default the state just
        after the first snap of the run from the unlit arch.

    Returns
    -------
    FixedPoint
    """
    t_max = float(t_max if t_max is not None else max(10.0, 4.0 * cfg["time"]["t_end"]))
    P, conv = _Map(cfg, t_max), Convergence()
    if start is None:
        first = start_state(cfg, t_max, xtol=COARSE_XTOL)
        if not first.ok:
            why = f"no cycle from the unlit arch: {first.why}"
            return FixedPoint(None, None, None, conv, why)
        y, eq, at = first.y, first.eq, first.y
    else:
        (y, eq), at = start, None
    t_prev, last_res, fine = math.nan, math.inf, start is not None
    while True:
        img = P(y, eq, at, MAP_XTOL if fine else COARSE_XTOL)
        conv.maps = P.count
        if not img.ok:
            why = f"the return map did not complete: {img.why}"
            if start is None and not conv.steps:  # the first map, from the first snap
                why = f"no cycle after the first snap: {img.why}"
            return FixedPoint(y, eq, None, conv, why)
        eq, at = img.start_eq, y  # the equilibrium the map solved at y
        r = img.y - y
        res = float(np.linalg.norm(r))
        rate = res / last_res if last_res > 0 else 0.0
        conv.error = max(_distance(img.period, t_prev, rate), 2.0 * MAP_XTOL)
        if not fine:
            conv.error = math.inf  # a coarse map's period is not the fixed point's
        if conv.error <= tol * img.period:
            return FixedPoint(y, eq, img, conv)
        if P.count >= max_maps:
            why = f"not converged after {P.count} maps (period change {conv.error:.2g} tau)"
            return FixedPoint(y, eq, img, conv, why)
        was_fine = fine
        fine = fine or res <= COARSE_UNTIL * max(1.0, float(np.max(np.abs(y))))
        if rate < PICARD_RATE or not was_fine:
            y, eq, at, kind = img.y, img.eq, img.y, "picard"
        else:
            d = _newton_step(P, y, eq, img, r)
            if d is None:
                why = "a Newton step failed (the map ends nearby)"
                return FixedPoint(y, eq, img, conv, why)
            y, kind = y + d, "newton"
        conv.steps.append((kind, res, img.period))
        t_prev = img.period if was_fine else math.nan
        last_res = res


def _distance(period: float, previous: float, rate: float) -> float:
    """The period's distance to the fixed point from its last change ``|T - T_prev|``:
    the geometric tail ``rate / (1 - rate)`` of a linear iteration, and at least the change
    itself (a Newton step's next change is smaller than its last)."""
    change = abs(period - previous) if math.isfinite(previous) else math.inf
    if not (0.0 <= rate < 1.0):
        return change
    return change * max(rate / (1.0 - rate), 1.0)


def _newton_step(P: _Map, y, eq, img: MapImage, r: np.ndarray) -> np.ndarray | None:
    """``d`` with ``(I - M) d = r`` by GMRES on the map's difference quotients."""
    failed = []

    def matvec(v):
        mv = P.jvp(y, eq, img, np.asarray(v, dtype=float).ravel())
        if mv is None:
            failed.append(True)
            return np.zeros_like(v)
        return v - mv

    n = r.size
    op = LinearOperator((n, n), matvec=matvec, dtype=float)
    d, info = gmres(op, r, rtol=1e-3, restart=KRYLOV, maxiter=2)
    return None if failed or not np.all(np.isfinite(d)) else d


def multipliers(
    cfg: dict[str, Any], point: FixedPoint, krylov: int = KRYLOV, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, int]:
    """The leading Floquet multipliers of the cycle ``point`` and the bound of their errors.

    Arnoldi on ``M = dP(y*)`` (see the module): ``krylov`` products from a fixed random start
    (``seed``, so that the answer is reproducible).  The eigenvalue 0 along the flow is not a
    multiplier and falls out with the smallest Ritz values.

    Returns
    -------
    (values, errors, maps) : ndarray, ndarray, int
        The Ritz values by decreasing modulus (complex), their residual bounds, and the maps
        the products took.
    """
    P = _Map(cfg, max(10.0, 4.0 * point.period))
    y, eq, base = point.y, point.eq, point.image
    n = y.size
    m = min(krylov, n - 1)
    Q = np.zeros((n, m + 1))
    H = np.zeros((m + 1, m))
    q = np.random.default_rng(seed).standard_normal(n)
    Q[:, 0] = q / np.linalg.norm(q)
    for j in range(m):
        w = P.jvp(y, eq, base, Q[:, j])
        if w is None:
            m = j
            break
        for _ in range(2):  # classical Gram-Schmidt, twice (Daniel et al. 1976)
            h = Q[:, : j + 1].T @ w
            H[: j + 1, j] += h
            w = w - Q[:, : j + 1] @ h
        H[j + 1, j] = np.linalg.norm(w)
        if H[j + 1, j] <= 1e-14:
            m = j + 1
            break
        Q[:, j + 1] = w / H[j + 1, j]
    theta, S = np.linalg.eig(H[:m, :m])
    resid = np.abs(H[m, m - 1] * S[m - 1, :]) if m < H.shape[0] else np.zeros(m)
    order = np.argsort(-np.abs(theta))
    return theta[order], resid[order], P.count


@dataclass
class Cycle:
    """A flapping cycle with its stability and its errors (:func:`solve_cycle`).

    ``period`` is the time between two snaps in the same direction and ``half`` the time from
    the section's snap to the opposite one (tau), each with its error (``errors``: ``time``,
    the step's; ``mesh``, the mesh's; ``iteration``, the fixed point's; ``total``, their sum);
    ``multipliers`` the leading Floquet multipliers (complex, by decreasing modulus) with
    ``multiplier_errors`` their Arnoldi residuals; ``point`` the fixed point (the natural
    curvature at the section and the snaps' states); ``why`` is empty for a cycle found."""

    period: float
    half: float
    errors: dict[str, dict[str, float]]
    multipliers: np.ndarray
    multiplier_errors: np.ndarray
    point: FixedPoint
    companions: dict[str, FixedPoint]
    products: int = 0  # the maps of the multipliers' Arnoldi products
    why: str = ""

    @property
    def ok(self) -> bool:
        return not self.why

    @property
    def stable(self) -> bool:
        """All the multipliers found inside the unit circle."""
        return bool(self.multipliers.size) and bool(np.all(np.abs(self.multipliers) < 1.0))


HEADLINES = ("period", "half")
"""The cycle's headlines (tau)."""


def _heads(point: FixedPoint) -> dict[str, float]:
    if not point.ok:
        return {}
    return {"period": point.image.period, "half": point.image.half}


def solve_cycle(cfg: dict[str, Any], tol: float = 1e-8, errors: bool = True) -> Cycle:
    """The cycle of ``cfg``: its fixed point, multipliers and errors (see the module).

    The errors come from the same cycle at twice the step (the companion of
    :func:`rodsim.stepping.accuracy.companion`, Richardson in the scheme's order) and on the
    coarser mesh (:func:`rodsim.stepping.mesh_error.mesh_errors`), each solved to ``tol``;
    with ``errors`` False only the iteration's own error is given.
    """
    point = fixed_point(cfg, tol)
    nan = {h: math.nan for h in HEADLINES}
    if not point.ok:
        empty = np.zeros(0, dtype=complex)
        return Cycle(math.nan, math.nan, {}, empty, np.zeros(0), point, {}, 0, point.why)
    heads = _heads(point)
    it = {h: point.convergence.error for h in HEADLINES}  # the half's no larger: one map
    mu, mu_err, products = multipliers(cfg, point)
    out = {"iteration": it, "time": dict(nan), "mesh": dict(nan)}
    comps: dict[str, FixedPoint] = {}
    if errors:
        comp = companion(cfg["time"])
        c = copy.deepcopy(cfg)
        c["time"].update(comp.overrides)
        comps["time"] = fixed_point(c, tol)
        ch = _heads(comps["time"])
        out["time"] = {h: abs(heads[h] - ch[h]) / comp.divisor if ch else math.inf for h in heads}
        n = int(cfg["rod"]["nodes"])
        coarse = coarse_nodes(n)
        if coarse:
            c = copy.deepcopy(cfg)
            c["rod"]["nodes"] = coarse[0]
            comps["mesh"] = fixed_point(c, tol)
            out["mesh"] = mesh_errors(heads, {coarse[0]: _heads(comps["mesh"])}, n)
        else:
            out["mesh"] = {h: math.inf for h in heads}
    out["total"] = {h: sum(out[k][h] for k in ("iteration", "time", "mesh")) for h in heads}
    return Cycle(heads["period"], heads["half"], out, mu, mu_err, point, comps, products)


MULTIPLIER_COLUMNS = ("index", "real", "imag", "modulus", "residual")
"""The columns of ``multipliers.csv``: each Ritz value of ``M`` and its Arnoldi residual."""


def cycle_summary(cyc: Cycle, tolerance: float) -> dict[str, Any]:
    """The ``summary.csv`` row of a cycle: its headlines (``period``, ``snap_interval``, tau)
    with their errors (``<name>_error``, and the period's parts), the leading multiplier's
    modulus, the stability, the work; ``ok`` only when each headline's error is within
    ``tolerance`` of it (``time.tolerance``)."""
    p = cyc.point
    conv = p.convergence
    row: dict[str, Any] = {
        "status": "ok",
        "reason": "",
        "regime": "periodic" if cyc.ok else "other",
        "period": cyc.period,
        "snap_interval": cyc.half,
        "section": p.image.snaps[-1].direction if cyc.ok else "",
    }
    names = {"period": "period", "half": "snap_interval"}
    for h, name in names.items():
        e = cyc.errors.get("total", {}).get(h, math.nan)
        row[f"{name}_error"] = e
        for part in ("time", "mesh", "iteration"):
            row[f"{name}_{part}_error"] = cyc.errors.get(part, {}).get(h, math.nan)
    mu = cyc.multipliers
    row["leading_multiplier"] = float(np.abs(mu[0])) if mu.size else math.nan
    row["stable"] = cyc.stable if cyc.ok else False
    row["maps"] = (
        conv.maps + cyc.products + sum(c.convergence.maps for c in cyc.companions.values())
    )
    row["newton_steps"] = sum(1 for k, _, _ in conv.steps if k == "newton")
    if not cyc.ok:
        row.update(status="other", reason=cyc.why)
        return row
    too_large = [
        f"{name} {row[f'{name}_error'] / row[name]:.2g}"
        for name in names.values()
        if not row[f"{name}_error"] <= tolerance * abs(row[name])
    ]
    if too_large:
        row["status"] = "inaccurate"
        row["reason"] = (
            f"estimated relative error of the {', '.join(too_large)} exceeds time.tolerance "
            f"{tolerance:g}: a smaller time.dt or a larger rod.nodes"
        )
    return row


def cycle_result(cyc: Cycle, tolerance: float) -> dict[str, Any]:
    """``cyc`` in the form of a run's result (:func:`rodsim.runs.runner.simulate`), for
    :mod:`rodsim.files.outputs`: the summary, the last map's timeseries (one period), its
    events (the two snaps) and shapes (before and after each snap), and ``multipliers``."""
    summary = cycle_summary(cyc, tolerance)
    mu, res = cyc.multipliers, cyc.multiplier_errors
    rows = [(i, z.real, z.imag, abs(z), r) for i, (z, r) in enumerate(zip(mu, res, strict=True))]
    tables = cyc.point.image.tables if cyc.ok else {}
    frames = {
        k: tables[k].to_frame() if k in tables else pd.DataFrame()
        for k in ("timeseries", "events", "shapes")
    }
    return {
        "summary": summary,
        **frames,
        "multipliers": pd.DataFrame(rows, columns=list(MULTIPLIER_COLUMNS)),
        "ok": summary["status"] == "ok",
    }
