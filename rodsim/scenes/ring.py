"""Scene: the closed ring rolling on the ground under light (supplement, section A.1).

The ring of ``N - 1`` distinct segments freezes segment 1 at angle 0 and imposes closure
``x_N = x_1`` (:meth:`rodsim.rod.Rod.ring`, :func:`rodsim.constraints.closure`).  It is
initialised as a circle: ``theta^i = (i - 1) h / R`` with ``R = L / (2 pi)``, which closes
exactly.

Rolling on flat ground (supplement A.1, with a continuous contact point).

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

The :class:`ContactTracker` follows the contact and the distance rolled from step to step;
:class:`RingScene` records the rolling, detects contact jumps (a finite roll in no time: the
ring tumbles) and measures the steady velocity.  The small-``Lambda`` linear theory is in
:mod:`rodsim.theory`.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from scipy.interpolate import CubicSpline

from rodsim import rod as rodmod
from rodsim.backend import light_target
from rodsim.backend import solve as backend_solve
from rodsim.constraints import closure
from rodsim.equilibrium import EquilibriumProblem
from rodsim.prescribed import discretize
from rodsim.records import EVENT_COLUMNS
from rodsim.rod import Rod
from rodsim.scenes.base import Scene
from rodsim.status import RingRegime, RunStatus
from rodsim.timeloop import LoopResult

__all__ = [
    "ContactTracker",
    "RingScene",
    "centre_of_mass",
    "circle_angles",
    "find_contact",
    "ring_problem",
]


def ring_problem(n_nodes: int, length: float = 1.0, stiffness: float = 1.0) -> EquilibriumProblem:
    """Ring rod with its closure constraint."""
    rod = Rod.ring(n_nodes, length, stiffness)
    return EquilibriumProblem(rod, (closure(rod),))


def circle_angles(rod: Rod) -> np.ndarray:
    """Free angles of the circle of perimeter ``L`` (segment 1 horizontal)."""
    radius = rod.length / (2 * np.pi)
    i = np.arange(1, rod.n_free + 1)
    return i * rod.h / radius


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


CONTACTS = ("continuous", "node-shift")
"""The contact schemes (a config's ``ring.contact``)."""

RING_METHODS = ("time", "steady")
"""How the steady velocity is found (a config's ``ring.method``): time stepping, or the
travelling wave directly (:mod:`rodsim.steady`)."""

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
    curve = (spl, spl.derivative(1), spl.derivative(2))
    ref = _circle_spline(rod.n_nodes, L)
    s, ok = _contact_newton(curve, ref, c, s_guess % L, rod.h, L)
    jumped = False
    if not ok:
        # the tracked minimum vanished: roll downhill (node distances) from the guess
        i, _ = _downhill(r2_nodes, int(round(s_guess / rod.h)) % (rod.n_nodes - 1))
        s, ok = _contact_newton(curve, ref, c, s_nodes[i], rod.h, L)
        jumped = True
    return Contact(s, spl(s), c, ok, jumped)


def _contact_newton(curve, ref, c: np.ndarray, s: float, h: float, L: float):
    """Newton on the stationarity of ``|p(s) - c|^2 / 2`` from ``s``: ``(s, found)``.

    The same quantity for the spline of the undeformed polygon is subtracted: its O(h^4)
    wiggle between nodes is not a property of the shape, and on a nearly round ring it would
    pick the contact (node to node).  ``found`` is False when ``s`` is not at a minimum.
    """
    spl, d1, d2 = curve
    for _ in range(40):
        p, dp, ddp = spl(s), d1(s), d2(s)
        g0, gp0 = _wiggle(ref, s)
        g = dp @ (p - c) - g0
        if abs(g) <= 1e-14 * L * L:
            return s, True  # stationary (a circle is neutral everywhere: keep the guess)
        gp = ddp @ (p - c) + dp @ dp - gp0
        if gp <= 1e-12:
            return s, False  # not a minimum of the distance here
        step = float(np.clip(g / gp, -2 * h, 2 * h))
        s = (s - step) % L
        if abs(step) < 1e-13 * L:
            return s, True
    return s, False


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


class ContactTracker:
    """The contact point and the distance rolled, followed from one accepted state to the next.

    Parameters
    ----------
    rod : Rod
    method : {"continuous", "node-shift"}
    s_c : float
        The initial contact arc length.
    backend : {"numpy", "compiled"}
    """

    def __init__(self, rod: Rod, method: str, s_c: float, backend: str = "numpy") -> None:
        self.rod, self.method, self.backend = rod, method, backend
        self.s_c, self.X = s_c, 0.0
        self.settled = False  # the ring has stopped being round: X counts from then
        self.tumbled = False  # the resting contact was lost on a deformed ring
        self.jumps: list[float] = []  # times of contact jumps on a deformed ring
        self.round_jumps: list[float] = []  # ... and on a nearly round one

    def _compiled(self, theta: np.ndarray, dist: float):
        """``(lab, tangents, s, ok, jumped, roundness)`` from the kernel."""
        from rodsim.backend import circle_reference, kernels, rod_arrays

        rod, ra = self.rod, rod_arrays(self.rod)
        ref = circle_reference(rod.n_nodes, rod.length)
        return kernels().ring_frame(
            theta,
            ra["ends"],
            ra["frozen"],
            rod.h,
            rod.length,
            self.s_c,
            self.method == "node-shift",
            ref[0],
            ref[1],
            ref[2],
            dist,
            NODE_SHIFT_JUMP,
        )

    def frame(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lab positions and tangents of ``theta`` resting on the tracked contact (the
        light's frame; nothing is updated)."""
        if self.backend == "compiled":
            return self._compiled(theta, self.X)[:2]
        s, pp, cc, _, _ = find_contact(self.rod, theta, self.s_c, self.method)
        lab, tang, _ = lab_pose(self.rod, theta, s, pp, cc, self.X)
        return lab, tang

    def update(self, t: float, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Move the contact to ``theta``'s; returns the lab positions, tangents and ``s_c``."""
        rod = self.rod
        if self.backend == "compiled":
            lab, tang, s, ok, jumped, roundness = self._compiled(theta, 0.0)
        else:
            s, pp, cc, ok, jumped = find_contact(rod, theta, self.s_c, self.method)
            roundness = _roundness(rod, theta)
        round_now = roundness <= ROUND_TOL
        if jumped and t > 0:
            # on a nearly round ring the contact is ill-defined: its jumps are not tumbles
            (self.round_jumps if round_now else self.jumps).append(t)
        if not ok and not round_now:
            # a nearly circular ring is nearly neutral: the contact is then ill-defined at the
            # level of the spline's O(h^2) artefacts, which is harmless; a lost minimum on a
            # clearly deformed ring means it tumbles
            self.tumbled = True
        # the distance rolled counts from the moment the ring stops being round: before, its
        # rest point is undefined (a circle rests anywhere) and moving it is no rolling
        self.settled = self.settled or not round_now
        if self.settled:
            self.X += ((s - self.s_c + 0.5 * rod.length) % rod.length) - 0.5 * rod.length
        self.s_c = s
        if self.backend == "compiled":
            lab[:, 0] += self.X
        else:
            lab, tang, _ = lab_pose(rod, theta, s, pp, cc, self.X)
        return lab, tang, s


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
    light : rodsim.light.Light, optional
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
        self.records.timeseries.append(
            {
                "t": state.t,
                "contact_s": s,
                "distance": self.tracker.X,
                "com_x": com[0],
                "com_y": com[1],
                "energy": state.eq.energy,
                "mean_kappa0": float(np.mean(state.y)),
            }
        )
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
        t_last = self.records.timeseries[-1]["t"]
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
            ts["velocity"] = np.gradient(ts["distance"].to_numpy(), ts["t"].to_numpy())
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
    t = np.array([r["t"] for r in ts])
    why = _why_not_rolling(t[-1], window, tracker)
    if why is not None:
        regime, reason = why
        out = {**base, "regime": regime, "reason": reason}
        if regime == RingRegime.NONE.value:  # too short to measure: no headline, not ok
            out["status"] = RunStatus.INCOMPLETE.value
        return out
    out = {**base, **_velocity(t, np.array([r["distance"] for r in ts]), window, rtol)}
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
