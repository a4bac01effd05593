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
lab frame of the ring at rest on its contact (node 0 under the centre of mass ``c``) with the
closed ring's equilibrium ``theta(K)`` (:mod:`rodsim.mechanics.equilibrium`), and ``t_0`` the
tangent at the contact.  ``N - 1`` joint values and ``v``: as many unknowns as equations.

Newton on ``(F, G)`` is built on Jacobian products: a product ``J (dK, dv)`` is one O(N) KKT
solve of the equilibrium's linearisation (the tangent predictor of
:class:`rodsim.stepping.dynamics.QuasiStatic`) and O(N) arithmetic.  On fine meshes the Newton
systems are solved matrix-free by GMRES, preconditioned by the circulant ``I - v D`` (inverted by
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
from rodsim.scenes.ring_contact import centre_of_mass, circle_angles, rest_angle

__all__ = [
    "DENSE_JACOBIAN_MAX",
    "DENSE_STABILITY_MAX",
    "NEWTON_TOL",
    "PROJECTED_MODES",
    "Wave",
    "WaveModel",
    "WavePoint",
    "fourier_basis",
    "linearisation",
    "stability",
]


NEWTON_TOL = 1e-10
"""Newton's tolerance on ``max(|F|_inf / max(1, |Lambda|), |G|)``."""


DENSE_JACOBIAN_MAX = 200
"""Largest ``N - 1`` whose Newton and continuation systems are solved with the dense
Jacobian (one KKT solve with ``N - 1`` right-hand sides and an LU): below it that costs less
than the few tens of Jacobian products, each a Python-level KKT solve, of GMRES (measured by
``benchmarks/bench_steady.py``); above it GMRES's ``O(N)`` products win."""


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
class WavePoint:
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

    def evaluate(self, K, v, theta_I, intensity, guess) -> WavePoint | None:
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
        return WavePoint(K - v * DK - T, G, eq, th_all, x, c, phi, lit, DK, tangents[0], blocks)

    def pose(self, p: WavePoint) -> tuple[np.ndarray, np.ndarray]:
        """Lab positions ``(N, 2)`` and tangent angles ``(N,)`` of the ring resting on its
        contact at the origin (node 0), the centre of mass straight above it."""
        alpha = rest_angle(p.c, p.x[0])
        ca, sa = np.cos(alpha), np.sin(alpha)
        rel = p.x - p.x[0]
        lab = np.column_stack([ca * rel[:, 0] - sa * rel[:, 1], sa * rel[:, 0] + ca * rel[:, 1]])
        return lab, rodmod.node_tangents(self.rod, p.eq.theta) + alpha

    def margin(self, p: WavePoint) -> float:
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
    def _dtheta(self, p: WavePoint, dK: np.ndarray) -> np.ndarray:
        """The equilibrium's response to ``dK``: all segment angles (one O(N) KKT solve)."""
        wd, off, a = p.blocks
        sol = backend.predict(self.problem, wd, off, a, dK, self.backend)
        dth = sol[0] if sol is not None else np.full(wd.size, np.nan)
        out = np.zeros(p.th_all.size)
        lo = p.th_all.size - dth.size
        out[lo:] = dth  # the ring's frozen segments come first
        return out

    def _dgeometry(self, p: WavePoint, dth_all: np.ndarray):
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

    def jvp(self, p: WavePoint, v, theta_I, intensity, dK, dv, dtheta_I=0.0, dintensity=0.0):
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

    def jacobian(self, p: WavePoint, v, theta_I, intensity) -> np.ndarray:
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


def _responses(model: WaveModel, p: WavePoint, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


def _block_products(model: WaveModel, p: WavePoint, v, theta_I, intensity, Y: np.ndarray):
    """``(F_K Y, G_K Y)`` for the columns of ``Y`` ``(N-1, m)``, ``G_K`` unscaled by
    ``L^2``: ``F_K = I - v D + Lambda sin(phi - theta_I) dphi/dK`` on the lit joints."""
    s = np.where(p.lit, np.sin(p.phi - theta_I), 0.0)
    dphi, gY = _responses(model, p, Y)
    DY = np.fft.irfft(model._ik[:, None] * np.fft.rfft(Y, axis=0), model.n, axis=0)
    return Y - v * DY + intensity * s[:, None] * dphi, gY


def linearisation(
    model: WaveModel, wave: Wave, basis: np.ndarray | None = None, point: WavePoint | None = None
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
    model: WaveModel, wave: Wave, point: WavePoint | None = None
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
