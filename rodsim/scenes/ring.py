"""Scene: the closed ring rolling on the ground under light (supplement, section A.1).

The ring of ``N - 1`` distinct segments freezes segment 1 at angle 0 and imposes closure
``x_N = x_1`` (:meth:`rodsim.mechanics.rod.Rod.ring`, :func:`rodsim.mechanics.constraints.closure`).
 It is
initialised as a circle: ``theta^i = (i - 1) h / R`` with ``R = L / (2 pi)``, which closes
exactly.

The ring's geometry (its circle, its centre of mass, the contact with the ground and rolling
without slip) is :mod:`rodsim.scenes.ring_contact`, shared with the travelling wave.

The :class:`~rodsim.scenes.ring_contact.ContactTracker` follows the contact and the distance rolled
from step to step; :class:`RingScene` records the rolling, detects contact jumps (a finite roll
in no time: the ring tumbles) and measures the steady velocity.  The small-``Lambda`` linear
theory is in :mod:`rodsim.mechanics.theory`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rodsim.core import registry
from rodsim.core.records import EVENT_COLUMNS
from rodsim.core.registry import POSITIVE, Section, rule
from rodsim.core.status import RingRegime, RunStatus
from rodsim.kernels.backend import solve as backend_solve
from rodsim.mechanics.prescribed import discretize
from rodsim.scenes.base import Scene
from rodsim.scenes.ring_contact import (
    CONTACTS,
    ContactTracker,
    centre_of_mass,
    circle_angles,
    find_contact,
    ring_problem,
)
from rodsim.stepping.dynamics import light_target
from rodsim.stepping.timeloop import LoopResult

__all__ = ["RING_METHODS", "SECTION", "RingScene", "is_steady"]


RING_METHODS = registry.RING_METHODS
"""How the steady velocity is found (a config's ``ring.method``): time stepping, or the
travelling wave directly (:mod:`rodsim.bifurcation.steady_ring`)."""
RING_METHODS.register("time", doc="step the rolling in time")
RING_METHODS.register("steady", doc="solve for the steady rolling wave directly")


def is_steady(cfg: dict[str, Any]) -> bool:
    """Whether ``cfg`` asks for the ring's steady rolling wave, solved directly
    (``ring.method: steady``, :mod:`rodsim.bifurcation.steady_ring`), rather than stepped in
    time."""
    return cfg.get("scene") == "ring" and cfg["ring"]["method"] == "steady"


TUMBLE_JUMPS = 10
"""A ring whose contact jumped this often within one steady-state window is tumbling: the run
stops there (an adaptive step would otherwise crawl through the discontinuities)."""


def _six_windows(cfg: dict[str, Any]) -> float:
    """6 ring.window (30 tau)"""
    return 6.0 * cfg["ring"]["window"]


SECTION = Section(
    "ring",
    defaults={"method": "time", "contact": "continuous", "window": 5.0, "steady_rtol": 1e-2},
    rules={
        "ring.method": rule(
            "choice",
            "time: step the rolling in time; steady: solve for the steady rolling wave "
            "directly (Newton, continuation in theta_I from 0; uniform light, always on)",
            choices=RING_METHODS,
        ),
        "ring.contact": rule(
            "choice",
            "contact point: continuous (between nodes) or node-shift (the supplement's)",
            choices=CONTACTS,
        ),
        "ring.window": rule("float", "window of the steady-velocity average", "tau", **POSITIVE),
        "ring.steady_rtol": rule(
            "float",
            "largest relative change of the velocity between the last two windows for a "
            "steady state",
            **POSITIVE,
        ),
    },
    # the counter-clockwise ring's lit face is its outer (bottom) face: its top face is the
    # inner one, which light never reaches; its headline, the steady velocity, is measured
    # over the last two windows after it has settled: six windows by default (30 tau)
    scene_defaults={"light.faces": "outer", "time.t_end": _six_windows},
    unused=("rod.clamp",),  # a closed ring has no clamps
)
"""The config section ``ring`` and the defaults the ring gives other sections."""


class RingScene(Scene):
    """The ring under light (``light``) or a prescribed ``kappa0`` (``program``).

    Steady state: the mean velocity over the last ``window`` tau and over the window before it
    differ by at most ``steady_rtol`` times the velocity (absolute floor ``1e-9 L/tau``); the
    steady velocity is the last window's mean.  Contact jumps (the tracked resting minimum
    vanished) are counted; late ones make the regime ``tumbling``.

    Parameters
    ----------
    problem : EquilibriumProblem
        From :func:`ring_problem`.
    light : rodsim.mechanics.light.Light, optional
    program : callable ``kappa0(s, t)``, optional
    contact : {"continuous", "node-shift"}
    window, steady_rtol : float
    """

    name = "ring"
    TIMESERIES_COLUMNS = [
        "t",
        "contact_s",
        "distance",
        "velocity",
        "com_x",
        "com_y",
        "energy",
        "mean_kappa0",
    ]
    EVENT_COLUMNS = EVENT_COLUMNS
    HEADLINES = ("steady_velocity",)
    MESH_PROBES = (-1, 0, 1)  # the lit edges fall at three places between the joints
    MESH_REFINEMENT = math.sqrt(2.0)  # a ring of N / 2 facets may not roll steadily

    def __init__(
        self,
        problem,
        *,
        light=None,
        program=None,
        contact="continuous",
        window=5.0,
        steady_rtol=1e-2,
        backend=None,
    ) -> None:
        if contact not in CONTACTS:
            raise ValueError(f"contact must be one of {CONTACTS}, got {contact!r}")
        super().__init__(problem, light, None, backend)
        if program is not None:
            self.program = lambda t: discretize(program, problem.rod, t)
        self.contact, self.window, self.steady_rtol = contact, window, steady_rtol
        self.tracker = ContactTracker(problem.rod, contact, 0.0, self.backend)

    @classmethod
    def from_config(cls, cfg: dict[str, Any]) -> RingScene:
        r, g = cfg["rod"], cfg["ring"]
        light, program = cls.drive_from_config(cfg)
        return cls(
            ring_problem(r["nodes"], r["length"], r["stiffness"]),
            light=light,
            program=program,
            contact=g["contact"],
            window=g["window"],
            steady_rtol=g["steady_rtol"],
            backend=cfg["solver"]["backend"],
        )

    @classmethod
    def headlines(cls, summary: dict) -> dict[str, float]:
        """The steady velocity of a rolling ring (a resting ring's regime is its result)."""
        v = summary.get("steady_velocity")
        if summary.get("regime") != RingRegime.ROLLING.value or not isinstance(v, float):
            return {}
        return {"steady_velocity": v} if np.isfinite(v) else {}

    @classmethod
    def measurement_errors(cls, cfg: dict, summary: dict) -> dict[str, float]:
        """How well the window mean measures the velocity: the change of the mean velocity
        between the last two windows, or its scatter over the windows that end within the
        last one (a velocity that oscillates, or a distance that advances in node-sized
        jumps, ``ring.contact: node-shift``), whichever is larger; plus, for node-shift
        contact, the resolution of its jump times (:func:`_node_shift_error`)."""
        change = float(summary.get("window_change", 0.0))
        scatter = float(summary.get("window_scatter", 0.0))
        jumps = float(summary.get("node_shift_error", 0.0))
        window = max(change, scatter if np.isfinite(scatter) else 0.0)
        return {"steady_velocity": window + (jumps if np.isfinite(jumps) else 0.0)}

    @classmethod
    def headline_note(cls, summary: dict) -> str:
        jumps = float(summary.get("node_shift_error", 0.0))
        total = float(summary.get("steady_velocity_error", 0.0))
        if not (np.isfinite(jumps) and jumps > 0.5 * total):
            return ""
        return (
            f"; most of it ({jumps:.2g} L/tau) is node-shift contact, which jumps only at step "
            "ends, so that its jump times are known to a step: a smaller time.dt (for rk23, "
            "tighter tolerances), or ring.contact: continuous"
        )

    def initial(self):
        rod = self.problem.rod
        k0 = self.program(0.0) if self.program is not None else np.zeros(rod.n_joints)
        eq = backend_solve(self.problem, k0, circle_angles(rod), backend=self.backend)
        if not eq.success:
            return f"initial state: {eq.message}"
        s_c = find_contact(rod, eq.theta, 0.0, self.contact).s
        self.tracker = ContactTracker(rod, self.contact, s_c, self.backend)
        return k0, eq

    def target(self):
        if self.light is None:
            return None
        return light_target(self.problem.rod, self.light, self.tracker.frame, self.backend)

    def model_options(self, eq) -> dict[str, Any]:
        return {"solver_options": {"mode": "newton"}}

    def lab_shape(self, state):
        return self._pose

    def record(self, state, check, log) -> str | None:
        lab, tang, s = self.tracker.update(state.t, state.eq.theta)
        self._pose = (lab, tang)
        com = centre_of_mass(lab)
        velocity = math.nan  # from the distance, once the run is over (:meth:`tables`)
        self.records.timeseries.add(
            state.t, s, self.tracker.X, velocity, com[0], com[1], state.eq.energy,
            float(np.mean(state.y)),
        )  # fmt: skip
        recent = [tj for tj in self.tracker.jumps if tj > state.t - self.window]
        if len(recent) >= TUMBLE_JUMPS:
            return (
                f"stopped at t={state.t:.4g}: tumbling ({len(recent)} contact jumps in "
                f"{self.window:g} tau)"
            )
        return None

    def headline_from(self, t_final: float) -> float:
        return t_final - 2 * self.window  # the steady velocity's two windows

    def summarise(self, loop: LoopResult) -> dict[str, Any]:
        status = (
            "stopped"
            if loop.stopped
            else ("completed" if loop.status is RunStatus.OK else loop.status.value)
        )
        return _steady_summary(
            self.records.timeseries,
            self.window,
            self.steady_rtol,
            status,
            loop.message,
            self.tracker,
        )

    def empty_summary(self) -> dict[str, Any]:
        return {"regime": RingRegime.NONE.value, "steady": False, "steady_velocity": float("nan")}

    def summary_extras(self) -> dict[str, Any]:
        return {"contact_jumps": len(self.tracker.jumps) + len(self.tracker.round_jumps)}

    def verdict_applies(self, summary: dict) -> bool:
        return summary["regime"] != RingRegime.TUMBLING.value

    def inaccuracy_note(self, summary: dict) -> str:
        t_last = self.records.timeseries.last("t")
        late = [tj for tj in self.tracker.round_jumps if tj > t_last - 2 * self.window]
        if not late:
            return ""
        return (
            f"; the contact of the nearly round ring jumped {len(late)} times in the last "
            f"{2 * self.window:g} tau: quasi-static rolling may not exist here"
        )

    def tables(self):
        ts, ev = super().tables()
        if len(ts) > 1:
            ts["velocity"] = np.gradient(ts["distance"].astype(float), ts["t"].astype(float))
        return ts, ev


def _steady_summary(
    ts, window: float, rtol: float, status: str, msg: str, tracker: ContactTracker
) -> dict:
    """The steady-velocity criterion and the ring's regime.

    ``regime``: ``rolling`` (steady, moving), ``resting`` (steady, ``|v| <= 1e-9``),
    ``tumbling`` (the resting contact was lost, or it jumped during the last two windows:
    no quasi-static rolling), ``not-steady`` (velocity still changing, or the contact of a
    nearly round ring jumped during the last two windows, so that it is ill-defined) or ``-``
    (the run did not complete).  A contact that jumped while the velocity was measured never
    gives ``rolling``.  ``status``: the loop's (``completed``, ``stopped`` or a failure).
    """
    base = {
        "status": "ok" if status in ("completed", "stopped") else status,
        "reason": "" if status == "completed" else msg,
        "regime": RingRegime.NONE.value,
        "steady": False,
        "steady_velocity": float("nan"),
        "window_change": float("nan"),
        "window_scatter": float("nan"),
        "time_to_steady": float("nan"),
        "direction": 0,
    }
    if status == "stopped":
        return {**base, "regime": RingRegime.TUMBLING.value}
    if status != "completed":
        return base
    t = ts.column("t")
    why = _why_not_rolling(t[-1], window, tracker)
    if why is not None:
        regime, reason = why
        out = {**base, "regime": regime, "reason": reason}
        if regime == RingRegime.NONE.value:  # too short to measure: no headline, not ok
            out["status"] = RunStatus.INCOMPLETE.value
        return out
    out = {**base, **_velocity(t, ts.column("distance"), window, rtol)}
    out["node_shift_error"] = _node_shift_error(t, window, out, tracker)
    return out


def _node_shift_error(t: np.ndarray, window: float, out: dict, tracker: ContactTracker) -> float:
    """The velocity error of node-shift contact: the contact moves by a whole segment ``h``
    only at the end of a step, so the time of each jump, and the period ``h / |v|`` of the
    jumps, is known to a step ``dt`` only: ``|v| dt / (h / |v|) = v^2 dt / h`` (``dt`` the
    longest step of the last window).  A step-locked rolling is exactly periodic, which the
    scatter of the windows and a companion at ``2 dt`` do not see.  0 for continuous
    contact, which moves between the nodes."""
    v = out.get("steady_velocity", float("nan"))
    if tracker.method != "node-shift" or not np.isfinite(v):
        return 0.0
    last = t[t >= t[-1] - window]
    dt = float(np.max(np.diff(last))) if len(last) > 1 else 0.0
    return float(v * v * dt / tracker.rod.h)


def _why_not_rolling(t_last: float, window: float, tracker: ContactTracker):
    """``(regime, reason)`` when the run cannot give a steady velocity, else None."""
    if tracker.tumbled:
        return RingRegime.TUMBLING.value, "lost the resting contact (the ring tumbles)"
    late = [tj for tj in tracker.jumps if tj > t_last - 2 * window]
    if late:
        return RingRegime.TUMBLING.value, (
            f"the resting contact jumped {len(late)} times in the last {2 * window:g} tau "
            f"(first at t={late[0]:.4g}): no quasi-static rolling (it tumbles, or dt is too "
            "coarse to follow the roll)"
        )
    if t_last < 2 * window:
        return RingRegime.NONE.value, (
            f"t_end = {t_last:g} tau is shorter than the two windows ({2 * window:g} tau) the "
            f"steady velocity is measured over: set time.t_end to {6 * window:g} or more (or "
            "a shorter ring.window)"
        )
    late_round = [tj for tj in tracker.round_jumps if tj > t_last - 2 * window]
    if late_round:
        return RingRegime.NOT_STEADY.value, (
            f"the contact of the nearly round ring jumped {len(late_round)} times in the "
            f"last {2 * window:g} tau: its resting point is ill-defined, no steady rolling"
        )
    return None


def _velocity(t: np.ndarray, X: np.ndarray, window: float, rtol: float) -> dict:
    """The mean velocity over the last window, its change from the window before, the regime
    and the time the running velocity settled."""

    def mean_v(a, b):
        return (np.interp(b, t, X) - np.interp(a, t, X)) / (b - a)

    v1 = mean_v(t[-1] - window, t[-1])
    v0 = mean_v(t[-1] - 2 * window, t[-1] - window)
    err = abs(v1 - v0)
    steady = err <= max(rtol * abs(v1), 1e-9)
    ends = t[t >= t[-1] - window]  # the windows that end within the last one
    scatter = float(np.max(np.abs(mean_v(ends - window, ends) - v1))) if len(ends) else 0.0
    out = {
        "steady_velocity": float(v1) if steady else float("nan"),
        "window_change": float(err),
        "window_scatter": scatter,
        "steady": bool(steady),
        "direction": int(np.sign(v1)) if steady and abs(v1) > 1e-9 else 0,
    }
    if not steady:  # no steady velocity by t_end: the run has no headline
        out["regime"] = RingRegime.NOT_STEADY.value
        out["status"] = RunStatus.INCOMPLETE.value
        out["reason"] = (
            f"velocity still changing: |dv| = {err:.3g} L/tau between the last two windows "
            f"of {window:g} tau (more than ring.steady_rtol = {rtol:g} of it): a longer "
            "time.t_end, or a longer ring.window if the velocity oscillates"
        )
        return out
    out["regime"] = RingRegime.ROLLING.value if abs(v1) > 1e-9 else RingRegime.RESTING.value
    # time to steady: first time after which the 1-tau running velocity stays within 1%
    w = min(1.0, window)
    tt = t[t >= t[0] + w]
    vr = np.array([mean_v(s - w, s) for s in tt])
    bad = np.nonzero(np.abs(vr - v1) > max(0.01 * abs(v1), 1e-9))[0]
    if not len(bad):
        out["time_to_steady"] = float(tt[0])
    else:
        out["time_to_steady"] = float(tt[bad[-1] + 1]) if bad[-1] + 1 < len(tt) else float("nan")
    return out


registry.SCENES.register("ring", RingScene, "a ring rolling on the ground under light", SECTION)
