"""The ring's travelling wave solved (:mod:`rodsim.bifurcation.travelling` is its model): Newton
on ``(F, G)`` from the small-``Lambda`` linear theory's guess (:func:`linear_guess`), and the
wave's mesh error, the same wave solved again on coarser meshes (:func:`mesh_error`).

On fine meshes the Newton systems are solved matrix-free by GMRES (:func:`gmres`; Saad and
Schultz 1986), preconditioned by the circulant ``I - v D`` (inverted by FFT), with the
Eisenstat-Walker forcing terms; up to :data:`DENSE_JACOBIAN_MAX` joints the Jacobian is
formed, all its columns in one KKT solve with ``N - 1`` right-hand sides, and factorised,
which costs less than GMRES's products there.  A step that does not reduce the residual is
halved (a backtracking line search).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rodsim.bifurcation.travelling import NEWTON_TOL, Wave, WaveModel, WavePoint
from rodsim.mechanics.linalg import scipy_linalg
from rodsim.mechanics.theory import light_modes, linear_theory_velocity

__all__ = [
    "MESH_ORDER",
    "MESH_PROBES",
    "MESH_SAFETY",
    "MIN_PROBE_NODES",
    "MeshError",
    "col_norm",
    "gmres",
    "linear_guess",
    "mesh_error",
    "newton_correction",
    "probe_nodes",
    "resample",
    "residual_norm",
    "solve_wave",
]


def gmres(n: int, matvec, rhs, precond, rtol: float, maxiter: int = 100):
    """GMRES on ``matvec x = rhs``, right-preconditioned by ``precond``; ``(x, converged)``.

    Arnoldi with classical Gram-Schmidt applied twice (CGS2), Givens rotations on the
    Hessenberg matrix, no restart: converged when the true residual ``|rhs - A x|_2`` is at
    most ``rtol |rhs|_2`` (Saad, *Iterative methods for sparse linear systems*, 2nd ed.,
    algorithm 9.5).  The systems here take a few tens of iterations.
    """
    beta = float(np.linalg.norm(rhs))
    if beta == 0.0 or not np.isfinite(beta):
        return np.zeros(n), beta == 0.0
    V = np.empty((maxiter + 1, n))
    Z = np.empty((maxiter, n))
    R = np.zeros((maxiter + 1, maxiter))
    cs, sn = np.zeros(maxiter), np.zeros(maxiter)
    g = np.zeros(maxiter + 1)
    g[0] = beta
    V[0] = rhs / beta
    k, ok = 0, False
    for j in range(maxiter):
        Z[j] = precond(V[j])
        w = matvec(Z[j])
        h = V[: j + 1] @ w
        w = w - h @ V[: j + 1]
        h2 = V[: j + 1] @ w
        w = w - h2 @ V[: j + 1]
        col = np.zeros(j + 2)
        col[: j + 1] = h + h2
        col[j + 1] = np.linalg.norm(w)
        for i in range(j):  # the earlier rotations
            col[i], col[i + 1] = (
                cs[i] * col[i] + sn[i] * col[i + 1],
                -sn[i] * col[i] + cs[i] * col[i + 1],
            )
        rho = np.hypot(col[j], col[j + 1])
        cs[j], sn[j] = (1.0, 0.0) if rho == 0.0 else (col[j] / rho, col[j + 1] / rho)
        breakdown = col[j + 1] <= 1e-14 * rho
        col[j], col[j + 1] = rho, 0.0
        R[: j + 2, j] = col
        g[j], g[j + 1] = cs[j] * g[j], -sn[j] * g[j]
        k = j + 1
        if abs(g[k]) <= rtol * beta or breakdown or not np.isfinite(g[k]):
            ok = bool(np.isfinite(g[k])) and (abs(g[k]) <= rtol * beta or breakdown)
            break
        V[k] = w / col_norm(w)
    y = _back_substitute(R[:k, :k], g[:k])
    return y @ Z[:k], ok


def col_norm(w: np.ndarray) -> float:
    return float(np.linalg.norm(w))


def _back_substitute(R: np.ndarray, g: np.ndarray) -> np.ndarray:
    return scipy_linalg().solve_triangular(R, g)


def _forcing(res: float, tol: float) -> float:
    """GMRES's relative tolerance for a Newton step from residual ``res`` (inexact Newton:
    loose far from the root, never tighter than needed to reach ``tol``)."""
    return float(min(1e-3, max(res, 1e-2 * tol / max(res, 1e-300))))


def newton_correction(model: WaveModel, p: WavePoint, v, theta_I, intensity, rtol):
    """The Newton correction ``(dK, dv)`` at ``p`` and whether it reached ``rtol``: by LU of
    the dense Jacobian up to :data:`DENSE_JACOBIAN_MAX` joints, else by GMRES on Jacobian
    products."""
    n = model.n
    if model.dense():
        try:
            J = model.jacobian(p, v, theta_I, intensity)
            return np.linalg.solve(J[:, : n + 1], -p.vector), True
        except np.linalg.LinAlgError:
            return np.full(n + 1, np.nan), False

    def matvec(u):
        dF, dG = model.jvp(p, v, theta_I, intensity, u[:n], u[n])
        return np.r_[dF, dG]

    return gmres(n + 1, matvec, -p.vector, lambda u: model.precondition(v, u), rtol)


def residual_norm(p: WavePoint, intensity: float) -> float:
    """Newton's measure of a residual: ``max(|F|_inf / max(1, |Lambda|), |G|)`` (the norm
    :data:`NEWTON_TOL` bounds)."""
    return max(float(np.max(np.abs(p.F))) / max(1.0, abs(intensity)), abs(p.G))


def solve_wave(
    model: WaveModel,
    theta_I: float,
    intensity: float,
    K0,
    v0: float,
    guess=None,
    tol: float = NEWTON_TOL,
    maxiter: int = 30,
    damped: bool = True,
) -> Wave:
    """Newton-GMRES on ``(F, G) = 0`` from ``(K0, v0)`` (see the module docstring).

    Converged when ``max(|F|_inf / max(1, |Lambda|), |G|) <= tol``; the correction that would
    follow is computed (not applied) and its ``v`` part reported as ``v_error``.  A line search
    on ``|(F, G)|_2`` globalises the steps.

    Parameters
    ----------
    model : WaveModel
    theta_I, intensity : float
        The light's angle (rad) and ``Lambda`` (1/L).
    K0, v0 : array, float
        The first guess (e.g. :func:`linear_guess`, or a neighbour on a branch).
    guess : (theta, lam), optional
        A first guess of the equilibrium for ``K0`` (the circle if omitted).
    damped : bool
        Globalise by the line search; False takes full Newton steps and gives up as soon as
        the residual does not halve (for a first guess known to be close).
    """
    jvps0 = model.jvps
    K, v = np.array(K0, dtype=float), float(v0)
    p = model.evaluate(K, v, theta_I, intensity, guess or model.start())
    if p is None:
        return Wave(K, v, theta_I, intensity, message="no equilibrium for the first guess")
    res = residual_norm(p, intensity)
    for it in range(maxiter + 1):
        du, _ = newton_correction(model, p, v, theta_I, intensity, _forcing(res, tol))
        if res <= tol:
            return _converged(model, K, v, theta_I, intensity, p, res, it, du, jvps0)
        if damped:
            step = _line_search(model, K, v, p, du, theta_I, intensity)
        else:
            step = _full_step(model, K, v, p, du, theta_I, intensity, res)
        if step is None:
            return _failed(model, K, v, theta_I, intensity, p, res, it, jvps0, "line")
        K, v, p = step
        res = residual_norm(p, intensity)
    return _failed(model, K, v, theta_I, intensity, p, res, maxiter, jvps0, "maxiter")


def _converged(model, K, v, theta_I, intensity, p, res, it, du, jvps0) -> Wave:
    w = _failed(model, K, v, theta_I, intensity, p, res, it, jvps0, "")
    w.success, w.message = True, "converged"
    w.v_error, w.margin = float(abs(du[-1])), model.margin(p)
    w.point = p
    return w


def _failed(model, K, v, theta_I, intensity, p, res, it, jvps0, why) -> Wave:
    msg = {
        "": "",
        "line": "the line search found no decrease of the residual",
        "maxiter": f"no convergence in {it} Newton iterations",
    }[why]
    return Wave(
        K,
        v,
        theta_I,
        intensity,
        p.eq,
        res,
        it,
        message=f"{msg} (residual {res:.2e})",
        n_products=model.jvps - jvps0,
    )


def _full_step(model, K, v, p, du, theta_I, intensity, res):
    """The full Newton step, or None if it does not halve the residual."""
    n = model.n
    Kt, vt = K + du[:n], v + du[n]
    pt = model.evaluate(Kt, vt, theta_I, intensity, (p.eq.theta, p.eq.multipliers))
    if pt is None or not residual_norm(pt, intensity) <= 0.5 * res:
        return None
    return Kt, vt, pt


def _line_search(model, K, v, p, du, theta_I, intensity):
    """Backtracking (Armijo) on ``|(F, G)|_2``; None if twelve halvings do not decrease it."""
    n = model.n
    norm0 = float(np.linalg.norm(p.vector))
    alpha = 1.0
    for _ in range(12):
        Kt, vt = K + alpha * du[:n], v + alpha * du[n]
        pt = model.evaluate(Kt, vt, theta_I, intensity, (p.eq.theta, p.eq.multipliers))
        if pt is not None and np.linalg.norm(pt.vector) < (1 - 1e-4 * alpha) * norm0:
            return Kt, vt, pt
        alpha *= 0.5
    return None


def linear_guess(model: WaveModel, theta_I: float, intensity: float, modes: int = 400):
    """``(K, v)`` of the small-``Lambda`` linear theory (:mod:`rodsim.mechanics.theory`), or None
    where
    it has no steady rolling.

    ``K`` is the theory's steady profile (:func:`rodsim.mechanics.theory.steady_profile`) at the
    joints, summed by one inverse FFT over the ring's ``N - 1`` joints (``min(modes, (N - 2) / 2)``
    Fourier modes): O(N log N), whatever ``N``.
    """
    rod, n = model.rod, model.n
    v = linear_theory_velocity(theta_I, rod.length)
    if not np.isfinite(v):
        return None
    f0 = light_modes()
    m = np.arange(-min(modes, (n - 1) // 2), min(modes, (n - 1) // 2) + 1)
    omega = 2 * np.pi * v / rod.length
    coeffs = np.zeros(n, dtype=complex)
    coeffs[m % n] = f0[m % f0.size] * np.exp(-1j * m * theta_I) / (1 - 1j * m * omega)
    values = np.real(np.fft.ifft(coeffs)) * n  # at psi = 2 pi j / n, j = 0 .. n - 1
    sign = 1.0 if model.faces != "both" else 0.0
    return sign * intensity * np.roll(values, -1), v  # joint j sits at psi = 2 pi (j + 1) / n


MESH_ORDER = 2
"""``p`` of the wave's mesh error ``v_N - v = C h^p``.  Measured (``theta_I = 0.3, 0.2``,
``Lambda = 1``, N from 11 to 801 against N = 3201): ``|v_N - v| (N - 1)^2`` stays below
0.34 L/tau, second order, but ``C`` is not a constant: it swings, with a period of a few
nodes in N, between -0.29 and 0.34 as the two edges of the lit face fall between other
joints (``T`` has a kink there), so that two meshes alone can agree by chance
(:func:`mesh_error`)."""


MESH_PROBES = (-4, -3, -2, -1, 0, 1, 2, 3, 4)
"""The coarser meshes the mesh error is measured against: ``N' = (N + 1) // 2 + j`` for
these ``j``, nine meshes about twice as coarse, on which the lit edges fall at nine
different places between the joints."""


MESH_SAFETY = 1.25
"""``F_s``: the safety factor of Roache's grid convergence index for studies of three or more
meshes (P. J. Roache, *Verification and Validation in Computational Science and
Engineering*, 1998, chapter 5)."""


MIN_PROBE_NODES = 9
"""The coarsest mesh of a probe: on fewer nodes the wave is far from converged (``v`` off by
tens of percent at 7 nodes), and against it a ring of 21 nodes would read an error of 5 to
9% of ``v`` where its error is 0.2 to 0.8% (measured as for :func:`mesh_error`); from 9
nodes the estimate at N = 21 is 1.7 to 4%."""


def probe_nodes(nodes: int) -> list[int]:
    """The node counts of the coarser meshes of :func:`mesh_error` for a ring of ``nodes``
    (:data:`MESH_PROBES`; at least :data:`MIN_PROBE_NODES`, fewer than ``nodes``)."""
    mid = (nodes + 1) // 2
    return sorted({mid + j for j in MESH_PROBES if MIN_PROBE_NODES <= mid + j < nodes})


def resample(K: np.ndarray, model: WaveModel, coarse: WaveModel) -> np.ndarray:
    """``K`` at the joints of ``model`` (``sigma_j = (j + 1) h``, from the contact)
    interpolated onto those of ``coarse`` (periodic, linear: a Newton guess)."""
    sigma = (np.arange(model.n) + 1) * model.h
    to = (np.arange(coarse.n) + 1) * coarse.h
    return np.interp(to, sigma, K, period=model.rod.length)


@dataclass(frozen=True)
class MeshError:
    """The mesh error of a wave's ``v`` (:func:`mesh_error`)."""

    error: float  # L/tau; inf when a coarser mesh has no wave near this one
    nodes: tuple[int, ...]  # the coarser meshes (rod.nodes)
    velocities: tuple[float, ...]  # their v (NaN where none was found)
    n_products: int = 0  # Jacobian products of their solves


def mesh_error(model: WaveModel, coarse: list[WaveModel], wave: Wave) -> MeshError:
    """The mesh error of a converged ``wave``'s velocity, against coarser meshes.

    Each coarser model ``k`` (spacing ``h_k``) solves the same wave from ``wave``'s pattern
    (:func:`resample`, Newton); with ``r_k = h_k / h`` and ``p`` = :data:`MESH_ORDER`,
    Richardson's ``|v - v_k| / (r_k^p - 1)`` estimates ``|v - v_exact|`` when the error is
    ``C h^p`` with the same ``C`` on both meshes.  Here ``C`` swings with where the lit edges
    fall between the joints (:data:`MESH_ORDER`), so that one pair may agree by chance and
    under-read the error a hundredfold; the largest of the estimates over the meshes of
    :data:`MESH_PROBES`, whose lit edges fall at different places, reads the envelope of
    ``C h^p``, and :data:`MESH_SAFETY` covers the part of the swing they miss.  Measured at
    every N from 11 to 230 (``theta_I, Lambda L = 0.3, 1; 0.2, 1; 0.5, 3``, 396 meshes,
    against N = 3201) the estimate bounds the error, by a factor of 1.16 at least, median
    5.9 (4 to 11 by case): it is the envelope, and the error of one N may be near zero by
    chance (a factor of 100 or more then).

    Returns
    -------
    MeshError
        ``error = F_s max_k |v - v_k| / (r_k^p - 1)`` (L/tau); ``inf`` when a coarser mesh
        finds no wave from this one (near the end of the branch): the error is not known.
    """
    found, error, products = [], 0.0, 0
    for cm in coarse:
        jvps = cm.jvps
        K0 = resample(wave.K, model, cm)
        w = solve_wave(cm, wave.theta_I, wave.intensity, K0, wave.v)
        products += cm.jvps - jvps
        found.append(w.v if w.success else np.nan)
        ratio = cm.h / model.h
        error = max(error, abs(wave.v - w.v) / (ratio**MESH_ORDER - 1.0) if w.success else np.inf)
    nodes = tuple(cm.rod.n_nodes for cm in coarse)
    total = MESH_SAFETY * float(error) if coarse else np.inf
    return MeshError(total, nodes, tuple(found), products)
