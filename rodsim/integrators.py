"""Time integrators for the natural curvature, registered by name.

The reduced ODE is ``d kappa0/dt = -kappa0 + T(t, theta*(kappa0))`` (supplement eq. 35; time
in units of ``tau``), evaluated by a :class:`rodsim.dynamics.QuasiStatic` model (one equilibrium
solve per evaluation).  ``T`` is frozen over a stage in each scheme below.

* ``euler`` -- explicit forward Euler (the supplement's scheme), order 1:
  ``k <- k + dt (T - k)``.  Stable only for ``dt < 2`` (amplification ``|1 - dt|``).
* ``exponential`` -- exponential Euler, exact for a target frozen over the step, order 1,
  stable for any ``dt``: ``k <- e^{-dt} k + (1 - e^{-dt}) T``.
* ``rk23`` -- Bogacki-Shampine 3(2) embedded pair (Bogacki & Shampine, Appl. Math. Lett. 2,
  1989), FSAL, three solves per step, with error control on
  ``|err_i| / (atol + rtol max(|k_i|, |k_i^new|))`` (RMS norm, as scipy's ``solve_ivp``) and
  step rejection.  Design order 3.  ``adaptive=False`` runs it at a fixed step (for order
  checks).

Every run records steps taken, rejected steps, equilibrium solves and Newton iterations.
Breakpoints (light switched on/off) are stepped onto exactly.  Events: functions
``g(t, kappa0, eq)`` whose sign changes are located in time by Brent's method on the length of
a re-taken step (the scheme's own solution inside the step), like ``solve_ivp`` events; a
``terminal`` event stops the run there.  A state that is non-finite or exceeds ``kappa_bound``
ends the run with status ``unstable`` and a reason -- never NaN in the output.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from rodsim.dynamics import QuasiStatic

__all__ = ["INTEGRATORS", "Event", "IntegrationResult", "integrate"]


@dataclass(frozen=True)
class MethodInfo:
    name: str
    order: int
    adaptive: bool
    solves_per_step: int
    description: str


INTEGRATORS: dict[str, MethodInfo] = {
    "euler": MethodInfo("euler", 1, False, 1, "explicit forward Euler (supplement)"),
    "exponential": MethodInfo("exponential", 1, False, 1, "exponential Euler, any dt"),
    "rk23": MethodInfo("rk23", 3, True, 3, "Bogacki-Shampine 3(2), error controlled"),
}


@dataclass
class Event:
    """An event function ``g(t, kappa0, eq) -> float`` (zero crossing located in time)."""

    fun: Callable
    terminal: bool = False
    direction: int = 0  # +1: only upward crossings, -1: only downward, 0: both
    name: str = "event"


@dataclass
class EventRecord:
    t: float
    name: str
    kappa0: np.ndarray = field(repr=False)
    eq: object = field(repr=False)
    value_before: float = 0.0


@dataclass
class IntegrationResult:
    status: str
    message: str
    t: float
    kappa0: np.ndarray = field(repr=False)
    eq: object = field(repr=False)
    steps: int = 0
    rejected: int = 0
    solves: int = 0
    newton_iterations: int = 0
    events: list = field(default_factory=list)
    error_estimate: float = 0.0  # max over the run of the global kappa0 error estimate (1/L)
    error_state: float = 0.0  # the estimate at the end (to continue it in a later call)
    next_step: float = np.inf  # adaptive methods: the step the controller would take next

    @property
    def success(self) -> bool:
        return self.status in ("completed", "event", "stopped")


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def integrate(
    model: QuasiStatic,
    kappa0: np.ndarray,
    t0: float,
    t_end: float,
    *,
    method: str = "exponential",
    dt: float = 0.05,
    rtol: float = 1e-4,
    atol: float = 1e-6,
    adaptive: bool = True,
    dt_min: float = 1e-10,
    dt_max: float = np.inf,
    breakpoints: Sequence[float] = (),
    events: Sequence[Event] = (),
    event_xtol: float = 1e-9,
    on_step: Callable | None = None,
    max_steps: int = 10_000_000,
    kappa_bound: float = 1e6,
    eq0=None,
    warm_start=None,
    error0: float = 0.0,
    retry_failures: bool = True,
) -> IntegrationResult:
    """Integrate ``kappa0`` from ``t0`` to ``t_end``.

    Parameters
    ----------
    model : QuasiStatic
    kappa0 : ndarray
        Initial natural curvature at the joints (1/L).
    t0, t_end : float
        Time span (tau).
    method : {"euler", "exponential", "rk23"}
    dt : float
        Step (fixed methods) or first step (adaptive).
    rtol, atol : float
        Tolerances of the adaptive method.
    adaptive : bool
        False runs ``rk23`` at the fixed step ``dt``.
    breakpoints : sequence of float
        Times to step onto exactly (discontinuities of the target).
    events : sequence of Event
    on_step : callable ``on_step(t, kappa0, eq) -> str | None``
        Called at every accepted state, the initial one included.  A returned string ends
        the run there with status ``stopped`` and that string as the message (the caller
        has seen enough, e.g. a ring that tumbles).
    kappa_bound : float
        ``max |kappa0|`` beyond which the run is declared unstable.
    eq0 : EquilibriumResult, optional
        Equilibrium at ``(t0, kappa0)`` if already known.
    warm_start : (kappa0, EquilibriumResult), optional
        State to warm start the first solves from instead of ``(kappa0, eq0)`` (a nearer
        state on the same branch, e.g. while bracketing a snap).
    error0 : float
        Global error estimate carried in from an earlier call (see below).
    retry_failures : bool
        Adaptive methods: retry a step whose equilibrium solve failed with a quarter of the
        step (down to ``dt_min``).  False ends the run at the first failure (a probe that
        only asks whether the branch reaches ``t_end``, e.g. the snap bisection).

    Returns
    -------
    IntegrationResult
        With ``error_estimate``: an a posteriori estimate of the global error in ``kappa0``
        (max norm, 1/L), for every method.  Each accepted step's local error ``l_n`` is
        estimated from quantities the step computed anyway -- ``h/2 |f_{n+1} - f_n|`` for
        forward Euler (the Heun correction), ``phi(h) |T_{n+1} - T_n|`` with
        ``phi(h) = (h - 1 + e^{-h}) / h`` for exponential Euler (the first neglected term
        for a target varying linearly over the step; Hochbruck & Ostermann, Acta Numerica
        19, 2010), the embedded difference for ``rk23`` -- and propagated by the relaxation,
        ``E_{n+1} = e^{-h} E_n + l_n``.  It measures the truncation error of ``kappa0``
        along the computed branch; a snap located by the scenes' bisection adds none.
    """
    if method not in INTEGRATORS:
        raise ValueError(f"unknown integrator {method!r}: expected one of {sorted(INTEGRATORS)}")
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    info = INTEGRATORS[method]
    adaptive = adaptive and info.adaptive
    stats0 = (model.stats.solves, model.stats.newton_iterations)
    t = float(t0)
    y = np.array(kappa0, dtype=float)
    bps = sorted(b for b in breakpoints if t0 < b < t_end)

    err_acc = [float(error0), float(error0)]  # [current E, max E]
    h = min(dt, dt_max)
    # largest step the equilibrium solves are known to survive: set by a failed solve and
    # relaxed by 25% per accepted step, so that the error control does not grow the step
    # straight back into the failure (each failure costs up to three solves)
    h_limit = np.inf

    def finish(status, message, t_, y_, eq_, steps, rejected, evs):
        return IntegrationResult(
            next_step=min(h, h_limit) if adaptive else dt,
            error_estimate=err_acc[1],
            error_state=err_acc[0],
            status=status,
            message=message,
            t=t_,
            kappa0=y_,
            eq=eq_,
            steps=steps,
            rejected=rejected,
            solves=model.stats.solves - stats0[0],
            newton_iterations=model.stats.newton_iterations - stats0[1],
            events=evs,
        )

    if eq0 is None:
        f, eq = model.rhs(t, y)
    else:
        eq = eq0
        f = model.target(t, y, eq) - y
    if f is None:
        return finish("equilibrium-failed", f"t={t:.6g}: {eq.message}", t, y, eq, 0, 0, [])
    model.accept(*(warm_start if warm_start is not None else (y, eq)))
    if on_step is not None:
        on_step(t, y, eq)
    ev_values = [ev.fun(t, y, eq) for ev in events]
    records: list[EventRecord] = []
    steps = rejected = 0

    def one_step(t_, y_, f_, h_, left_limit):
        """One step; returns ((y_new, f_new, eq_new, err_norm, local_error), None) or a failure."""
        t_new = t_ + h_
        t_eval = np.nextafter(t_new, -np.inf) if left_limit else t_new
        if method == "euler":
            y_new = y_ + h_ * f_
        elif method == "exponential":
            e = np.exp(-h_)
            y_new = e * y_ + (1.0 - e) * (f_ + y_)
        else:
            k1 = f_
            k2, eq2 = model.rhs(t_ + 0.5 * h_, y_ + 0.5 * h_ * k1)
            if k2 is None:
                return None, eq2
            k3, eq3 = model.rhs(t_ + 0.75 * h_, y_ + 0.75 * h_ * k2)
            if k3 is None:
                return None, eq3
            y_new = y_ + h_ * (2.0 / 9.0 * k1 + 1.0 / 3.0 * k2 + 4.0 / 9.0 * k3)
        if not np.all(np.isfinite(y_new)) or np.max(np.abs(y_new)) > kappa_bound:
            return "unstable", y_new
        f_new, eq_new = model.rhs(t_eval, y_new)
        if f_new is None:
            return None, eq_new
        err = 0.0
        if method == "rk23":
            e = h_ * (-5.0 / 72.0 * k1 + 1.0 / 12.0 * k2 + 1.0 / 9.0 * k3 - 1.0 / 8.0 * f_new)
            scale = atol + rtol * np.maximum(np.abs(y_), np.abs(y_new))
            err = _rms(e / scale)
            local = float(np.max(np.abs(e)))
        elif method == "euler":
            local = 0.5 * h_ * float(np.max(np.abs(f_new - f_)))
        else:  # exponential: T = f + y
            phi = (h_ - 1.0 + np.exp(-h_)) / h_
            local = phi * float(np.max(np.abs((f_new + y_new) - (f_ + y_))))
        if left_limit:
            f_new = model.target(t_new, y_new, eq_new) - y_new
        return (y_new, f_new, eq_new, err, local), None

    while t < t_end:
        if steps >= max_steps:
            return finish(
                "max-steps",
                f"stopped after {steps} steps at t={t:.6g}",
                t,
                y,
                eq,
                steps,
                rejected,
                records,
            )
        next_stop = bps[0] if bps else t_end
        h_eff = min(h, next_stop - t)
        on_break = h_eff >= next_stop - t - 1e-14 * max(1.0, abs(t))
        if on_break:
            h_eff = next_stop - t
        out, aux = one_step(t, y, f, h_eff, left_limit=on_break and next_stop != t_end)
        if out == "unstable":
            why = f"max |kappa0| exceeded {kappa_bound:g} at t={t + h_eff:.6g}"
            if method == "euler" and h_eff >= 2.0:
                why += f"; forward Euler is unstable for dt >= 2 tau (dt={h_eff:g})"
            return finish("unstable", why, t, y, eq, steps, rejected, records)
        if out is None:
            if adaptive and retry_failures and h_eff > dt_min:
                rejected += 1
                h = 0.25 * h_eff
                h_limit = 0.5 * h_eff
                continue
            return finish(
                "equilibrium-failed",
                f"t={t + h_eff:.6g}: {aux.message}",
                t,
                y,
                eq,
                steps,
                rejected,
                records,
            )
        y_new, f_new, eq_new, err, local = out
        if adaptive:
            if err > 1.0:
                rejected += 1
                h = max(dt_min, h_eff * max(0.2, 0.9 * err ** (-1.0 / 3.0)))
                if h_eff <= dt_min:
                    return finish(
                        "step-too-small",
                        f"step below {dt_min:g} at t={t:.6g}",
                        t,
                        y,
                        eq,
                        steps,
                        rejected,
                        records,
                    )
                continue
            grow = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err ** (-1.0 / 3.0)))
            h = min(dt_max, h_eff * grow, h_limit) if not on_break else max(h, h_eff)
            h_limit *= 1.25
        t_new = next_stop if on_break else t + h_eff
        # events: sign changes between t and t_new, located before accepting
        new_values = [ev.fun(t_new, y_new, eq_new) for ev in events]
        hit = None
        for i, ev in enumerate(events):
            a, b = ev_values[i], new_values[i]
            if not (np.isfinite(a) and np.isfinite(b)) or a == 0 or np.sign(a) == np.sign(b):
                continue
            if ev.direction and np.sign(b - a) != ev.direction:
                continue

            def g(tau, ev=ev, t=t, y=y, f=f, v0=a):
                if tau <= 0:
                    return v0
                o, _ = one_step(t, y, f, tau, left_limit=False)
                if o is None or isinstance(o, str):
                    return np.nan
                return ev.fun(t + tau, o[0], o[2])

            try:
                tau = brentq(g, 0.0, t_new - t, xtol=event_xtol, rtol=4 * np.finfo(float).eps)
            except ValueError:
                tau = t_new - t
            if hit is None or tau < hit[0]:
                hit = (tau, i)
        if hit is not None:
            tau, i = hit
            o, _ = (
                one_step(t, y, f, tau, left_limit=False)
                if tau > 0
                else ((y, f, eq, 0.0, 0.0), None)
            )
            if o is not None and not isinstance(o, str):
                ye, fe, eqe, _, le = o
                rec = EventRecord(t + tau, events[i].name, ye, eqe, ev_values[i])
                records.append(rec)
                if events[i].terminal:
                    steps += 1
                    err_acc[0] = np.exp(-tau) * err_acc[0] + le
                    err_acc[1] = max(err_acc[1], err_acc[0])
                    model.accept(ye, eqe)
                    if on_step is not None:
                        on_step(t + tau, ye, eqe)
                    return finish(
                        "event",
                        f"{events[i].name} at t={t + tau:.9g}",
                        t + tau,
                        ye,
                        eqe,
                        steps,
                        rejected,
                        records,
                    )
        steps += 1
        err_acc[0] = np.exp(-(t_new - t)) * err_acc[0] + local
        err_acc[1] = max(err_acc[1], err_acc[0])
        model.stats.time_error = err_acc[0]
        t, y, f, eq = t_new, y_new, f_new, eq_new
        model.accept(y, eq)
        ev_values = new_values
        if bps and on_break and t >= bps[0]:
            bps.pop(0)
        if on_step is not None:
            why = on_step(t, y, eq)
            if why:
                return finish("stopped", why, t, y, eq, steps, rejected, records)
    return finish("completed", f"reached t_end={t_end:g}", t, y, eq, steps, rejected, records)
