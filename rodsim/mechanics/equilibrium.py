"""Constrained equilibrium of the discrete rod: Newton on the KKT system, ``O(N)`` per step.

Problem (supplement, sections A and B)
--------------------------------------
``min_theta E(theta; kappa0)  subject to  c(theta) = 0``, with Lagrangian
``L = E + lam . c``.  Equilibrium: ``grad E + A^T lam = 0`` and ``c = 0``.

Newton step: with ``W = Hess E + sum lam_i Hess c_i`` (tridiagonal, see
:mod:`rodsim.mechanics.constraints`), solve

``[W A^T; A 0] [d; dlam] = [-(grad E + A^T lam); -c]``,  ``lam+ = lam + dlam``

by the ``O(N)`` Schur-complement solver of :mod:`rodsim.mechanics.linalg` (in increment form, so
that the elimination does not cancel when ``W`` is ill-conditioned).

Globalisation (``mode="minimize"``, the default)
-------------------------------------------------
* Inertia-free curvature test (Chiang & Zavala, Comput. Optim. Appl. 64, 2016): the tangential
  part ``t`` of the step must satisfy ``t.W t >= eta |t|^2``; otherwise ``W <- W + delta I``
  with growing ``delta`` (as in IPOPT's inertia correction).
* Backtracking Armijo line search on the exact l1 merit ``phi = E + rho |c|_1`` with
  ``rho > |lam+|_inf`` (Nocedal & Wright, Numerical Optimization, Alg. 18.3); a full step that
  halves the KKT residual is accepted (avoids the Maratos effect near the solution).
* At convergence the exact inertia is computed (:func:`rodsim.mechanics.stability.reduced_count`).
  If the point is a saddle, the solver steps along the unstable mode and continues (``max_escapes``
  times); if it still ends on a saddle it says so (``status=3``), it never reports a saddle as a
  minimum.

``mode="newton"`` takes undamped-direction Newton steps with a line search on the KKT residual
norm: it converges to the nearest KKT point, stable or not (used to follow unstable branches,
e.g. the antisymmetric buckled mode).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rodsim.core.roots import Result
from rodsim.core.status import SolveStatus
from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.constraints import stack
from rodsim.mechanics.linalg import SingularKKT, lowest_eigenvalue, solve_kkt, tridiag_matvec
from rodsim.mechanics.rod import Rod
from rodsim.mechanics.stability import lowest_modes, reduced_count

__all__ = ["EquilibriumProblem", "EquilibriumResult", "solve_equilibrium"]

STAGNATION_WINDOW = 5  # newton mode: fail when 5 iterations have not halved the KKT residual
FLOOR_FACTOR = 32.0  # the tolerances stay this far above the residual's round-off level


def residual_floor(rod: Rod, theta: np.ndarray, natural_turning: np.ndarray) -> float:
    """Round-off level of ``|grad L|_inf / h`` (units B/L^2) at ``theta``.

    The gradient is a difference of joint moments ``M_j = J_j (dtheta_j - l_j kappa0_j)``,
    each computed from angles of size ``|theta|`` with relative error ``eps``, and the residual
    is divided by ``h``: its noise is about ``2 eps max(J) (max|theta| + max|l kappa0|) / h``,
    which grows like ``N^2`` (``J ~ B/h``).  A fixed ``gtol`` below it can never be met (the
    ring at ``N = 1201`` stopped at the iteration limit), so the tolerance is raised to
    :data:`FLOOR_FACTOR` times this level.
    """
    ends = [abs(e.angle) for e in (rod.left, rod.right) if e is not None]
    th = max(float(np.abs(theta).max(initial=0.0)), *ends, 1.0)
    nt = float(np.abs(natural_turning).max(initial=0.0))
    eps = np.finfo(float).eps
    return 2.0 * eps * float(rod.joint_stiffness.max()) * (th + nt) / rod.h


@dataclass(frozen=True)
class EquilibriumProblem:
    """A rod and its constraints.

    Parameters
    ----------
    rod : Rod
    constraints : tuple
        Constraint objects (:mod:`rodsim.mechanics.constraints`).
    """

    rod: Rod
    constraints: tuple = ()

    @property
    def n_multipliers(self) -> int:
        return int(sum(c.size for c in self.constraints))

    def lagrangian_hessian(self, theta: np.ndarray, lam: np.ndarray, eq=None):
        """``W = Hess E + sum lam_i Hess c_i`` as ``(diag, off)``; also returns ``A``.

        ``eq``: an :class:`EquilibriumResult` at ``(theta, lam)``, whose stored blocks are
        reused instead of re-evaluating the constraints.
        """
        if eq is not None and eq.get("kkt_blocks") is not None:
            return eq.kkt_blocks
        _, a, hd = stack(self.constraints, theta, lam)
        return self.rod.hess_diag + hd, self.rod.hess_off, a

    def force(self, reactions: dict[str, np.ndarray]) -> np.ndarray | None:
        """The reaction of the first force constraint (end position, closure), if any."""
        for c in self.constraints:
            if getattr(c, "kind", "") == "force":
                return reactions[c.name]
        return None

    def reactions(self, lam: np.ndarray) -> dict[str, np.ndarray]:
        """Reaction of each constraint on the rod, ``-lam`` (see :mod:`rodsim.core.conventions`)."""
        out, i = {}, 0
        for c in self.constraints:
            out[c.name] = -np.asarray(lam[i : i + c.size])
            i += c.size
        return out


class EquilibriumResult(Result):
    """Result of :func:`solve_equilibrium` (a dict whose keys are attributes, in the manner
    of :class:`scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    theta : ndarray
        Free segment angles at the solution.
    multipliers : ndarray
        Lagrange multipliers ``lam`` (stacked over constraints).
    reactions : dict
        ``-lam`` per constraint name: the physical force (or moment) the constraint applies.
    force : ndarray or None
        Reaction of the end-position / closure constraint, if any (units B/L^2).
    energy : float
        Bending energy (units B/L).
    nit : int
        Newton iterations.
    success : bool
        True when a KKT point was found (and, in ``minimize`` mode, it is a minimum).
    status : SolveStatus
        Why it ended (:class:`rodsim.core.status.SolveStatus`, an ``int``).
    message : str
    stable : bool or None
        Reduced Hessian positive definite (None if not checked).
    n_negative : int or None
        Number of negative reduced eigenvalues.
    residuals : list of (float, float)
        ``(|grad L|_inf / h, |c|_inf)`` at every iterate (for convergence-order checks).
    kkt_blocks : tuple
        ``(diag W, off W, A)`` at the solution (reused by the tangent predictor and the
        stability monitor).
    """


def _tangential(a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Component of ``d`` in the tangent space ``{u : A u = 0}``."""
    g = a @ a.T
    b = a @ d
    if g.shape == (2, 2):
        det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]
        y = np.array([g[1, 1] * b[0] - g[0, 1] * b[1], g[0, 0] * b[1] - g[1, 0] * b[0]]) / det
    else:
        y = np.linalg.solve(g, b)
    return d - y @ a


def _newton_step(wd, off, a, g, lam, c, k, minimize, eta, scale_diag, rho, slack):
    """Newton step with inertia-free regularisation.

    The system is solved for the *increments* ``(d, dlam)`` with the Lagrangian gradient
    ``g + A^T lam`` on the right: near the solution both sides are small, so the block
    elimination of :func:`rodsim.mechanics.linalg.solve_kkt` does not cancel (solving for ``lam+``
    directly loses ``log10 cond(W)`` digits, which stalled Newton at ``N = 1601``).

    Returns ``(d, lam_new, rho, regularised)`` or None.  In ``minimize`` mode the step is kept
    when the tangential curvature ``t.W t >= eta |t|^2`` and it descends the l1 merit;
    (``slack``: the merit's round-off level); otherwise ``W`` is shifted just past
    positive definiteness (``delta > -lambda_min(W)``),
    which makes the Schur complement SPD and the step a descent direction (Nocedal & Wright,
    Thm 18.2), and the shift is grown until those tests pass.
    """
    delta = 0.0
    dual_reg = 0.0
    dual_grad = g + lam @ a if k else g
    for _ in range(30):
        w = wd + delta if delta else wd
        try:
            sol = solve_kkt(w, off, a, -dual_grad, -c, dual_reg)
        except SingularKKT:
            sol = None
        if sol is not None:
            d, lam_new = sol.x, lam + sol.y
            if not minimize:
                return d, lam_new, rho, False
            t = _tangential(a, d) if k and not dual_reg else d
            tt = float(t @ t)
            curv = float(t @ tridiag_matvec(w, off, t))
            rho_t = max(rho, 1.1 * float(np.abs(lam_new).max()) + 1e-12) if k else 0.0
            dphi = float(g @ d) - (rho_t * float(np.abs(c).sum()) if k else 0.0)
            tiny = float(np.abs(d).max()) < 1e-12
            if tiny or (curv >= eta * tt and dphi < slack):
                return d, lam_new, rho_t, delta > 0
        if delta == 0.0:
            lmin = lowest_eigenvalue(wd, off)
            delta = max(-1.5 * lmin, 0.0) + 1e-6 * scale_diag
        else:
            delta *= 4.0
        if sol is None:
            dual_reg = max(1e-10 * scale_diag, 4 * dual_reg)
    return None


def solve_equilibrium(
    problem: EquilibriumProblem,
    kappa0: np.ndarray,
    theta0: np.ndarray,
    lam0: np.ndarray | None = None,
    *,
    mode: str = "minimize",
    gtol: float = 1e-9,
    ctol: float = 1e-12,
    maxiter: int = 100,
    check_stability: bool = True,
    max_escapes: int = 3,
) -> EquilibriumResult:
    """Find an equilibrium of the rod for the natural curvature ``kappa0``.

    Parameters
    ----------
    problem : EquilibriumProblem
    kappa0 : ndarray, shape (n_joints,)
        Natural curvature at the joints (1/L).
    theta0 : ndarray, shape (M,)
        Starting free angles (warm start: the previous state).
    lam0 : ndarray, optional
        Starting multipliers (warm start).
    mode : {"minimize", "newton"}
        ``minimize`` seeks a (local) minimum and escapes saddles; ``newton`` converges to the
        nearest KKT point whatever its stability.
    gtol : float
        Tolerance on ``|grad L|_inf / h`` (a force), relative to ``max(B / L^2, |lam|)``; never
        below :data:`FLOOR_FACTOR` times the residual's round-off level
        (:func:`residual_floor`).
    ctol : float
        Tolerance on ``|c|_inf``, relative to ``L``.
    maxiter : int
        Cap on Newton iterations.
    check_stability : bool
        Compute the inertia of the reduced Hessian at the solution (``O(N)``) and, in
        ``minimize`` mode, escape saddles.  When False the result is a KKT point reached by
        descent with ``stable=None`` (not checked); callers that track the lowest eigenvalue
        themselves (the snapping beam) use this.
    max_escapes : int
        In ``minimize`` mode, how many times to leave a saddle along its unstable mode.

    Returns
    -------
    EquilibriumResult
    """
    if mode not in ("minimize", "newton"):
        raise ValueError(f"mode must be 'minimize' or 'newton', got {mode!r}")
    rod = problem.rod
    k = problem.n_multipliers
    kappa0 = np.asarray(kappa0, dtype=float)
    if kappa0.shape != (rod.n_joints,):
        raise ValueError(f"kappa0 must have shape ({rod.n_joints},), got {kappa0.shape}")
    theta = np.array(theta0, dtype=float)
    if theta.shape != (rod.n_free,):
        raise ValueError(f"theta0 must have shape ({rod.n_free},), got {theta.shape}")
    lam = np.zeros(k) if lam0 is None else np.array(lam0, dtype=float)
    nw = _Newton(problem, kappa0, mode, gtol, ctol, theta)
    residuals: list[tuple[float, float]] = []
    history: list[float] = []
    rho, escapes, nit = 0.0, 0, 0
    cur, cur_norms = nw.evaluate(theta, lam), None
    while True:
        rd, rc = nw.norms(cur, lam) if cur_norms is None else cur_norms
        cur_norms = None
        residuals.append((rd, rc))
        if not (np.isfinite(rd) and np.isfinite(rc) and np.isfinite(cur.energy)):
            status = SolveStatus.NON_FINITE
            break
        if nw.converged(rd, rc, lam):
            status, kick = nw.at_solution(cur, check_stability, escapes < max_escapes)
            if kick is not None:  # a saddle in minimize mode: step off along the unstable mode
                theta, escapes = theta + kick, escapes + 1
                cur = nw.evaluate(theta, lam)
                continue
            break
        if nit >= maxiter:
            status = SolveStatus.MAX_ITERATIONS
            break
        nit += 1
        slack = 1e-13 * (1.0 + abs(cur.energy))  # round-off level of the merit function
        step = _newton_step(
            nw.hdiag0 + cur.hd,
            nw.off,
            cur.a,
            cur.grad,
            lam,
            cur.c,
            nw.k,
            nw.minimize,
            nw.eta,
            nw.scale_diag,
            rho,
            slack,
        )
        if step is None:
            status = SolveStatus.SINGULAR
            break
        rho = step[2]
        found = nw.line_search(theta, lam, cur, step, (rd, rc), slack)
        if found is None:
            status = SolveStatus.LINE_SEARCH
            break
        theta, lam, cur, cur_norms = found
        if not nw.minimize and _stagnated(history, rd * nw.h + rc):
            status = SolveStatus.STAGNATED
            break
    return nw.result(theta, lam, cur, nit, status, escapes, residuals)


def _stagnated(history: list[float], residual: float) -> bool:
    """Newton mode: no KKT point nearby (e.g. past a fold) when the KKT residual has not
    halved over :data:`STAGNATION_WINDOW` iterations; say so early instead of spending
    ``maxiter`` iterations of backtracking."""
    history.append(residual)
    window = STAGNATION_WINDOW
    return len(history) > window and history[-1] > 0.5 * history[-1 - window]


@dataclass(frozen=True)
class _Point:
    """The energy, its gradient and the constraint blocks at an iterate."""

    energy: float
    grad: np.ndarray
    c: np.ndarray
    a: np.ndarray
    hd: object  # diagonal of the constraints' Hessian (or 0.0)


class _Newton:
    """The fixed data of one :func:`solve_equilibrium` call, and its stages."""

    def __init__(self, problem, kappa0, mode, gtol, ctol, theta0) -> None:
        rod = problem.rod
        self.problem, self.rod, self.cons = problem, rod, problem.constraints
        self.k, self.h = problem.n_multipliers, rod.h
        self.hdiag0, self.off = rod.hess_diag, rod.hess_off
        self.scale_diag = float(self.hdiag0.max())
        self.minimize = mode == "minimize"
        self.eta = 1e-8 * self.scale_diag
        self.natural_turning = rod.joint_lengths * kappa0
        self.force_unit = rod.stiffness / rod.length**2
        self.g_floor = FLOOR_FACTOR * residual_floor(rod, theta0, self.natural_turning)
        self.gtol, self.c_tol = gtol, ctol * rod.length

    def evaluate(self, th: np.ndarray, lm: np.ndarray) -> _Point:
        e, g = rodmod.energy_and_gradient(self.rod, th, self.natural_turning)
        c, a, hd = stack(self.cons, th, lm)
        return _Point(e, g, c, a, hd)

    def norms(self, p: _Point, lm: np.ndarray) -> tuple[float, float]:
        """``(|grad L|_inf / h, |c|_inf)``."""
        dual = p.grad + lm @ p.a if self.k else p.grad
        return float(np.abs(dual).max()) / self.h, (float(np.abs(p.c).max()) if self.k else 0.0)

    def converged(self, rd: float, rc: float, lam: np.ndarray) -> bool:
        lam_max = float(np.abs(lam).max()) if self.k else 0.0
        return rd <= max(self.gtol * max(self.force_unit, lam_max), self.g_floor) and (
            rc <= self.c_tol
        )

    def at_solution(self, p: _Point, check_stability: bool, may_escape: bool):
        """``(status, kick)``: the status of a KKT point, and a step off it when it is a saddle
        that ``minimize`` mode may still leave (else None)."""
        if not check_stability:
            return SolveStatus.CONVERGED, None
        wd = self.hdiag0 + p.hd
        try:
            nneg = reduced_count(wd, self.off, p.a, 0.0)
        except SingularKKT:
            nneg = 0
        if nneg > 0 and self.minimize and may_escape:
            v = lowest_modes(wd, self.off, p.a, n=1).vectors[:, 0]
            # step along the unstable mode: ~0.1 rad per angle (|v| = 1 over M angles)
            return None, 0.1 * np.sqrt(v.size) * v * np.sign(v[np.argmax(np.abs(v))])
        if nneg == 0:
            return SolveStatus.STABLE, None
        return (SolveStatus.SADDLE if self.minimize else SolveStatus.SADDLE_NEWTON), None

    def line_search(self, theta, lam, cur: _Point, step, res, slack):
        """Backtracking on the l1 merit (minimize) or the KKT residual (newton): the accepted
        ``(theta, lam, point, norms)``, or None."""
        d, lam_new, rho, regularised = step
        k, h = self.k, self.h
        csum = float(np.abs(cur.c).sum()) if k else 0.0
        phi0 = cur.energy + rho * csum
        dphi = float(cur.grad @ d) - rho * csum
        res0 = res[0] * h + res[1]
        alpha = 1.0
        for ls in range(40 if self.minimize else 20):
            th_t = theta + alpha * d
            lm_t = lam_new if alpha == 1.0 else lam + alpha * (lam_new - lam)
            trial = self.evaluate(th_t, lm_t)
            trial_norms = None
            if self.minimize:
                phi_t = trial.energy + rho * (float(np.abs(trial.c).sum()) if k else 0.0)
                # Armijo, with a round-off slack so that a negligible step is accepted
                if phi_t <= phi0 + 1e-4 * alpha * dphi + slack:
                    return th_t, lm_t, trial, trial_norms
                if ls == 0 and not regularised:
                    # full step that halves the KKT residual: accept (Maratos safeguard)
                    trial_norms = rdt, rct = self.norms(trial, lm_t)
                    if rdt * h + rct <= 0.5 * res0:
                        return th_t, lm_t, trial, trial_norms
            else:
                trial_norms = rdt, rct = self.norms(trial, lm_t)
                if rdt * h + rct <= (1 - 1e-4 * alpha) * res0 or rdt * h + rct < 1e-14:
                    return th_t, lm_t, trial, trial_norms
            alpha *= 0.5
        return None

    def result(self, theta, lam, cur: _Point, nit, status, escapes, residuals):
        wd = self.hdiag0 + cur.hd
        stable = n_negative = None
        if status in (SolveStatus.STABLE, SolveStatus.SADDLE_NEWTON, SolveStatus.SADDLE):
            stable = status == SolveStatus.STABLE
            n_negative = 0 if stable else max(1, int(reduced_count(wd, self.off, cur.a, 0.0)))
        reactions = self.problem.reactions(lam)
        return EquilibriumResult(
            theta=theta,
            multipliers=lam,
            reactions=reactions,
            force=self.problem.force(reactions),
            energy=float(cur.energy),
            nit=nit,
            success=status.success,
            status=status,
            message=status.message,
            stable=stable,
            n_negative=n_negative,
            escapes=escapes,
            residuals=residuals,
            kkt_blocks=(wd, self.off, cur.a),
        )
