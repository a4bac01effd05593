"""Pseudo-arclength continuation of the ring's travelling waves in ``theta_I`` or ``Lambda``.

The waves of :mod:`rodsim.bifurcation.travelling` form branches ``(K, v)(p)`` in a parameter ``p``
(``theta_I`` in rad, or ``Lambda`` in 1/L).  A branch is followed by arclength ``s``: the
unknowns ``X = (K, v, p)`` solve

``F(K, v; p) = 0``,  ``G(K) = 0``,  ``<t, X - X_0>_W = ds``

(Keller's pseudo-arclength condition), with ``t`` the unit tangent of the branch at ``X_0`` in
the weighted inner product ``<a, b>_W = sum w^2 a b``: ``w_K = 1 / (sqrt(N - 1) max(1,
|Lambda|))``, ``w_v = 1 / max(0.1, |v|)`` (a step changes ``v`` by a bounded fraction),
``w_p = 1`` per rad, or ``1 / max(1, |Lambda|)``.  The bordered Newton systems are solved by
GMRES on the matrix-free products of :meth:`rodsim.bifurcation.travelling.WaveModel.jvp`,
preconditioned by ``(I - v D)^{-1}``.

Along the path three events end steady rolling, each located by the secant method on its
indicator to :data:`EVENT_TOL`:

* ``fold`` -- the tangent's ``p`` component changes sign (a turning point: the stable wave
  meets an unstable one);
* ``hopf`` -- the rightmost eigenvalue of the linearised rolling dynamics
  (:func:`rodsim.bifurcation.travelling.stability`) crosses the imaginary axis (complex pair: the
  rolling starts to oscillate; a real one is called ``unstable``);
* ``tumbling`` -- the rest margin ``1 - kappa_c |c - x_c|`` of the contact changes sign: the
  contact stops being a minimum of the centre of mass's height.

Each requested parameter value met on the way is solved exactly there (Newton at fixed
``p``), with its stability.

References: H. B. Keller, *Numerical solution of bifurcation and nonlinear eigenvalue
problems* (1977); E. Allgower and K. Georg, *Introduction to numerical continuation methods*
(SIAM, 2003), chapters 2 and 6 (predictor-corrector, step control, detecting turning points).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from rodsim.bifurcation.travelling import NEWTON_TOL, Wave, WaveModel, stability
from rodsim.bifurcation.wave_solve import gmres, linear_guess, residual_norm, solve_wave

__all__ = ["EVENT_TOL", "V_MAX", "Branch", "BranchPoint", "Event", "follow", "start_wave"]

PARAMETERS = ("theta_I", "intensity")
EVENT_TOL = 1e-7
"""An event's location: the secant iteration stops when the parameter changes by less than
``EVENT_TOL`` (rad, or 1/L relative to ``max(1, |Lambda|)``)."""

V_MAX = 20.0
"""A path stops when ``|v|`` exceeds this (L/tau): the branch runs off to infinite speed."""


@dataclass
class BranchPoint:
    """A wave on a branch: the parameter, the wave, the branch index (the folds passed on the
    way from the start), its stability, its rightmost eigenvalue (1/tau) and that
    eigenvalue's error estimate (:func:`rodsim.bifurcation.travelling.stability`)."""

    param: float
    wave: Wave
    branch: int
    stable: bool | None = None
    rightmost: complex = complex(np.nan, np.nan)
    rightmost_error: float = float("nan")
    event: str = ""  # the event located at this point, if any

    @property
    def rolling(self) -> bool:
        """A stable wave resting on a true contact."""
        return bool(self.stable) and self.wave.margin > 0


@dataclass
class Event:
    """Where steady rolling changes along a branch (``kind``: fold, hopf, unstable, tumbling,
    and their reverses restabilised, rests)."""

    kind: str
    param: float
    v: float


@dataclass
class Branch:
    """What :func:`follow` found.

    ``path``: the converged points in arclength order (for plots); ``at``: the requested
    values met before any fold (branch 0); ``beyond``: those met after a fold; ``events``:
    in path order; ``message``: why the path ended.
    """

    param: str
    path: list[BranchPoint] = field(default_factory=list)
    at: dict[float, BranchPoint] = field(default_factory=dict)
    beyond: dict[float, BranchPoint] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    message: str = ""
    steps: int = 0
    products: int = 0

    @property
    def folds(self) -> list[float]:
        return [e.param for e in self.events if e.kind == "fold"]

    @property
    def end(self) -> Event | None:
        """The first event after which the branch no longer rolls steadily."""
        for e in self.events:
            if e.kind in ("fold", "hopf", "unstable", "tumbling"):
                return e
        return None


def _not_rolling(bp: BranchPoint) -> str:
    """The end event a wave that does not roll steadily stands for: tumbling, hopf, unstable."""
    if bp.wave.margin <= 0:
        return "tumbling"
    return "hopf" if abs(bp.rightmost.imag) > 1e-9 else "unstable"


def _get(wave: Wave, param: str) -> float:
    return wave.theta_I if param == "theta_I" else wave.intensity


class _Arc:
    """The bordered system of one branch: the weights and the Jacobian products."""

    def __init__(self, model: WaveModel, param: str, scale: float, other: float) -> None:
        self.model, self.param, self.n = model, param, model.n
        self.scale, self.other = scale, other  # ``other``: the parameter held fixed
        self.w = np.ones(model.n + 2)
        self.w[: model.n] = 1.0 / (np.sqrt(model.n) * scale)
        self.w[-1] = 1.0 if param == "theta_I" else 1.0 / scale

    def rescale(self, v: float) -> None:
        self.w[self.n] = 1.0 / max(0.1, abs(v))

    def vector(self, wave: Wave) -> np.ndarray:
        return np.r_[wave.K, wave.v, _get(wave, self.param)]

    def dot(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sum(self.w**2 * a * b))

    def unit(self, t: np.ndarray) -> np.ndarray:
        return t / np.sqrt(self.dot(t, t))

    def split(self, X: np.ndarray) -> tuple[float, float]:
        """``(theta_I, Lambda)`` at ``X``."""
        p = float(X[-1])
        return (p, self.other) if self.param == "theta_I" else (self.other, p)

    def evaluate(self, X: np.ndarray, guess):
        th, lam = self.split(X)
        return self.model.evaluate(X[: self.n], X[self.n], th, lam, guess)

    def solve(self, pt, X: np.ndarray, t: np.ndarray, rhs: np.ndarray, rtol: float):
        """``[J_u J_p; t^T W^2] dX = rhs`` at the point ``pt``: by LU of the dense Jacobian
        (:meth:`rodsim.bifurcation.travelling.WaveModel.jacobian`) on small meshes, else by
        GMRES."""
        n, m = self.n, self.model
        th, lam = self.split(X)
        v = float(X[n])
        on_theta = self.param == "theta_I"
        tw = self.w**2 * t
        if m.dense():
            try:
                J = m.jacobian(pt, v, th, lam)
                col = n + 1 if on_theta else n + 2
                A = np.vstack([np.column_stack([J[:, : n + 1], J[:, col]]), tw])
                return np.linalg.solve(A, rhs), True
            except np.linalg.LinAlgError:
                return np.full(n + 2, np.nan), False

        def matvec(u):
            dp = u[-1]
            dth, dlam = (dp, 0.0) if on_theta else (0.0, dp)
            dF, dG = m.jvp(pt, v, th, lam, u[:n], u[n], dth, dlam)
            return np.r_[dF, dG, tw @ u]

        def precond(r):
            return np.r_[m.precondition(v, r[:-1]), r[-1]]

        return gmres(n + 2, matvec, rhs, precond, rtol)

    def tangent(self, pt, X: np.ndarray, t_prev: np.ndarray) -> np.ndarray | None:
        """The unit tangent at ``X``, oriented along ``t_prev``."""
        rhs = np.zeros(self.n + 2)
        rhs[-1] = 1.0
        t, ok = self.solve(pt, X, t_prev, rhs, 1e-9)
        if not ok or not np.all(np.isfinite(t)):
            return None
        t = self.unit(t)
        return t if self.dot(t, t_prev) >= 0 else -t


@dataclass
class _Step:
    """A converged point of the path with its tangent and its stability."""

    X: np.ndarray
    t: np.ndarray
    pt: object
    point: BranchPoint

    @property
    def guess(self):
        return self.pt.eq.theta, self.pt.eq.multipliers


def start_wave(model: WaveModel, theta_I: float, intensity: float) -> Wave:
    """The wave at ``(theta_I, Lambda)`` from the linear theory's guess, reached through a
    continuation in ``Lambda`` from a small value when Newton does not converge directly."""
    guess = linear_guess(model, theta_I, intensity)
    if guess is None:
        return Wave(np.zeros(model.n), np.nan, theta_I, intensity, message="no linear guess")
    wave = solve_wave(model, theta_I, intensity, *guess)
    if wave.success or abs(intensity) <= 0.05:
        return wave
    small = float(np.copysign(0.05, intensity))
    first = solve_wave(model, theta_I, small, *linear_guess(model, theta_I, small))
    if not first.success:
        return wave
    branch = follow(model, "intensity", first, [intensity], check=False)
    hit = branch.at.get(float(intensity))
    return hit.wave if hit is not None else replace(wave, message=branch.message)


def _corrector(arc: _Arc, X0: np.ndarray, t0: np.ndarray, ds: float, guess, maxiter=8):
    """Newton on the bordered system from the predictor ``X0 + ds t0``: ``(X, pt, nit,
    v_error)``, or None.  ``v_error`` is the ``v`` part of the correction that would follow
    (computed, not applied: Newton's error estimate)."""
    X = X0 + ds * t0
    pt = arc.evaluate(X, guess)
    if pt is None:
        return None
    lam = arc.split(X)[1]
    for it in range(maxiter + 1):
        h = arc.dot(t0, X - X0) - ds
        res = max(residual_norm(pt, lam), abs(h))
        rtol = min(1e-3, max(res, 1e-2 * NEWTON_TOL / max(res, 1e-300)))
        dX, _ = arc.solve(pt, X, t0, -np.r_[pt.F, pt.G, h], rtol)
        if res <= NEWTON_TOL:
            return X, pt, it, float(abs(dX[arc.n]))
        if it == maxiter:
            break
        X = X + dX
        pt = arc.evaluate(X, (pt.eq.theta, pt.eq.multipliers))
        if pt is None:
            return None
    return None


def _point(arc: _Arc, X: np.ndarray, pt, branch: int, check: bool, v_error=0.0) -> BranchPoint:
    th, lam = arc.split(X)
    n = arc.n
    wave = Wave(
        X[:n].copy(),
        float(X[n]),
        th,
        lam,
        pt.eq,
        residual_norm(pt, lam),
        success=True,
        message="converged",
        v_error=v_error,
        margin=arc.model.margin(pt),
        point=pt,
    )
    bp = BranchPoint(float(X[-1]), wave, branch)
    if check:
        bp.stable, bp.rightmost, bp.rightmost_error = stability(arc.model, wave, pt)
    return bp


def _step_to(
    arc: _Arc, cur: _Step, s: float, branch: int, check: bool, tangent: bool = True
) -> _Step | None:
    """The converged point at arclength ``s`` from ``cur`` along ``cur.t``, with its tangent
    (or ``cur``'s, if ``tangent`` is False)."""
    out = _corrector(arc, cur.X, cur.t, s, cur.guess)
    if out is None:
        return None
    X, pt, _, v_error = out
    t = arc.tangent(pt, X, cur.t) if tangent else cur.t
    if t is None:
        return None
    return _Step(X, t, pt, _point(arc, X, pt, branch, check, v_error))


def _advance(arc: _Arc, cur: _Step, ds: float, ds_min: float, ds_max: float, check: bool):
    """One accepted arclength step from ``cur`` (halving ``ds`` on failure): ``(step, next
    ds)``, or ``(None, ds)``."""
    arc.rescale(cur.point.wave.v)
    cur.t = arc.unit(cur.t)
    while abs(ds) >= ds_min:
        out = _corrector(arc, cur.X, cur.t, ds, cur.guess)
        t = arc.tangent(out[1], out[0], cur.t) if out is not None else None
        if t is not None:
            X, pt, nit, v_error = out
            grow = 1.6 if nit <= 2 else (1.0 if nit <= 4 else 0.6)
            nxt = _Step(X, t, pt, _point(arc, X, pt, cur.point.branch, check, v_error))
            return nxt, float(np.sign(ds) * min(abs(ds) * grow, ds_max))
        ds *= 0.5
    return None, ds


# the indicators whose sign changes are the events; None where the point has no value
INDICATORS: dict[str, Callable[[_Step], float | None]] = {
    "fold": lambda s: float(s.t[-1]),
    "stability": lambda s: None if s.point.stable is None else float(s.point.rightmost.real),
    "margin": lambda s: float(s.point.wave.margin),
}


def _event_kind(name: str, a: _Step, b: _Step) -> str:
    if name == "fold":
        return "fold"
    if name == "margin":
        return "tumbling" if b.point.wave.margin <= 0 else "rests"
    if b.point.stable:
        return "restabilised"
    return "hopf" if abs(b.point.rightmost.imag) > 1e-9 else "unstable"


def _locate(
    arc: _Arc,
    a: _Step,
    b: _Step,
    ds: float,
    g,
    check: bool,
    tol: float,
    tangent: bool = False,
    gtol: float = 0.0,
) -> _Step:
    """The point between ``a`` and ``b`` (arclength ``ds`` apart) where ``g(step)`` changes
    sign: secant (Illinois) on the arclength from ``a``, until the parameter moves by less
    than ``tol`` or ``|g| <= gtol``."""
    s0, s1, f0, f1 = 0.0, ds, g(a), g(b)
    best, side = b, 0
    p_prev = float(b.X[-1])
    for _ in range(60):
        s = s1 - f1 * (s1 - s0) / (f1 - f0)
        nxt = _step_to(arc, a, s, a.point.branch, check, tangent)
        fs = g(nxt) if nxt is not None else None
        if fs is None:
            break
        best = nxt
        if abs(float(nxt.X[-1]) - p_prev) <= tol or abs(fs) <= gtol:
            break
        p_prev = float(nxt.X[-1])
        if np.sign(fs) == np.sign(f1):
            s1, f1 = s, fs
            f0, side = (f0 * 0.5 if side == 1 else f0), 1
        else:
            s0, f0 = s, fs
            f1, side = (f1 * 0.5 if side == -1 else f1), -1
    return best


def _targets_between(targets: list[float], p0: float, p1: float) -> list[float]:
    """The targets passed going from ``p0`` (excluded) to ``p1`` (included), in that order."""
    if p1 >= p0:
        out = [p for p in targets if p0 < p <= p1]
    else:
        out = [p for p in targets if p1 <= p < p0]
    return sorted(out, key=lambda p: abs(p - p0))


def _at_fixed(arc: _Arc, near: _Step, p: float) -> Wave:
    """Plain Newton at the fixed parameter ``p`` from the tangent predictor of ``near``."""
    th, lam = arc.split(np.r_[near.X[:-1], p])
    X = near.X + (p - near.X[-1]) / near.t[-1] * near.t if near.t[-1] else near.X
    return solve_wave(arc.model, th, lam, X[: arc.n], X[arc.n], near.guess, damped=False)


def _solve_target(arc: _Arc, a: _Step, b: _Step, p: float, check: bool) -> BranchPoint | None:
    """The wave at exactly ``p`` between the path points ``a`` and ``b``.

    First plain Newton at fixed ``p`` from the tangent predictor of the nearer point; if that
    does not converge quadratically, the arclength where the parameter is ``p`` (secant on the
    arclength corrector), then Newton at fixed ``p`` from there.  (Where the ring is nearly
    round its contact is nearly neutral and ``dF/d(K, v)`` nearly singular, so that Newton at
    fixed ``p`` has a small basin; the arclength corrector does not.)"""
    near = a if abs(p - a.X[-1]) <= abs(p - b.X[-1]) else b
    th, lam = arc.split(np.r_[near.X[:-1], p])
    w = _at_fixed(arc, near, p)
    if not w.success:
        ds = arc.dot(a.t, b.X - a.X)
        step = _locate(arc, a, b, ds, lambda st: float(st.X[-1]) - p, False, 0.0, gtol=1e-10)
        w = solve_wave(arc.model, th, lam, step.X[: arc.n], step.X[arc.n], step.guess)
    if not w.success:
        return None
    bp = BranchPoint(p, w, a.point.branch)
    if check:
        bp.stable, bp.rightmost, bp.rightmost_error = stability(arc.model, w, w.point)
    return bp


class _Walker:
    """The state of one :func:`follow`: the arc, the targets, the branch being built."""

    def __init__(self, arc: _Arc, targets: list[float], check: bool, to_end: bool) -> None:
        self.arc, self.targets, self.check, self.to_end = arc, targets, check, to_end
        self.branch = Branch(arc.param)
        self.lo, self.hi = min(targets), max(targets)

    def record(self, step: _Step, prev: _Step | None) -> None:
        """Add ``step`` to the path, and solve the targets passed since ``prev``."""
        b = self.branch
        b.path.append(step.point)
        table = b.at if step.point.branch == 0 else b.beyond
        if prev is None:
            hits = [(p, step.point) for p in self.targets if p == step.point.param]
        else:
            passed = _targets_between(self.targets, prev.point.param, step.point.param)
            hits = [
                (p, step.point if p == step.point.param else self._solve(prev, step, p))
                for p in passed
            ]
        for p, bp in hits:
            if bp is not None and p not in table:
                table[p] = bp

    def segment(self, cur: _Step, nxt: _Step) -> None:
        """Record the path from ``cur`` to ``nxt``, with the events between them in order."""
        ds = self.arc.dot(cur.t, nxt.X - cur.X)  # the step taken (the arclength condition)
        found = []
        for name, g in INDICATORS.items():
            ga, gb = g(cur), g(nxt)
            if ga is not None and gb is not None and ga != 0 and np.sign(ga) != np.sign(gb):
                tol = EVENT_TOL * (1.0 if self.arc.param == "theta_I" else self.arc.scale)
                check = self.check or name == "stability"
                at = _locate(self.arc, cur, nxt, ds, g, check, tol, tangent=name == "fold")
                found.append((name, at))
        found.sort(key=lambda item: abs(item[1].point.param - cur.point.param))
        prev = cur
        for name, at in found:
            self.record(at, prev)
            kind = _event_kind(name, cur, nxt)
            at.point.event = kind
            self.branch.events.append(Event(kind, at.point.param, at.point.wave.v))
            if kind == "fold":
                nxt.point.branch += 1
                at = replace(at, point=replace(at.point, branch=nxt.point.branch))
            prev = at
        self.record(nxt, prev)

    def _solve(self, prev: _Step, step: _Step, p: float) -> BranchPoint | None:
        return _solve_target(self.arc, prev, step, p, self.check)

    def land(self, cur: _Step, ds: float) -> _Step | None:
        """The step onto the nearest target the arclength step ``ds`` would pass, by Newton at
        that fixed parameter from the tangent predictor, so that the target is a point of the
        path rather than a solve of its own; None if there is none, or Newton does not
        converge from there (near a fold: the arclength step then goes on as usual)."""
        arc = self.arc
        arc.rescale(cur.point.wave.v)
        t = cur.t = arc.unit(cur.t)
        p0, dp = float(cur.X[-1]), ds * float(t[-1])
        ahead = [
            p
            for p in self.targets
            if p not in self.branch.at and 0 < (p - p0) * np.sign(dp) <= abs(dp)
        ]
        if cur.point.branch != 0 or not ahead:
            return None
        p = min(ahead, key=lambda q: abs(q - p0))
        w = _at_fixed(arc, cur, p)
        if not w.success:
            return None
        X = np.r_[w.K, w.v, p]
        tn = arc.tangent(w.point, X, t)
        if tn is None:
            return None
        return _Step(X, tn, w.point, _point(arc, X, w.point, 0, self.check, w.v_error))

    def stop(self, cur: _Step) -> str | None:
        b, p = self.branch, cur.point.param
        if not b.folds and all(q in b.at for q in self.targets):
            if not self.to_end:
                return "every target reached"
            if b.end is not None:
                return f"every target reached, and the end of steady rolling ({b.end.kind})"
        if abs(cur.point.wave.v) > V_MAX:
            return (
                f"|v| > {V_MAX:g} L/tau at {self.arc.param}={p:.6g}: the branch runs off to "
                "infinite speed"
            )
        if b.folds and not (self.lo - 1e-12 <= p <= self.hi + 1e-12):
            return f"left the range after the fold at {self.arc.param}={b.folds[0]:.6g}"
        if len(b.folds) >= 2:
            return "second fold"
        return None


def follow(
    model: WaveModel,
    param: str,
    start: Wave,
    targets: list[float],
    *,
    ds: float = 0.05,
    ds_min: float = 1e-6,
    ds_max: float = 0.3,
    max_steps: int = 400,
    check: bool = True,
    to_end: bool = False,
) -> Branch:
    """Follow the branch through ``start`` in ``param`` toward the ``targets``.

    The path goes from ``start`` toward the farthest target; it ends when every target has been
    met on branch 0 (and, with ``to_end``, steady rolling has ended), when ``|v|`` exceeds
    :data:`V_MAX`, when it leaves the targets' range after a fold, at a second fold, after
    ``max_steps`` steps, or when a step below ``ds_min`` fails (``message`` says which).

    Parameters
    ----------
    model : WaveModel
    param : {"theta_I", "intensity"}
    start : Wave
        A converged wave (e.g. :func:`start_wave`).
    targets : list of float
        The parameter values wanted (rad or 1/L).
    ds, ds_min, ds_max : float
        First, smallest and largest arclength steps (weighted norm).
    check : bool
        Compute the stability of every point (and find the events that need it).
    to_end : bool
        Go on past the targets until steady rolling ends (an event), ``|v|`` exceeds
        :data:`V_MAX` or the steps run out.
    """
    if param not in PARAMETERS:
        raise ValueError(f"param must be one of {PARAMETERS}, got {param!r}")
    targets = sorted({float(p) for p in targets})
    p0 = _get(start, param)
    far = max(targets, key=lambda p: abs(p - p0))
    scale = max(1.0, abs(start.intensity), *(abs(p) for p in targets if param == "intensity"))
    arc = _Arc(model, param, scale, start.intensity if param == "theta_I" else start.theta_I)
    arc.rescale(start.v)
    walker = _Walker(arc, targets, check, to_end and check)
    jvps0 = model.jvps
    X = arc.vector(start)
    pt = arc.evaluate(X, (start.eq.theta, start.eq.multipliers))
    t_dir = np.zeros(model.n + 2)
    t_dir[-1] = 1.0 if far >= p0 else -1.0
    t = arc.tangent(pt, X, t_dir) if pt is not None else None
    if t is None:
        walker.branch.message = "no tangent at the start (singular Jacobian)"
        return walker.branch
    cur = _Step(X, t, pt, _point(arc, X, pt, 0, check, start.v_error))
    walker.record(cur, None)
    if check and not cur.point.rolling:  # steady rolling ends where it would start
        kind = _not_rolling(cur.point)
        cur.point.event = kind
        walker.branch.events.append(Event(kind, cur.point.param, cur.point.wave.v))
    walker.branch.message = f"{max_steps} continuation steps"
    for _ in range(max_steps):
        why = walker.stop(cur)
        if why is not None:
            walker.branch.message = why
            break
        nxt, ds_next = walker.land(cur, ds), ds
        if nxt is None:
            nxt, ds_next = _advance(arc, cur, ds, ds_min, ds_max, check)
        if nxt is None:
            walker.branch.message = (
                f"the continuation step fell below {ds_min:g} at {param}={cur.point.param:.6g}"
            )
            break
        walker.branch.steps += 1
        walker.segment(cur, nxt)
        cur, ds = nxt, ds_next
    walker.branch.products = model.jvps - jvps0
    return walker.branch
