"""Scene: the doubly clamped buckled beam (supplement, section A.2).

Constraints: both ends clamped horizontally and ``x_N - x_1 = l_f e1`` with ``l_f < L``.
The clamps are the second-order ones of :mod:`rodsim.rod` by default (``scheme="seed"`` gives
the supplement's frozen end segments).

Initial buckled state by continuation (supplement A.2: "decreasing l_f from 1 to its actual
value in small steps"): the end shortening ``L - l_f`` is increased in steps, each solve warm
started from the previous one.  The symmetry between the upward and downward first modes is
broken by the first guess, ``theta = A sin(2 pi s / L)`` with ``A > 0`` (the clamped first mode
``y ~ 1 - cos(2 pi s / L)``, arch *up*), with ``A = 2 sqrt(1 - l_f/L)`` from
``L - l_f ~ int theta^2 / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rodsim.accuracy import kappa_verdict
from rodsim.constraints import EndPosition
from rodsim.dynamics import QuasiStatic, light_target
from rodsim.equilibrium import EquilibriumProblem, EquilibriumResult, solve_equilibrium
from rodsim.integrators import INTEGRATORS, integrate
from rodsim.prescribed import discretize
from rodsim.records import shape_records
from rodsim.rod import Rod, node_tangents, positions
from rodsim.rod import energy as rodmod_energy
from rodsim.stability import lowest_modes

__all__ = ["clamped_problem", "buckled_state", "mid_height"]


def clamped_problem(
    n_nodes: int,
    end_distance: float,
    length: float = 1.0,
    stiffness: float = 1.0,
    scheme: str = "second-order",
) -> EquilibriumProblem:
    """Rod clamped at both ends with ``x_N - x_1 = (end_distance, 0)``."""
    if not (0.0 < end_distance < length):
        raise ValueError(f"end_distance must satisfy 0 < l_f < L, got {end_distance}")
    rod = Rod.clamped(n_nodes, length, stiffness, scheme=scheme)
    return EquilibriumProblem(rod, (EndPosition(rod, (end_distance, 0.0)),))


def _free_segment_s(rod: Rod) -> np.ndarray:
    return rod.segment_s[rod.free_slice]


def buckled_state(
    problem: EquilibriumProblem,
    kappa0: np.ndarray | None = None,
    steps: int = 8,
    direction: int = +1,
) -> EquilibriumResult:
    """First-mode buckled equilibrium by continuation in the end shortening.

    Parameters
    ----------
    problem : EquilibriumProblem
        From :func:`clamped_problem`.
    kappa0 : ndarray, optional
        Natural curvature at the joints (default zero).
    steps : int
        Continuation steps, uniform in ``sqrt(L - l_f)`` (the amplitude).
    direction : {+1, -1}
        Arch up (+1) or down (-1).

    Returns
    -------
    EquilibriumResult
        The final solve; ``success`` is False if any continuation step failed.
    """
    rod = problem.rod
    (end,) = problem.constraints
    lf, L = float(end.target[0]), rod.length
    k0 = np.zeros(rod.n_joints) if kappa0 is None else np.asarray(kappa0, dtype=float)
    s = _free_segment_s(rod) / L
    theta = None
    lam = None
    res = None
    for j in range(1, steps + 1):
        short = (L - lf) * (j / steps) ** 2
        lf_j = L - short
        prob_j = EquilibriumProblem(rod, (EndPosition(rod, (lf_j, 0.0)),))
        if theta is None:
            theta = direction * 2.0 * np.sqrt(short / L) * np.sin(2 * np.pi * s)
        res = solve_equilibrium(prob_j, k0, theta, lam, check_stability=(j == steps))
        if not res.success:
            res.message = f"continuation step {j}/{steps} (l_f={lf_j:.6g}): {res.message}"
            return res
        theta, lam = res.theta, res.multipliers
    return res


def mid_height(rod: Rod, theta: np.ndarray) -> float:
    """Height of the point at arc length ``L/2`` (linear interpolation between nodes)."""
    x = positions(rod, theta)
    sm = 0.5 * (rod.n_nodes - 1)
    i = int(np.floor(sm))
    f = sm - i
    if f == 0.0:
        return float(x[i, 1])
    return float((1 - f) * x[i, 1] + f * x[i + 1, 1])


# ---------------------------------------------------------------------------- dynamics
"""Time stepping with snap-through events (supplement A.2 and B).

Every accepted step checks that

1. the new equilibrium is on the branch being followed (the solve stays within
   ``max_jump`` of the tangent predictor, :class:`rodsim.dynamics.QuasiStatic`), and
2. it is stable: the lowest reduced eigenvalue ``mu1 > 0`` (warm-started Rayleigh quotient
   iteration, :func:`rodsim.stability.lowest_modes`).

When a step fails either test the branch has ended (fold: ``mu1 -> 0`` and the branch
disappears) or lost stability (bifurcation: ``mu1`` crosses zero).  The snap time is then
bracketed by bisection on the length ``tau`` of a re-taken step from the last good state, with
the predicate "one step of ``tau`` lands on the branch with ``mu1 > 0``", to ``snap_xtol``.
The new state is found by minimising the energy from ``theta +/- eps v`` (``v`` the unstable
mode) at the natural curvature just past the snap, and must be stable and off the old branch.
A snap is instantaneous in this quasi-static model: ``kappa0`` is continuous across it.
"""


@dataclass
class ClampedRun:
    """Records of one clamped-beam run (plain lists of dicts; the runner makes tables)."""

    timeseries: list = field(default_factory=list)
    events: list = field(default_factory=list)
    shapes: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def _mode_kind(v: np.ndarray) -> str:
    """``symmetric`` (theta odd about mid-span: symmetric deflection) or ``antisymmetric``."""
    odd = np.linalg.norm(v - v[::-1])
    even = np.linalg.norm(v + v[::-1])
    return "symmetric" if even < odd else "antisymmetric"


def _antisym_amplitude(rod: Rod, theta: np.ndarray) -> float:
    """``(y(L/4) - y(3L/4)) / 2``: amplitude of the antisymmetric part of the deflection."""
    x = positions(rod, theta)
    s = np.arange(rod.n_nodes) * rod.h
    y = np.interp([0.25 * rod.length, 0.75 * rod.length], s, x[:, 1])
    return float(0.5 * (y[0] - y[1]))


def simulate_clamped(
    problem: EquilibriumProblem,
    *,
    drive: str,
    t_end: float,
    dt: float,
    light=None,
    program=None,
    integrator: str = "exponential",
    rtol: float = 1e-5,
    atol: float = 1e-7,
    tolerance: float = 0.05,
    direction: int = +1,
    continuation_steps: int = 8,
    shape_every: float = 0.0,
    snap_xtol: float = 1e-7,
    max_snaps: float = np.inf,
    steady_tol: float = 1e-3,
    max_jump: float | None = None,
    progress=None,
) -> ClampedRun:
    """Simulate the clamped beam under light or a prescribed ``kappa0(s, t)``.

    Parameters
    ----------
    problem : EquilibriumProblem
        From :func:`clamped_problem`.
    drive : {"light", "prescribed"}
    t_end, dt : float
        End time and step (output interval for ``rk23``), units of tau.
    light : rodsim.light.Light
        For ``drive="light"``.
    program : callable ``kappa0(s, t)``
        For ``drive="prescribed"`` (:mod:`rodsim.prescribed`).
    integrator : {"euler", "exponential", "rk23"}
    direction : +1 or -1
        Initial arch up or down.
    shape_every : float
        Shape output cadence in tau (0: first, last and around snaps only).
    snap_xtol : float
        Width of the bracket locating a snap in time (tau).
    max_snaps : float
        Stop (status ``other``) after this many snaps (default: no limit; chattering, 20 snaps
        within 1 tau, always stops the run).
    steady_tol : float
        The end state counts as steady when ``max |d kappa0/dt| < steady_tol * max(1, |Lambda|)``
        (for a prescribed drive: the change of kappa0 over the last tau, times max(1, |A|)).
    max_jump : float, optional
        Branch guard in rad (default ``0.25 * max |theta| + 0.02`` of the initial arch).
    rtol, atol : float
        Tolerances of ``rk23``.
    tolerance : float
        Largest accepted estimated relative time-step error of kappa0
        (:func:`rodsim.accuracy.kappa_verdict`); above it the status is
        ``inaccurate``.

    Returns
    -------
    ClampedRun
        ``summary`` includes ``kappa_error`` (1/L) and ``kappa_rel_error``, the run's
        a posteriori time-step error estimate.
    """
    if drive not in ("light", "prescribed"):
        raise ValueError(f"drive must be 'light' or 'prescribed', got {drive!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}")
    rod = problem.rod
    s_j = rod.joint_s
    out = ClampedRun()
    if drive == "light" and integrator == "euler" and dt >= 2.0:
        # the decay term alone has amplification |1 - dt| >= 1: say so instead of letting the
        # snap bracketing shrink the step behind the user's back
        out.summary = {
            "regime": "other",
            "status": "unstable",
            "n_snaps": 0,
            "reason": f"forward Euler is unstable for dt >= 2 tau (dt={dt:g})",
        }
        return out
    k_init = discretize(program, rod, 0.0) if drive == "prescribed" else np.zeros(rod.n_joints)
    eq = buckled_state(problem, k_init, steps=continuation_steps, direction=direction)
    if not eq.success:
        out.summary = {
            "regime": "other",
            "reason": f"initial state: {eq.message}",
            "status": "failed",
        }
        return out
    jump_tol = max_jump if max_jump is not None else 0.25 * float(np.max(np.abs(eq.theta))) + 0.02
    target = light_target(rod, light) if drive == "light" else None
    model = QuasiStatic(
        problem,
        target if target is not None else (lambda t, k, e: k),
        eq.theta,
        eq.multipliers,
        k_init,
        max_jump=jump_tol,
        # branch following: plain Newton to the nearby KKT point; stability is monitored
        # separately (mu1) and jumps by the guard
        solver_options={"mode": "newton"},
    )
    breakpoints = light.breakpoints() if drive == "light" else ()
    kappa_bound = 1e3 * (1.0 + (abs(light.intensity) if light is not None else 0.0))

    def modes(eq_, v0=None):
        wd, off, a = problem.lagrangian_hessian(eq_.theta, eq_.multipliers, eq_)
        return lowest_modes(wd, off, a, n=1, v0=v0)

    adaptive = INTEGRATORS[integrator].adaptive
    inner_step = [np.inf]

    def step(t, y, eq_, h, warm=None):
        """One step of length h from an accepted state: (y, eq, ok, reason, error estimate).

        ``warm``: a nearer on-branch state to warm start the equilibrium from.
        """
        if drive == "prescribed":
            y_new = discretize(program, rod, t + h)
            model.accept(*(warm if warm is not None else (y, eq_)))
            e = model.equilibrium(y_new)
            return y_new, e, e.success, e.message, 0.0
        res = integrate(
            model,
            y,
            t,
            t + h,
            method=integrator,
            # adaptive: start from the step the controller reached in the last call
            dt=min(h, inner_step[0]) if adaptive else h,
            rtol=rtol,
            atol=atol,
            adaptive=adaptive,
            breakpoints=breakpoints,
            kappa_bound=kappa_bound,
            eq0=eq_,
            warm_start=warm,
            error0=err[0],
            retry_failures=warm is None,  # bisection probes only ask "on the branch?"
        )
        if adaptive and np.isfinite(res.next_step):
            inner_step[0] = res.next_step
        if res.status != "completed":
            return res.kappa0, res.eq, False, res.message, res.error_state
        return res.kappa0, res.eq, True, "", res.error_state

    def record(t, y, eq_, mu1):
        f = eq_.force
        out.timeseries.append(
            {
                "t": t,
                "mid_height": mid_height(rod, eq_.theta),
                "force_x": float(f[0]),
                "force_y": float(f[1]),
                "lowest_eigenvalue": mu1,
                "energy": eq_.energy,
                "antisym_amplitude": _antisym_amplitude(rod, eq_.theta),
                "mean_kappa0": float(np.mean(y)),
            }
        )

    def shape(t, y, eq_):
        k_nodes = np.interp(np.arange(rod.n_nodes) * rod.h, s_j, y)
        out.shapes.extend(
            shape_records(
                t, rod.h, positions(rod, eq_.theta), node_tangents(rod, eq_.theta), k_nodes
            )
        )

    t, y = 0.0, np.array(k_init, dtype=float)
    err = [0.0, 0.0]  # global kappa0 error estimate: current, max (see integrators.integrate)
    kscale = float(np.max(np.abs(y)))
    md = modes(eq)
    mu1, v = float(md.values[0]), md.vectors[:, 0]
    record(t, y, eq, mu1)
    shape(t, y, eq)
    next_shape = shape_every if shape_every > 0 else np.inf
    status, reason = "ok", ""
    h = dt
    while t < t_end - 1e-12:
        h_try = min(h, t_end - t)
        y_new, eq_new, ok, why, err_new = step(t, y, eq, h_try)
        mu_new, v_new = mu1, v
        if ok:
            md = modes(eq_new, v0=v)
            mu_new, v_new = float(md.values[0]), md.vectors[:, 0]
            ok = md.count_below_zero == 0 and mu_new > 0
        if ok:
            t, y, eq, mu1, v = t + h_try, y_new, eq_new, mu_new, v_new
            err[0] = err_new
            err[1] = max(err[1], err[0])
            kscale = max(kscale, float(np.max(np.abs(y))))
            record(t, y, eq, mu1)
            if progress is not None:
                progress(t, t_end)
            if t >= next_shape - 1e-12:
                shape(t, y, eq)
                next_shape += shape_every
            h = dt
            continue
        if "exceeded" in why:
            status, reason = "unstable", why
            break
        # bracket the end of the branch: lo is on-branch and stable, hi is not
        lo, hi = 0.0, h_try
        lo_state = (y, eq, mu1, v)
        lo_err = err[0]
        while hi - lo > snap_xtol:
            mid = 0.5 * (lo + hi)
            y_m, eq_m, ok_m, _, err_m = step(t, y, eq, mid, warm=lo_state[:2])
            if ok_m:
                md = modes(eq_m, v0=lo_state[3])
                ok_m = md.count_below_zero == 0 and md.values[0] > 0
            if ok_m:
                lo = mid
                lo_state = (y_m, eq_m, float(md.values[0]), md.vectors[:, 0])
                lo_err = err_m
            else:
                hi = mid
        y_lo, eq_lo, mu_lo, v_lo = lo_state
        err[0] = lo_err
        err[1] = max(err[1], err[0])
        if mu_lo > 0.25 * mu1 and lo > 0:
            # mu1 did not go to zero: no snap, the step was too large for the branch guard.
            # (Near a fold mu1 ~ sqrt(t* - t), near a bifurcation ~ (t* - t): both -> 0.)
            t, y, eq, mu1, v = t + lo, y_lo, eq_lo, mu_lo, v_lo
            record(t, y, eq, mu1)
            h = max(lo, 0.25 * dt)
            continue
        t_snap = t + hi
        if drive == "prescribed":
            y_hi = discretize(program, rod, t_snap)
        else:
            # kappa0 just past the snap from the last good state (exact for the frozen
            # target over hi - lo <= snap_xtol); independent of the failed solve
            d_ = hi - lo
            y_hi = np.exp(-d_) * y_lo + (1.0 - np.exp(-d_)) * model.target(t + lo, y_lo, eq_lo)
        # did the branch really end?  plain Newton from the nearest on-branch state
        cont = solve_equilibrium(
            problem,
            y_hi,
            eq_lo.theta,
            eq_lo.multipliers,
            mode="newton",
            maxiter=200,
            check_stability=True,
        )
        if (
            cont.success
            and cont.stable
            and float(np.max(np.abs(cont.theta - eq_lo.theta))) <= jump_tol
        ):
            # Newton's basin had shrunk near a fold but the branch goes on: no snap
            t, y, eq = t_snap, y_hi, cont
            model.accept(y, eq)
            md = modes(eq, v0=v_lo)
            mu1, v = float(md.values[0]), md.vectors[:, 0]
            record(t, y, eq, mu1)
            h = max(0.25 * dt, hi)
            continue
        new = _snap(problem, y_hi, eq_lo, v_lo)
        if new is None:
            status, reason = "failed", f"no stable state found after the snap at t={t_snap:.6g}"
            break
        h_before = mid_height(rod, eq_lo.theta)
        h_after = mid_height(rod, new.theta)
        shape(t + lo, y_lo, eq_lo)
        out.events.append(
            {
                "t": t_snap,
                "mid_height_before": h_before,
                "mid_height_after": h_after,
                "direction": (
                    "up-to-down"
                    if h_before > 0 > h_after
                    else "down-to-up"
                    if h_before < 0 < h_after
                    else "same-side"
                ),
                "energy_released": float(eq_lo.energy - new.energy),
                "lowest_eigenvalue_before": mu_lo,
                "mode": _mode_kind(v_lo),
            }
        )
        if len(out.events) > max_snaps:
            status, reason = "other", f"more than {max_snaps} snaps"
            break
        recent = [e for e in out.events if e["t"] > t_snap - 1.0]
        if len(recent) > 20:
            status = "other"
            reason = f"chattering: {len(recent)} snaps within 1 tau before t={t_snap:.6g}"
            break
        t, y, eq = t_snap, y_hi, new
        model.accept(y, eq)
        md = modes(eq)
        mu1, v = float(md.values[0]), md.vectors[:, 0]
        record(t, y, eq, mu1)
        shape(t, y, eq)
    if out.shapes and out.shapes[-1]["t"] != t:
        shape(t, y, eq)
    # steadiness of the end state
    if drive == "light":
        rate = float(np.max(np.abs(model.target(t, y, eq) - y)))
    else:
        rate = float(
            np.max(
                np.abs(discretize(program, rod, t) - discretize(program, rod, max(0.0, t - 1.0)))
            )
        )
    drive_scale = max(1.0, abs(light.intensity) if light is not None else 0.0)
    if program is not None and hasattr(program, "amplitude"):
        drive_scale = max(1.0, abs(program.amplitude))
    out.summary = _classify(out.events, t, t_end, rate, steady_tol * drive_scale, status, reason)
    rel = err[1] / kscale if kscale > 0 else 0.0
    verdict = (
        kappa_verdict(rel, tolerance, {"integrator": integrator, "dt": dt, "rtol": rtol})
        if drive == "light"
        else None
    )
    if verdict is not None and out.summary["status"] == "ok":
        out.summary["status"], out.summary["reason"] = verdict
    out.summary.update(
        {
            "kappa_error": err[1],
            "kappa_rel_error": rel,
            "solves": model.stats.solves,
            "newton_iterations": model.stats.newton_iterations,
            "t_final": t,
        }
    )
    return out


def _project(problem, theta, iters=4):
    """Return ``theta`` moved back onto the constraints by minimum-norm Gauss-Newton steps."""
    from rodsim.constraints import stack

    for _ in range(iters):
        c, a, _ = stack(problem.constraints, theta, None)
        theta = theta - a.T @ np.linalg.solve(a @ a.T, c)
    return theta


SNAP_KICK = 0.01
"""Kick along the unstable mode, per angle (rad): small, so that the descent from the fold
stays in the basin the quasi-static dynamics actually reaches."""


def _snap(problem, kappa0, eq_lo, v):
    """New stable state after a snap at natural curvature ``kappa0``.

    The state leaves along the unstable mode ``v`` in the direction in which the energy
    decreases (compared after projecting ``theta_lo +/- delta v`` back onto the constraints;
    at a fold the cubic term decides, at a symmetric bifurcation both sides are equivalent),
    then the energy is minimised with the constraints and the result must be stable with a
    lower energy.  A larger kick, then the other direction, are tried if that fails.
    """
    rod = problem.rod
    delta = 1e-3 * np.sqrt(v.size)
    energies = []
    for sign in (+1.0, -1.0):
        th = _project(problem, eq_lo.theta + sign * delta * v)
        energies.append(rodmod_energy(rod, th, kappa0))
    order = (+1.0, -1.0) if energies[0] <= energies[1] else (-1.0, +1.0)
    # small kick first (stays in the basin the dynamics reaches); a 10x kick if the descent
    # from the small one crawls out of the fold's ghost without converging
    for sign in order:
        for kick in (SNAP_KICK, 10 * SNAP_KICK):
            th0 = eq_lo.theta + sign * kick * np.sqrt(v.size) * v
            res = solve_equilibrium(
                problem,
                kappa0,
                th0,
                eq_lo.multipliers,
                check_stability=True,
                max_escapes=5,
                maxiter=500,
            )
            if res.success and res.stable and res.energy < eq_lo.energy:
                return res
    return None


def _classify(events, t, t_end, rate, steady_tol, status, reason) -> dict:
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
    if status != "ok":
        return {**base, "regime": "other"}
    steady = rate < steady_tol
    if n == 0:
        if steady:
            return {**base, "regime": "static"}
        return {**base, "regime": "other", "reason": "no snap and no steady state by t_end"}
    if steady and n == 1:
        return {**base, "regime": "single-snap"}
    times = np.array([e["t"] for e in events])
    dirs = [e["direction"] for e in events]
    if n >= 4 and all(dirs[i] != dirs[i + 1] for i in range(1, n - 1)):
        periods = times[3:] - times[1:-2]  # same-direction snaps, first snap dropped
        periods = periods[-6:]
        mean = float(np.mean(periods))
        std = float(np.std(periods))
        recent = (t - times[-1]) < 2.0 * mean
        if len(periods) >= 1 and std <= 0.05 * mean and recent:
            return {
                **base,
                "regime": "periodic",
                "period": mean,
                "period_std": std,
                "cycles": int(len(periods)),
            }
    if steady:
        return {**base, "regime": "other", "reason": f"{n} snaps, then steady"}
    return {**base, "regime": "other", "reason": f"{n} snaps, not periodic by t_end"}
