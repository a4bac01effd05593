"""Two backends, one logic: the numpy reference and the compiled kernels
(:mod:`rodsim.kernels.jit`).

``solver.backend`` in a config chooses (``compiled`` by default); the environment variable
``RODSIM_BACKEND`` overrides it (``RODSIM_BACKEND=numpy make test`` runs the suite on the
reference).  Each function here takes the backend's name and calls the numpy implementation
or the kernel of the same algorithm; the compiled path falls back to numpy where it has no
kernel (a solve that checks stability, constraints other than one end position, raycast
shadows).  The results agree to round-off (``tests/test_backends.py``).
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from rodsim.core import registry
from rodsim.core.status import SolveStatus
from rodsim.kernels import aot
from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.constraints import EndPosition
from rodsim.mechanics.equilibrium import (
    FLOOR_FACTOR,
    STAGNATION_WINDOW,
    EquilibriumResult,
    residual_floor,
    solve_equilibrium,
)
from rodsim.mechanics.linalg import SingularKKT, solve_kkt
from rodsim.mechanics.stability import lowest_modes

__all__ = [
    "BACKENDS",
    "ENV",
    "FACE_CODES",
    "CompiledSolver",
    "choose",
    "compiled_light_target",
    "kernels",
    "lowest_mode",
    "predict",
    "rod_arrays",
    "solve",
]

BACKENDS = registry.BACKENDS
BACKENDS.register("compiled", doc="the compiled kernels (numba): the fast path")
BACKENDS.register("numpy", doc="the numpy reference")
ENV = "RODSIM_BACKEND"


def choose(name: str | None = None) -> str:
    """The backend to use: ``$RODSIM_BACKEND`` if set, else ``name``, else ``compiled``."""
    chosen = os.environ.get(ENV) or name or "compiled"
    if chosen not in BACKENDS:
        raise ValueError(f"{ENV}={chosen!r}: expected one of {', '.join(BACKENDS)}")
    return chosen


def kernels():
    """The compiled kernels: the modules built ahead of time (:mod:`rodsim.kernels.aot`) when they
    are
    built for this source, else numba's JIT kernels (:mod:`rodsim.kernels.jit`, numba loaded and the
    kernels compiled or loaded from its cache on first use)."""
    built = aot.load()
    if built is not None:
        return built
    # deferred: importing the kernels loads numba (a second or more), which a numpy run, a
    # config check or ``--help`` never needs
    from rodsim.kernels import jit as module

    return module


def rod_arrays(rod) -> dict:
    """The rod as the kernels take it (computed once per rod)."""
    cached = getattr(rod, "_kernel_arrays", None)
    if cached is not None:
        return cached
    ends = np.array([np.nan, np.nan])
    frozen = np.zeros(2, dtype=np.int64)
    for i, end in enumerate((rod.left, rod.right)):
        if end is not None:
            ends[i] = end.angle
            frozen[i] = end.frozen_segments
    arrays = {
        "jst": np.ascontiguousarray(rod.joint_stiffness, dtype=float),
        "jl": np.ascontiguousarray(rod.joint_lengths, dtype=float),
        "hdiag": np.ascontiguousarray(rod.hess_diag, dtype=float),
        "hoff": np.ascontiguousarray(rod.hess_off, dtype=float),
        "ends": ends,
        "frozen": frozen,
    }
    object.__setattr__(rod, "_kernel_arrays", arrays)
    return arrays


def _end_constraint(problem):
    """``(n_con, offset)`` if the kernels can take the constraints (none, or one end
    position), else None."""
    cons = problem.constraints
    if not cons:
        return 0, np.zeros(2)
    if len(cons) == 1 and isinstance(cons[0], EndPosition):
        return 1, np.asarray(cons[0].offset, dtype=float)
    return None


def solve(problem, kappa0, theta0, lam0=None, *, backend: str = "numpy", **options):
    """:func:`rodsim.mechanics.equilibrium.solve_equilibrium` on the chosen backend."""
    con = _end_constraint(problem) if backend == "compiled" else None
    if con is None:
        return solve_equilibrium(problem, kappa0, theta0, lam0, **options)
    solver = CompiledSolver(problem, con)
    lam0 = np.zeros(problem.n_multipliers) if lam0 is None else np.asarray(lam0, dtype=float)
    theta0 = np.asarray(theta0, dtype=float)
    if options.pop("check_stability", True):
        return solver.solve_checked(kappa0, theta0, lam0, **options)
    return solver.solve(kappa0, theta0, lam0, **options)[0]


class CompiledSolver:
    """The compiled solve of one problem: the arrays prepared once, one kernel call a solve.

    ``None`` from :meth:`for_problem` when the kernels cannot take the problem's constraints.
    """

    def __init__(self, problem, con) -> None:
        rod = problem.rod
        self.problem, self.rod = problem, rod
        self.n_con, self.offset = con
        self.ra = ra = rod_arrays(rod)
        self.rodt = (ra["jst"], ra["jl"], ra["hdiag"], ra["hoff"], ra["ends"])
        self.cont = (self.n_con, rod.h, self.offset)
        self.force_unit = rod.stiffness / rod.length**2
        self.statuses = {int(s): s for s in _solve_statuses()}

    @classmethod
    def for_problem(cls, problem) -> CompiledSolver | None:
        con = _end_constraint(problem)
        return None if con is None else cls(problem, con)

    def solve(
        self,
        kappa0,
        theta,
        lam,
        *,
        accepted=None,
        cap=np.inf,
        mode="minimize",
        gtol=1e-9,
        ctol=1e-12,
        maxiter=100,
        **_ignored,
    ):
        """Newton at ``kappa0`` from ``(theta, lam)``; with ``accepted = (kappa, (wd, off,
        a))`` of that state, from the tangent predictor first.  Returns the result and the
        largest change of ``theta``."""
        ra, rod = self.ra, self.rod
        kappa_prev, (wd, off, a) = (
            accepted if accepted is not None else (kappa0, (ra["hdiag"], ra["hoff"], _NO_ROWS))
        )
        out, jump = kernels().solve_from(
            theta,
            lam,
            kappa_prev,
            np.asarray(kappa0, dtype=float),
            (wd, off, np.ascontiguousarray(a)),
            accepted is not None,
            cap,
            rod.stiffness,
            self.rodt,
            self.cont,
            (
                mode == "minimize",
                gtol,
                ctol * rod.length,
                maxiter,
                self.force_unit,
                FLOOR_FACTOR,
                STAGNATION_WINDOW,
            ),
        )
        return self._result(out), float(jump)

    def solve_checked(
        self,
        kappa0,
        theta,
        lam,
        *,
        mode="minimize",
        gtol=1e-9,
        ctol=1e-12,
        maxiter=100,
        max_escapes=3,
    ):
        """Newton with the stability check of
        :func:`rodsim.mechanics.equilibrium.solve_equilibrium`: at
        a KKT point the reduced Hessian's inertia is counted and, in ``minimize`` mode, a
        saddle is left along its unstable mode (``max_escapes`` times), the iteration resumed
        with its penalty and its iteration count."""
        rod, k = self.rod, kernels()
        kappa0 = np.asarray(kappa0, dtype=float)
        rho, nit, escapes, residuals = 0.0, 0, 0, []
        floor = FLOOR_FACTOR * _floor(rod, theta, kappa0)
        while True:
            tolt = (
                mode == "minimize",
                gtol,
                ctol * rod.length,
                maxiter,
                self.force_unit,
                floor,
                STAGNATION_WINDOW,
            )
            out = k.newton(theta, lam, kappa0, self.rodt, self.cont, tolt, rho, nit)
            theta, lam, nit, status, wd, a, rho = (
                out[0],
                out[1],
                out[3],
                out[4],
                out[5],
                out[6],
                out[8],
            )
            residuals.append(out[7])
            if status != 1:
                break
            try:
                nneg = compiled_reduced_count(wd, rod.hess_off, a, 0.0)
            except SingularKKT:
                nneg = 0
            if nneg > 0 and mode == "minimize" and escapes < max_escapes:
                _, v, _ = lowest_mode(wd, rod.hess_off, a, None, "compiled")
                theta = theta + 0.1 * np.sqrt(v.size) * v * np.sign(v[np.argmax(np.abs(v))])
                escapes += 1
                continue
            status = 0 if nneg == 0 else (3 if mode == "minimize" else 2)
            break
        res = self._result((theta, lam, out[2], nit, status, wd, a, np.vstack(residuals)))
        if status in (0, 2, 3):
            res.stable = status == 0
            res.n_negative = (
                0 if res.stable else max(1, compiled_reduced_count(wd, rod.hess_off, a, 0.0))
            )
        res.escapes = escapes
        return res

    def _result(self, out):
        theta, lam, energy, nit, status, wd, a, residuals = out[:8]
        status = self.statuses[int(status)]
        reactions = {
            c.name: -lam[2 * i : 2 * i + 2] for i, c in enumerate(self.problem.constraints)
        }
        return EquilibriumResult(
            theta=theta,
            multipliers=lam,
            reactions=reactions,
            force=reactions[self.problem.constraints[0].name] if self.n_con else None,
            energy=float(energy),
            nit=int(nit),
            success=status.success,
            status=status,
            message=status.message,
            stable=None,
            n_negative=None,
            escapes=0,
            residuals=residuals,
            kkt_blocks=(wd, self.rod.hess_off, a),
        )


_NO_ROWS = np.zeros((0, 1))


def _floor(rod, theta, kappa0) -> float:
    return residual_floor(rod, theta, rod.joint_lengths * kappa0)


def compiled_reduced_count(wd, off, a, mu: float) -> int:
    """:func:`rodsim.mechanics.stability.reduced_count` by the kernels (the same Haynsworth count,
    with
    the kernels' Sturm sequence for LAPACK's bisection)."""
    k = kernels()
    count = k.reduced_count(wd, off, k.row_basis(np.ascontiguousarray(a, dtype=float), 1e-10), mu)
    if count < 0:
        raise SingularKKT("cannot count reduced eigenvalues: shifted matrix singular")
    return int(count)


def _solve_statuses():
    return list(SolveStatus)


def predict(problem, wd, off, a, dk, backend: str = "numpy"):
    """The tangent predictor's ``(d theta, d lam)``, or None if the system is singular."""
    rod = problem.rod
    if backend == "compiled":
        x, y, ok = kernels().predictor(
            wd, off, np.ascontiguousarray(a), dk, rod.stiffness, rod_arrays(rod)["ends"]
        )
        return (x, y) if ok else None
    try:
        sol = solve_kkt(
            wd, off, a, rodmod.joint_divergence(rod, rod.stiffness * dk), np.zeros(a.shape[0])
        )
    except SingularKKT:
        return None
    return sol.x, sol.y


def lowest_mode(wd, off, a, v0=None, backend: str = "numpy") -> tuple[float, np.ndarray, int]:
    """``(mu1, v1, count below zero)`` of the reduced Hessian (the stability monitor)."""
    if backend == "compiled" and a.shape[0] <= 2:  # the kernel counts with two rows at most
        guess = np.zeros(0) if v0 is None else np.asarray(v0, dtype=float)
        mu, v, count = kernels().lowest_mode(
            wd, off, np.ascontiguousarray(a, dtype=float), guess, 1e-10
        )
        if count < 0:
            raise SingularKKT("cannot count reduced eigenvalues: shifted matrix singular")
        return float(mu), v, int(count)
    md = lowest_modes(wd, off, a, n=1, v0=v0)
    return float(md.values[0]), md.vectors[:, 0], int(md.count_below_zero)


FACE_CODES = {"top": 0, "bottom": 1, "outer": 1, "both": 2}


def compiled_light_target(rod, light, frame: Callable | None = None) -> Callable:
    """``T(t, kappa0, eq)`` of the light at the joints by the kernels (local shadowing), the
    compiled twin of :func:`rodsim.stepping.dynamics.light_target`."""
    k = kernels()
    ra, nodes = rod_arrays(rod), rod.joint_nodes
    face, gaussian = FACE_CODES[light.faces], light.profile == "gaussian"
    zeros = np.zeros(rod.n_joints)

    def target(t, kappa0, eq):
        if not light.is_on(t) or light.intensity == 0.0:
            return zeros.copy()
        if frame is not None:
            x, phi = frame(eq.theta)
        else:
            phi = k.node_tangents(eq.theta, ra["ends"], ra["frozen"], rod.closed)
            x = k.positions(eq.theta, ra["ends"], ra["frozen"], rod.h) if gaussian else None
        pts = x[nodes] if gaussian else np.zeros((nodes.size, 2))
        return k.light_target(
            phi[nodes],
            pts,
            light.intensity,
            light.theta_I,
            face,
            gaussian,
            light.center,
            light.width,
        )

    return target
