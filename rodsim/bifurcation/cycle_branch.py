"""The flapping cycle followed along a parameter: its period curve and its multipliers.

Each point is the fixed point of the return map (:func:`rodsim.bifurcation.cycle.fixed_point`)
at one value of the parameter, started from the secant extrapolation of the natural curvature at
the section through the two previous points (Allgower & Georg, *Introduction to numerical
continuation methods*, SIAM 2003, section 2.2: the predictor; the corrector is the map's
Newton-Picard iteration), on the branch of equilibria the previous point's section snap landed
on.  The branch ends, with its reason, where a point cannot be found: the map no longer
completes (the snap lands on a stable state, the period grows without bound as the map's last
snap nears a fold it no longer reaches) or its iteration does not converge (a multiplier nears
+1: the cycle's fold, where natural continuation cannot turn).  The leading multiplier of each
point says how near that end is.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rodsim.bifurcation.cycle import FixedPoint, fixed_point, multipliers
from rodsim.core.table import pd
from rodsim.stepping.mesh_error import mesh_errors

__all__ = ["BRANCH_COLUMNS", "BranchPoint", "CycleBranch", "branch_table", "follow"]


@dataclass
class BranchPoint:
    """One point of the branch: the parameter's ``value``, the fixed point, its leading
    multipliers (by decreasing modulus) and the maps it took."""

    value: float
    point: FixedPoint
    multipliers: np.ndarray
    maps: int

    @property
    def period(self) -> float:
        return self.point.period

    @property
    def half(self) -> float:
        return self.point.image.half if self.point.ok else math.nan


@dataclass
class CycleBranch:
    """The points found, in the order of the values, and why the branch ended before the
    last value (empty when it reached it)."""

    points: list[BranchPoint]
    end: str = ""


def _predict(points: list[BranchPoint], value: float) -> np.ndarray:
    """The secant predictor of ``y`` at ``value`` from the last two points (the last
    point's ``y`` with one)."""
    last = points[-1].point
    if len(points) < 2:
        return last.y.copy()
    a, b = points[-2], points[-1]
    if b.value == a.value:
        return last.y.copy()
    slope = (b.point.y - a.point.y) / (b.value - a.value)
    return last.y + slope * (value - b.value)


def follow(
    config_at: Callable[[float], dict[str, Any]],
    values: Sequence[float],
    tol: float = 1e-8,
    krylov: int = 8,
    progress: Callable[[BranchPoint], None] | None = None,
) -> CycleBranch:
    """The cycle at each of ``values`` in turn (see the module).

    Parameters
    ----------
    config_at : callable
        ``config_at(value)``: the validated config at one value of the parameter.
    values : sequence of float
        The parameter's values, in the order to follow them.
    tol : float
        Each point's relative convergence of the period.
    krylov : int
        The Arnoldi products of each point's multipliers.
    progress : callable, optional
        Called with each point found.

    Returns
    -------
    CycleBranch
    """
    points: list[BranchPoint] = []
    for value in values:
        cfg = config_at(float(value))
        found = None
        if points:
            last = points[-1].point
            for y0 in (_predict(points, value), last.y):  # the secant, else the last point
                found = fixed_point(cfg, tol, start=(y0, last.eq))
                if found.ok:
                    break
        else:
            found = fixed_point(cfg, tol)
        if not found.ok:
            where = f"at {value:.6g}" + (f" (after {points[-1].value:.6g})" if points else "")
            return CycleBranch(points, f"no cycle {where}: {found.why}")
        mu, products = np.zeros(0, dtype=complex), 0
        if krylov > 0:
            mu, _, products = multipliers(cfg, found, krylov=krylov)
        bp = BranchPoint(float(value), found, mu, found.convergence.maps + products)
        points.append(bp)
        if progress is not None:
            progress(bp)
    return CycleBranch(points)


BRANCH_COLUMNS = (
    "value",
    "period",
    "period_error",
    "snap_interval",
    "snap_interval_error",
    "leading_multiplier",
    "stable",
    "maps",
    "status",
)
"""The columns of ``cycle_branch.csv``: one row per value of the parameter where the cycle
was found (``value`` in the unit of the key along which it was followed)."""


def _heads(p: BranchPoint) -> dict[str, float]:
    return {"period": p.period, "snap_interval": p.half}


def branch_table(
    main: CycleBranch,
    time_branch: CycleBranch,
    mesh_branch: CycleBranch,
    divisor: float,
    nodes: int,
    coarse: int,
    tolerance: float,
):
    """The table of ``main`` with each point's errors: the step's from ``time_branch`` (the
    same values at twice the step; ``|H - H_c| / divisor``) and the mesh's from
    ``mesh_branch`` (on ``coarse`` nodes; :func:`rodsim.stepping.mesh_error.mesh_errors`),
    and the iteration's; a point is ``ok`` when each headline's error is within
    ``tolerance`` of it, ``inaccurate`` otherwise (a companion that ended before it:
    ``inf``)."""
    at_time = {p.value: p for p in time_branch.points}
    at_mesh = {p.value: p for p in mesh_branch.points}
    rows = []
    for p in main.points:
        heads = _heads(p)
        t = at_time.get(p.value)
        m = at_mesh.get(p.value)
        step = {h: abs(v - _heads(t)[h]) / divisor if t else math.inf for h, v in heads.items()}
        mesh = mesh_errors(heads, {coarse: _heads(m)} if m else {coarse: {}}, nodes)
        it = p.point.convergence.error
        err = {h: step[h] + mesh[h] + it for h in heads}
        ok = all(err[h] <= tolerance * abs(v) for h, v in heads.items())
        mu = float(np.abs(p.multipliers[0])) if p.multipliers.size else math.nan
        rows.append(
            (
                p.value,
                heads["period"],
                err["period"],
                heads["snap_interval"],
                err["snap_interval"],
                mu,
                bool(mu < 1.0),
                p.maps,
                "ok" if ok else "inaccurate",
            )
        )
    return pd.DataFrame(rows, columns=list(BRANCH_COLUMNS))
