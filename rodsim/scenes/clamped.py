"""Scene: the doubly clamped buckled beam (supplement, section A.2).

Constraints: both ends clamped horizontally and ``x_N - x_1 = l_f e1`` with ``l_f < L``.  The
clamps are the second-order ones of :mod:`rodsim.mechanics.rod` by default (``scheme="seed"`` gives
the supplement's frozen end segments).

The initial buckled state comes from continuation (supplement A.2: "decreasing l_f from 1 to
its actual value in small steps"): the end shortening ``L - l_f`` is increased in steps, each
solve warm started from the previous one.  The symmetry between the upward and downward first
modes is broken by the first guess ``theta = A sin(2 pi s / L)`` with ``A > 0`` (the clamped
first mode ``y ~ 1 - cos(2 pi s / L)``, arch *up*), ``A = 2 sqrt(1 - l_f/L)`` from
``L - l_f ~ int theta^2 / 2``.

Under light (or a prescribed ``kappa0``) the beam follows its equilibrium branch, its
stability checked at every step, and snaps when the branch ends (:mod:`rodsim.scenes.snap`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rodsim.core import registry
from rodsim.core.records import EVENT_COLUMNS, SHAPE_COLUMNS
from rodsim.core.registry import POSITIVE, Section, rule
from rodsim.core.status import RunStatus
from rodsim.core.table import Table
from rodsim.kernels import backend
from rodsim.mechanics.constraints import EndPosition
from rodsim.mechanics.elastica import clamped_first_mode
from rodsim.mechanics.equilibrium import (
    FLOOR_FACTOR,
    STAGNATION_WINDOW,
    EquilibriumProblem,
    EquilibriumResult,
)
from rodsim.mechanics.prescribed import discretize
from rodsim.mechanics.rod import Rod, moments, node_tangents, positions
from rodsim.scenes import snap
from rodsim.scenes.base import Scene, TimeSettings
from rodsim.scenes.snap import ModeCheck, mid_height
from rodsim.stepping.dynamics import light_target
from rodsim.stepping.global_error import ErrorCarrier
from rodsim.stepping.steppers import State
from rodsim.stepping.timeloop import Block, BranchEnd, ErrorLog, LoopResult, Resolution

__all__ = [
    "SECTION",
    "SNAP_XTOL_MIN",
    "ClampedScene",
    "buckled_state",
    "clamped_problem",
    "mid_height",
]

SNAP_XTOL_MIN = 1e-10
"""The finest snap bracket: below it, the bisection cannot tell the fold from round-off."""

SECTION = Section(
    "clamped",
    defaults={
        "end_distance": 0.95,
        "continuation_steps": 8,
        "direction": "up",
        "snap_xtol": 1e-7,
        "stop_when_converged": False,  # rodsim sweep turns it on unless the config says
        "period_rtol": 1e-4,
    },
    rules={
        "clamped.end_distance": rule(
            "float", "end-to-end distance l_f (< rod.length)", "len", **POSITIVE
        ),
        "clamped.continuation_steps": rule(
            "int", "steps of the continuation from the straight beam", lo=1, hi=10000
        ),
        "clamped.direction": rule("choice", "initial arch", choices=("up", "down")),
        "clamped.snap_xtol": rule(
            "float",
            "width of the bracket locating a snap in time (at least 1e-10: the lowest "
            "eigenvalue vanishes like sqrt(t* - t), so round-off hides the fold closer than "
            "that)",
            "tau",
            lo=SNAP_XTOL_MIN,
        ),
        "clamped.stop_when_converged": rule(
            "bool",
            "stop before t_end once the period (or the relaxed, stable static state) has "
            "converged; rodsim sweep turns it on unless the config sets it",
        ),
        "clamped.period_rtol": rule(
            "float", "the periods that must agree to stop a periodic run (relative)", **POSITIVE
        ),
    },
    # the beam's lit face is its top face
    scene_defaults={"light.faces": "top"},
)
"""The config section ``clamped`` and the defaults the beam gives other sections."""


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


def buckled_state(
    problem: EquilibriumProblem,
    kappa0: np.ndarray | None = None,
    steps: int = 8,
    direction: int = +1,
    backend_name: str = "numpy",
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
    backend_name : {"numpy", "compiled"}

    Returns
    -------
    EquilibriumResult
        The final solve; ``success`` is False if any continuation step failed.
    """
    rod = problem.rod
    (end,) = problem.constraints
    lf, L = float(end.target[0]), rod.length
    k0 = np.zeros(rod.n_joints) if kappa0 is None else np.asarray(kappa0, dtype=float)
    s = rod.segment_s[rod.free_slice] / L
    theta, lam, res = None, None, None
    for j in range(1, steps + 1):
        short = (L - lf) * (j / steps) ** 2
        prob_j = EquilibriumProblem(rod, (EndPosition(rod, (L - short, 0.0)),))
        if theta is None:
            theta = direction * 2.0 * np.sqrt(short / L) * np.sin(2 * np.pi * s)
        res = backend.solve(
            prob_j, k0, theta, lam, backend=backend_name, check_stability=(j == steps)
        )
        if not res.success:
            res.message = f"continuation step {j}/{steps} (l_f={L - short:.6g}): {res.message}"
            return res
        theta, lam = res.theta, res.multipliers
    return res


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def antisym_amplitude(rod: Rod, theta: np.ndarray) -> float:
    """``(y(L/4) - y(3L/4)) / 2``: amplitude of the antisymmetric part of the deflection."""
    x = positions(rod, theta)
    s = np.arange(rod.n_nodes) * rod.h
    y = np.interp([0.25 * rod.length, 0.75 * rod.length], s, x[:, 1])
    return float(0.5 * (y[0] - y[1]))


class ClampedScene(Scene):
    """The clamped beam under light (``light``) or a prescribed ``kappa0`` (``program``).

    Parameters
    ----------
    problem : EquilibriumProblem
        From :func:`clamped_problem`.
    light : rodsim.mechanics.light.Light, optional
    program : callable ``kappa0(s, t)``, optional
        A prescribed program (:mod:`rodsim.mechanics.prescribed`).
    direction : +1 or -1
        Initial arch up or down.
    continuation_steps : int
    snap_xtol : float
        Width of the bracket locating a snap in time (tau).
    steady_tol : float
        The end state counts as steady when ``max |d kappa0/dt| < steady_tol * max(1, |A|)``,
        ``A`` the light intensity or the program's amplitude (for a program: the change of
        ``kappa0`` over the last tau).
    max_jump : float, optional
        Branch guard in rad (default ``0.25 * max |theta| + 0.02`` of the initial arch).
    max_snaps : float
        Stop (status ``other``) after this many snaps (default no limit; chattering, 20 snaps
        within 1 tau, always stops the run).
    stop_when_converged : bool
        Stop before ``t_end`` once the answer has converged: a periodic run when its last
        :data:`rodsim.scenes.snap.CONVERGED_CYCLES` same-direction periods agree to
        ``period_rtol``; a light-driven run without snaps to come when ``kappa0`` has relaxed
        (the ``steady_tol`` test) and the state is stable with margin (the lowest eigenvalue at
        least :data:`STATIC_MARGIN` of the initial one).
    period_rtol : float
    """

    STATIC_MARGIN = 0.1
    """The stable margin of a converged static state (fraction of the initial ``mu1``)."""

    name = "clamped"
    TIMESERIES_COLUMNS = [
        "t",
        "mid_height",
        "force_x",
        "force_y",
        "lowest_eigenvalue",
        "energy",
        "antisym_amplitude",
        "mean_kappa0",
    ]
    EVENT_COLUMNS = EVENT_COLUMNS
    HEADLINES = ("first_snap_time", "period")
    MESH_PROBES = (0,)  # the beam's headlines converge as a clean power series of h^2
    MESH_EXTRAPOLATES = True

    def __init__(
        self,
        problem,
        *,
        light=None,
        program=None,
        direction=+1,
        continuation_steps=8,
        snap_xtol=1e-7,
        steady_tol=1e-3,
        max_jump=None,
        max_snaps=math.inf,
        stop_when_converged=False,
        period_rtol=1e-4,
        backend=None,
    ) -> None:
        super().__init__(problem, light, None, backend)
        self.stop_when_converged, self.period_rtol = stop_when_converged, period_rtol
        self.mu0: float | None = None
        self.converged: tuple[str, float, float] | None = None  # (why, period, its error)
        self.kappa_program = program
        if program is not None:
            self.program = lambda t: discretize(program, problem.rod, t)
        self.direction, self.continuation_steps = direction, continuation_steps
        self.snap_xtol, self.steady_tol, self.max_snaps = snap_xtol, steady_tol, max_snaps
        self.max_jump, self.jump_tol = max_jump, math.inf
        self.carrier: ErrorCarrier | None = None

    @classmethod
    def from_config(cls, cfg: dict[str, Any]) -> ClampedScene:
        r, c = cfg["rod"], cfg["clamped"]
        problem = clamped_problem(
            r["nodes"], c["end_distance"], r["length"], r["stiffness"], r["clamp"]
        )
        light, program = cls.drive_from_config(cfg)
        return cls(
            problem,
            light=light,
            program=program,
            direction=+1 if c["direction"] == "up" else -1,
            continuation_steps=c["continuation_steps"],
            snap_xtol=c["snap_xtol"],
            stop_when_converged=bool(c["stop_when_converged"]),
            period_rtol=c["period_rtol"],
            backend=cfg["solver"]["backend"],
        )

    @classmethod
    def headlines(cls, summary: dict) -> dict[str, float]:
        """The headline values of a summary: the first snap time and the period, if any; the
        static beam's (``time.t_end: 0``, no snap count) its mid-height."""
        names = cls.headline_names(summary)
        out = {k: summary.get(k) for k in names}
        return {k: float(v) for k, v in out.items() if _finite(v)}

    @classmethod
    def headline_names(cls, summary: dict) -> tuple[str, ...]:
        """The headlines a summary may have: the static beam's mid-height, or
        :attr:`HEADLINES`."""
        static = "n_snaps" not in summary and "mid_height" in summary
        return ("mid_height",) if static else cls.HEADLINES

    @classmethod
    def measurement_errors(cls, cfg: dict, summary: dict) -> dict[str, float]:
        """The bisection width of a snap time; for the period, twice that plus the spread of
        the periods of the last cycles."""
        xtol = float(cfg["clamped"]["snap_xtol"])
        std = summary.get("period_std", math.nan)
        return {"first_snap_time": xtol, "period": 2.0 * xtol + (std if _finite(std) else 0.0)}

    # ------------------------------------------------------------------ the hooks
    def initial(self) -> tuple[np.ndarray, EquilibriumResult] | str:
        rod = self.problem.rod
        k0 = self.program(0.0) if self.program is not None else np.zeros(rod.n_joints)
        eq = buckled_state(self.problem, k0, self.continuation_steps, self.direction, self.backend)
        if not eq.success:
            return f"initial state: {eq.message}"
        jump = 0.25 * float(np.max(np.abs(eq.theta))) + 0.02
        self.jump_tol = self.max_jump if self.max_jump is not None else jump
        self.carrier = self._carrier()
        return k0, eq

    def _carrier(self) -> ErrorCarrier | None:
        """The embedded error estimate's carrier, where the run has one
        (:mod:`rodsim.stepping.global_error`): exponential Euler under uniform, locally shadowed
        light; None otherwise (the headline errors then come from a companion run)."""
        light = self.light
        if light is None or self.program is not None:
            return None
        if self.settings.integrator != "exponential" or self.settings.error_estimate != "auto":
            return None
        if light.profile != "uniform" or light.shadowing != "local":
            return None
        return ErrorCarrier(self.problem, light, self.backend, self.target())

    def target(self):
        if self.light is None:
            return None
        return light_target(self.problem.rod, self.light, backend=self.backend)

    def model_options(self, eq) -> dict[str, Any]:
        # branch following: plain Newton to the nearby KKT point; the stability is checked
        # separately (mu1) and jumps by the guard
        return {"max_jump": self.jump_tol, "solver_options": {"mode": "newton"}}

    def kappa_bound(self) -> float:
        return 1e3 * (1.0 + (abs(self.light.intensity) if self.light is not None else 0.0))

    def max_step(self, settings: TimeSettings) -> float:
        return settings.dt  # the stability is checked at least every dt

    def modes(self, eq, v0=None) -> tuple[bool, ModeCheck]:
        wd, off, a = self.problem.lagrangian_hessian(eq.theta, eq.multipliers, eq)
        mu, v, below = backend.lowest_mode(wd, off, a, v0, self.backend)
        return below == 0 and mu > 0, ModeCheck(mu, v)

    def check(self, state: State, ref):
        return self.modes(state.eq, v0=None if ref is None else ref.v)

    def observables(self, theta: np.ndarray) -> tuple[float, float]:
        """``(mid-height, antisymmetric amplitude)``."""
        rod = self.problem.rod
        if self.backend == "compiled":
            ra = backend.rod_arrays(rod)
            kernels = backend.kernels()
            return kernels.beam_observables(theta, ra["ends"], ra["frozen"], rod.h, rod.length)
        return mid_height(rod, theta), antisym_amplitude(rod, theta)

    def record(self, state: State, check, log: ErrorLog) -> str | None:
        eq = state.eq
        if self.mu0 is None:
            self.mu0 = float(check.mu)
        mid, antisym = self.observables(eq.theta)
        self.records.timeseries.add(
            state.t,
            mid,
            float(eq.force[0]),
            float(eq.force[1]),
            check.mu,
            eq.energy,
            antisym,
            float(np.mean(state.y)),
        )
        return self._converged(state, check)

    def after_block(self, state: State, check) -> str | None:
        return self._converged(state, check)

    def _converged(self, state: State, check) -> str | None:
        """Why the run may stop now (``stop_when_converged``), or None."""
        if not self.stop_when_converged:
            return None
        conv = snap.converged_period(self.records.events, self.period_rtol)
        if conv is not None:
            why = (
                f"the period has converged to {self.period_rtol:g} (estimated change "
                f"{conv[1]:.2g} tau over the cycles to come)"
            )
            self.converged = (why, *conv)
            return f"stopped at t={state.t:.6g}: {why}"
        if self._relaxed(state) and check.mu >= self.STATIC_MARGIN * (self.mu0 or 0.0) > 0:
            why = f"kappa0 relaxed and stable with margin (mu1 = {check.mu:.4g})"
            self.converged = (why, math.nan, math.nan)
            return f"stopped at t={state.t:.6g}: {why}"
        return None

    def _change_scale(self) -> float:
        if self.kappa_program is not None and hasattr(self.kappa_program, "amplitude"):
            return max(1.0, abs(self.kappa_program.amplitude))
        return max(1.0, abs(self.light.intensity) if self.light is not None else 0.0)

    def _relaxed(self, state: State) -> bool:
        """``kappa0`` at its target (the light's steady state; never for a program)."""
        if self.light is None:
            return False
        change = self.target()(state.t, state.y, state.eq) - state.y
        return float(np.max(np.abs(change))) < self.steady_tol * self._change_scale()

    FAST_ROWS = 4096
    """Steps a compiled block accepts at most before it returns to the loop."""

    def _fast_solver(self, stepper):
        """The compiled solver when a block of steps can run compiled, else None: the
        compiled backend, a fixed one-stage scheme, local shadowing and the predictor."""
        light, model = self.light, stepper.model
        if self.backend != "compiled" or light is None or light.shadowing != "local":
            return None
        if stepper.name not in ("exponential", "euler") or not model.predictor:
            return None
        if model.solver_options.get("mode") != "newton" or model.max_jump is None:
            return None
        return model._compiled_solver()

    def fast_steps(self, state, check, log, stepper, next_stop, max_steps) -> Block | None:
        solver = self._fast_solver(stepper)
        if solver is None or max_steps <= 0:
            return None
        if self.stop_when_converged:  # look at least every tau
            next_stop = min(next_stop, state.t + 1.0)
        model, rod, ra, light = stepper.model, self.problem.rod, solver.ra, self.light
        on = light.is_on(state.t + 0.5 * (next_stop - state.t))
        lights = (
            on,
            light.intensity,
            light.theta_I,
            backend.FACE_CODES[light.faces],
            light.profile == "gaussian",
            light.center,
            light.width,
        )
        wd, off, a = self.problem.lagrangian_hessian(state.eq.theta, state.eq.multipliers, state.eq)
        carrier = self.carrier
        n, stop, rows, logs, end, nit_total = backend.kernels().beam_block(
            stepper.name == "exponential",
            carrier is not None,
            state.t,
            self.settings.dt,
            (next_stop, self.records.next_shape),
            min(self.FAST_ROWS, max_steps),
            (
                state.y,
                state.rate,
                state.eq.theta,
                state.eq.multipliers,
                (wd, off, np.ascontiguousarray(a)),
                check.v,
                carrier.error if carrier is not None else np.zeros(0),
            ),
            log.current,
            (stepper.kappa_bound, model.max_jump, 0.5 * model.max_jump),
            lights,
            (rod.stiffness, ra["frozen"], rod.joint_nodes, rod.length),
            solver.rodt,
            solver.cont,
            (
                False,
                1e-9,
                1e-12 * rod.length,
                100,
                solver.force_unit,
                FLOOR_FACTOR,
                STAGNATION_WINDOW,
            ),
        )
        if n == 0:
            return None
        return self._block(n, stop, rows, logs, end, nit_total, solver, model, log)

    def _block(self, n, stop, rows, logs, end, nit_total, solver, model, log) -> Block:
        """Take a compiled block's steps into the records, the log and the model."""
        t, y, rate, theta, lam, wd, a, v, energy, err, nit, carried = end
        eq = solver._result((theta, lam, energy, nit, 1, wd, a, np.zeros((0, 2))))
        state = State(t, y, rate, eq)
        if self.carrier is not None:
            self.carrier.carried(state, carried)
        self.records.timeseries.extend(rows)
        log.t.extend(rows[:, 0].tolist())
        log.error.extend(logs[:, 0].tolist())
        log.kappa_max.extend(logs[:, 1].tolist())
        log.current = float(err)
        model.stats.solves += n
        model.stats.newton_iterations += int(nit_total)
        model.accept(y, eq)
        if stop == 3:
            self.shape_if_due(state)
        if self.progress is not None:
            self.progress(t, self.t_end)
        return Block(n, state, ModeCheck(float(rows[-1, 4]), v))

    def branch_end(self, ctx: BranchEnd) -> Resolution:
        return snap.resolve(self, ctx)

    def accepted(self, state: State, check, log: ErrorLog) -> str | None:
        if self.carrier is not None:
            self.carrier.step(state)
        return super().accepted(state, check, log)

    def headline_estimate(self, summary: dict) -> dict[str, float] | None:
        """The headlines at the exact solution's snap times (the embedded estimate,
        :mod:`rodsim.stepping.global_error`), or None when the run has none, or when it grazed a
        fold (:func:`rodsim.scenes.snap.near_miss`: whether it snaps there is what a companion
        run at another step tells)."""
        events = self.records.events
        shifted = self.carrier.shifted(events) if self.carrier else None
        if shifted is None or not self.mu0:
            return None
        ts, periodic = self.records.timeseries, summary.get("regime") == "periodic"
        t, mu = ts.column("t"), ts.column("lowest_eigenvalue")
        if snap.near_miss(t, mu, [e["t"] for e in events], self.mu0, at_end=not periodic):
            return None
        out = {"first_snap_time": shifted[0]["t"]} if shifted else {}
        if _finite(summary.get("period")):
            if self.converged is not None and _finite(self.converged[1]):
                out["period"] = shifted[-1]["t"] - shifted[-3]["t"]  # the last period
            else:
                found = snap.periodic(shifted, float(summary["t_final"]))
                out["period"] = found["period"] if found else math.nan
        return out

    def restart(
        self,
        ctx: BranchEnd,
        state: State,
        error: float,
        next_step,
        check=None,
        v0=None,
        snapped=None,
    ) -> Resolution:
        """Continue from ``state`` (after a snap, on a branch that goes on, or from the last
        probe on the branch): record it and hand it back to the loop.  ``snapped``: the
        bracket of the snap that led to ``state``, if any."""
        if state.rate is None and self.program is None:
            state = State(state.t, state.y, ctx.stepper.rate(state.t, state.y, state.eq), state.eq)
        if self.carrier is not None:
            if snapped is None:
                self.carrier.step(state)
            else:
                self.carrier.snap(snapped.state, snapped.check.v, state)
        if check is None:
            _, check = self.modes(state.eq, v0=v0)
        ctx.log.current = error
        ctx.log.log(state, scale=False)  # its kappa0 does not count in the scale
        self.record(state, check, ctx.log)
        return Resolution("restart", state, error, next_step, check=check)

    def summarise(self, loop: LoopResult) -> dict[str, Any]:
        state, events = loop.state, self.records.events
        if self.program is None:
            change = self.target()(state.t, state.y, state.eq) - state.y
        else:  # the change of kappa0 over the last tau
            change = self.program(state.t) - self.program(max(0.0, state.t - 1.0))
        rate = float(np.max(np.abs(change)))
        reason = "" if loop.status is RunStatus.OK else loop.message
        out = snap.classify(
            events,
            state.t,
            self.t_end,
            rate,
            self.steady_tol * self._change_scale(),
            loop.status.value,
            reason,
        )
        stopped = loop.stopped and self.converged is not None
        out.update(t_stop=state.t if stopped else math.nan, stop_reason="")
        if stopped:
            why, period, change = self.converged
            out["stop_reason"] = why
            if math.isfinite(period) and out["regime"] == "periodic":
                # the last period, and its change to come as its spread (the first cycles
                # are still transient)
                out.update(period=period, period_std=change)
        return out

    def empty_summary(self) -> dict[str, Any]:
        return {"regime": "other", "n_snaps": 0}

    # ------------------------------------------------------------------ the static beam
    def static(self) -> dict[str, Any]:
        """The buckled state itself (``time.t_end = 0``), beside the exact elastica."""
        rod, (end,) = self.problem.rod, self.problem.constraints
        res = buckled_state(
            self.problem,
            steps=self.continuation_steps,
            direction=self.direction,
            backend_name=self.backend,
        )
        k0 = np.zeros(rod.n_joints)
        x = positions(rod, res.theta)
        exact = clamped_first_mode(float(end.target[0]), rod.length, rod.stiffness)
        summary = {
            "status": "ok" if res.success else "failed",
            "reason": "" if res.success else res.message,
            "mid_height": mid_height(rod, res.theta),
            "force_x": float(res.force[0]),
            "force_y": float(res.force[1]),
            "clamp_moment": float(abs(moments(rod, res.theta, k0)[0])),
            "energy": res.energy,
            "stable": bool(res.stable),
            "newton_iterations": int(res.nit),
            "exact_mid_height": exact.mid_height * self.direction,
            "exact_force_x": -exact.force,
            "exact_energy": exact.energy,
        }
        shapes = Table(
            SHAPE_COLUMNS,
            {
                "t": np.zeros(rod.n_nodes),
                "node": np.arange(rod.n_nodes),
                "s": np.arange(rod.n_nodes) * rod.h,
                "x": x[:, 0],
                "y": x[:, 1],
                "theta": node_tangents(rod, res.theta),
                "kappa0": np.zeros(rod.n_nodes),
            },
        )
        return {"summary": summary, "shapes": shapes}


registry.SCENES.register(
    "clamped", ClampedScene, "a doubly clamped buckled beam that snaps under light", SECTION
)
