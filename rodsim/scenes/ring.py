"""Scene: the closed ring (supplement, section A.1) -- static part.

The ring of ``N - 1`` distinct segments freezes segment 1 at angle 0 and imposes closure
``x_N = x_1`` (:meth:`rodsim.rod.Rod.ring`, :func:`rodsim.constraints.closure`).  It is
initialised as a circle: ``theta^i = (i - 1) h / R`` with ``R = L / (2 pi)``, which closes
exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline

from rodsim import rod as rodmod
from rodsim.accuracy import kappa_verdict
from rodsim.constraints import closure
from rodsim.dynamics import QuasiStatic, light_target
from rodsim.equilibrium import EquilibriumProblem, solve_equilibrium
from rodsim.integrators import integrate
from rodsim.records import shape_records
from rodsim.rod import Rod

__all__ = ["ring_problem", "circle_angles"]


def ring_problem(n_nodes: int, length: float = 1.0, stiffness: float = 1.0) -> EquilibriumProblem:
    """Ring rod with its closure constraint."""
    rod = Rod.ring(n_nodes, length, stiffness)
    return EquilibriumProblem(rod, (closure(rod),))


def circle_angles(rod: Rod) -> np.ndarray:
    """Free angles of the circle of perimeter ``L`` (segment 1 horizontal)."""
    radius = rod.length / (2 * np.pi)
    i = np.arange(1, rod.n_free + 1)
    return i * rod.h / radius


# ---------------------------------------------------------------------------- rolling
"""Rolling on flat ground (supplement A.1, with a continuous contact point).

Pose.  The shape comes from the equilibrium in the material frame (segment 1 at angle 0).  It
rests on the ground at the point ``p(s_c)`` of the curve that lies directly below the centre of
mass ``c`` (uniform line density) at a *local minimum* of the distance ``|p(s) - c|``: the
stationarity ``p'(s_c) . (p(s_c) - c) = 0`` says the ground (tangent at ``s_c``) is normal to
``c - p``, and the minimum makes that rest point stable (gravity only selects the orientation).
The lab pose rotates ``c - p(s_c)`` to vertical and puts ``p(s_c)`` at ``(X, 0)``.

``contact="continuous"`` (default) finds ``s_c`` between nodes, by Newton's method on the
stationarity condition for a periodic cubic spline through the nodes, started from the previous
contact.  ``contact="node-shift"`` is the supplement's scheme: the contact is the node nearest to
the centre of mass, so it moves in steps of ``h``.

Rolling without slip: the distance travelled is the arc length rolled over,
``X(t) = s_c(t) - s_c(t_0)`` (unwrapped), from the time ``t_0`` when the ring stops being
round (before, a circle rests anywhere).  The ring is traversed counter-clockwise, so an
increasing ``s_c`` rolls it toward ``+e1``.
"""


def centre_of_mass(x: np.ndarray) -> np.ndarray:
    """Centre of mass of a closed polygon of equal segments (nodes ``x``, last = first)."""
    return 0.5 * (x[:-1] + x[1:]).mean(axis=0)


class Contact(NamedTuple):
    """Result of :func:`find_contact`."""

    s: float  # contact arc length in [0, L)
    point: np.ndarray  # material-frame contact point p(s_c)
    com: np.ndarray  # material-frame centre of mass
    ok: bool  # a local minimum of |p(s) - c| was found
    jumped: bool  # the minimum tracked from the guess had vanished: the contact jumped


ROUND_TOL = 1e-3
"""Relative spread of the radius below which the ring counts as round (contact neutral)."""

TUMBLE_JUMPS = 10
"""A ring whose contact jumped this often within one steady-state window is tumbling: the run
stops there (an adaptive step would otherwise crawl through the discontinuities)."""

NODE_SHIFT_JUMP = 3
"""node-shift: a walk of more than this many nodes in one call counts as a jump."""


def find_contact(
    rod: Rod, theta: np.ndarray, s_guess: float, method: str = "continuous"
) -> Contact:
    """Contact arc length ``s_c`` in ``[0, L)`` and the material-frame contact point and COM.

    The contact follows the local minimum of ``|p(s) - c|`` tracked from ``s_guess`` (the
    previous contact).  If that minimum has vanished -- Newton from the guess leaves the
    convex basin -- the ring rolls downhill to the nearest other minimum and ``jumped`` is
    True: a finite roll in no time, the ring's analogue of a snap, which the quasi-static
    model cannot resolve (the ring tumbles, or the step is too coarse to follow a fast roll).
    ``ok`` is False when no local minimum was found at all.
    """
    L = rod.length
    x = rodmod.positions(rod, theta)
    x[-1] = x[0]
    c = centre_of_mass(x)
    s_nodes = np.arange(rod.n_nodes) * rod.h
    r2_nodes = np.sum((x[:-1] - c) ** 2, axis=1)
    if method == "node-shift":
        n = rod.n_nodes - 1
        # walk downhill from the previous contact node (local minimum of the node distance)
        i, walked = _downhill(r2_nodes, int(round(s_guess / rod.h)) % n)
        return Contact(s_nodes[i], x[i], c, True, walked > NODE_SHIFT_JUMP)
    spl = CubicSpline(s_nodes, x, bc_type="periodic")
    d1, d2 = spl.derivative(1), spl.derivative(2)
    ref = _circle_spline(rod.n_nodes, L)

    def newton(s):
        for _ in range(40):
            p, dp, ddp = spl(s), d1(s), d2(s)
            # stationarity of |p - c|^2 / 2 minus the same quantity for the spline of the
            # undeformed polygon: its O(h^4) wiggle between nodes is not a property of the
            # shape, and on a nearly round ring it would pick the contact (node to node)
            g0, gp0 = _wiggle(ref, s)
            g = dp @ (p - c) - g0
            if abs(g) <= 1e-14 * L * L:
                return s, True  # stationary (a circle is neutral everywhere: keep the guess)
            gp = ddp @ (p - c) + dp @ dp - gp0
            if gp <= 1e-12:
                return s, False  # not a minimum of the distance here
            step = float(np.clip(g / gp, -2 * rod.h, 2 * rod.h))
            s = (s - step) % L
            if abs(step) < 1e-13 * L:
                return s, True
        return s, False

    s, ok = newton(s_guess % L)
    jumped = False
    if not ok:
        # the tracked minimum vanished: roll downhill (node distances) from the guess
        i, _ = _downhill(r2_nodes, int(round(s_guess / rod.h)) % (rod.n_nodes - 1))
        s, ok = newton(s_nodes[i])
        jumped = True
    return Contact(s, spl(s), c, ok, jumped)


def _downhill(r2_nodes: np.ndarray, i: int) -> tuple[int, int]:
    """Walk from node ``i`` to the local minimum of ``r2_nodes`` downhill of it (periodic).

    Returns the node and the number of nodes walked.
    """
    n = r2_nodes.size
    walked = 0
    for _ in range(n):
        nxt = min(((i - 1) % n, (i + 1) % n), key=lambda j: r2_nodes[j])
        if r2_nodes[nxt] >= r2_nodes[i]:
            break
        i = nxt
        walked += 1
    return i, walked


@lru_cache(maxsize=16)
def _circle_spline(n_nodes: int, length: float):
    """Periodic spline through the nodes of the undeformed ring (a regular polygon)."""
    rod = Rod.ring(n_nodes, length)
    x = rodmod.positions(rod, circle_angles(rod))
    x[-1] = x[0]
    spl = CubicSpline(np.arange(n_nodes) * rod.h, x, bc_type="periodic")
    return spl, spl.derivative(1), spl.derivative(2), centre_of_mass(x)


def _wiggle(ref, s: float) -> tuple[float, float]:
    """``d/ds`` and ``d^2/ds^2`` of ``|p0(s) - c0|^2 / 2`` for the undeformed ring's spline."""
    spl, d1, d2, c0 = ref
    p, dp, ddp = spl(s), d1(s), d2(s)
    return float(dp @ (p - c0)), float(ddp @ (p - c0) + dp @ dp)


def _roundness(rod: Rod, theta: np.ndarray) -> float:
    """Relative spread of the node distances to the centre of mass (0 for a circle)."""
    x = rodmod.positions(rod, theta)
    r = np.linalg.norm(x[:-1] - centre_of_mass(x), axis=1)
    return float((r.max() - r.min()) / r.mean())


def lab_pose(rod: Rod, theta: np.ndarray, s_c: float, p: np.ndarray, c: np.ndarray, X: float):
    """Lab-frame node positions and tangents, resting on ``(X, 0)`` below the COM."""
    d = c - p
    alpha = 0.5 * np.pi - np.arctan2(d[1], d[0])
    ca, sa = np.cos(alpha), np.sin(alpha)
    rot = np.array([[ca, -sa], [sa, ca]])
    x = rodmod.positions(rod, theta)
    lab = (x - p) @ rot.T + np.array([X, 0.0])
    return lab, rodmod.node_tangents(rod, theta) + alpha, alpha


@dataclass
class RingRun:
    timeseries: list = field(default_factory=list)
    shapes: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def simulate_ring(
    n_nodes: int,
    light,
    *,
    t_end: float,
    dt: float,
    integrator: str = "exponential",
    contact: str = "continuous",
    program=None,
    length: float = 1.0,
    stiffness: float = 1.0,
    window: float = 5.0,
    steady_rtol: float = 1e-2,
    shape_every: float = 0.0,
    rtol: float = 1e-5,
    atol: float = 1e-7,
    tolerance: float = 0.05,
    max_steps: int = 10_000_000,
    progress=None,
) -> RingRun:
    """Simulate the ring rolling under ``light`` (or a prescribed ``program(s, t)``).

    Steady state: the mean velocity over the last ``window`` tau and over the window before it
    differ by at most ``steady_rtol`` times the velocity (absolute floor ``1e-9 L/tau``); the
    steady velocity is the last window's mean and its error estimate the difference.
    ``summary`` also carries ``kappa_rel_error``, the a posteriori time-step error estimate
    of kappa0 (:func:`rodsim.integrators.integrate`); above ``tolerance`` the status is
    ``inaccurate`` (:func:`rodsim.accuracy.kappa_verdict`).  Contact jumps (the tracked
    resting minimum vanished) are counted; late ones make the regime ``tumbling``.
    """
    if contact not in ("continuous", "node-shift"):
        raise ValueError(f"contact must be 'continuous' or 'node-shift', got {contact!r}")
    prob = ring_problem(n_nodes, length, stiffness)
    rod = prob.rod
    k0 = np.zeros(rod.n_joints)
    if program is not None:
        from rodsim.prescribed import discretize

        k0 = discretize(program, rod, 0.0)
    eq = solve_equilibrium(prob, k0, circle_angles(rod))
    out = RingRun()
    if not eq.success:
        out.summary = {"status": "failed", "reason": eq.message, "steady": False}
        return out
    state = {"s_c": 0.0, "X": 0.0, "tumbled": False, "settled": False}
    state["s_c"] = find_contact(rod, eq.theta, 0.0, contact).s
    jumps: list[float] = []  # times of contact jumps (accepted steps) on a deformed ring
    round_jumps: list[float] = []  # ... and on a nearly round one

    def frame(theta):
        s, pp, cc, ok, _ = find_contact(rod, theta, state["s_c"], contact)
        lab, tang, _ = lab_pose(rod, theta, s, pp, cc, state["X"])
        return lab, tang

    target = light_target(rod, light, frame=frame) if light is not None else None
    model = QuasiStatic(
        prob,
        target or (lambda t, k, e: k),
        eq.theta,
        eq.multipliers,
        k0,
        solver_options={"mode": "newton"},
    )
    next_shape = [0.0]

    def on_step(t, k, e):
        s, pp, cc, ok, jumped = find_contact(rod, e.theta, state["s_c"], contact)
        round_now = _roundness(rod, e.theta) <= ROUND_TOL
        if jumped and t > 0:
            # on a nearly round ring the contact is ill-defined: its jumps are not tumbles
            (round_jumps if round_now else jumps).append(t)
        if not ok and not round_now:
            # a nearly circular ring is nearly neutral: the contact is then ill-defined at the
            # level of the spline's O(h^2) artefacts, which is harmless; a lost minimum on a
            # clearly deformed ring means it tumbles
            state["tumbled"] = True
        # the distance rolled counts from the moment the ring stops being round: before, its
        # rest point is undefined (a circle rests anywhere) and moving it is no rolling
        state["settled"] = state["settled"] or not round_now
        if state["settled"]:
            ds = ((s - state["s_c"] + 0.5 * rod.length) % rod.length) - 0.5 * rod.length
            state["X"] += ds
        state["s_c"] = s
        lab, tang, alpha = lab_pose(rod, e.theta, s, pp, cc, state["X"])
        com = centre_of_mass(lab)
        out.timeseries.append(
            {
                "t": t,
                "contact_s": s,
                "distance": state["X"],
                "com_x": com[0],
                "com_y": com[1],
                "energy": e.energy,
                "mean_kappa0": float(np.mean(k)),
                "max_kappa0": float(np.max(np.abs(k))),
                "kappa_error": model.stats.time_error,
            }
        )
        if t >= next_shape[0] - 1e-12:
            kn = np.interp(np.arange(rod.n_nodes) * rod.h, np.r_[0.0, rod.joint_s], np.r_[k[-1], k])
            out.shapes.extend(shape_records(t, rod.h, lab, tang, kn))
            next_shape[0] += shape_every if shape_every > 0 else np.inf
        if progress is not None:
            progress(t, t_end)
        recent = [tj for tj in jumps if tj > t - window]
        if len(recent) >= TUMBLE_JUMPS:
            return f"stopped at t={t:.4g}: tumbling ({len(recent)} contact jumps in {window:g} tau)"
        return None

    err_est = {"kappa_error": 0.0, "kappa_rel_error": 0.0}  # prescribed: no time error
    if program is not None:
        from rodsim.prescribed import discretize

        t = 0.0
        on_step(t, k0, eq)
        nsteps = int(np.ceil(t_end / dt))
        res_status, msg = "completed", ""
        for j in range(1, nsteps + 1):
            t = min(t_end, j * dt)
            k = discretize(program, rod, t)
            e = model.equilibrium(k)
            if not e.success:
                res_status, msg = "equilibrium-failed", f"t={t:.6g}: {e.message}"
                break
            model.accept(k, e)
            why = on_step(t, k, e)
            if why:
                res_status, msg = "stopped", why
                break
    else:
        res = integrate(
            model,
            k0,
            0.0,
            t_end,
            method=integrator,
            dt=dt,
            rtol=rtol,
            atol=atol,
            breakpoints=light.breakpoints(),
            on_step=on_step,
            eq0=eq,
            max_steps=max_steps,
        )
        res_status, msg = res.status, res.message
        # the steady velocity depends on the last two windows: the estimate there (an early
        # contact jump of the nearly round ring would otherwise dominate the max)
        t_last = out.timeseries[-1]["t"]
        late = [r for r in out.timeseries if r["t"] >= t_last - 2 * window] or out.timeseries
        kerr = max(r["kappa_error"] for r in late)
        kscale = max(r["max_kappa0"] for r in late)
        err_est = {
            "kappa_error": kerr,
            "kappa_rel_error": kerr / kscale if kscale > 0 else 0.0,
        }
    out.summary = _steady_summary(
        out.timeseries, window, steady_rtol, res_status, msg, state["tumbled"], jumps, round_jumps
    )
    out.summary.update(err_est)
    verdict = (
        kappa_verdict(
            err_est["kappa_rel_error"],
            tolerance,
            {"integrator": integrator, "dt": dt, "rtol": rtol},
        )
        if program is None
        else None
    )
    if (
        verdict is not None
        and out.summary["status"] == "ok"
        and out.summary["regime"] != "tumbling"
    ):
        status, reason = verdict
        t_last = out.timeseries[-1]["t"]
        late = [tj for tj in round_jumps if tj > t_last - 2 * window]
        if late:
            reason += (
                f"; the contact of the nearly round ring jumped {len(late)} times in the last "
                f"{2 * window:g} tau: quasi-static rolling may not exist here"
            )
        out.summary["status"], out.summary["reason"] = status, reason
    out.summary.update(
        {
            "contact_jumps": len(jumps) + len(round_jumps),
            "solves": model.stats.solves,
            "newton_iterations": model.stats.newton_iterations,
        }
    )
    return out


def _steady_summary(ts, window, rtol, status, msg, tumbled, jumps=(), round_jumps=()) -> dict:
    """Steady-velocity criterion and the ring's regime.

    ``regime``: ``rolling`` (steady, moving), ``resting`` (steady, ``|v| <= 1e-9``),
    ``tumbling`` (the resting contact was lost, or it jumped during the last two windows:
    no quasi-static rolling), ``not-steady`` (velocity still changing, or the contact of a
    nearly round ring jumped during the last two windows, so that it is ill-defined) or ``-``
    (the run did not complete).  A contact that jumped while the velocity was measured never
    gives ``rolling``.
    """
    t = np.array([r["t"] for r in ts])
    X = np.array([r["distance"] for r in ts])
    base = {
        "status": "ok" if status in ("completed", "stopped") else status,
        "reason": msg,
        "regime": "-",
        "steady": False,
        "steady_velocity": float("nan"),
        "window_change": float("nan"),
        "time_to_steady": float("nan"),
        "direction": 0,
    }
    if status == "stopped":
        return {**base, "regime": "tumbling"}
    if status != "completed":
        return base
    if tumbled:
        return {
            **base,
            "regime": "tumbling",
            "reason": "lost the resting contact (the ring tumbles)",
        }
    late = [tj for tj in jumps if tj > t[-1] - 2 * window]
    if late:
        return {
            **base,
            "regime": "tumbling",
            "reason": (
                f"the resting contact jumped {len(late)} times in the last {2 * window:g} tau "
                f"(first at t={late[0]:.4g}): no quasi-static rolling (it tumbles, or dt is too "
                "coarse to follow the roll)"
            ),
        }
    if t[-1] < 2 * window:
        return {**base, "reason": f"t_end < 2 windows ({2 * window:g} tau)"}
    late_round = [tj for tj in round_jumps if tj > t[-1] - 2 * window]
    if late_round:
        return {
            **base,
            "regime": "not-steady",
            "reason": (
                f"the contact of the nearly round ring jumped {len(late_round)} times in the "
                f"last {2 * window:g} tau: its resting point is ill-defined, no steady rolling"
            ),
        }

    def mean_v(a, b):
        return (np.interp(b, t, X) - np.interp(a, t, X)) / (b - a)

    v1 = mean_v(t[-1] - window, t[-1])
    v0 = mean_v(t[-1] - 2 * window, t[-1] - window)
    err = abs(v1 - v0)
    steady = err <= max(rtol * abs(v1), 1e-9)
    out = {
        **base,
        "steady_velocity": float(v1) if steady else float("nan"),
        "window_change": float(err),
        "steady": bool(steady),
        "direction": int(np.sign(v1)) if steady and abs(v1) > 1e-9 else 0,
    }
    if not steady:
        out["regime"] = "not-steady"
        out["reason"] = f"velocity still changing: |dv| = {err:.3g} over {window:g} tau"
        return out
    out["regime"] = "rolling" if abs(v1) > 1e-9 else "resting"
    # time to steady: first time after which the 1-tau running velocity stays within 1%
    w = min(1.0, window)
    tt = t[t >= t[0] + w]
    vr = np.array([mean_v(s - w, s) for s in tt])
    bad = np.nonzero(np.abs(vr - v1) > max(0.01 * abs(v1), 1e-9))[0]
    out["time_to_steady"] = (
        float(tt[bad[-1] + 1])
        if len(bad) and bad[-1] + 1 < len(tt)
        else (float(tt[0]) if not len(bad) else float("nan"))
    )
    return out


# ---------------------------------------------------------------------------- linear theory
def _light_modes(n: int = 8192):
    psi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.fft.fft(np.minimum(0.0, np.cos(psi))) / n


def linear_theory_velocity(theta_I: float, length: float = 1.0, modes: int = 400) -> float:
    """Small-Lambda steady rolling velocity (L/tau) of the ring, outer face, local shadowing.

    Lab angle ``psi`` counter-clockwise from the contact; rolling toward ``+e1`` at angular
    speed ``omega`` moves material as ``d psi/dt = -omega``, so the lab-steady natural
    curvature obeys ``-omega kappa0' + kappa0 = Lambda F(psi)``, ``F = min(0, cos(psi -
    theta_I))``.  An inextensible ring takes the curvature change ``kappa0_m`` for Fourier modes
    ``m >= 2`` (``m = 0, 1`` leave it circular), i.e. ``w_m = R^2 kappa0_m / (m^2 - 1)``, and
    rests where ``w'(0) = 0``:
    ``sum_{m>=2} m/(m^2-1) Im[F0_m e^{-i m theta_I} / (1 - i m omega)] = 0`` (Lambda drops
    out).  Returns ``omega R`` (0 at ``theta_I = 0``).
    """
    from scipy.optimize import brentq

    if theta_I == 0.0:
        return 0.0
    f0 = _light_modes()
    m = np.arange(2, modes)

    def g(om):
        cm = f0[m] * np.exp(-1j * m * theta_I) / (1 - 1j * m * om)
        return float(np.sum(m / (m**2 - 1) * cm.imag))

    grid = np.linspace(-5, 5, 1001)
    vals = np.array([g(o) for o in grid])
    idx = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    if len(idx) == 0:
        return float("nan")
    roots = [brentq(g, grid[i], grid[i + 1]) for i in idx]
    root = min(roots, key=abs)
    return root * length / (2 * np.pi)


def steady_profile(
    psi: np.ndarray, theta_I: float, velocity: float, length: float = 1.0, modes: int = 400
) -> np.ndarray:
    """Analytic lab-steady ``kappa0 / Lambda`` around a near-circular ring rolling at ``velocity``.

    The periodic solution of ``-omega k' + k = F(psi)``: ``k = sum_m F_m e^{i m psi} / (1 - i m
    omega)`` with ``omega = 2 pi velocity / L``.
    """
    f0 = _light_modes()
    om = 2 * np.pi * velocity / length
    m = np.arange(-modes, modes + 1)
    cm = f0[m % f0.size] * np.exp(-1j * m * theta_I) / (1 - 1j * m * om)
    return np.real(np.exp(1j * np.outer(np.asarray(psi), m)) @ cm)
