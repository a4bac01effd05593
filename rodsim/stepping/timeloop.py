"""The one time loop: steps, breakpoints, events on the dense output, the error estimate,
and the hand-over to the scene when its equilibrium branch ends.

:func:`integrate` advances a :class:`rodsim.stepping.steppers.Stepper` from a state to ``t_end``.
At each attempted step:

1. the step is cut to land exactly on the next breakpoint (a light switching on or off) or on
   ``t_end``;
2. a diverged step ends the run (``unstable``); an adaptive step the error control rejects is
   retried smaller;
3. a completed step is shown to the scene (:meth:`Hooks.check`: is the new state still on the
   branch, and stable?); if it passes, event functions are located on the step's dense output
   (a root finder on ``kappa0(t + tau)``, with no re-taken steps), the step is accepted and the
   scene records it (:meth:`Hooks.accepted`), which may stop the run;
4. otherwise the branch may have ended inside the step: the scene decides
   (:meth:`Hooks.branch_end`) whether to retry a smaller step, to restart from another state
   (after a snap) or to stop.  :func:`bracket` finds where it ended, by bisection on the
   dense output.

The global error estimate of ``kappa0`` is propagated by the relaxation,
``E_{n+1} = e^{-dt} E_n + l_n`` with ``l_n`` each accepted step's local error estimate
(:mod:`rodsim.stepping.steppers`), and logged with ``max |kappa0|`` at every accepted state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from rodsim.core.roots import brentq
from rodsim.core.status import RunStatus, StepStatus
from rodsim.stepping.steppers import Controller, State, Step, Stepper

__all__ = [
    "Block",
    "Bracket",
    "ErrorLog",
    "Event",
    "Hooks",
    "LoopResult",
    "Resolution",
    "bracket",
    "integrate",
]


@dataclass
class Event:
    """A function ``g(t, kappa0)`` whose zero crossings are located on the dense output."""

    fun: Callable[[float, np.ndarray], float]
    terminal: bool = False
    direction: int = 0  # +1: only upward crossings, -1: only downward, 0: both
    name: str = "event"


@dataclass
class EventRecord:
    t: float
    name: str
    kappa0: np.ndarray = field(repr=False)


@dataclass
class ErrorLog:
    """The global error estimate of ``kappa0`` along the run (1/L)."""

    current: float = 0.0
    t: list = field(default_factory=list)
    error: list = field(default_factory=list)
    kappa_max: list = field(default_factory=list)

    def advance(self, dt: float, local: float) -> float:
        """The estimate after a step of length ``dt`` with local error ``local``."""
        return float(np.exp(-dt) * self.current + local)

    def log(self, state: State, scale: bool = True) -> None:
        """Log the estimate at ``state``; ``scale``: let its ``|kappa0|`` count in the scale."""
        self.t.append(state.t)
        self.error.append(self.current)
        size = float(np.max(np.abs(state.y))) if scale and state.y.size else 0.0
        self.kappa_max.append(size)

    def relative(self, t_from: float = -np.inf) -> tuple[float, float]:
        """``(max E, max E / max |kappa0|)`` over the states at ``t >= t_from``."""
        t = np.asarray(self.t)
        sel = t >= t_from
        if not sel.any():
            sel = np.ones(t.size, dtype=bool)
        err = float(np.max(np.asarray(self.error)[sel], initial=0.0))
        scale = float(np.max(np.asarray(self.kappa_max)[sel], initial=0.0))
        return err, (err / scale if scale > 0 else 0.0)


@dataclass
class Resolution:
    """What the scene decided at the end of a branch."""

    action: str  # "retry" (a smaller step), "restart" (from ``state``) or "stop"
    state: State | None = None
    error: float | None = None  # the error estimate at the restart state
    next_step: float | None = None  # the next step, once (fixed-step schemes)
    status: RunStatus = RunStatus.FAILED
    message: str = ""
    check: object = None  # the scene's check of the restart state


@dataclass
class Bracket:
    """Where a branch ended: ``lo`` is the last probe on the branch, ``hi`` the first off."""

    lo: float
    hi: float
    state: State  # at t + lo
    check: object  # the scene's check there
    error: float  # the error estimate there


@dataclass
class Block:
    """Steps a scene accepted at once (:meth:`Hooks.fast_steps`): how many, and where to."""

    steps: int
    state: State
    check: object


class Hooks:
    """What the loop asks of a scene; the defaults suit a scene without a branch to follow."""

    def fast_steps(self, state, check, log, stepper, next_stop, max_steps) -> Block | None:
        """Accept a run of ordinary fixed steps at once (a compiled backend's block of the
        same steps), logging each in ``log``; None when the scene has no such path.  The loop
        takes the first step the block did not: a breakpoint, a failure, a shape."""
        return None

    def after_block(self, state: State, check) -> str | None:
        """Called after a block of :meth:`fast_steps`; a returned string stops the run."""
        return None

    def check(self, state: State, ref):
        """``(ok, data)``: whether ``state`` is on the branch followed (and stable); ``ref``
        is the data of the nearest accepted state (None at the start)."""
        return True, None

    def accepted(self, state: State, check, log: ErrorLog) -> str | None:
        """Record an accepted state; a returned string stops the run with that message."""
        return None

    def branch_end(self, ctx: BranchEnd) -> Resolution:
        """A step failed (a solve, or :meth:`check`): retry smaller if adaptive, else stop."""
        if ctx.adaptive and ctx.dt > ctx.dt_min:
            return Resolution("retry")
        return Resolution(
            "stop", status=RunStatus.FAILED, message=f"t={ctx.state.t + ctx.dt:.6g}: {ctx.why}"
        )


@dataclass
class BranchEnd:
    """The loop's view of a failed step, handed to :meth:`Hooks.branch_end`."""

    state: State  # the last accepted state
    step: Step  # the failed step
    dt: float
    check: object  # the scene's check of ``state``
    stepper: Stepper
    log: ErrorLog
    adaptive: bool
    dt_min: float

    @property
    def why(self) -> str:
        return self.step.message or self.step.status.message


@dataclass
class LoopResult:
    """How a run of the loop ended, where, and what it cost."""

    status: RunStatus
    message: str
    state: State
    check: object
    steps: int = 0
    rejected: int = 0
    events: list = field(default_factory=list)
    log: ErrorLog = field(default_factory=ErrorLog)
    stopped: bool = False  # the scene (or a terminal event) ended the run early


MAX_BISECTIONS = 200
"""Probes of a snap's bisection at most (a bracket halves 200 times long before that)."""


def bracket(ctx: BranchEnd, hooks: Hooks, xtol: float) -> Bracket:
    """Bisection for the end of the branch inside the failed step ``ctx.step``.

    A probe at ``tau`` takes the state at ``t + tau`` from the step's dense output (or, when
    the step has none because an inner stage failed, re-takes the step with length ``tau``),
    solves for the equilibrium warm started from the last probe on the branch, and asks the
    scene's :meth:`Hooks.check`.  Ends when ``hi - lo <= xtol``, or when the bracket can no
    longer be halved in floating point (an ``xtol`` below the resolution of ``t``), or after
    :data:`MAX_BISECTIONS` probes.
    """
    stepper, model = ctx.stepper, ctx.stepper.model
    lo = Bracket(0.0, ctx.dt, ctx.state, ctx.check, ctx.log.current)
    t = ctx.state.t
    for _ in range(MAX_BISECTIONS):
        if lo.hi - lo.lo <= xtol:
            break
        mid = 0.5 * (lo.lo + lo.hi)
        if not (t + lo.lo < t + mid < t + lo.hi):
            break  # the bracket is down to the resolution of t: no time lies inside it
        tau = (t + mid) - t  # the probe at the time t + mid, exactly
        model.accept(lo.state.y, lo.state.eq)  # warm start from the nearest state on it
        if ctx.step.dense is not None:
            end, local = stepper.partial(ctx.state, tau, ctx.step)
        else:  # an inner stage failed: re-take the step, shorter (a rejection still got there)
            s = stepper.attempt(ctx.state, tau)
            end, local = s.end, s.local_error
        ok, data = hooks.check(end, lo.check) if end is not None else (False, None)
        if ok:
            err = float(np.exp(-tau) * ctx.log.current + local)
            lo = Bracket(mid, lo.hi, end, data, err)
        else:
            lo.hi = mid
    return lo


def _locate_events(events, values, state, step, t_new, y_new):
    """The first event crossed during ``step`` (``(tau, index)``) and the new values."""
    new_values = [ev.fun(t_new, y_new) for ev in events]
    hit = None
    for i, ev in enumerate(events):
        a, b = values[i], new_values[i]
        if not (np.isfinite(a) and np.isfinite(b)) or a == 0 or np.sign(a) == np.sign(b):
            continue
        if ev.direction and np.sign(b - a) != ev.direction:
            continue

        def g(tau, ev=ev, a=a):
            return ev.fun(state.t + tau, step.dense(tau)) if tau > 0 else a

        tau = brentq(g, 0.0, step.dt, xtol=1e-12, rtol=4 * np.finfo(float).eps)
        if hit is None or tau < hit[0]:
            hit = (tau, i)
    return hit, new_values


@dataclass
class _Loop:
    """The mutable state of one :func:`integrate` call."""

    state: State
    check: object
    log: ErrorLog
    ctrl: Controller | None
    dt: float
    max_steps: int = 10_000_000
    next_step: float | None = None
    steps: int = 0
    rejected: int = 0
    records: list = field(default_factory=list)

    def step_size(self) -> float:
        if self.next_step is not None:
            dt, self.next_step = self.next_step, None
            return dt
        return self.ctrl.dt if self.ctrl is not None else self.dt


def integrate(
    stepper: Stepper,
    state: State,
    t_end: float,
    hooks: Hooks,
    *,
    dt: float,
    max_step: float = np.inf,
    breakpoints: Sequence[float] = (),
    events: Sequence[Event] = (),
    max_steps: int = 10_000_000,
    dt_min: float = 1e-10,
    error0: float = 0.0,
    adaptive: bool = True,
) -> LoopResult:
    """Advance ``state`` to ``t_end`` (see the module docstring).

    Parameters
    ----------
    stepper : Stepper
    state : State
        The initial state (its equilibrium solved).
    t_end : float
        End time (tau).
    hooks : Hooks
        The scene's checks, records and branch-end decisions.
    dt : float
        The step (fixed-step schemes) or the first step (adaptive ones).
    max_step : float
        Largest step of an adaptive scheme.
    breakpoints : sequence of float
        Times to step onto exactly (discontinuities of the target).
    events : sequence of Event
        A terminal event stops the run where it is located.
    max_steps : int
        The run stops with status ``max-steps`` after this many accepted steps.
    dt_min : float
        Smallest step of an adaptive scheme.
    error0 : float
        The error estimate at the initial state.
    adaptive : bool
        False runs an adaptive scheme at the fixed step ``dt`` (for order checks).

    Returns
    -------
    LoopResult
    """
    ctrl = Controller(dt, max_step, dt_min) if stepper.adaptive and adaptive else None
    ok, data = hooks.check(state, None)
    loop = _Loop(state, data, ErrorLog(current=error0), ctrl, dt, max_steps)
    bps = sorted(b for b in breakpoints if state.t < b < t_end)
    stepper.model.accept(state.y, state.eq)
    loop.log.log(state)
    why = hooks.accepted(state, data, loop.log)
    ev_values = [ev.fun(state.t, state.y) for ev in events]
    while why is None and loop.state.t < t_end - 1e-12 * max(1.0, abs(t_end)):
        if loop.steps >= max_steps:
            return _finish(
                loop,
                RunStatus.MAX_STEPS,
                f"stopped after {loop.steps} steps at t={loop.state.t:.6g} (time.max_steps)",
            )
        outcome = _one_step(loop, stepper, hooks, t_end, bps, dt_min, events, ev_values)
        if isinstance(outcome, LoopResult):
            return outcome
        why = outcome
    if why is not None:
        return _finish(loop, RunStatus.OK, why, stopped=True)
    return _finish(loop, RunStatus.OK, f"reached t_end={t_end:g}")


def _finish(loop: _Loop, status: RunStatus, message: str, stopped: bool = False) -> LoopResult:
    return LoopResult(
        status,
        message,
        loop.state,
        loop.check,
        loop.steps,
        loop.rejected,
        loop.records,
        loop.log,
        stopped,
    )


def _one_step(loop, stepper, hooks, t_end, bps, dt_min, events, ev_values):
    """Attempt one step; returns a stop message, a LoopResult (the run ended) or None."""
    state = loop.state
    next_stop = bps[0] if bps else t_end
    if loop.ctrl is None and loop.next_step is None and not events:
        block = hooks.fast_steps(
            state, loop.check, loop.log, stepper, next_stop, loop.max_steps - loop.steps
        )
        if block is not None:
            loop.steps += block.steps
            loop.state, loop.check = block.state, block.check
            return hooks.after_block(block.state, block.check)
    nominal = min(loop.step_size(), next_stop - state.t)
    on_break = nominal >= next_stop - state.t - 1e-14 * max(1.0, abs(state.t))
    if on_break:  # land exactly on the breakpoint (or t_end)
        dt = next_stop - state.t
    elif loop.ctrl is None:  # a fixed step lands exactly on the time t + dt
        dt = (state.t + nominal) - state.t
    else:
        dt = nominal
    step = stepper.attempt(state, dt, left_limit=on_break and next_stop != t_end)
    if step.status is StepStatus.DIVERGED:
        why = f"{step.message} at t={state.t + dt:.6g}"
        return _finish(loop, RunStatus.UNSTABLE, why)
    if step.status is StepStatus.REJECTED and loop.ctrl is None:
        step.status = StepStatus.OK  # a fixed step is not controlled
    if step.status is StepStatus.REJECTED:
        loop.rejected += 1
        if dt <= dt_min:
            return _finish(loop, RunStatus.FAILED, f"step below {dt_min:g} at t={state.t:.6g}")
        loop.ctrl.rejected(dt, step.err_norm)
        return None
    if step.status is StepStatus.OK:
        ok, data = hooks.check(step.end, loop.check)
        if ok:
            return _accept(loop, stepper, hooks, step, data, on_break, bps, events, ev_values)
    return _branch_end(loop, stepper, hooks, step, nominal if not on_break else dt, dt_min)


def _accept(loop, stepper, hooks, step, data, on_break, bps, events, ev_values):
    """Accept ``step`` (cut at a terminal event); returns a stop message or None."""
    state, terminal = loop.state, None
    if events:
        step, terminal = _events_in(loop, stepper, step, events, ev_values)
        if step is None:
            return terminal
    loop.steps += 1
    loop.log.current = loop.log.advance(step.dt, step.local_error)
    if loop.ctrl is not None:
        loop.ctrl.accepted(step.dt, step.err_norm, on_break)
    end = step.end
    if bps and on_break and end.t >= bps[0] - 1e-14 * max(1.0, abs(state.t)):
        bps.pop(0)
    loop.state, loop.check = end, data
    stepper.model.accept(end.y, end.eq)
    loop.log.log(end)
    return hooks.accepted(end, data, loop.log) or terminal


def _events_in(loop, stepper, step, events, ev_values):
    """Record the first event crossed in ``step``; a terminal one cuts the step there.

    Returns ``(step, terminal message)``; ``(None, message)`` if the cut step has no
    equilibrium.
    """
    state = loop.state
    hit, new_values = _locate_events(events, ev_values, state, step, step.end.t, step.end.y)
    ev_values[:] = new_values
    if hit is None:
        return step, None
    tau, i = hit
    loop.records.append(EventRecord(state.t + tau, events[i].name, step.dense(tau)))
    if not events[i].terminal:
        return step, None
    end, local = stepper.partial(state, tau, step)
    message = f"{events[i].name} at t={state.t + tau:.9g}"
    if end is None:
        return None, f"no equilibrium at the event {message}"
    return Step(StepStatus.OK, tau, end, step.dense, local), message


def _branch_end(loop, stepper, hooks, step, dt, dt_min):
    ctx = BranchEnd(
        loop.state, step, dt, loop.check, stepper, loop.log, loop.ctrl is not None, dt_min
    )
    res = hooks.branch_end(ctx)
    if res.action == "retry":
        loop.rejected += 1
        loop.ctrl.solve_failed(dt)
        return None
    if res.action == "stop":
        return _finish(loop, res.status, res.message)
    loop.state, loop.check = res.state, res.check
    if res.error is not None:
        loop.log.current = res.error
    loop.next_step = res.next_step
    stepper.model.accept(res.state.y, res.state.eq)
    return None
