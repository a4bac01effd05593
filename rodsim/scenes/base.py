"""What a scene is, and :func:`run_scene`, which runs any scene through the one time loop.

A scene (:class:`Scene`) says what is simulated: its equilibrium problem, its initial state,
what drives ``kappa0`` (light, or a prescribed program), what it checks and records at each
accepted step, what it does when its equilibrium branch ends, its summary and its table
columns.  Everything else is the same for every scene and lives here: the model and the
stepper, the time loop (:func:`rodsim.stepping.timeloop.integrate`), the shape cadence, ``kappa0``
at the nodes, progress, the error estimate of ``kappa0`` and its verdict, the work counters and the
tables.  A new scene is one file: subclass :class:`Scene`, fill in the hooks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rodsim.core.records import RowLog, shape_block, shape_log
from rodsim.core.status import RunStatus
from rodsim.core.table import Table
from rodsim.kernels.backend import choose
from rodsim.mechanics.light import Light
from rodsim.mechanics.prescribed import program_from_config
from rodsim.mechanics.rod import node_tangents, positions
from rodsim.stepping.accuracy import kappa_verdict
from rodsim.stepping.dynamics import QuasiStatic
from rodsim.stepping.steppers import STEPPERS, State, make_stepper
from rodsim.stepping.timeloop import ErrorLog, Hooks, LoopResult, integrate

__all__ = ["Records", "Scene", "SceneRun", "TimeSettings", "run_scene"]


@dataclass(frozen=True)
class TimeSettings:
    """The ``time`` (and ``output``) settings of a run (units of tau)."""

    t_end: float
    dt: float
    integrator: str = "exponential"
    rtol: float = 1e-5
    atol: float = 1e-7
    tolerance: float = 0.05
    max_steps: int = 10_000_000
    shape_every: float = 0.0
    error_estimate: str = "auto"  # "auto": embedded where the scheme has one; "companion"

    @classmethod
    def from_config(cls, cfg: dict[str, Any]) -> TimeSettings:
        t = cfg["time"]
        return cls(
            t["t_end"],
            t["dt"],
            t["integrator"],
            t["rtol"],
            t["atol"],
            t["tolerance"],
            t["max_steps"],
            cfg["output"]["shape_every"],
            t["error_estimate"],
        )

    def as_dict(self) -> dict[str, Any]:
        return {"integrator": self.integrator, "dt": self.dt, "rtol": self.rtol}


class Records:
    """What a run records: time-series rows and shapes (:class:`rodsim.core.records.RowLog`),
    events (dicts: a few per run).

    Parameters
    ----------
    shape_every : float
        The interval between recorded shapes (tau; 0: the first only).
    columns : sequence of str
        The time series' columns (the scene's ``TIMESERIES_COLUMNS``).
    """

    def __init__(self, shape_every: float = 0.0, columns: Sequence[str] = ()) -> None:
        self.shape_every = shape_every
        self.timeseries = RowLog(columns)
        self.events: list[dict] = []
        self.shapes = shape_log()
        self.next_shape = 0.0

    def shape(self, rod, t: float, x: np.ndarray, tangents: np.ndarray, kappa0: np.ndarray):
        """Record the shape at ``t`` (lab positions, tangents, ``kappa0`` at the joints)."""
        self.shapes.extend(shape_block(t, rod.h, x, tangents, rod.kappa0_at_nodes(kappa0)))

    @property
    def last_shape_time(self) -> float | None:
        return self.shapes.last("t") if len(self.shapes) else None


@dataclass
class SceneRun:
    """The result of :func:`run_scene`: summary and tables (:class:`rodsim.core.table.Table`)."""

    summary: dict
    timeseries: Table
    events: Table
    shapes: Table
    estimate: dict | None = None  # the embedded estimate (:meth:`Scene.headline_estimate`)

    @property
    def ok(self) -> bool:
        return self.summary.get("status") == RunStatus.OK.value


class Scene(Hooks):
    """Base of the scenes.  Subclasses set the class attributes and fill in the hooks.

    Attributes
    ----------
    name : str
    TIMESERIES_COLUMNS, EVENT_COLUMNS : list of str
        The scene's table columns.
    problem : EquilibriumProblem
    light : Light or None
    program : callable ``program(t) -> kappa0`` (prescribed drive) or None
    backend : {"compiled", "numpy"}
        Where the hot path runs (:mod:`rodsim.kernels.backend`; ``$RODSIM_BACKEND`` overrides).
    """

    name = "scene"
    TIMESERIES_COLUMNS: list[str] = ["t"]
    EVENT_COLUMNS: list[str] = ["t"]

    def __init__(self, problem, light=None, program=None, backend: str | None = None) -> None:
        self.problem = problem
        self.light = light
        self.program = program
        self.backend = choose(backend)
        self.records = Records(columns=self.TIMESERIES_COLUMNS)
        self.progress: Callable[[float, float], None] | None = None
        self.settings = TimeSettings(0.0, 1.0)  # set by run_scene
        self.t_end = 0.0

    @staticmethod
    def drive_from_config(cfg: dict[str, Any]):
        """``(light, program)`` of a config: one of them, as its ``drive`` says."""
        if cfg["drive"] == "light":
            return Light.from_config(cfg["light"]), None
        return None, program_from_config(cfg)

    # ------------------------------------------------------------- what a scene says
    def initial(self) -> tuple[np.ndarray, Any] | str:
        """``(kappa0, equilibrium)`` at ``t = 0``, or the reason there is none."""
        raise NotImplementedError

    def target(self) -> Callable | None:
        """``T(t, kappa0, eq)`` of the light (None for a prescribed program)."""
        return None

    def model_options(self, eq) -> dict[str, Any]:
        """Options of :class:`rodsim.stepping.dynamics.QuasiStatic` (branch guard, solver mode)."""
        return {}

    def kappa_bound(self) -> float:
        """``max |kappa0|`` beyond which the run has diverged."""
        return 1e6

    HEADLINES: tuple[str, ...] = ()
    MESH_PROBES: tuple[int, ...] = (0,)
    """The coarser meshes of the mesh error, ``(N + 1) // 2 + j``
    (:mod:`rodsim.stepping.mesh_error`)."""
    MESH_REFINEMENT = 2.0
    """The ratio ``h' / h`` of the coarser meshes (about)."""
    MESH_EXTRAPOLATES = False
    """Whether the headlines' mesh error is a clean power series of ``h``, so that they may be
    extrapolated in the mesh (:func:`rodsim.stepping.mesh_error.extrapolate`)."""

    @classmethod
    def headline_names(cls, summary: dict) -> tuple[str, ...]:
        """The headlines a summary of this scene may have (:attr:`HEADLINES`)."""
        return cls.HEADLINES

    @classmethod
    def headline_note(cls, summary: dict) -> str:
        """What to add to the reason of an inaccurate headline (what dominates its error)."""
        return ""

    def max_step(self, settings: TimeSettings) -> float:
        """Largest step of an adaptive scheme."""
        return math.inf

    def breakpoints(self) -> tuple[float, ...]:
        return self.light.breakpoints() if self.light is not None else ()

    def record(self, state: State, check, log: ErrorLog) -> str | None:
        """Record an accepted state (time-series row); a string stops the run."""
        return None

    def lab_shape(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """Lab-frame node positions and tangent angles of ``state``."""
        return positions(self.problem.rod, state.eq.theta), node_tangents(
            self.problem.rod, state.eq.theta
        )

    def headline_from(self, t_final: float) -> float:
        """Time from which the headline is measured (the span of ``kappa_rel_error``)."""
        return -math.inf

    def summarise(self, loop: LoopResult) -> dict[str, Any]:
        """The scene's summary (with ``status`` and ``reason``) from the loop's result."""
        return {
            "status": loop.status.value,
            "reason": "" if loop.status is RunStatus.OK else loop.message,
        }

    def empty_summary(self) -> dict[str, Any]:
        """The summary of a run that could not start (before its status and reason)."""
        return {}

    def summary_extras(self) -> dict[str, Any]:
        """Columns after the error estimate (before the work counters)."""
        return {}

    def verdict_applies(self, summary: dict) -> bool:
        """Whether an inaccurate ``kappa0`` estimate downgrades this summary."""
        return True

    def inaccuracy_note(self, summary: dict) -> str:
        """Added to the reason of an ``inaccurate`` verdict."""
        return ""

    def headline_estimate(self, summary: dict) -> dict[str, float] | None:
        """The headlines of the exact solution as the run's own (embedded) error estimate
        sees them, their differences from ``summary``'s being the estimate of their errors;
        None when the scene has no such estimate (a companion run then gives it)."""
        return None

    def tables(self) -> tuple[Table, Table]:
        """The time-series and events tables, with the scene's columns."""
        ts = self.records.timeseries.table()
        return ts, Table.from_records(self.records.events, self.EVENT_COLUMNS)

    # ------------------------------------------------------------- the loop's hooks
    def accepted(self, state: State, check, log: ErrorLog) -> str | None:
        why = self.record(state, check, log)
        self.shape_if_due(state)
        if self.progress is not None:
            self.progress(state.t, self.t_end)
        return why

    def shape(self, state: State) -> None:
        x, tangents = self.lab_shape(state)
        self.records.shape(self.problem.rod, state.t, x, tangents, state.y)

    def shape_if_due(self, state: State) -> None:
        rec = self.records
        if state.t >= rec.next_shape - 1e-12:
            self.shape(state)
            rec.next_shape += rec.shape_every if rec.shape_every > 0 else math.inf


def _stepper_for(scene: Scene, settings: TimeSettings, model) -> Any:
    name = "program" if scene.program is not None else settings.integrator
    return make_stepper(
        name,
        model,
        kappa_bound=scene.kappa_bound(),
        rtol=settings.rtol,
        atol=settings.atol,
        program=scene.program,
    )


def _unstable_up_front(scene: Scene, settings: TimeSettings) -> str | None:
    """A fixed-step scheme run past its stability limit: say so instead of running."""
    cls = STEPPERS[settings.integrator]
    if scene.program is None and not cls.adaptive and settings.dt >= cls.max_stable_step:
        return (
            f"{cls.description} is unstable for dt >= {cls.max_stable_step:g} tau "
            f"(dt={settings.dt:g})"
        )
    return None


def _fail(scene: Scene, status: RunStatus, reason: str) -> SceneRun:
    """A run that could not start: the scene's summary columns, with status and reason."""
    summary = {**scene.empty_summary(), "status": status.value, "reason": reason}
    ts, ev = scene.tables()
    return SceneRun(summary, ts, ev, scene.records.shapes.table())


def run_scene(scene: Scene, settings: TimeSettings, progress: Callable | None = None) -> SceneRun:
    """Run ``scene`` from ``t = 0`` to ``settings.t_end`` through the one time loop.

    ``progress(t, t_end)``, if given, is called at every accepted step.
    """
    scene.records = Records(settings.shape_every, scene.TIMESERIES_COLUMNS)
    scene.progress, scene.settings, scene.t_end = progress, settings, settings.t_end
    why = _unstable_up_front(scene, settings)
    if why is not None:
        return _fail(scene, RunStatus.UNSTABLE, why)
    init = scene.initial()
    if isinstance(init, str):
        return _fail(scene, RunStatus.FAILED, init)
    k0, eq = init
    target = scene.target()
    model = QuasiStatic(
        scene.problem,
        target if target is not None else (lambda t, k, e: k),
        eq.theta,
        eq.multipliers,
        k0,
        backend=scene.backend,
        **scene.model_options(eq),
    )
    stepper = _stepper_for(scene, settings, model)
    state = stepper.start(0.0, k0, eq)
    loop = integrate(
        stepper,
        state,
        settings.t_end,
        scene,
        dt=settings.dt,
        max_step=scene.max_step(settings),
        breakpoints=scene.breakpoints(),
        max_steps=settings.max_steps,
    )
    if scene.records.last_shape_time != loop.state.t:
        scene.shape(loop.state)
    summary = _summary(scene, settings, loop, model, stepper)
    ts, ev = scene.tables()
    estimate = scene.headline_estimate(summary)
    return SceneRun(summary, ts, ev, scene.records.shapes.table(), estimate)


_JUDGED = (RunStatus.OK.value, RunStatus.INCOMPLETE.value)
"""The statuses whose natural curvature's error is judged: an incomplete run's too, since
its step may be what is wrong with it."""


def _summary(scene: Scene, settings: TimeSettings, loop: LoopResult, model, stepper) -> dict:
    """The scene's summary, the error estimate of ``kappa0`` and its verdict, the counters."""
    summary = scene.summarise(loop)
    err, rel = loop.log.relative(scene.headline_from(loop.state.t))
    if stepper.name == "program":
        err = rel = 0.0
    elif summary["status"] in _JUDGED and scene.verdict_applies(summary):
        verdict = kappa_verdict(rel, settings.tolerance, settings.as_dict())
        if verdict is not None:  # inaccurate before incomplete: a longer run would not help
            before = summary.get("reason") if summary["status"] != RunStatus.OK.value else ""
            summary["status"], summary["reason"] = verdict
            summary["reason"] += scene.inaccuracy_note(summary)
            summary["reason"] += f"; and {before}" if before else ""
    summary.update({"kappa_error": err, "kappa_rel_error": rel})
    summary.update(scene.summary_extras())
    summary.update(
        {
            "solves": model.stats.solves,
            "newton_iterations": model.stats.newton_iterations,
            "t_final": loop.state.t,
        }
    )
    return summary
