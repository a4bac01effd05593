"""Where the lit static state of a clamped rod ends: continuation in ``Lambda`` (:func:`follow`),
and the boundary itself continued in a second parameter (:func:`trace`), each point one solve
of an augmented system (:mod:`rodsim.bifurcation.lit_systems`).

One parameter (:func:`follow`).  From the unlit state, the steady states ``F(x; Lambda) = 0``
of :mod:`rodsim.bifurcation.lit_state` are followed by pseudo-arclength continuation in
``Lambda`` (Keller; unknowns ``(theta, lam / lam_s, Lambda)``, ``lam_s`` the multipliers' scale
at the start).  Three indicators are watched between steps; the first that changes sign ends
the stable state:

* ``elastic`` -- the lowest eigenvalue of the Lagrangian Hessian on the constraints' tangent
  space: the shape stops being an elastic minimum of its own natural curvature (the beam
  snaps through elastically, at once);
* ``fold`` -- the ``Lambda`` component of the tangent: the steady state ceases to exist;
* ``hopf`` -- the real part of the rightmost eigenvalue of the coupled dynamics, a complex
  pair (a real one crossing alone is reported as ``unstable``).

A step in which two change is halved until one does.

The boundary (:func:`trace`).  In the second parameter ``p`` (``theta_I``, the end distance,
...) the boundary is traced point by point: a secant predictor from the last two points, then
the augmented Newton (:func:`rodsim.bifurcation.lit_systems.locate`,
:func:`~rodsim.bifurcation.lit_systems.locate_hopf`); a failed point halves the step.

References: H. B. Keller (1977); W. Govaerts (2000); E. Allgower and K. Georg (2003).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from rodsim.bifurcation import lit_state as ls
from rodsim.bifurcation.lit_systems import (
    BoundaryPoint,
    State,
    Work,
    bracket_growth,
    hopf_point,
    is_first,
    locate,
)

__all__ = [
    "Followed",
    "MAX_GROWTH",
    "follow",
    "trace",
]


@dataclass
class Followed:
    """The path of :func:`follow`: its states, the event that ended it (``kind`` one of
    :data:`KINDS`, or ``""`` when none before ``max_intensity``), the two states bracketing
    it, why it stopped, and the work."""

    states: list[State]
    kind: str = ""
    bracket: tuple[State, State] | None = None
    reason: str = ""
    work: Work = field(default_factory=Work)


class _Arc:
    """The scaled path ``Y = (theta, lam / lam_s, Lambda)`` of one lit rod."""

    def __init__(self, lit: ls.LitRod, lam_scale: float, work: Work) -> None:
        self.lit, self.work = lit, work
        n = lit.n_angles
        self.scale = np.ones(lit.problem.n_multipliers + n + 1)
        self.scale[n:-1] = lam_scale

    def unscale(self, y: np.ndarray) -> tuple[np.ndarray, float]:
        z = y * self.scale
        return z[:-1], float(z[-1])

    def scaled(self, x: np.ndarray, intensity: float) -> np.ndarray:
        return np.append(x, intensity) / self.scale

    def jac(self, y: np.ndarray) -> np.ndarray:
        x, lam = self.unscale(y)
        fx, fl = ls.jacobian(self.lit, x, lam)
        self.work.jacobians += 1
        return np.column_stack((fx, fl)) * self.scale[None, :]

    def tangent(self, y: np.ndarray, previous: np.ndarray) -> np.ndarray:
        m = np.vstack((self.jac(y), previous))
        rhs = np.zeros(y.size)
        rhs[-1] = 1.0
        t = np.linalg.solve(m, rhs)
        self.work.solves += 1
        t /= np.linalg.norm(t)
        return t if t @ previous >= 0 else -t

    def correct(self, y0: np.ndarray, t0: np.ndarray, ds: float, maxiter: int = 8):
        """Keller's corrector from ``y0 + ds t0``; None when it does not converge."""
        y = y0 + ds * t0
        tol = ls.tolerance(self.lit)
        for _ in range(maxiter):
            x, lam = self.unscale(y)
            r = np.append(ls.residual(self.lit, x, lam), t0 @ (y - y0) - ds)
            if np.linalg.norm(r[:-1]) < tol and abs(r[-1]) < 1e-12:
                return y
            m = np.vstack((self.jac(y), t0))
            try:
                y = y - np.linalg.solve(m, r)
            except np.linalg.LinAlgError:
                return None
            self.work.solves += 1
            if not np.all(np.isfinite(y)):
                return None
        return None

    def state(self, y: np.ndarray, t: np.ndarray) -> State:
        x, lam = self.unscale(y)
        return State(x, lam, t, ls.stability(self.lit, x, lam))


def _changed(a: State, b: State) -> list[str]:
    """The indicators that change sign from ``a`` to ``b``, as event kinds."""
    ia, ib = a.indicators(), b.indicators()
    out = []
    if ia["elastic"] > 0 >= ib["elastic"]:
        out.append("elastic")
    if ia["fold"] * ib["fold"] < 0:
        out.append("fold")
    if ia["growth"] < 0 <= ib["growth"] and ib["elastic"] > 0 and ia["elastic"] > 0:
        out.append("hopf" if abs(b.stab.rightmost.imag) > 1e-9 else "unstable")
    return out


def _first_of(kinds: list[str]) -> str:
    """The event of a step of length ``ds_fine`` in which several indicators changed."""
    for k in ("hopf", "unstable", "elastic", "fold"):
        if k in kinds:
            return k
    return kinds[0]


MAX_GROWTH = 16
"""The continuation's step grows (doubling every second step without an event) to this many
times its first step ``ds``."""


def follow(
    lit: ls.LitRod,
    x0: np.ndarray,
    sign: int = +1,
    max_intensity: float = 50.0,
    ds: float = 0.25,
    ds_min: float = 1e-9,
    ds_fine: float = 1e-5,
    max_steps: int = 5000,
    start: float = 0.0,
) -> Followed:
    """Follow the steady states from ``(x0, Lambda = 0)`` toward ``sign * Lambda > 0`` until
    the first event (see the module) or ``|Lambda| = max_intensity``.

    Parameters
    ----------
    lit : LitRod
    x0 : ndarray
        The unlit equilibrium ``(theta, lam)``, elastically stable.
    sign : {+1, -1}
        The direction in ``Lambda``.
    max_intensity : float
        Stop there (1/L).
    ds, ds_min : float
        The first and the smallest arclength step (scaled units).
    start : float
        The ``Lambda`` of ``x0`` (0: the unlit state), a stable steady state.
    ds_fine : float
        A step in which an indicator changes is halved down to this, advancing while none
        does, so the event the path meets first is the one that changes in the last step
        (a complex pair that crosses just before the elastic point is found as ``hopf``; the
        growth rate's jump through infinity at the elastic point itself is not a crossing).
        A step in which the growth rate alone crosses zero, both ends elastic minima, is
        not halved: that crossing is located in the step by :func:`locate_growth`.
    """
    work = Work()
    lam_scale = max(1.0, float(np.max(np.abs(x0[lit.n_angles :]), initial=0.0)))
    arc = _Arc(lit, lam_scale, work)
    y = arc.scaled(np.asarray(x0, dtype=float), start)
    t = np.zeros(y.size)
    t[-1] = float(np.sign(sign) or 1.0)
    t = arc.tangent(y, t)
    cur = arc.state(y, t)
    out = Followed([cur], work=work)
    if not cur.stab.stable:
        out.reason = f"the state at Lambda = {start:g} is not stable"
        return out
    step, refining = ds, False
    while work.steps < max_steps:
        yn = arc.correct(arc.scaled(cur.x, cur.intensity), cur.tangent, step)
        if yn is None:
            step *= 0.5
            if step < ds_min:
                out.reason = f"the continuation stalled at Lambda = {cur.intensity:.6g}"
                return out
            continue
        work.steps += 1
        nxt = arc.state(yn, arc.tangent(yn, cur.tangent))
        kinds = _changed(cur, nxt)
        alone = len(kinds) == 1 and kinds[0] in ("hopf", "unstable")
        if kinds and step > ds_fine and not alone:
            step, refining = 0.5 * step, True  # close in: the first event is then alone
            continue
        if kinds:
            out.states.append(nxt)
            out.kind, out.bracket = _first_of(kinds), (cur, nxt)
            return out
        out.states.append(nxt)
        cur = nxt
        if abs(cur.intensity) >= max_intensity:
            out.reason = f"no event up to |Lambda| = {max_intensity:g} /L"
            return out
        if not refining and work.steps % 2 == 0:
            step = min(2 * step, MAX_GROWTH * ds)
    out.reason = f"{max_steps} steps without an event"
    return out


def _predict(pts: list[BoundaryPoint], p: float) -> tuple[np.ndarray, float]:
    """The secant predictor of the state and ``Lambda`` at ``p`` from the last two points."""
    a = pts[-1]
    if len(pts) > 1 and pts[-2].param != a.param and pts[-2].kind == a.kind:
        r = (p - a.param) / (a.param - pts[-2].param)
        return a.x + r * (a.x - pts[-2].x), a.intensity + r * (a.intensity - pts[-2].intensity)
    return a.x, a.intensity


def _next_point(make, pts: list[BoundaryPoint], p: float) -> BoundaryPoint:
    a = pts[-1]
    x0, lam0 = _predict(pts, p)
    if a.kind in ("elastic", "fold"):
        return locate(make(p), a.kind, x0, lam0, a.null, p)
    if a.kind == "hopf":
        return hopf_point(make(p), x0, lam0, a, p)
    return bracket_growth(make(p), a.kind, x0, lam0, p, a.slope)


def trace(
    make: Callable[[float], ls.LitRod],
    params: Sequence[float],
    first: BoundaryPoint,
    restart: Callable[[float], BoundaryPoint | None] | None = None,
    pts: list[BoundaryPoint] | None = None,
    max_halvings: int = 6,
) -> tuple[list[BoundaryPoint], str]:
    """The boundary through ``first`` (at ``params[0]``) at each of ``params``.

    Each point: a secant predictor from the last two, then :func:`locate` (or
    :func:`bracket_growth`), then :func:`is_first`.  A point that is not first (another
    boundary crossed this one) or that fails: ``restart(p)`` finds the first loss of
    stability at ``p`` afresh (one-parameter continuation) and the curve goes on with its
    kind.  If that fails too, the point is retried from halfway, ``max_halvings`` times (the
    points between are steps, not part of the curve).  Returns the points at ``params``
    and why the curve stopped (empty when it reached the last parameter).
    """
    pts = pts if pts is not None else []  # the points so far, shared with ``restart``
    pts[:] = [replace(first, param=float(params[0]))]
    targets = list(params[1:])
    wanted = {float(p) for p in params}
    halvings = 0
    while targets:
        p, a = targets[0], pts[-1]
        got = _next_point(make, pts, p)
        near = abs(got.intensity - a.intensity) < 0.5 * max(1.0, abs(a.intensity))
        if not (got.converged and near and is_first(make(p), got, got.work)):
            fresh = restart(p) if restart is not None else None  # the first loss afresh
            got = fresh if fresh is not None else replace(got, converged=False)
            near = got.converged
        if got.converged and near:
            pts.append(got)
            targets.pop(0)
            halvings = 0
            continue
        halvings += 1
        if halvings > max_halvings:
            kept = [q for q in pts if q.param in wanted]
            return kept, f"the {a.kind} point did not converge beyond {a.param:.6g}"
        targets.insert(0, 0.5 * (a.param + p))  # a step between: kept out of the curve
    return [q for q in pts if q.param in wanted], ""
