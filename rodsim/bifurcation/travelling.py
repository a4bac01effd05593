"""The ring's steady rolling as a travelling wave: Newton on the steady state itself.

In steady rolling the shape and the natural-curvature pattern are fixed in the frame of the
contact while the material flows through them.  Let ``sigma`` be the arc length from the
contact, counter-clockwise, and let the contact move through the material at the speed ``v``
(L/tau; ``v > 0`` rolls the ring toward ``+x``).  Then ``kappa0(s, t) = K(s - v t)``, and the
relaxation law ``d kappa0/dt + kappa0 = T`` (supplement eq. 35) becomes, for the pattern ``K``
at the joints (``sigma_j = (j + 1) h``, the last joint at the contact),

``F(K, v) = K - v D K - T[K] = 0``   (one equation per joint)
``G(K) = t_0 . (c - x_0) / L^2 = 0``  (the contact: the ground is normal to the COM direction)

``D`` is the derivative along the ring (spectral: exact on the trigonometric interpolant of
``K``), ``T[K]`` the light's target (:func:`rodsim.mechanics.light.target`, local shadowing) in the
lab
frame of the ring at rest on its contact (node 0 under the centre of mass ``c``) with the
closed ring's equilibrium ``theta(K)`` (:mod:`rodsim.mechanics.equilibrium`), and ``t_0`` the
tangent at
the contact.  ``N - 1`` joint values and ``v``: as many unknowns as equations.

Newton on ``(F, G)`` is built on Jacobian products: a product ``J (dK, dv)`` is one O(N) KKT
solve of the equilibrium's linearisation (the tangent predictor of
:class:`rodsim.stepping.dynamics.QuasiStatic`) and O(N) arithmetic.  On fine meshes the Newton
systems
are solved matrix-free by GMRES, preconditioned by the circulant ``I - v D`` (inverted by
FFT); up to :data:`DENSE_JACOBIAN_MAX` joints the Jacobian is formed, all its columns in one
KKT solve with ``N - 1`` right-hand sides, and factorised, which costs less than GMRES's
products there.  The stability of a wave (:func:`stability`) is the sign of the rightmost
eigenvalue of the linearised rolling dynamics: the whole spectrum up to
:data:`DENSE_STABILITY_MAX` joints, the projection on the lowest Fourier modes above.
Continuation in ``theta_I`` or ``Lambda`` is in :mod:`rodsim.bifurcation.continuation`.

The travelling wave and the time stepping of :mod:`rodsim.scenes.ring` are two
discretisations of the same model: the time stepping carries ``kappa0`` with the material and
puts the contact between nodes, the wave samples the pattern at the nodes from the contact.
Both converge to the continuum at ``O(h^2)`` (see ``docs/accuracy.md``); the wave's mesh
error is measured against the same wave on coarser meshes (:func:`mesh_error`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rodsim.kernels import backend
from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.linalg import scipy_linalg
from rodsim.mechanics.theory import light_modes, linear_theory_velocity
from rodsim.scenes.ring_contact import centre_of_mass, circle_angles, rest_angle

__all__ = [
    "MESH_ORDER",
    "MESH_PROBES",
    "MESH_SAFETY",
    "NEWTON_TOL",
    "MeshError",
    "Wave",
    "WaveModel",
    "gmres",
    "mesh_error",
    "probe_nodes",
    "residual_norm",
    "resample",
    "linear_guess",
    "linearisation",
    "solve_wave",
    "stability",
]

NEWTON_TOL = 1e-10
"""Newton's tolerance on ``max(|F|_inf / max(1, |Lambda|), |G|)``."""


@dataclass
class Wave:
    """A steady rolling state (or the last iterate of a failed solve).

    ``v_error`` is the remaining Newton correction of ``v`` (an upper bound of the solver's
    error on ``v`` once Newton converges quadratically); ``margin`` the contact's rest margin
    ``1 - kappa_c |c - x_c|`` (positive: the contact is a minimum of the centre of mass's
    height, the ring rests on it; negative: it would tumble).
    """

    K: np.ndarray  # kappa0 at the joints, from the contact (1/L)
    v: float  # rolling velocity (L/tau)
    theta_I: float
    intensity: float
    eq: object = field(repr=False, default=None)  # the ring's equilibrium for K
    residual: float = np.inf
    nit: int = 0
    success: bool = False
    message: str = ""
    v_error: float = np.inf
    margin: float = np.nan
    n_products: int = 0  # Jacobian products used
    point: object = field(repr=False, default=None)  # the evaluation at the converged wave


@dataclass
class _Point:
    """The residual at ``(K, v, theta_I, Lambda)`` and what its Jacobian products need."""

    F: np.ndarray
    G: float
    eq: object
    th_all: np.ndarray  # all segment angles
    x: np.ndarray  # node positions, node 0 at the origin
    c: np.ndarray  # centre of mass
    phi: np.ndarray  # lab tangent at the joints
    lit: np.ndarray  # the joints whose active face is lit
    DK: np.ndarray
    tangent0: float  # the tangent's angle at the contact (material frame)
    blocks: tuple = ()  # the KKT blocks (W diag, W off, A) at the equilibrium
    jac: np.ndarray | None = None  # the dense Jacobian, once computed (WaveModel.jacobian)

    @property
    def vector(self) -> np.ndarray:
        return np.r_[self.F, self.G]


class WaveModel:
    """The travelling-wave equations of one ring, lit by parallel uniform light.

    Parameters
    ----------
    problem : EquilibriumProblem
        From :func:`rodsim.scenes.ring_contact.ring_problem`.
    faces : {"outer", "bottom", "both"}
        The photo-active face (local shadowing: the lit part of that face).
    backend_name : {"numpy", "compiled"}
        Where the equilibrium solves and the KKT solves run.
    """

    def __init__(self, problem, faces: str = "outer", backend_name: str = "numpy") -> None:
        self.problem, self.rod = problem, problem.rod
        self.faces, self.backend = faces, backend_name
        rod = self.rod
        self.n = rod.n_joints  # = N - 1, the distinct nodes
        self.h = rod.h
        self.nodes = rod.joint_nodes
        k = 2 * np.pi * np.fft.rfftfreq(self.n, d=self.h)
        if self.n % 2 == 0:
            k[-1] = 0.0  # the Nyquist mode has no derivative on the grid
        self._ik = 1j * k
        self.jvps = 0  # Jacobian products so far (for the benchmarks)
        self.jacobians = 0  # dense Jacobians so far
        self.solves = 0  # equilibrium solves so far

    # ----------------------------------------------------------------- the equations
    def D(self, K: np.ndarray) -> np.ndarray:
        """``dK/dsigma`` of the trigonometric interpolant of ``K`` (periodic, spectral)."""
        return np.fft.irfft(self._ik * np.fft.rfft(K), self.n)

    def _target(self, phi: np.ndarray, theta_I: float, intensity: float):
        c = np.cos(phi - theta_I)
        if self.faces == "both":
            lit = np.ones(c.size, dtype=bool)
        else:
            lit = c < 0
        return intensity * np.where(lit, c, 0.0), lit

    def evaluate(self, K, v, theta_I, intensity, guess) -> _Point | None:
        """The residual at ``(K, v)``; ``guess = (theta, lam)`` warm-starts the equilibrium.
        None if there is no equilibrium."""
        self.solves += 1
        eq = backend.solve(
            self.problem,
            K,
            guess[0],
            guess[1],
            backend=self.backend,
            mode="newton",
            check_stability=False,
            maxiter=50,
            gtol=1e-12,  # the wave's residual is no better than the equilibrium's
        )
        if not eq.success:
            return None
        rod = self.rod
        th_all = rodmod.segment_angles(rod, eq.theta)
        x = rodmod.positions(rod, eq.theta)
        x[-1] = x[0]
        c = centre_of_mass(x)
        alpha = rest_angle(c, x[0])
        tangents = rodmod.node_tangents(rod, eq.theta)
        phi = tangents[self.nodes] + alpha
        T, lit = self._target(phi, theta_I, intensity)
        DK = self.D(K)
        t0 = np.array([np.cos(tangents[0]), np.sin(tangents[0])])
        G = float(t0 @ (c - x[0])) / rod.length**2
        blocks = self.problem.lagrangian_hessian(eq.theta, eq.multipliers, eq)
        return _Point(K - v * DK - T, G, eq, th_all, x, c, phi, lit, DK, tangents[0], blocks)

    def pose(self, p: _Point) -> tuple[np.ndarray, np.ndarray]:
        """Lab positions ``(N, 2)`` and tangent angles ``(N,)`` of the ring resting on its
        contact at the origin (node 0), the centre of mass straight above it."""
        alpha = rest_angle(p.c, p.x[0])
        ca, sa = np.cos(alpha), np.sin(alpha)
        rel = p.x - p.x[0]
        lab = np.column_stack([ca * rel[:, 0] - sa * rel[:, 1], sa * rel[:, 0] + ca * rel[:, 1]])
        return lab, rodmod.node_tangents(self.rod, p.eq.theta) + alpha

    def margin(self, p: _Point) -> float:
        """``1 - kappa_c |c - x_c|``: positive when the contact is a minimum of the height of
        the centre of mass over the ground (``kappa_c`` the curvature at the contact node).

        ``kappa_c = 2 sin(dtheta / 2) / h`` is the curvature of the circle through the contact
        node and its two neighbours (turning angle ``dtheta``), so that the margin of the
        regular polygon, a circle at rest in neutral equilibrium, is 0 to round-off; the
        turning angle over ``h`` would leave it at ``-(pi/(N-1))^2 / 6``, and call the nearly
        circular rings of weak light tumbling."""
        turn = p.th_all[0] - (p.th_all[-1] - 2 * np.pi)
        kappa = 2.0 * np.sin(0.5 * turn) / self.h
        return float(1.0 - kappa * np.linalg.norm(p.c - p.x[0]))

    # ----------------------------------------------------------------- the linearisation
    def _dtheta(self, p: _Point, dK: np.ndarray) -> np.ndarray:
        """The equilibrium's response to ``dK``: all segment angles (one O(N) KKT solve)."""
        wd, off, a = p.blocks
        sol = backend.predict(self.problem, wd, off, a, dK, self.backend)
        dth = sol[0] if sol is not None else np.full(wd.size, np.nan)
        out = np.zeros(p.th_all.size)
        lo = p.th_all.size - dth.size
        out[lo:] = dth  # the ring's frozen segments come first
        return out

    def _dgeometry(self, p: _Point, dth_all: np.ndarray):
        """``(d phi at the joints, d phi at node 0, d c)`` for a change of the angles."""
        h, n = self.h, self.n
        dx = np.zeros((n + 1, 2))
        np.cumsum(-h * np.sin(p.th_all) * dth_all, out=dx[1:, 0])
        np.cumsum(h * np.cos(p.th_all) * dth_all, out=dx[1:, 1])
        dx[-1] = dx[0]
        dc = 0.5 * (dx[:-1] + dx[1:]).mean(axis=0)
        rel = p.c - p.x[0]
        dalpha = -(rel[0] * dc[1] - rel[1] * dc[0]) / float(rel @ rel)
        dnt = np.empty(n + 1)
        dnt[1:n] = 0.5 * (dth_all[:-1] + dth_all[1:])
        dnt[0] = 0.5 * (dth_all[-1] + dth_all[0])
        dnt[n] = dnt[0]
        return dnt[self.nodes] + dalpha, dnt[0], dc

    def jvp(self, p: _Point, v, theta_I, intensity, dK, dv, dtheta_I=0.0, dintensity=0.0):
        """``(dF, dG)``: the Jacobian of ``(F, G)`` applied to a change of the unknowns
        ``(dK, dv)`` and of the parameters ``(dtheta_I, dintensity)``."""
        self.jvps += 1
        dphi, dphi0, dc = self._dgeometry(p, self._dtheta(p, dK))
        s = np.where(p.lit, np.sin(p.phi - theta_I), 0.0)
        dT = intensity * s * (dtheta_I - dphi)
        if dintensity:
            dT = dT + self._target(p.phi, theta_I, 1.0)[0] * dintensity
        dF = dK - v * self.D(dK) - dv * p.DK - dT
        t0 = p.tangent0
        rel = p.c - p.x[0]
        dG = (-np.sin(t0) * rel[0] + np.cos(t0) * rel[1]) * dphi0
        dG += np.cos(t0) * dc[0] + np.sin(t0) * dc[1]
        return dF, dG / self.rod.length**2

    def dense(self) -> bool:
        """Whether the Newton and continuation systems are solved with the dense Jacobian
        (:data:`DENSE_JACOBIAN_MAX`) rather than by GMRES on Jacobian products."""
        return self.n <= DENSE_JACOBIAN_MAX

    def jacobian(self, p: _Point, v, theta_I, intensity) -> np.ndarray:
        """The Jacobian of ``(F, G)`` at ``p``, dense, ``(N, N + 2)``: rows ``F`` (``N - 1``)
        and ``G``; columns ``K`` (``N - 1``), ``v``, ``theta_I``, ``Lambda``.

        The ``K`` columns are :meth:`jvp` on every unit vector at once (one KKT solve with
        ``N - 1`` right-hand sides, :func:`_responses`); ``F_v = -DK``, ``F_theta = -Lambda
        sin(phi - theta_I)`` on the lit joints, ``F_Lambda = -T / Lambda``, and ``G`` depends
        on ``K`` only.  Kept on ``p`` (its tangent and its correction share it)."""
        if p.jac is not None:
            return p.jac
        n = self.n
        self.jacobians += 1
        self.jvps += n  # its columns: the work of N - 1 products, in one KKT solve
        J = np.zeros((n + 1, n + 3))
        J[:n, :n], gK = _block_products(self, p, v, theta_I, intensity, np.eye(n))
        J[:n, n] = -p.DK
        J[:n, n + 1] = -intensity * np.where(p.lit, np.sin(p.phi - theta_I), 0.0)
        J[:n, n + 2] = -self._target(p.phi, theta_I, 1.0)[0]
        J[n, :n] = gK / self.rod.length**2
        p.jac = J
        return J

    def precondition(self, v: float, r: np.ndarray) -> np.ndarray:
        """``(I - v D)^{-1}`` on the ``K`` part (circulant: by FFT); identity on the rest."""
        out = r.copy()
        out[: self.n] = np.fft.irfft(np.fft.rfft(r[: self.n]) / (1 - v * self._ik), self.n)
        return out

    def start(self):
        """``(theta, lam)`` of the circle: the equilibrium solves' first guess."""
        return circle_angles(self.rod), np.zeros(self.problem.n_multipliers)


# ----------------------------------------------------------------------------- Newton

DENSE_JACOBIAN_MAX = 200
"""Largest ``N - 1`` whose Newton and continuation systems are solved with the dense
Jacobian (one KKT solve with ``N - 1`` right-hand sides and an LU): below it that costs less
than the few tens of Jacobian products, each a Python-level KKT solve, of GMRES (measured by
``benchmarks/bench_steady.py``); above it GMRES's ``O(N)`` products win."""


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


def newton_correction(model: WaveModel, p: _Point, v, theta_I, intensity, rtol):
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


def residual_norm(p: _Point, intensity: float) -> float:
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
    joints,
    summed by one inverse FFT over the ring's ``N - 1`` joints (``min(modes, (N - 2) / 2)``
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


# ----------------------------------------------------------------------------- stability

DENSE_STABILITY_MAX = 400
"""Largest ``N - 1`` whose wave's whole spectrum is computed (densely: ``N - 1`` products and
one eigenvalue decomposition; measured in ``make bench``).  Above it, the linearisation is
projected on the lowest :data:`PROJECTED_MODES` Fourier modes (:func:`fourier_basis`)."""

PROJECTED_MODES = 301
"""Fourier modes of the projected linearisation above :data:`DENSE_STABILITY_MAX` joints.  The
modes that lose stability are smooth (the light acts on the shape through the inverse bending
stiffness, a smoothing operator); the rightmost eigenvalue on 301 modes differs from the full
spectrum's by about 1e-7/tau (``tests/test_steady.py``), and the estimate
:func:`stability` returns is its change from half as many modes."""


def fourier_basis(n: int, m: int) -> np.ndarray:
    """The lowest ``m`` real Fourier modes on ``n`` periodic points, ``(n, m)`` orthonormal
    columns in the order ``1, cos psi, sin psi, cos 2 psi, ...`` (``psi = 2 pi j / n``)."""
    psi = 2 * np.pi * np.arange(n) / n
    q = np.empty((n, m))
    q[:, 0] = 1.0 / np.sqrt(n)
    for j in range(1, m):
        k = (j + 1) // 2
        q[:, j] = (np.cos if j % 2 else np.sin)(k * psi) * np.sqrt(2.0 / n)
    if n % 2 == 0 and m == n:
        q[:, -1] = np.cos(n // 2 * psi) / np.sqrt(n)  # the Nyquist mode has no sine
    return q


def _kkt_columns(wd, off, a, R: np.ndarray) -> np.ndarray:
    """``x`` of ``[W A^T; A 0] [x; y] = [R; 0]`` for every column of ``R`` (one banded LU with
    ``n + k`` right-hand sides, :func:`rodsim.mechanics.linalg.solve_kkt`)."""
    m = R.shape[1]
    *_, sol, info = scipy_linalg().lapack.dgtsv(off, wd, off, np.hstack([R, a.T]))
    if info != 0:
        raise np.linalg.LinAlgError(f"tridiagonal block singular (dgtsv info={info})")
    X0, XA = sol[:, :m], sol[:, m:]
    return X0 - XA @ np.linalg.solve(a @ XA, a @ X0)


def _responses(model: WaveModel, p: _Point, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The response of the equilibrium to the curvature changes ``Y`` ``(N-1, m)``: the
    light's angles at the joints ``(N-1, m)`` (as :meth:`WaveModel._dgeometry`, for every
    column by one KKT solve with ``m`` right-hand sides) and ``G_K Y`` ``(m,)``, unscaled."""
    n, h, rod = model.n, model.h, model.rod
    m = Y.shape[1]
    R = rodmod.joint_divergence(rod, (np.asarray(rod.stiffness) * Y.T).T)
    wd, off, a_con = p.blocks
    dth = np.zeros((p.th_all.size, m))
    dth[p.th_all.size - wd.size :] = _kkt_columns(wd, off, a_con, R)
    dx = np.zeros((n + 1, 2, m))
    np.cumsum(-h * np.sin(p.th_all)[:, None] * dth, axis=0, out=dx[1:, 0])
    np.cumsum(h * np.cos(p.th_all)[:, None] * dth, axis=0, out=dx[1:, 1])
    dx[-1] = dx[0]
    dc = 0.5 * (dx[:-1] + dx[1:]).mean(axis=0)  # (2, m)
    rel = p.c - p.x[0]
    dalpha = -(rel[0] * dc[1] - rel[1] * dc[0]) / float(rel @ rel)
    dnt = np.empty((n + 1, m))
    dnt[1:n] = 0.5 * (dth[:-1] + dth[1:])
    dnt[0] = 0.5 * (dth[-1] + dth[0])
    dnt[n] = dnt[0]
    t0 = p.tangent0
    gG = (-np.sin(t0) * rel[0] + np.cos(t0) * rel[1]) * dnt[0]
    return dnt[model.nodes] + dalpha, gG + np.cos(t0) * dc[0] + np.sin(t0) * dc[1]


def _block_products(model: WaveModel, p: _Point, v, theta_I, intensity, Y: np.ndarray):
    """``(F_K Y, G_K Y)`` for the columns of ``Y`` ``(N-1, m)``, ``G_K`` unscaled by
    ``L^2``: ``F_K = I - v D + Lambda sin(phi - theta_I) dphi/dK`` on the lit joints."""
    s = np.where(p.lit, np.sin(p.phi - theta_I), 0.0)
    dphi, gY = _responses(model, p, Y)
    DY = np.fft.irfft(model._ik[:, None] * np.fft.rfft(Y, axis=0), model.n, axis=0)
    return Y - v * DY + intensity * s[:, None] * dphi, gY


def linearisation(
    model: WaveModel, wave: Wave, basis: np.ndarray | None = None, point: _Point | None = None
) -> np.ndarray:
    """The rolling dynamics linearised at ``wave``, as an ``(N-1, N-1)`` matrix (1/tau), or
    projected on the orthonormal columns of ``basis`` ``(N-1, m)``: ``Q^T L Q``.

    In the contact's frame ``dK/dt = -F(K, u)`` with the contact's speed ``u`` such that
    ``G(K) = 0`` holds at all times.  Linearised, ``dk/dt = -(I - a g^T) F_K k`` on
    ``g^T k = 0``, with ``a = F_u = -D K`` and ``g = G_K / (G_K a)``; extended to all ``k`` by
    ``-1`` along ``a`` (one spurious eigenvalue ``-1``), ``L = -(I - a g^T) F_K - a g^T``.
    ``F_K`` and ``G_K`` are the dense Jacobian's (:meth:`WaveModel.jacobian`), or, projected,
    :meth:`WaveModel.jvp` on every column at once (one KKT solve with ``m`` right-hand
    sides, and a second one for ``g^T F_K Q``): the
    stability check needs every eigenvalue near the imaginary axis, which a dense ``O(m^3)``
    eigensolver gives at less cost than a shift-invert Arnoldi iteration whose every step is
    a Krylov solve.
    """
    n = model.n
    p = (
        point
        if point is not None
        else model.evaluate(
            wave.K, wave.v, wave.theta_I, wave.intensity, (wave.eq.theta, wave.eq.multipliers)
        )
    )
    if basis is None:  # F_K, G_K and a are the dense Jacobian's
        J = model.jacobian(p, wave.v, wave.theta_I, wave.intensity)
        JF, gK, a = J[:n, :n], J[n, :n], J[:n, n]
        g = gK / (gK @ a)
        return -(JF - np.outer(a, g @ JF)) - np.outer(a, g)
    a = -p.DK
    cols = np.column_stack([basis, a])  # one solve for the basis and a
    JFa, gQa = _block_products(model, p, wave.v, wave.theta_I, wave.intensity, cols)
    JF, gQ, ga = JFa[:, :-1], gQa[:-1], float(gQa[-1])
    gJF = _responses(model, p, JF)[1]
    LQ = -(JF - np.outer(a, gJF / ga)) - np.outer(a, gQ / ga)
    return basis.T @ LQ


def _rightmost(mat: np.ndarray) -> complex:
    vals = np.linalg.eigvals(mat)
    return complex(vals[np.argmax(vals.real)])


def stability(
    model: WaveModel, wave: Wave, point: _Point | None = None
) -> tuple[bool, complex, float]:
    """``(stable, rightmost eigenvalue, its error estimate)`` of the rolling dynamics at a
    converged ``wave`` (:func:`linearisation`; 1/tau): stable when every eigenvalue has a
    negative real part.  Up to :data:`DENSE_STABILITY_MAX` joints the whole spectrum (error
    0: round-off); above, the projection on :data:`PROJECTED_MODES` Fourier modes, its error
    estimated by the change of the rightmost eigenvalue from the leading half of the modes
    (the projection on the lower modes is the leading block of the matrix).  ``point``: the
    evaluation at ``wave``, if at hand."""
    if model.n <= DENSE_STABILITY_MAX:
        top = _rightmost(linearisation(model, wave, point=point))
        return bool(top.real < 0), top, 0.0
    m = PROJECTED_MODES
    LQ = linearisation(model, wave, fourier_basis(model.n, m), point)
    top = _rightmost(LQ)
    half = _rightmost(LQ[: m // 2 + 1, : m // 2 + 1])
    return bool(top.real < 0), top, abs(top - half)


# ----------------------------------------------------------------------------- the mesh error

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
