"""The lit static state of a clamped rod as one steady problem, with its stability.

A rod under constant light is static when its natural curvature has relaxed to the light's
target and its shape is the constrained equilibrium of that curvature (supplement eq. 35 at
rest, with eqs. 33-34)::

    kappa0_j = Lambda f(phi_j(theta) - theta_I)                    (at every joint j)
    dE/dtheta(theta; kappa0) + A(theta)^T lam = 0,   c(theta) = 0

``phi_j`` is the tangent angle at joint ``j``'s node (:func:`rodsim.mechanics.rod.node_tangents`, an
affine function ``Phi theta + phi_c`` of the angles), ``f`` the signed Lambert factor
(:func:`rodsim.mechanics.light.lit_cosine`), ``c`` the end-position constraint.  Eliminating
``kappa0`` leaves ``F(x; Lambda) = 0`` in ``x = (theta, lam)``; ``F`` is affine in
``Lambda``.  No time step enters, so a steady state has no time-step error.

Jacobian.  ``dE/dtheta = jd(J dtheta) - jd(B kappa0)`` (``jd``:
:func:`rodsim.mechanics.rod.joint_divergence`), so with ``W = Hess E + sum lam_k Hess c_k``::

    F_x = [[W - Lambda P, A^T], [A, 0]],   P = jd(B diag(f'(phi)) Phi),   F_Lambda = -jd(B f)

Stability under the coupled dynamics.  Near the state, ``kappa0`` obeys
``d kappa0/dt = -kappa0 + Lambda f(phi(theta*(kappa0)))`` on the equilibrium manifold, whose
linearisation is ``D = -I + Lambda diag(f') Phi S`` with ``S = d theta*/d kappa0`` from the
KKT system at fixed ``kappa0`` (as in :mod:`rodsim.stepping.dynamics`).  Since
``det F_x = det K det(-D)`` (``K`` the KKT matrix at fixed ``kappa0``; Sylvester's
determinant identity), the steady state turns (a *fold* in ``Lambda``) exactly where a real
eigenvalue of ``D`` crosses zero; a complex pair crossing is a *Hopf* point; and the state
may also lose its *elastic* stability (the lowest eigenvalue of ``W`` on the constraints'
tangent space, :func:`elastic_modes`, crossing zero: ``K`` singular).

The matrices are dense, ``(N + 1)^2`` entries: these are steady solves, not a time loop.
Only ``local`` shadowing and a ``uniform`` profile are modelled here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.constraints import EndPosition, stack
from rodsim.mechanics.equilibrium import EquilibriumProblem
from rodsim.mechanics.light import lit_cosine, lit_cosine_curvature, lit_cosine_slope

__all__ = [
    "LitRod",
    "LitStability",
    "Solve",
    "dynamics_derivative",
    "dynamics_matrix",
    "elastic_modes",
    "jacobian",
    "kkt_matrix",
    "natural_curvature",
    "residual",
    "solve",
    "stability",
    "with_end_distance",
]


def _tangent_map(rod: rodmod.Rod) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, phi_c)``: the joints' node tangents are ``Phi theta + phi_c`` (affine)."""
    base = rodmod.node_tangents(rod, np.zeros(rod.n_free))[rod.joint_nodes]
    cols = np.eye(rod.n_free)
    phi = np.column_stack([rodmod.node_tangents(rod, c)[rod.joint_nodes] - base for c in cols])
    return phi, base


@dataclass(frozen=True)
class LitRod:
    """A clamped rod lit by a parallel beam from ``theta_I`` on its ``faces``.

    Parameters
    ----------
    problem : EquilibriumProblem
        The rod and its constraints (an end position; no ring).
    theta_I : float
        The light's angle from the downward vertical (rad).
    faces : {"top", "bottom", "both"}
        The photo-active faces.
    """

    problem: EquilibriumProblem
    theta_I: float
    faces: str = "top"
    tangent_map: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.problem.rod.closed:
            raise ValueError("the lit steady state is modelled for open (clamped) rods only")
        object.__setattr__(self, "tangent_map", _tangent_map(self.problem.rod))

    @property
    def n_angles(self) -> int:
        return self.problem.rod.n_free

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(theta, lam)`` of ``x``."""
        return x[: self.n_angles], x[self.n_angles :]

    def tangents(self, theta: np.ndarray) -> np.ndarray:
        phi, base = self.tangent_map
        return phi @ theta + base


def with_end_distance(lit: LitRod, end_distance: float) -> LitRod:
    """The same lit rod with its ends ``end_distance`` apart (units of L)."""
    rod = lit.problem.rod
    problem = EquilibriumProblem(rod, (EndPosition(rod, (end_distance, 0.0)),))
    return LitRod(problem, lit.theta_I, lit.faces)


def natural_curvature(lit: LitRod, theta: np.ndarray, intensity: float) -> np.ndarray:
    """The steady natural curvature ``Lambda f(phi(theta) - theta_I)`` at the joints (1/L)."""
    return intensity * lit_cosine(lit.tangents(theta), lit.theta_I, lit.faces)


def residual(lit: LitRod, x: np.ndarray, intensity: float) -> np.ndarray:
    """``F(x; Lambda)``: the equilibrium's gradient and the constraints (see the module)."""
    theta, lam = lit.split(x)
    rod = lit.problem.rod
    c, a, _ = stack(lit.problem.constraints, theta, lam)
    g = rodmod.gradient(rod, theta, natural_curvature(lit, theta, intensity)) + a.T @ lam
    return np.concatenate((g, c))


def _hessian_into(out: np.ndarray, rod: rodmod.Rod, hd: np.ndarray) -> None:
    """Write the Lagrangian Hessian ``W`` (tridiagonal: the rod's, plus the constraints'
    diagonal ``hd``) into the leading ``n x n`` block of the zeroed ``out``."""
    n = rod.n_free
    i = np.arange(n)
    out[i, i] = rod.hess_diag + hd
    out[i[:-1], i[1:]] = rod.hess_off
    out[i[1:], i[:-1]] = rod.hess_off


def kkt_matrix(lit: LitRod, theta: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The KKT matrix ``K = [[W, A'], [A, 0]]`` at fixed ``kappa0``, dense, and ``A``."""
    rod = lit.problem.rod
    _, a, hd = stack(lit.problem.constraints, theta, lam)
    n, m = rod.n_free, a.shape[0]
    k = np.zeros((n + m, n + m))
    _hessian_into(k, rod, hd)
    k[:n, n:] = a.T
    k[n:, :n] = a
    return k, a


def _light_coupling(lit: LitRod, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, F_Lambda)``: ``dF/dtheta`` of the light per unit ``Lambda``, and ``dF/dLambda``."""
    rod = lit.problem.rod
    phi_map, _ = lit.tangent_map
    phi = lit.tangents(theta)
    slope = lit_cosine_slope(phi, lit.theta_I, lit.faces)
    p = rodmod.joint_divergence(rod, rod.stiffness * slope[:, None] * phi_map)
    f_lam = -rodmod.joint_divergence(rod, rod.stiffness * lit_cosine(phi, lit.theta_I, lit.faces))
    return p, f_lam


def jacobian(lit: LitRod, x: np.ndarray, intensity: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F_x, F_Lambda)`` at ``x`` (dense)."""
    theta, lam = lit.split(x)
    k, a = kkt_matrix(lit, theta, lam)
    p, f_lam = _light_coupling(lit, theta)
    n = lit.n_angles
    k[:n, :n] -= intensity * p
    return k, np.concatenate((f_lam, np.zeros(a.shape[0])))


def dynamics_matrix(lit: LitRod, x: np.ndarray, intensity: float) -> np.ndarray:
    """``D = -I + Lambda diag(f') Phi S``: the linearised natural-curvature dynamics at a
    steady state (1/tau), ``S = d theta*/d kappa0`` from the KKT system at fixed kappa0."""
    theta, lam = lit.split(x)
    rod = lit.problem.rod
    k, a = kkt_matrix(lit, theta, lam)
    nj, n = rod.n_joints, lit.n_angles
    rhs = np.zeros((n + a.shape[0], nj))
    rhs[:n] = rodmod.joint_divergence(rod, rod.stiffness * np.eye(nj))
    s = np.linalg.solve(k, rhs)[:n]
    phi_map, _ = lit.tangent_map
    slope = lit_cosine_slope(lit.tangents(theta), lit.theta_I, lit.faces)
    return -np.eye(nj) + intensity * slope[:, None] * (phi_map @ s)


def _kkt_sensitivity(lit: LitRod, theta, lam, u: np.ndarray) -> np.ndarray:
    """``G[:, j, c] = d(K(x) u_c)/dx_j`` (see :func:`dynamics_derivative`)."""
    cons = lit.problem.constraints
    n, mc = theta.size, lam.size
    eps = 1e-7 * max(1.0, float(np.max(np.abs(theta))))
    _, a0, h0 = stack(cons, theta, lam)
    _, a1, h1 = stack(cons, theta + eps, lam)
    da, dh = (a1 - a0) / eps, (np.asarray(h1) - np.asarray(h0)) / eps * np.ones(n)
    ut, ul = u[:n], u[n:]
    g = np.zeros((n + mc, n + mc, u.shape[1]))
    idx = np.arange(n)
    g[idx, idx] = dh[:, None] * ut + da.T @ ul  # the diagonal: theta_j moves entry j alone
    g[n:, :n] = da[:, :, None] * ut[None, :, :]
    for k in range(mc):  # h is linear in lam: its part along lam_k, times u_theta
        e = np.zeros(mc)
        e[k] = 1.0
        hk = np.asarray(stack(cons, theta, e)[2]) * np.ones(n)
        g[:n, n + k] = hk[:, None] * ut
    return g


def dynamics_derivative(
    lit: LitRod, x: np.ndarray, intensity: float, vecs: np.ndarray
) -> list[np.ndarray]:
    """``d(D v)/dx`` for each column ``v`` of ``vecs`` (joints x k), ``D`` the dynamics
    matrix (:func:`dynamics_matrix`) at the steady state ``x``: each ``n_joints x x.size``.

    With ``s = f'(phi)`` and ``u = K^{-1} [B v; 0]`` (so that ``S v = u_theta``)::

        D v = -v + Lambda s * (Phi u_theta)
        d(D v)/dx_j = Lambda [ f''(phi) Phi_j * (Phi u_theta) - s * (Phi (K^{-1} G)_theta,j) ]

    ``G = d(K(x) u)/dx``: ``K`` depends on ``x`` only through the constraints' Jacobian ``A``
    and Hessian diagonal ``h``, whose entry (column) ``i`` depends on ``theta_i`` alone (sums
    over segments, as :class:`rodsim.mechanics.constraints.EndPosition`), and ``h`` is linear in
    ``lam``. So one forward difference with every angle moved at once gives all the angle columns,
    and one evaluation per multiplier the rest.  ``f'' = -cos(phi - theta_I)`` where the face is
    lit.  One KKT solve for all columns: ``O(N^3)``, where differencing ``D`` itself would
    be ``O(N^4)``."""
    theta, lam = lit.split(x)
    rod = lit.problem.rod
    k, a = kkt_matrix(lit, theta, lam)
    n, nj, nx = lit.n_angles, rod.n_joints, x.size
    phi_map, _ = lit.tangent_map
    phi = lit.tangents(theta)
    s = lit_cosine_slope(phi, lit.theta_I, lit.faces)
    s2 = lit_cosine_curvature(phi, lit.theta_I, lit.faces)
    vecs = np.asarray(vecs, dtype=float).reshape(nj, -1)
    rhs = np.zeros((nx, vecs.shape[1]))
    rhs[:n] = rodmod.joint_divergence(rod, rod.stiffness * vecs)
    u = np.linalg.solve(k, rhs)
    g = _kkt_sensitivity(lit, theta, lam, u)
    du = np.linalg.solve(k, g.reshape(nx, -1)).reshape(nx, nx, -1)[:n]
    out = []
    for col in range(vecs.shape[1]):
        z = phi_map @ u[:n, col]
        first = np.zeros((nj, nx))
        first[:, :n] = (s2 * z)[:, None] * phi_map
        out.append(intensity * (first - s[:, None] * (phi_map @ du[:, :, col])))
    return out


@dataclass(frozen=True)
class LitStability:
    """The stability of a lit steady state.

    Attributes
    ----------
    rightmost : complex
        The eigenvalue of :func:`dynamics_matrix` of largest real part (1/tau): < 0 stable.
    elastic : float
        The lowest eigenvalue of the Lagrangian Hessian on the constraints' tangent space
        (B/L per rad^2): > 0 the shape is an elastic minimum at its natural curvature.
    """

    rightmost: complex
    elastic: float

    @property
    def stable(self) -> bool:
        return self.rightmost.real < 0 and self.elastic > 0


def elastic_modes(lit: LitRod, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(values, vectors)``: the eigenpairs of the Lagrangian Hessian ``W`` on the
    constraints' tangent space ``{u : A u = 0}``, ascending (``Z' W Z`` with ``Z`` an
    orthonormal basis of the null space of ``A``; the vectors in the angles).  Dense, as the
    rest of the steady problem (:func:`rodsim.mechanics.stability.lowest_modes` is its ``O(N)`` twin
    for the time loop)."""
    theta, lam = lit.split(x)
    rod = lit.problem.rod
    _, a, hd = stack(lit.problem.constraints, theta, lam)
    w = np.zeros((rod.n_free, rod.n_free))
    _hessian_into(w, rod, hd)
    q, _ = np.linalg.qr(a.T, mode="complete")
    z = q[:, a.shape[0] :]
    values, vecs = np.linalg.eigh(z.T @ w @ z)
    return values, z @ vecs


def stability(lit: LitRod, x: np.ndarray, intensity: float) -> LitStability:
    """The rightmost eigenvalue of the coupled dynamics and the elastic one (see above)."""
    elastic = float(elastic_modes(lit, x)[0][0])
    ev = np.linalg.eigvals(dynamics_matrix(lit, x, intensity))
    return LitStability(complex(ev[np.argmax(ev.real)]), elastic)


@dataclass
class Solve:
    """A Newton solve: the state, its residual norm, iterations, Jacobians formed."""

    x: np.ndarray
    residual: float
    iterations: int
    converged: bool


def tolerance(lit: LitRod) -> float:
    """The residual norm a steady state is solved to: ``1e-10`` of the bending scale
    ``B / L`` (the moments' units), well above round-off of an ``O(N)`` sum."""
    rod = lit.problem.rod
    return 1e-10 * rod.stiffness / rod.length * np.sqrt(rod.n_free)


def solve(lit: LitRod, x0: np.ndarray, intensity: float, maxiter: int = 30) -> Solve:
    """Newton on ``F(x; Lambda) = 0`` from ``x0`` (quadratic near a regular state)."""
    x = np.array(x0, dtype=float)
    tol = tolerance(lit)
    r = residual(lit, x, intensity)
    for it in range(1, maxiter + 1):
        fx, _ = jacobian(lit, x, intensity)
        try:
            x = x - np.linalg.solve(fx, r)
        except np.linalg.LinAlgError:
            return Solve(x, float(np.linalg.norm(r)), it, False)
        r = residual(lit, x, intensity)
        norm = float(np.linalg.norm(r))
        if not np.isfinite(norm):
            return Solve(x, norm, it, False)
        if norm < tol:
            return Solve(x, norm, it, True)
    return Solve(x, float(np.linalg.norm(r)), maxiter, False)
