"""Quasi-static dynamics: the elastic shape is in equilibrium at every instant.

The state is the natural curvature ``kappa0`` at the joints; its rate is

``d kappa0 / dt = -kappa0 + T(t, theta*(kappa0))``     (supplement eq. 35)

where ``theta*(kappa0)`` is the constrained equilibrium (:mod:`rodsim.mechanics.equilibrium`) and
``T`` the target set by the light (:mod:`rodsim.mechanics.light`) in the scene's lab frame.  Each
evaluation of the right-hand side is one equilibrium solve, warm started from the last accepted
state and, by default, from the implicit-function (tangent) predictor

``[W A^T; A 0] [d theta; d lam] = [joint_divergence(B d kappa0); 0]``

(the derivative of the KKT conditions with respect to ``kappa0``), which is one extra ``O(N)``
bordered solve and leaves Newton an ``O(|d kappa0|^2)`` error to correct.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rodsim.core.status import SolveStatus
from rodsim.kernels import backend
from rodsim.kernels.backend import compiled_light_target
from rodsim.mechanics import light as lightmod
from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.equilibrium import EquilibriumProblem, EquilibriumResult

__all__ = ["QuasiStatic", "SolverStats", "light_target"]


@dataclass
class SolverStats:
    """Work counters (reported in meta.json and the benchmarks)."""

    solves: int = 0
    newton_iterations: int = 0
    failed_solves: int = 0


@dataclass
class QuasiStatic:
    """Right-hand side of the reduced ODE with equilibrium tracking.

    Parameters
    ----------
    problem : EquilibriumProblem
    target : callable ``target(t, kappa0, eq) -> ndarray``
        Target natural curvature at the joints (1/L).
    theta, lam : ndarray
        Accepted equilibrium to warm start from.
    kappa0 : ndarray
        Natural curvature of that accepted equilibrium.
    predictor : bool
        Use the tangent predictor.
    solver_options : dict
        Passed to :func:`rodsim.mechanics.equilibrium.solve_equilibrium`.
    max_jump : float or None
        Branch guard: a solve that lands farther than this (rad, max norm) from the accepted
        state is reported as failed ("left the equilibrium branch").
    backend : {"numpy", "compiled"}
        Where the solve and the predictor run (:mod:`rodsim.kernels.backend`).
    """

    problem: EquilibriumProblem
    target: Callable
    theta: np.ndarray
    lam: np.ndarray
    kappa0: np.ndarray
    predictor: bool = True
    solver_options: dict = field(default_factory=dict)
    stats: SolverStats = field(default_factory=SolverStats)
    max_jump: float | None = None
    eq: EquilibriumResult | None = None  # the accepted equilibrium (its KKT blocks are reused)
    backend: str = "numpy"  # "compiled": the solve and the predictor by rodsim.kernels.jit
    _solver: object = field(default=None, repr=False)

    def equilibrium(self, kappa0: np.ndarray) -> EquilibriumResult:
        """Equilibrium for ``kappa0``, warm started from the accepted state (and, with
        ``predictor``, the tangent predictor from it)."""
        opts = {"check_stability": False, **self.solver_options}
        cap = 0.5 if self.max_jump is None else 0.5 * self.max_jump
        solver = self._compiled_solver() if not opts["check_stability"] else None
        if solver is not None:
            accepted = None
            if self.predictor:
                blocks = self.problem.lagrangian_hessian(self.theta, self.lam, self.eq)
                accepted = (self.kappa0, blocks)
            res, jump = solver.solve(
                kappa0, self.theta, self.lam, accepted=accepted, cap=cap, **opts
            )
        else:
            theta0, lam0 = self._predicted(kappa0, cap)
            res = backend.solve(self.problem, kappa0, theta0, lam0, **opts)
            jump = float(np.max(np.abs(res.theta - self.theta))) if res.success else 0.0
        self.stats.solves += 1
        self.stats.newton_iterations += res.nit
        if res.success and self.max_jump is not None and jump > self.max_jump:
            # Newton left the branch it was following (a snap, or a step far too large)
            res.success = False
            res.status = SolveStatus.LEFT_BRANCH
            res.message = f"{res.status.message} (max |d theta| = {jump:.3g} rad)"
        if not res.success:
            self.stats.failed_solves += 1
        return res

    def _predicted(self, kappa0: np.ndarray, cap: float):
        """The warm start: the accepted state moved by the tangent predictor, unless it
        overshoots (near a fold W is nearly singular along the branch)."""
        if not self.predictor:
            return self.theta, self.lam
        dk = kappa0 - self.kappa0
        if not np.any(dk):
            return self.theta, self.lam
        wd, off, a = self.problem.lagrangian_hessian(self.theta, self.lam, self.eq)
        pred = backend.predict(self.problem, wd, off, a, dk, "numpy")
        if pred is None or not np.all(np.isfinite(pred[0])) or np.max(np.abs(pred[0])) >= cap:
            return self.theta, self.lam
        return self.theta + pred[0], self.lam + pred[1]

    def _compiled_solver(self):
        """The problem's :class:`rodsim.kernels.backend.CompiledSolver` (None: solve with numpy)."""
        if self.backend != "compiled":
            return None
        if self._solver is None:
            self._solver = backend.CompiledSolver.for_problem(self.problem) or False
        return self._solver or None

    def rhs(self, t: float, kappa0: np.ndarray):
        """``(d kappa0/dt, equilibrium)``; the rate is None when the solve failed."""
        eq = self.equilibrium(kappa0)
        if not eq.success:
            return None, eq
        return self.target(t, kappa0, eq) - kappa0, eq

    def accept(self, kappa0: np.ndarray, eq: EquilibriumResult) -> None:
        """Make ``(kappa0, eq)`` the warm start of the following solves."""
        self.kappa0 = np.array(kappa0, dtype=float)
        self.theta = eq.theta
        self.lam = eq.multipliers
        self.eq = eq


def light_target(rod, light, frame: Callable | None = None, backend: str = "numpy") -> Callable:
    """Target ``T(t, kappa0, eq)`` of the light at the joints, for a rod.

    The Lambert target of :func:`rodsim.mechanics.light.target` at the rod's nodes (supplement eq.
    35); on the compiled backend with local shadowing, the kernels'
    (:func:`rodsim.kernels.backend.compiled_light_target`, equal to round-off).

    Parameters
    ----------
    rod : Rod
    light : rodsim.mechanics.light.Light
    frame : callable ``frame(theta) -> (positions (N, 2), node_tangents (N,))``, optional
        Lab-frame geometry of the rod (default: the rod's own frame, ``x_1 = 0``).  The ring
        scene supplies its rolled pose here.
    backend : {"numpy", "compiled"}
    """
    if backend == "compiled" and light.shadowing == "local":
        return compiled_light_target(rod, light, frame)
    nodes_idx = rod.joint_nodes

    def geometry(theta):
        if frame is not None:
            return frame(theta)
        return rodmod.positions(rod, theta), rodmod.node_tangents(rod, theta)

    def target(t, kappa0, eq):
        if not light.is_on(t) or light.intensity == 0.0:
            return np.zeros(rod.n_joints)
        x, phi = geometry(eq.theta)
        pts, tang = x[nodes_idx], phi[nodes_idx]
        visible = None
        if light.shadowing == "raycast":
            visible = lightmod.raycast_visible(
                pts, nodes_idx, x, light.source_direction, closed=rod.closed
            )
        return lightmod.target(light, t, pts, tang, visible)

    return target
