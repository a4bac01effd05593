"""Benchmark (issue 7): what a compiled kernel would buy for one time step.

A numba prototype of the flapping-beam time step -- light target, exponential-Euler update of
kappa0, tangent predictor and undamped Newton on the KKT system -- against the library's
numpy path (``QuasiStatic`` + ``integrate``) on the same trajectory.  It reports us/step for
both, their ratio (measured in the same run) and the largest difference in theta after the
run, which must be at the solver tolerance: the prototype is the same algorithm, not a
different model.  numba is *not* a dependency of rodsim; this script is skipped without it
(``pip install numba``).

Prototype simplifications (why it is a measurement, not a product): second-order clamps and
one end-position constraint only, uniform light on the top face, local shadowing, no line
search, and the tridiagonal solve is Thomas' algorithm without pivoting (``W`` is indefinite
under compression; the library uses LAPACK's pivoted ``dgttrf``).

Usage: python benchmarks/bench_numba.py
"""

from __future__ import annotations

import platform
import sys
import time

import numpy as np

from rodsim.dynamics import QuasiStatic, light_target
from rodsim.integrators import integrate
from rodsim.light import Light
from rodsim.scenes.clamped import buckled_state, clamped_problem

try:
    import numba
    from numba import njit
except ImportError:  # pragma: no cover - optional
    print("numba is not installed: skipped (pip install numba)")
    sys.exit(0)

SIZES = (51, 101, 201, 401, 801, 1601)
T_END, DT = 0.5, 0.01


@njit(cache=True)
def _thomas(d, e, rhs):
    """Solve the symmetric tridiagonal (d, e) system for the columns of rhs (no pivoting)."""
    m, k = rhs.shape
    c = np.empty(m)
    x = rhs.copy()
    piv = d[0]
    for j in range(k):
        x[0, j] /= piv
    for i in range(1, m):
        c[i - 1] = e[i - 1] / piv
        piv = d[i] - e[i - 1] * c[i - 1]
        for j in range(k):
            x[i, j] = (x[i, j] - e[i - 1] * x[i - 1, j]) / piv
    for i in range(m - 2, -1, -1):
        for j in range(k):
            x[i, j] -= c[i] * x[i + 1, j]
    return x


@njit(cache=True)
def _kkt(wd, off, s_, c_, r, cvec):
    """[W A^T; A 0][x; y] = [r; cvec] with A = h(-sin, cos) given as rows s_ = -h sin, c_."""
    m = wd.size
    rhs = np.empty((m, 3))
    rhs[:, 0] = r
    rhs[:, 1] = s_
    rhs[:, 2] = c_
    z = _thomas(wd, off, rhs)
    s00 = s01 = s11 = b0 = b1 = 0.0
    for i in range(m):
        s00 += s_[i] * z[i, 1]
        s01 += s_[i] * z[i, 2]
        s11 += c_[i] * z[i, 2]
        b0 += s_[i] * z[i, 0]
        b1 += c_[i] * z[i, 0]
    b0 -= cvec[0]
    b1 -= cvec[1]
    det = s00 * s11 - s01 * s01
    y0 = (s11 * b0 - s01 * b1) / det
    y1 = (s00 * b1 - s01 * b0) / det
    x = z[:, 0] - z[:, 1] * y0 - z[:, 2] * y1
    return x, y0, y1


@njit(cache=True)
def _eval(theta, lam, jst, nt, h, off0, off1):
    """Gradient, constraint value and Jacobian rows, Lagrangian Hessian diagonal."""
    m = theta.size
    mom = np.empty(m + 1)
    prev = 0.0
    for j in range(m):
        mom[j] = jst[j] * (theta[j] - prev - nt[j])
        prev = theta[j]
    mom[m] = jst[m] * (0.0 - prev - nt[m])
    g = np.empty(m)
    s_ = np.empty(m)
    c_ = np.empty(m)
    hd = np.empty(m)
    cx = off0
    cy = off1
    for i in range(m):
        g[i] = mom[i] - mom[i + 1]
        sn = np.sin(theta[i])
        cs = np.cos(theta[i])
        s_[i] = -h * sn
        c_[i] = h * cs
        cx += h * cs
        cy += h * sn
        hd[i] = jst[i] + jst[i + 1] - h * (lam[0] * cs + lam[1] * sn)
    return g, np.array([cx, cy]), s_, c_, hd


@njit(cache=True)
def run_steps(theta, lam, k0, jst, lj, h, off0, off1, amp, theta_i, dt, nsteps, gtol, ctol):
    """nsteps of exponential Euler with predictor + Newton; returns theta, lam, k0, its."""
    m = theta.size
    nj = m + 1
    off = np.empty(m - 1)
    for i in range(m - 1):
        off[i] = -jst[i + 1]
    e = np.exp(-dt)
    its = 0
    for _ in range(nsteps):
        # light target at the joints (tangent: clamp angle at the ends, average inside)
        k_new = np.empty(nj)
        for j in range(nj):
            if j == 0 or j == m:
                phi = 0.0
            else:
                phi = 0.5 * (theta[j - 1] + theta[j])
            cval = np.cos(phi - theta_i)
            tgt = amp * cval if cval > 0 else 0.0
            k_new[j] = e * k0[j] + (1.0 - e) * tgt
        # tangent predictor: [W A^T; A 0][dth; dlam] = [div(B dk); 0]
        g, cv, s_, c_, hd = _eval(theta, lam, jst, lj * k0, h, off0, off1)
        rhs = np.empty(m)
        for i in range(m):
            rhs[i] = (k_new[i] - k0[i]) - (k_new[i + 1] - k0[i + 1])
        dth, dl0, dl1 = _kkt(hd, off, s_, c_, rhs, np.zeros(2))
        theta = theta + dth
        lam = np.array([lam[0] + dl0, lam[1] + dl1])
        k0 = k_new
        nt = lj * k0
        for _it in range(50):
            g, cv, s_, c_, hd = _eval(theta, lam, jst, nt, h, off0, off1)
            rd = 0.0
            for i in range(m):
                v = abs(g[i] + lam[0] * s_[i] + lam[1] * c_[i])
                if v > rd:
                    rd = v
            rd /= h
            rc = max(abs(cv[0]), abs(cv[1]))
            if rd <= gtol * max(1.0, abs(lam[0]), abs(lam[1])) and rc <= ctol:
                break
            for i in range(m):  # increment form: residual on the right (see linalg)
                g[i] = -(g[i] + lam[0] * s_[i] + lam[1] * c_[i])
            d, y0, y1 = _kkt(hd, off, s_, c_, g, -cv)
            theta = theta + d
            lam = np.array([lam[0] + y0, lam[1] + y1])
            its += 1
    return theta, lam, k0, its


def main() -> None:
    print(
        f"# {platform.machine()} python {platform.python_version()} numpy {np.__version__} "
        f"numba {numba.__version__}; beam l_f/L = 0.95, Lambda = 10, theta_I = pi/4, "
        f"exponential Euler dt = {DT}, {T_END / DT:.0f} steps, median of 5"
    )
    print(f"{'N':>6} {'numpy us':>9} {'numba us':>9} {'ratio':>7} {'its/step':>9} {'|dtheta|':>9}")
    for n in SIZES:
        prob = clamped_problem(n, 0.95)
        rod = prob.rod
        base = buckled_state(prob)
        light = Light(theta_I=np.pi / 4, intensity=10.0, faces="top")
        k0 = np.zeros(rod.n_joints)
        (end,) = prob.constraints
        args = (
            np.asarray(rod.joint_stiffness, float),
            np.asarray(rod.joint_lengths, float),
            rod.h,
            float(end.offset[0]),
            float(end.offset[1]),
            10.0,
            np.pi / 4,
            DT,
            round(T_END / DT),
            1e-9,
            1e-12,
        )
        run_steps(base.theta.copy(), base.multipliers.copy(), k0.copy(), *args)  # compile
        t_np, t_nb = [], []
        for _ in range(5):
            model = QuasiStatic(
                prob,
                light_target(rod, light),
                base.theta,
                base.multipliers,
                k0,
                solver_options={"mode": "newton"},
            )
            t0 = time.perf_counter()
            res = integrate(model, k0, 0.0, T_END, method="exponential", dt=DT, eq0=base)
            t_np.append((time.perf_counter() - t0) / res.steps)
            t0 = time.perf_counter()
            th, _, _, its = run_steps(base.theta.copy(), base.multipliers.copy(), k0.copy(), *args)
            t_nb.append((time.perf_counter() - t0) / res.steps)
        diff = float(np.max(np.abs(th - res.eq.theta)))
        a, b = np.median(t_np), np.median(t_nb)
        print(
            f"{n:6d} {a * 1e6:9.1f} {b * 1e6:9.2f} {a / b:7.0f} {its / res.steps:9.2f} {diff:9.1e}"
        )


if __name__ == "__main__":
    main()
