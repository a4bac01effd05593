"""Snap-through of the clamped beam: what happens when the branch it follows ends.

Every accepted step checks that the new equilibrium is on the branch (the solve stays within
the branch guard of :class:`rodsim.stepping.dynamics.QuasiStatic`) and stable (the lowest reduced
eigenvalue ``mu1 > 0``, :func:`rodsim.mechanics.stability.lowest_modes`).  When a step fails either
test, the branch has ended (a fold: ``mu1 -> 0`` and the branch disappears) or lost stability (a
bifurcation: ``mu1`` crosses zero).  The stages, in order (:func:`resolve`):

1. **bracket** the end of the branch on the step's dense output, by bisection to
   ``snap_xtol`` (:func:`rodsim.stepping.timeloop.bracket`);
2. **the step was too large** for the branch guard if ``mu1`` did not go to zero: continue
   from the last state on the branch (near a fold ``mu1 ~ sqrt(t* - t)``, near a bifurcation
   ``~ (t* - t)``: both go to 0);
3. **does the branch continue?** plain Newton from the nearest state on the branch: Newton's
   basin shrinks near a fold, and the branch may go on;
4. **the new state** (:func:`new_state`): leave along the unstable mode on the side where the
   energy decreases, minimise, and require a stable state of lower energy;
5. the **event row** (:func:`event_row`), and a stop on **chattering** (:func:`chatter`).

A snap is instantaneous in this quasi-static model: ``kappa0`` is continuous across it.
:func:`classify` names the regime of a run from its snaps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rodsim.core.status import BeamRegime, RunStatus
from rodsim.kernels import backend
from rodsim.mechanics.constraints import stack
from rodsim.mechanics.rod import energy, positions
from rodsim.stepping.steppers import State
from rodsim.stepping.timeloop import BranchEnd, Resolution, bracket

__all__ = ["ModeCheck", "classify", "event_row", "mid_height", "new_state", "resolve"]

SNAP_KICK = 0.01
"""Kick along the unstable mode, per angle (rad): small, so that the descent from the fold
stays in the basin the quasi-static dynamics actually reaches."""

CHATTER_SNAPS = 20
"""More snaps than this within one tau is chattering: the run stops."""


@dataclass
class ModeCheck:
    """The lowest reduced eigenpair of a state (its stability check)."""

    mu: float
    v: np.ndarray


def mid_height(rod, theta: np.ndarray) -> float:
    """Height of the point at arc length ``L/2`` (linear interpolation between nodes)."""
    x = positions(rod, theta)
    sm = 0.5 * (rod.n_nodes - 1)
    i = int(np.floor(sm))
    f = sm - i
    if f == 0.0:
        return float(x[i, 1])
    return float((1 - f) * x[i, 1] + f * x[i + 1, 1])


def mode_kind(v: np.ndarray) -> str:
    """``symmetric`` (theta odd about mid-span: symmetric deflection) or ``antisymmetric``."""
    odd = np.linalg.norm(v - v[::-1])
    even = np.linalg.norm(v + v[::-1])
    return "symmetric" if even < odd else "antisymmetric"


def _project(problem, theta: np.ndarray, iters: int = 4) -> np.ndarray:
    """``theta`` moved back onto the constraints by minimum-norm Gauss-Newton steps."""
    for _ in range(iters):
        c, a, _ = stack(problem.constraints, theta, None)
        theta = theta - a.T @ np.linalg.solve(a @ a.T, c)
    return theta


def new_state(problem, kappa0: np.ndarray, eq_lo, v: np.ndarray, backend_name: str = "numpy"):
    """New stable state after a snap at natural curvature ``kappa0``, or None.

    The state leaves along the unstable mode ``v`` in the direction in which the energy
    decreases (compared after projecting ``theta_lo +/- delta v`` back onto the constraints;
    at a fold the cubic term decides, at a symmetric bifurcation both sides are equivalent),
    then the energy is minimised with the constraints and the result must be stable with a
    lower energy.  A larger kick, then the other direction, are tried if that fails.
    """
    rod = problem.rod
    delta = 1e-3 * np.sqrt(v.size)
    energies = [
        energy(rod, _project(problem, eq_lo.theta + sign * delta * v), kappa0)
        for sign in (+1.0, -1.0)
    ]
    order = (+1.0, -1.0) if energies[0] <= energies[1] else (-1.0, +1.0)
    for sign in order:
        for kick in (SNAP_KICK, 10 * SNAP_KICK):
            th0 = eq_lo.theta + sign * kick * np.sqrt(v.size) * v
            res = backend.solve(
                problem,
                kappa0,
                th0,
                eq_lo.multipliers,
                backend=backend_name,
                check_stability=True,
                max_escapes=5,
                maxiter=500,
            )
            if res.success and res.stable and res.energy < eq_lo.energy:
                return res
    return None


def branch_continues(
    problem, kappa0: np.ndarray, eq_lo, jump_tol: float, backend_name: str = "numpy"
):
    """The equilibrium at ``kappa0`` on the branch of ``eq_lo``, if plain Newton finds one
    (stable, within the branch guard), else None."""
    cont = backend.solve(
        problem,
        kappa0,
        eq_lo.theta,
        eq_lo.multipliers,
        backend=backend_name,
        mode="newton",
        maxiter=200,
        check_stability=True,
    )
    near = float(np.max(np.abs(cont.theta - eq_lo.theta))) <= jump_tol
    return cont if cont.success and cont.stable and near else None


def event_row(rod, t_snap: float, eq_lo, new, check_lo: ModeCheck) -> dict:
    """The ``events.csv`` row of a snap."""
    before, after = mid_height(rod, eq_lo.theta), mid_height(rod, new.theta)
    if before > 0 > after:
        direction = "up-to-down"
    elif before < 0 < after:
        direction = "down-to-up"
    else:
        direction = "same-side"
    return {
        "t": t_snap,
        "mid_height_before": before,
        "mid_height_after": after,
        "direction": direction,
        "energy_released": float(eq_lo.energy - new.energy),
        "lowest_eigenvalue_before": check_lo.mu,
        "mode": mode_kind(check_lo.v),
    }


def chatter(events: list, t_snap: float, max_snaps: float) -> str | None:
    """Why the run must stop after this snap (too many snaps), or None."""
    if len(events) > max_snaps:
        return f"more than {max_snaps:g} snaps"
    recent = [e for e in events if e["t"] > t_snap - 1.0]
    if len(recent) > CHATTER_SNAPS:
        return f"chattering: {len(recent)} snaps within 1 tau before t={t_snap:.6g}"
    return None


def resolve(scene, ctx: BranchEnd) -> Resolution:
    """What to do when the beam's branch ends inside the failed step ``ctx`` (stages 1-5)."""
    problem, dt, t = scene.problem, scene.settings.dt, ctx.state.t
    b = bracket(ctx, scene, scene.snap_xtol)
    if b.check.mu > 0.25 * ctx.check.mu and b.lo > 0:
        # stage 2: mu1 did not go to zero: the step was too large for the branch guard
        return scene.restart(ctx, b.state, b.error, max(b.lo, 0.25 * dt), check=b.check)
    t_snap = t + b.hi
    y_hi = ctx.stepper.extrapolate(b.state, b.hi - b.lo)
    cont = branch_continues(problem, y_hi, b.state.eq, scene.jump_tol, scene.backend)
    if cont is not None:  # stage 3: Newton's basin had shrunk near a fold; no snap
        return scene.restart(
            ctx, State(t_snap, y_hi, None, cont), b.error, max(0.25 * dt, b.hi), v0=b.check.v
        )
    new = new_state(problem, y_hi, b.state.eq, b.check.v, scene.backend)  # stage 4
    if new is None:
        why = f"no stable state found after the snap at t={t_snap:.6g}"
        return Resolution("stop", status=RunStatus.FAILED, message=why)
    scene.shape(State(t + b.lo, b.state.y, b.state.rate, b.state.eq))
    scene.records.events.append(event_row(problem.rod, t_snap, b.state.eq, new, b.check))
    why = chatter(scene.records.events, t_snap, scene.max_snaps)  # stage 5
    if why is not None:
        return Resolution("stop", status=RunStatus.OTHER, message=why)
    # go on with the step that was being tried
    res = scene.restart(ctx, State(t_snap, y_hi, None, new), b.error, ctx.dt, snapped=b)
    scene.shape(res.state)
    return res


def classify(
    events, t: float, t_end: float, rate: float, steady_tol: float, status: str, reason: str
) -> dict:
    """The regime of a run from its snaps and the final rate of ``kappa0``.

    ``periodic`` needs at least four snaps, alternating in direction after the first, with
    same-direction intervals (the first snap dropped) that vary by at most 5% and a last snap
    within two periods of the end.  A run that ends before any conclusion (no snap and
    ``kappa0`` still changing, or snaps that are not yet periodic) is ``incomplete``: it has
    no headline to trust, whatever it measured on the way.
    """
    n = len(events)
    base = {
        "n_snaps": n,
        "first_snap_time": events[0]["t"] if n else float("nan"),
        "period": float("nan"),
        "period_std": float("nan"),
        "cycles": 0,
        "status": status,
        "reason": reason,
        "steady": bool(rate < steady_tol),
        "final_rate": rate,
    }
    if status != RunStatus.OK.value:
        return {**base, "regime": BeamRegime.OTHER.value}
    steady = rate < steady_tol
    if n == 0:
        if steady:
            return {**base, "regime": BeamRegime.STATIC.value}
        return _incomplete(base, "no snap and no steady state by t_end", t_end)
    if steady and n == 1:
        return {**base, "regime": BeamRegime.SINGLE_SNAP.value}
    found = periodic(events, t)
    if found is not None:
        return {**base, **found, "regime": BeamRegime.PERIODIC.value}
    if steady:
        return {**base, "regime": BeamRegime.OTHER.value, "reason": f"{_snaps(n)}, then steady"}
    return _incomplete(base, f"{_snaps(n)}, not periodic by t_end", t_end)


def _snaps(n: int) -> str:
    return f"{n} snap" if n == 1 else f"{n} snaps"


def _incomplete(base: dict, why: str, t_end: float) -> dict:
    """A run that ended before it reached a conclusion (neither static, nor one snap and
    steady, nor periodic): it has no headline to trust, so it is ``incomplete``, not ``ok``
    (as a ring that is still accelerating), and it says what to change."""
    return {
        **base,
        "regime": BeamRegime.OTHER.value,
        "status": RunStatus.INCOMPLETE.value,
        "reason": f"{why} = {t_end:g} tau: a longer time.t_end",
    }


NEAR_MISS = 0.25
"""A state whose lowest eigenvalue is below this fraction of the initial one is near a snap:
within a few per cent of the light that would snap it (``mu ~ sqrt`` of the distance to the
fold), where a run's regime may depend on its time step."""


def near_miss(t: np.ndarray, mu: np.ndarray, snap_times, mu0: float, at_end: bool = True) -> bool:
    """Whether the lowest eigenvalue ``mu`` (at the recorded times ``t``) came within
    :data:`NEAR_MISS` of zero, relative to ``mu0``, without a snap ending that approach (it
    rose again, or, with ``at_end``, the run ended there): a trajectory that grazes a fold,
    whose exact counterpart may snap where it did not, or not where it did.  A periodic
    run ends on its way to the next snap, which its regime does not hang on (``at_end``
    False)."""
    low = np.asarray(mu) < NEAR_MISS * mu0
    if not low.any():
        return False
    t, snaps = np.asarray(t), np.asarray(sorted(snap_times), dtype=float)
    ends = np.flatnonzero(low & ~np.append(low[1:], False))  # the last point of each dip
    for i in ends:
        if i + 1 >= t.size:
            return at_end  # the run ended in the dip
        lo, hi = t[i] - 1e-12, t[i + 1] + 1e-12
        if not np.any((snaps > lo) & (snaps <= hi)):
            return True  # mu rose again: no snap ended this approach
    return False


CONVERGED_CYCLES = 3
"""Same-direction periods whose differences judge whether the period has converged."""


def converged_period(events, rtol: float) -> tuple[float, float] | None:
    """``(period, estimated error)`` once the period has converged to ``rtol``, else None.

    From the last :data:`CONVERGED_CYCLES` same-direction periods ``P`` (the first snap
    dropped, directions alternating), with differences ``d1, d2`` contracting at the ratio
    ``r = |d2 / d1| < 1``, the last period is within ``|d2| r / (1 - r)`` of the limit (a
    geometric tail; ``r`` taken at least 0.1).  Converged when that is at most ``rtol P``.
    """
    n = len(events)
    if n < CONVERGED_CYCLES + 3:
        return None
    dirs = [e["direction"] for e in events[1:]]
    if any(a == b for a, b in zip(dirs[:-1], dirs[1:], strict=True)):
        return None
    times = np.array([e["t"] for e in events])
    p = (times[3:] - times[1:-2])[-CONVERGED_CYCLES:]
    d1, d2 = p[-2] - p[-3], p[-1] - p[-2]
    r = abs(d2 / d1) if d1 != 0 else 0.0
    if r >= 0.9:
        return None
    err = abs(d2) * max(r, 0.1) / (1.0 - max(r, 0.1))
    return (float(p[-1]), float(err)) if err <= rtol * p[-1] else None


def periodic(events, t: float) -> dict | None:
    """The period of a periodic run's snaps (``period``, ``period_std``, ``cycles``), or None."""
    n = len(events)
    times = np.array([e["t"] for e in events])
    dirs = [e["direction"] for e in events]
    if n < 4 or any(dirs[i] == dirs[i + 1] for i in range(1, n - 1)):
        return None
    periods = (times[3:] - times[1:-2])[-6:]  # same-direction snaps, first snap dropped
    mean, std = float(np.mean(periods)), float(np.std(periods))
    if len(periods) >= 1 and std <= 0.05 * mean and (t - times[-1]) < 2.0 * mean:
        return {"period": mean, "period_std": std, "cycles": int(len(periods))}
    return None
