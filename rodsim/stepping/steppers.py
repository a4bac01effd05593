"""Time steppers for the natural curvature, each defined once and registered by name.

The reduced ODE is ``d kappa0/dt = -kappa0 + T(t, theta*(kappa0))`` (supplement eq. 35; time
in units of ``tau``), evaluated by a :class:`rodsim.stepping.dynamics.QuasiStatic` model: one
equilibrium solve per evaluation.  A stepper attempts one step from a :class:`State` and
returns a :class:`Step`: its status, the end state, a **dense output** of ``kappa0`` over the
step, and the step's **local error** estimate, taken from quantities the step computed anyway.
It never changes the state it was given (the loop in :mod:`rodsim.stepping.timeloop` accepts steps).

* ``euler`` -- forward Euler, the supplement's scheme, order 1, ``k <- k + dt (T - k)``.  Its
  amplification is ``|1 - dt|``: unstable for ``dt >= 2`` (:attr:`Stepper.max_stable_step`).
  Local error ``dt/2 |f_{n+1} - f_n|`` (the Heun correction).
* ``exponential`` -- exponential Euler, exact for a target frozen over the step, order 1,
  stable for any step: ``k <- e^{-dt} k + (1 - e^{-dt}) T``.  Local error
  ``phi(dt) |T_{n+1} - T_n|`` with ``phi(dt) = (dt - 1 + e^{-dt}) / dt``, the first neglected term
  for a target varying linearly over the step (Hochbruck & Ostermann, Acta Numerica 19, 2010).
* ``rk23`` -- Bogacki-Shampine 3(2) (Appl. Math. Lett. 2, 1989), FSAL: three solves per step,
  error control on ``|err_i| / (atol + rtol max(|k_i|, |k_i^new|))`` (RMS norm, as scipy's
  ``solve_ivp``), dense output by the cubic Hermite-type interpolant of scipy's ``RK23``
  (``scipy.integrate._ivp.rk``), design order 3.  The step size is chosen by
  :class:`Controller`.
* ``program`` -- a prescribed ``kappa0(s, t)`` (:mod:`rodsim.mechanics.prescribed`): ``kappa0`` is
  given, so there is no time-step error; one solve per step.

Each scheme is its coefficients and two formulas (the step and its dense output), in the
spirit of Dedalus' timesteppers; the registry :data:`STEPPERS` is what configs name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rodsim.core import registry
from rodsim.core.status import StepStatus

__all__ = [
    "STEPPERS",
    "Controller",
    "State",
    "Step",
    "Stepper",
    "exponential_local_error",
    "make_stepper",
]


@dataclass
class State:
    """An accepted point of the trajectory: time, natural curvature, its rate, equilibrium."""

    t: float
    y: np.ndarray  # kappa0 at the joints (1/L)
    rate: np.ndarray | None  # d kappa0 / dt (None for a prescribed program)
    eq: object  # the EquilibriumResult at (t, y)


@dataclass
class Step:
    """The outcome of one attempted step of length ``dt`` from a state."""

    status: StepStatus
    dt: float
    end: State | None = None  # the state at t + dt (None if the step did not get there)
    dense: Callable[[float], np.ndarray] | None = None  # kappa0 at t + tau, 0 <= tau <= dt
    local_error: float = 0.0  # estimate of the step's local error (max norm, 1/L)
    err_norm: float = 0.0  # adaptive: the scaled error (the step is kept when <= 1)
    message: str = ""


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


class Stepper:
    """Base of the schemes: the model, the solve at a new ``kappa0``, the common checks.

    Parameters
    ----------
    model : QuasiStatic
        The right-hand side (one equilibrium solve per evaluation).
    kappa_bound : float
        ``max |kappa0|`` beyond which a step has diverged.
    rtol, atol : float
        Tolerances (adaptive schemes only).
    program : callable ``program(t) -> kappa0``
        The prescribed natural curvature (``program`` scheme only).
    """

    name = ""
    order = 1
    adaptive = False
    solves_per_step = 1
    max_stable_step = np.inf
    description = ""

    def __init__(self, model, kappa_bound: float = 1e6, rtol=1e-4, atol=1e-6, program=None):
        self.model = model
        self.kappa_bound = kappa_bound
        self.rtol, self.atol = rtol, atol
        self.program = program

    # ----------------------------------------------------------------- evaluations
    def rate(self, t: float, y: np.ndarray, eq) -> np.ndarray | None:
        """``d kappa0/dt = T(t, y, eq) - y`` at a solved point."""
        return self.model.target(t, y, eq) - y

    def start(self, t: float, y: np.ndarray, eq=None) -> State | None:
        """The state at ``(t, y)`` (solving for the equilibrium unless ``eq`` is given)."""
        if eq is None:
            eq = self.model.equilibrium(y)
            if not eq.success:
                return None
        return State(t, np.asarray(y, dtype=float), self.rate(t, y, eq), eq)

    def _solve(self, t: float, y: np.ndarray, left_limit: bool):
        """``(rate, eq)`` at a new point; the rate is the left limit at a breakpoint."""
        t_eval = np.nextafter(t, -np.inf) if left_limit else t
        return self.model.rhs(t_eval, y)

    def diverged(self, y: np.ndarray) -> bool:
        return not np.all(np.isfinite(y)) or float(np.max(np.abs(y))) > self.kappa_bound

    def _diverged_step(self, dt: float) -> Step:
        return Step(StepStatus.DIVERGED, dt, message=f"max |kappa0| exceeded {self.kappa_bound:g}")

    def _end(self, t, y, rate, eq, left_limit) -> State:
        if left_limit:  # the rate from here on is the one after the breakpoint
            rate = self.rate(t, y, eq)
        return State(t, y, rate, eq)

    def _one_stage(self, state: State, dt: float, dense, left_limit: bool) -> Step:
        """A one-stage scheme's step: ``kappa0`` from its dense output, one solve at the end."""
        y1 = dense(dt)
        if self.diverged(y1):
            return self._diverged_step(dt)
        f1, eq1 = self._solve(state.t + dt, y1, left_limit)
        if f1 is None:
            return Step(StepStatus.SOLVE_FAILED, dt, dense=dense, message=eq1.message)
        local = self.local_error(state, dt, State(state.t + dt, y1, f1, eq1), None)
        return Step(
            StepStatus.OK, dt, self._end(state.t + dt, y1, f1, eq1, left_limit), dense, local
        )

    # ----------------------------------------------------------------- the scheme
    def attempt(self, state: State, dt: float, left_limit: bool = False) -> Step:
        """One step of length ``dt`` from ``state`` (the state is not changed)."""
        raise NotImplementedError

    def extrapolate(self, state: State, d: float) -> np.ndarray:
        """``kappa0`` a tiny time ``d`` after ``state`` (past a snap), by the scheme's own
        first-stage update."""
        return state.y + d * state.rate

    def partial(self, state: State, tau: float, full: Step) -> tuple[State | None, float]:
        """The state at ``t + tau`` on the dense output of ``full`` (solved), and the local
        error of a step of length ``tau``; ``(None, 0)`` if the solve fails."""
        y = full.dense(tau)
        rate, eq = self.model.rhs(state.t + tau, y)
        if rate is None:
            return None, 0.0
        end = State(state.t + tau, y, rate, eq)
        return end, self.local_error(state, tau, end, full)

    def local_error(self, state: State, dt: float, end: State, full: Step | None) -> float:
        raise NotImplementedError


class ForwardEuler(Stepper):
    name = "euler"
    max_stable_step = 2.0
    description = "explicit forward Euler (the supplement's scheme)"

    def attempt(self, state: State, dt: float, left_limit: bool = False) -> Step:
        y0, f0 = state.y, state.rate
        return self._one_stage(state, dt, lambda tau: y0 + tau * f0, left_limit)

    def local_error(self, state, dt, end, full) -> float:
        return 0.5 * dt * float(np.max(np.abs(end.rate - state.rate)))


class ExponentialEuler(Stepper):
    name = "exponential"
    description = "exponential Euler, exact for a frozen target, any dt"

    def attempt(self, state: State, dt: float, left_limit: bool = False) -> Step:
        y0, target = state.y, state.rate + state.y

        def dense(tau: float) -> np.ndarray:
            decay = np.exp(-tau)
            return decay * y0 + (1.0 - decay) * target

        return self._one_stage(state, dt, dense, left_limit)

    def extrapolate(self, state: State, d: float) -> np.ndarray:
        decay = np.exp(-d)
        return decay * state.y + (1.0 - decay) * self.model.target(state.t, state.y, state.eq)

    def local_error(self, state, dt, end, full) -> float:
        d = exponential_local_error(dt, state.rate + state.y, end.rate + end.y)
        return float(np.max(np.abs(d)))


def exponential_local_error(
    dt: float, target_before: np.ndarray, target_after: np.ndarray
) -> np.ndarray:
    """Exponential Euler's local error ``phi(dt) (T_{n+1} - T_n)``, ``phi(dt) = (dt - 1 +
    e^{-dt}) / dt`` (1/L; see the module), as a vector: its norm is what the loop logs, the
    vector what :mod:`rodsim.stepping.global_error` carries."""
    phi = (dt - 1.0 + np.exp(-dt)) / dt if dt > 0 else 0.0
    return phi * (np.asarray(target_after) - np.asarray(target_before))


class BogackiShampine(Stepper):
    name = "rk23"
    order = 3
    adaptive = True
    solves_per_step = 3
    description = "Bogacki-Shampine 3(2), error controlled"
    # tableau (c, a, b) and the error weights b - b* of the embedded second-order pair
    C = (0.5, 0.75)
    B = (2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0)
    E = (-5.0 / 72.0, 1.0 / 12.0, 1.0 / 9.0, -1.0 / 8.0)
    # dense output: y(t + theta dt) = y + dt K^T P [theta, theta^2, theta^3] (scipy's RK23)
    P = np.array([[1, -4 / 3, 5 / 9], [0, 1, -2 / 3], [0, 4 / 3, -8 / 9], [0, -1, 1]])

    def attempt(self, state: State, dt: float, left_limit: bool = False) -> Step:
        t, y0, k1 = state.t, state.y, state.rate
        k2, eq2 = self.model.rhs(t + self.C[0] * dt, y0 + self.C[0] * dt * k1)
        if k2 is None:
            return Step(StepStatus.SOLVE_FAILED, dt, message=eq2.message)
        k3, eq3 = self.model.rhs(t + self.C[1] * dt, y0 + self.C[1] * dt * k2)
        if k3 is None:
            return Step(StepStatus.SOLVE_FAILED, dt, message=eq3.message)
        b1, b2, b3 = self.B
        y1 = y0 + dt * (b1 * k1 + b2 * k2 + b3 * k3)
        if self.diverged(y1):
            return self._diverged_step(dt)
        k4, eq1 = self._solve(t + dt, y1, left_limit)
        if k4 is None:
            return Step(StepStatus.SOLVE_FAILED, dt, message=eq1.message)
        e1, e2, e3, e4 = self.E
        err = dt * (e1 * k1 + e2 * k2 + e3 * k3 + e4 * k4)
        scale = self.atol + self.rtol * np.maximum(np.abs(y0), np.abs(y1))
        q = np.stack((k1, k2, k3, k4)).T @ self.P

        def dense(tau: float) -> np.ndarray:
            th = tau / dt
            return y0 + dt * (q @ np.array([th, th * th, th**3]))

        status = StepStatus.OK if _rms(err / scale) <= 1.0 else StepStatus.REJECTED
        end = self._end(t + dt, y1, k4, eq1, left_limit)
        return Step(status, dt, end, dense, float(np.max(np.abs(err))), _rms(err / scale))

    def local_error(self, state, dt, end, full) -> float:
        # a step truncated at dt on the dense output of ``full``: the error of an order-3
        # local step scales like dt^3
        return full.local_error * (dt / full.dt) ** 3


class Program(Stepper):
    name = "program"
    order = 0
    description = "prescribed kappa0(s, t): no time-step error"

    def rate(self, t, y, eq):
        return None

    def attempt(self, state: State, dt: float, left_limit: bool = False) -> Step:
        t = state.t

        def dense(tau: float) -> np.ndarray:
            return self.program(t + tau)

        y1 = dense(dt)
        eq1 = self.model.equilibrium(y1)
        if not eq1.success:
            return Step(StepStatus.SOLVE_FAILED, dt, dense=dense, message=eq1.message)
        return Step(StepStatus.OK, dt, State(t + dt, y1, None, eq1), dense, 0.0)

    def extrapolate(self, state: State, d: float) -> np.ndarray:
        return self.program(state.t + d)

    def partial(self, state: State, tau: float, full: Step) -> tuple[State | None, float]:
        y = full.dense(tau)
        eq = self.model.equilibrium(y)
        return (State(state.t + tau, y, None, eq), 0.0) if eq.success else (None, 0.0)

    def local_error(self, state, dt, end, full) -> float:
        return 0.0


STEPPERS = registry.STEPPERS
"""The schemes by name; a config's ``time.integrator`` is one of those with a time-step
error (``program`` is chosen by a prescribed drive)."""
for _scheme in (ForwardEuler, ExponentialEuler, BogackiShampine, Program):
    STEPPERS.register(_scheme.name, _scheme, _scheme.description)


def make_stepper(name: str, model, **kwargs) -> Stepper:
    """The stepper registered as ``name``."""
    if name not in STEPPERS:
        raise ValueError(f"unknown integrator {name!r}: expected one of {sorted(STEPPERS)}")
    return STEPPERS[name](model, **kwargs)


class Controller:
    """Step-size control of an adaptive scheme (the standard ``0.9 err^{-1/(p)}`` rule,
    factors clipped to [0.2, 5], as scipy's ``solve_ivp``).

    A failed equilibrium solve is remembered: the step is cut to a quarter and the growth is
    capped at half the failed step, relaxed by 25% per accepted step, so that the error
    control does not grow the step straight back into the failure.
    """

    def __init__(self, dt0: float, dt_max: float = np.inf, dt_min: float = 1e-10):
        self.dt = min(dt0, dt_max)
        self.dt_max, self.dt_min = dt_max, dt_min
        self.dt_limit = np.inf

    def rejected(self, dt: float, err: float) -> None:
        self.dt = max(self.dt_min, dt * max(0.2, 0.9 * err ** (-1.0 / 3.0)))

    def solve_failed(self, dt: float) -> None:
        self.dt = 0.25 * dt
        self.dt_limit = 0.5 * dt

    def accepted(self, dt: float, err: float, on_break: bool) -> None:
        grow = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err ** (-1.0 / 3.0)))
        self.dt = min(self.dt_max, dt * grow, self.dt_limit) if not on_break else max(self.dt, dt)
        self.dt_limit *= 1.25
