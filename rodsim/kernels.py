"""Compiled kernels (numba, ``cache=True``): the hot path of a time step, close to the machine.

These are the same algorithms as the numpy reference, written as loops so that numba can
compile them; each function names its reference.  The ``compiled`` backend
(:mod:`rodsim.backend`) calls them; tests compare the two backends on the same inputs.

* :func:`gtsv` -- the tridiagonal solve of LAPACK's ``dgtsv`` (Gaussian elimination with
  partial pivoting, rows interchanged when ``|d_i| < |dl_i|``), its elimination ported line
  by line so that it is stable for the indefinite Hessians of a compressed beam and makes
  the same pivoting choices as the library's LAPACK call (:func:`rodsim.linalg.solve_kkt`);
* :func:`kkt_solve` -- the bordered solve by Schur complement (:mod:`rodsim.linalg`);
* :func:`sturm_count`, :func:`lowest_eigenvalue` -- the Sturm sequence of ``W - mu I`` (its
  ``LDL^T`` pivots; Golub & Van Loan section 8.4.1), with LAPACK's ``pivmin`` guard;
* :func:`energy_gradient`, :func:`end_position` -- the rod (eq. 33-34) and its end-position
  constraint (:mod:`rodsim.rod`, :mod:`rodsim.constraints`);
* :func:`newton` -- the constrained Newton iteration with its line search
  (:func:`rodsim.equilibrium.solve_equilibrium`, without the stability check);
* :func:`predictor` -- the tangent predictor (:class:`rodsim.dynamics.QuasiStatic`);
* :func:`lowest_mode` -- the lowest reduced eigenpair by Rayleigh-quotient iteration,
  certified by a count (:func:`rodsim.stability.lowest_modes`);
* :func:`node_tangents`, :func:`light_target` -- the Lambert target with local shadowing
  (:mod:`rodsim.light`);
* :func:`periodic_spline`, :func:`contact` -- the ring's contact point on a periodic cubic
  spline (:func:`rodsim.scenes.ring.find_contact`).

The rod is passed as arrays: joint stiffness ``jst`` and lengths ``jl``, the boundary angles
``ends = (left, right)`` (NaN for a free end) and the number of frozen segments at each end.
"""

from __future__ import annotations

import numpy as np
from numba import njit

EPS = np.finfo(np.float64).eps

# --------------------------------------------------------------------------- linear algebra


@njit(cache=True)
def gtsv(dl_in, d_in, du_in, b_in):
    """Solve the tridiagonal system ``(dl, d, du) X = B`` (LAPACK ``dgtsv``, NRHS >= 1).

    Returns ``(X, info)``; ``info > 0`` means the ``info``-th pivot is exactly zero.
    """
    n = d_in.size
    nrhs = b_in.shape[1]
    dl = dl_in.copy()
    d = d_in.copy()
    du = du_in.copy()
    b = b_in.copy()
    for i in range(n - 2):
        if abs(d[i]) >= abs(dl[i]):
            if d[i] == 0.0:
                return b, i + 1
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            for j in range(nrhs):
                b[i + 1, j] = b[i + 1, j] - fact * b[i, j]
            dl[i] = 0.0
        else:
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            dl[i] = du[i + 1]
            du[i + 1] = -fact * dl[i]
            du[i] = temp
            for j in range(nrhs):
                temp = b[i, j]
                b[i, j] = b[i + 1, j]
                b[i + 1, j] = temp - fact * b[i + 1, j]
    if n > 1:
        i = n - 2
        if abs(d[i]) >= abs(dl[i]):
            if d[i] == 0.0:
                return b, i + 1
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            for j in range(nrhs):
                b[i + 1, j] = b[i + 1, j] - fact * b[i, j]
        else:
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            du[i] = temp
            for j in range(nrhs):
                temp = b[i, j]
                b[i, j] = b[i + 1, j]
                b[i + 1, j] = temp - fact * b[i + 1, j]
    if d[n - 1] == 0.0:
        return b, n
    # back substitution by reciprocals: one division per row, off the dependency chain of
    # the right-hand sides (2.3x faster than a division per entry; equal to round-off)
    inv = 1.0 / d[n - 1]
    for j in range(nrhs):
        b[n - 1, j] *= inv
    if n > 1:
        inv = 1.0 / d[n - 2]
        for j in range(nrhs):
            b[n - 2, j] = (b[n - 2, j] - du[n - 2] * b[n - 1, j]) * inv
    for i in range(n - 3, -1, -1):
        inv = 1.0 / d[i]
        for j in range(nrhs):
            b[i, j] = (b[i, j] - du[i] * b[i + 1, j] - dl[i] * b[i + 2, j]) * inv
    return b, 0


@njit(cache=True)
def _small_solve(s, r):
    """Solve the small dense system ``s y = r`` (k <= 3 in practice; partial pivoting)."""
    k = r.size
    a = s.copy()
    y = r.copy()
    for c in range(k):
        p = c
        for i in range(c + 1, k):
            if abs(a[i, c]) > abs(a[p, c]):
                p = i
        if a[p, c] == 0.0:
            return y, False
        if p != c:
            for j in range(k):
                a[c, j], a[p, j] = a[p, j], a[c, j]
            y[c], y[p] = y[p], y[c]
        for i in range(c + 1, k):
            f = a[i, c] / a[c, c]
            for j in range(c, k):
                a[i, j] -= f * a[c, j]
            y[i] -= f * y[c]
    for c in range(k - 1, -1, -1):
        acc = y[c]
        for j in range(c + 1, k):
            acc -= a[c, j] * y[j]
        y[c] = acc / a[c, c]
    return y, True


@njit(cache=True)
def kkt_solve(diag, off, a, r, c, dual_reg):
    """``[W A^T; A 0] [x; y] = [r; c]`` by block elimination (:func:`rodsim.linalg.solve_kkt`).

    Returns ``(x, y, S, ok)`` with ``S = A W^{-1} A^T``.
    """
    m = diag.size
    k = a.shape[0]
    rhs = np.empty((m, 1 + k))
    rhs[:, 0] = r
    for j in range(k):
        rhs[:, 1 + j] = a[j]
    sol, info = gtsv(off, diag, off, rhs)
    s = np.zeros((k, k))
    if info != 0:
        return sol[:, 0], np.zeros(k), s, False
    x0 = sol[:, 0]
    if k == 0:
        return x0.copy(), np.zeros(0), s, True
    rhs_y = np.empty(k)
    for i in range(k):
        acc = 0.0
        for q in range(m):
            acc += a[i, q] * x0[q]
        rhs_y[i] = acc - c[i]
        for j in range(k):
            acc = 0.0
            for q in range(m):
                acc += a[i, q] * sol[q, 1 + j]
            s[i, j] = acc
    sr = s.copy()
    for i in range(k):
        sr[i, i] += dual_reg
    if k == 2:
        det = sr[0, 0] * sr[1, 1] - sr[0, 1] * sr[1, 0]
        if det == 0.0:
            return x0, np.zeros(k), s, False
        y = np.empty(2)
        y[0] = (sr[1, 1] * rhs_y[0] - sr[0, 1] * rhs_y[1]) / det
        y[1] = (sr[0, 0] * rhs_y[1] - sr[1, 0] * rhs_y[0]) / det
    elif k == 1:
        y = rhs_y / sr[0, 0]
    else:
        y, ok = _small_solve(sr, rhs_y)
        if not ok:
            return x0, np.zeros(k), s, False
    for i in range(k):
        if not np.isfinite(y[i]):
            return x0, y, s, False
    x = x0.copy()
    for j in range(k):
        for q in range(m):
            x[q] -= sol[q, 1 + j] * y[j]
    return x, y, sr if dual_reg != 0.0 else s, True


@njit(cache=True)
def _rows_dot(a, v):
    """``A v`` for the few rows of ``A``."""
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        out[i] = np.sum(a[i] * v)
    return out


@njit(cache=True)
def _combine(y, a):
    """``y . A`` (a combination of the rows of ``A``)."""
    out = np.zeros(a.shape[1])
    for i in range(a.shape[0]):
        out += y[i] * a[i]
    return out


@njit(cache=True)
def tridiag_matvec(diag, off, v):
    w = diag * v
    for i in range(v.size - 1):
        w[i] += off[i] * v[i + 1]
        w[i + 1] += off[i] * v[i]
    return w


@njit(cache=True)
def sturm_count(diag, off, mu):
    """Eigenvalues of the tridiagonal ``W`` below (or at) ``mu``: the negative pivots of
    ``LDL^T = W - mu I``, with LAPACK's ``pivmin`` guard (``dlaebz``)."""
    n = diag.size
    emax = 0.0
    for i in range(n - 1):
        emax = max(emax, off[i] * off[i])
    pivmin = max(1e-300, 2.2250738585072014e-308 * max(1.0, emax))
    count = 0
    q = diag[0] - mu
    if abs(q) < pivmin:
        q = -pivmin
    if q <= 0.0:
        count += 1
    for i in range(1, n):
        q = (diag[i] - mu) - off[i - 1] * off[i - 1] / q
        if abs(q) < pivmin:
            q = -pivmin
        if q <= 0.0:
            count += 1
    return count


@njit(cache=True)
def lowest_eigenvalue(diag, off):
    """Smallest eigenvalue of the tridiagonal ``W`` by bisection on the Sturm count."""
    n = diag.size
    lo, hi = np.inf, -np.inf
    for i in range(n):
        r = (abs(off[i - 1]) if i > 0 else 0.0) + (abs(off[i]) if i < n - 1 else 0.0)
        lo = min(lo, diag[i] - r)
        hi = max(hi, diag[i] + r)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if sturm_count(diag, off, mid) >= 1:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 4.0 * EPS * max(abs(lo), abs(hi)) + 1e-300:
            break
    return 0.5 * (lo + hi)


@njit(cache=True)
def _n_positive(s):
    k = s.shape[0]
    if k == 0:
        return 0
    if k == 1:
        return 1 if s[0, 0] > 0 else 0
    if k == 2:
        det = s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]
        if det < 0:
            return 1
        return 2 if s[0, 0] + s[1, 1] > 0 else 0
    return -1  # more than two constraint rows: the caller counts with numpy


@njit(cache=True)
def row_basis(a, rtol):
    """Orthonormal rows spanning those of ``A`` (Gram-Schmidt twice;
    :func:`rodsim.stability.row_basis`)."""
    k, m = a.shape
    out = np.zeros((k, m))
    nb = 0
    norms = np.empty(k)
    for i in range(k):
        norms[i] = np.sqrt(np.sum(a[i] * a[i]))
    floor = rtol * max(np.max(norms) if k else 0.0, 1e-300)
    for i in range(k):
        if norms[i] <= floor:
            continue
        v = a[i] / norms[i]
        for _ in range(2):
            for j in range(nb):
                v = v - np.sum(v * out[j]) * out[j]
        nv = np.sqrt(np.sum(v * v))
        if nv * norms[i] <= floor:
            continue
        out[nb] = v / nv
        nb += 1
    return out[:nb].copy()


@njit(cache=True)
def reduced_count(diag, off, basis, mu):
    """Reduced eigenvalues below ``mu`` (Haynsworth; :func:`rodsim.stability._count`);
    -1 when the shifted matrix stays singular."""
    k = basis.shape[0]
    shift = mu
    for attempt in range(4):
        d = diag - shift
        _, _, s, ok = kkt_solve(d, off, basis, np.zeros(diag.size), np.zeros(k), 0.0)
        if ok:
            return sturm_count(diag, off, shift) + _n_positive(s) - k
        shift = mu - (1e-13 * (1 + abs(mu))) * 10.0**attempt
    return -1


# --------------------------------------------------------------------------- the rod


@njit(cache=True)
def extended(theta, ends):
    """``[a_L, theta..., a_R]`` (a NaN end is free: left out)."""
    has_l, has_r = not np.isnan(ends[0]), not np.isnan(ends[1])
    m = theta.size
    ext = np.empty(m + int(has_l) + int(has_r))
    i = 0
    if has_l:
        ext[0] = ends[0]
        i = 1
    ext[i : i + m] = theta
    if has_r:
        ext[i + m] = ends[1]
    return ext


@njit(cache=True)
def divergence(mom, ends):
    """``out_i = m_{left joint of i} - m_{right joint of i}``
    (:func:`rodsim.rod.joint_divergence`)."""
    has_l, has_r = not np.isnan(ends[0]), not np.isnan(ends[1])
    mm = np.zeros(mom.size + int(not has_l) + int(not has_r))
    i0 = 0 if has_l else 1
    mm[i0 : i0 + mom.size] = mom
    return mm[:-1] - mm[1:]


@njit(cache=True)
def energy_gradient(theta, natural_turning, jst, ends):
    """``(E, dE/dtheta)`` of eq. 33-34 (:func:`rodsim.rod.energy_and_gradient`)."""
    r = np.diff(extended(theta, ends)) - natural_turning
    mom = jst * r
    return 0.5 * np.sum(mom * r), divergence(mom, ends)


@njit(cache=True)
def end_position(theta, lam, h, offset):
    """Value, Jacobian rows and ``d^2 (lam . c)`` of ``x_N - x_1 = target``
    (:meth:`rodsim.constraints.EndPosition.evaluate`)."""
    m = theta.size
    a = np.empty((2, m))
    for i in range(m):
        a[0, i] = -h * np.sin(theta[i])
        a[1, i] = h * np.cos(theta[i])
    c = np.array([np.sum(a[1]) + offset[0], -np.sum(a[0]) + offset[1]])
    hd = lam[1] * a[0] - lam[0] * a[1]
    return c, a, hd


@njit(cache=True)
def _evaluate(theta, lam, nt, jst, ends, n_con, h, offset):
    """Energy, gradient and the constraint blocks in one pass (:func:`energy_gradient`,
    :func:`end_position`)."""
    e, g = energy_gradient(theta, nt, jst, ends)
    m = theta.size
    if n_con == 0:
        return e, g, np.zeros(0), np.zeros((0, m)), np.zeros(m)
    a = np.empty((2, m))
    hd = np.empty(m)
    for i in range(m):
        sn, cs = np.sin(theta[i]), np.cos(theta[i])
        a[0, i] = -h * sn
        a[1, i] = h * cs
        hd[i] = lam[1] * a[0, i] - lam[0] * a[1, i]
    c = np.array([np.sum(a[1]) + offset[0], -np.sum(a[0]) + offset[1]])
    return e, g, c, a, hd


@njit(cache=True)
def _norms(g, c, a, lam, h):
    dual = g.copy()
    for i in range(a.shape[0]):
        dual += lam[i] * a[i]
    rc = np.max(np.abs(c)) if c.size else 0.0
    return np.max(np.abs(dual)) / h, rc


@njit(cache=True)
def _tangential(a, d):
    """The component of ``d`` tangent to the constraints, ``{u : A u = 0}``."""
    k = a.shape[0]
    g = np.empty((k, k))
    for i in range(k):
        for j in range(k):
            g[i, j] = np.sum(a[i] * a[j])
    y, _ = _small_solve(g, _rows_dot(a, d))
    return d - _combine(y, a)


@njit(cache=True)
def newton_step(wd, off, a, g, lam, c, minimize, eta, scale_diag, rho, slack):
    """The regularised Newton step of :func:`rodsim.equilibrium._newton_step`:
    ``(d, lam_new, rho, regularised, ok)``."""
    k = a.shape[0]
    delta, dual_reg = 0.0, 0.0
    dual_grad = g.copy()
    for i in range(k):
        dual_grad += lam[i] * a[i]
    for _ in range(30):
        w = wd + delta if delta else wd
        d, y, _, ok = kkt_solve(w, off, a, -dual_grad, -c, dual_reg)
        if ok:
            lam_new = lam + y
            if not minimize:
                return d, lam_new, rho, False, True
            t = _tangential(a, d) if k and not dual_reg else d
            curv = np.sum(t * tridiag_matvec(w, off, t))
            rho_t = max(rho, 1.1 * np.max(np.abs(lam_new)) + 1e-12) if k else 0.0
            dphi = np.sum(g * d) - (rho_t * np.sum(np.abs(c)) if k else 0.0)
            tiny = np.max(np.abs(d)) < 1e-12
            if tiny or (curv >= eta * np.sum(t * t) and dphi < slack):
                return d, lam_new, rho_t, delta > 0, True
        if delta == 0.0:
            delta = max(-1.5 * lowest_eigenvalue(wd, off), 0.0) + 1e-6 * scale_diag
        else:
            delta *= 4.0
        if not ok:
            dual_reg = max(1e-10 * scale_diag, 4 * dual_reg)
    return np.zeros(wd.size), lam, rho, False, False


@njit(cache=True)
def _line_search(theta, lam, point, step, res, slack, minimize, nt, rodt, cont):
    """Backtracking of :meth:`rodsim.equilibrium._Newton.line_search`:
    ``(ok, theta, lam, (e, g, c, a, hd), (rd, rc))``; ``rd < 0`` means "not computed".

    ``point = (e, g, c, a, hd)`` at ``(theta, lam)``; ``step = (d, lam_new, rho,
    regularised)``; ``rodt = (jst, jl, hdiag0, hoff, ends)``; ``cont = (n_con, h, offset)``.
    """
    e0, g0, c0, a0, hd0 = point
    d, lam_new, rho, regularised = step
    jst, _, _, _, ends = rodt
    n_con, h, offset = cont
    k = lam.size
    csum = np.sum(np.abs(c0)) if k else 0.0
    phi0 = e0 + rho * csum
    dphi = np.sum(g0 * d) - rho * csum
    res0 = res[0] * h + res[1]
    alpha = 1.0
    for ls in range(40 if minimize else 20):
        th_t = theta + alpha * d
        lm_t = lam_new if alpha == 1.0 else lam + alpha * (lam_new - lam)
        trial = _evaluate(th_t, lm_t, nt, jst, ends, n_con, h, offset)
        e, g, c, a, _ = trial
        if minimize:
            phi_t = e + rho * (np.sum(np.abs(c)) if k else 0.0)
            if phi_t <= phi0 + 1e-4 * alpha * dphi + slack:
                return True, th_t, lm_t, trial, (-1.0, -1.0)
            if ls == 0 and not regularised:
                rdt, rct = _norms(g, c, a, lm_t, h)
                if rdt * h + rct <= 0.5 * res0:
                    return True, th_t, lm_t, trial, (rdt, rct)
        else:
            rdt, rct = _norms(g, c, a, lm_t, h)
            if rdt * h + rct <= (1 - 1e-4 * alpha) * res0 or rdt * h + rct < 1e-14:
                return True, th_t, lm_t, trial, (rdt, rct)
        alpha *= 0.5
    return False, theta, lam, point, (-1.0, -1.0)


@njit(cache=True)
def newton(theta0, lam0, kappa0, rodt, cont, tolt, rho0=0.0, nit0=0):
    """:func:`rodsim.equilibrium.solve_equilibrium` without the stability check.

    ``rodt = (jst, jl, hdiag0, hoff, ends)``, ``cont = (n_con, h, offset)`` (one end-position
    constraint or none), ``tolt = (minimize, gtol, c_tol, maxiter, force_unit, g_floor,
    window)``.  ``rho0`` and ``nit0`` resume an iteration (the merit's penalty and the
    iterations spent, after a step off a saddle).  Returns ``(theta, lam, energy, nit, status,
    wd, a, residuals, rho)``; ``status`` is a :class:`rodsim.status.SolveStatus` value (1
    converged, 4, 5, 6, 7 or 9).
    """
    jst, jl, hdiag0, hoff, ends = rodt
    n_con, h, offset = cont
    minimize, gtol, c_tol, maxiter, force_unit, g_floor, window = tolt
    theta, lam = theta0.copy(), lam0.copy()
    k, nt = lam.size, jl * kappa0
    scale_diag = np.max(hdiag0)
    residuals, history = np.zeros((maxiter + 2, 2)), np.zeros(maxiter + 1)
    rho, nit, status, nres = rho0, nit0, 4, 0
    point = _evaluate(theta, lam, nt, jst, ends, n_con, h, offset)
    e, g, c, a, hd = point
    rd, rc = _norms(g, c, a, lam, h)
    while True:
        residuals[nres] = (rd, rc)
        nres += 1
        if not (np.isfinite(rd) and np.isfinite(rc) and np.isfinite(e)):
            status = 7
            break
        lam_max = np.max(np.abs(lam)) if k else 0.0
        if rd <= max(gtol * max(force_unit, lam_max), g_floor) and rc <= c_tol:
            status = 1
            break
        if nit >= maxiter:
            status = 4
            break
        nit += 1
        slack = 1e-13 * (1.0 + abs(e))
        d, lam_new, rho, regularised, ok = newton_step(
            hdiag0 + hd, hoff, a, g, lam, c, minimize, 1e-8 * scale_diag, scale_diag, rho, slack
        )
        if not ok:
            status = 6
            break
        found, theta_t, lam_t, point, norms = _line_search(
            theta,
            lam,
            point,
            (d, lam_new, rho, regularised),
            (rd, rc),
            slack,
            minimize,
            nt,
            rodt,
            cont,
        )
        if not found:
            status = 5
            break
        history[nit - 1] = rd * h + rc
        theta, lam = theta_t, lam_t
        e, g, c, a, hd = point
        rd, rc = norms if norms[0] >= 0.0 else _norms(g, c, a, lam, h)
        if not minimize and nit > window and history[nit - 1] > 0.5 * history[nit - 1 - window]:
            status = 9
            break
    return theta, lam, e, nit, status, hdiag0 + hd, a, residuals[:nres].copy(), rho


@njit(cache=True)
def predictor(wd, off, a, dk, stiffness, ends):
    """The tangent predictor: ``[W A^T; A 0] [d theta; d lam] = [div(B dk); 0]``
    (:meth:`rodsim.dynamics.QuasiStatic.equilibrium`); ``(d theta, d lam, ok)``."""
    rhs = divergence(stiffness * dk, ends)
    x, y, _, ok = kkt_solve(wd, off, a, rhs, np.zeros(a.shape[0]), 0.0)
    return x, y, ok


# --------------------------------------------------------------------------- stability


@njit(cache=True)
def _rqi(diag, off, a, v, mu, tol, maxiter=30):
    """Constrained Rayleigh-quotient iteration (:func:`rodsim.stability._rqi`)."""
    k = a.shape[0]
    zeros = np.zeros(k)
    scale = max(1.0, np.max(np.abs(diag)))
    for _ in range(maxiter):
        w, _, _, ok = kkt_solve(diag - mu, off, a, v, zeros, 0.0)
        if not ok:
            mu = mu + 1e-12 * scale
            continue
        nw = np.sqrt(np.sum(w * w))
        if not np.isfinite(nw) or nw == 0:
            break
        v = w / nw
        wv = tridiag_matvec(diag, off, v)
        mu = np.sum(v * wv)
        r = wv - mu * v
        if k:
            r = r - _combine(_rows_dot(a, r), a)
        if np.sqrt(np.sum(r * r)) <= tol * scale:
            return v, mu, True
    return v, mu, False


@njit(cache=True)
def lowest_mode(diag, off, a_rows, v0, tol):
    """The lowest reduced eigenpair and the number of negative reduced eigenvalues
    (:func:`rodsim.stability.lowest_modes` with ``n = 1``); ``v0`` empty: no guess.

    Returns ``(mu, v, count_below_zero)``; the count is -1 if a shifted matrix stayed singular.
    """
    m = diag.size
    a = row_basis(a_rows, 1e-10)
    offmax = np.max(np.abs(off)) if off.size else 0.0
    lo_bound, hi_bound = np.min(diag) - 2 * offmax, np.max(diag) + 2 * offmax
    if v0.size == m:
        v = v0.copy()
    else:
        s = (np.arange(m) + 0.5) / m
        v = np.sin(np.pi * s) + 0.1 * np.cos(2 * np.pi * s)
    if a.shape[0]:
        v = v - _combine(_rows_dot(a, v), a)
    v = v / np.sqrt(np.sum(v * v))
    v, mu, ok = _rqi(diag, off, a, v, np.sum(v * tridiag_matvec(diag, off, v)), tol)
    eps = 1e-9 * max(1.0, abs(mu), hi_bound - lo_bound) * 1e-3
    lo, hi = lo_bound, mu - eps
    certified = ok and reduced_count(diag, off, a, hi) == 0
    if not certified:
        if not ok:
            hi = hi_bound
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if reduced_count(diag, off, a, mid) >= 1:
                hi = mid
            else:
                lo = mid
            if hi - lo <= 1e-6 * max(1.0, abs(hi)):
                break
        mu = 0.5 * (lo + hi)
        for _ in range(3):
            w, _, _, good = kkt_solve(
                diag - (mu - 1e-7 * max(1.0, abs(mu))), off, a, v, np.zeros(a.shape[0]), 0.0
            )
            if not good:
                break
            v = w / np.sqrt(np.sum(w * w))
        v, mu, ok = _rqi(diag, off, a, v, np.sum(v * tridiag_matvec(diag, off, v)), tol)
    count0 = 0 if certified and hi >= 0.0 else reduced_count(diag, off, a, 0.0)
    return mu, v, count0


# --------------------------------------------------------------------------- geometry, light


@njit(cache=True)
def segment_angles(theta, ends, frozen):
    """All ``N - 1`` segment angles, the frozen end segments included."""
    fl, fr = frozen[0], frozen[1]
    out = np.empty(theta.size + fl + fr)
    out[:fl] = ends[0]
    out[fl : fl + theta.size] = theta
    out[fl + theta.size :] = ends[1]
    return out


@njit(cache=True)
def positions(theta, ends, frozen, h):
    """Node positions from ``x_1 = 0`` (:func:`rodsim.rod.positions`)."""
    th = segment_angles(theta, ends, frozen)
    x = np.zeros((th.size + 1, 2))
    x[1:, 0] = np.cumsum(h * np.cos(th))
    x[1:, 1] = np.cumsum(h * np.sin(th))
    return x


@njit(cache=True)
def node_tangents(theta, ends, frozen, closed):
    """Tangent angle at each node (:func:`rodsim.rod.node_tangents`)."""
    th = segment_angles(theta, ends, frozen)
    n = th.size
    out = np.empty(n + 1)
    if closed:
        first = 0.5 * (th[-1] - 2.0 * np.pi + th[0])
        for i in range(1, n):
            out[i] = 0.5 * (th[i - 1] + th[i])
        out[0] = first
        out[n] = first + 2.0 * np.pi
        return out
    for i in range(1, n):
        out[i] = 0.5 * (th[i - 1] + th[i])
    out[0] = th[0] if np.isnan(ends[0]) else ends[0]
    out[n] = th[-1] if np.isnan(ends[1]) else ends[1]
    return out


@njit(cache=True)
def light_target(tangents, points, intensity, theta_i, faces, gaussian, center, width):
    """``Lambda cos(phi - theta_I) [lit face active] I(x)`` at the given nodes
    (:func:`rodsim.light.target` with local shadowing); ``faces``: 0 top, 1 bottom or outer,
    2 both."""
    n = tangents.size
    out = np.empty(n)
    tan_i = np.tan(theta_i)
    for j in range(n):
        c = np.cos(tangents[j] - theta_i)
        if faces == 0:
            c = c if c > 0 else 0.0
        elif faces == 1:
            c = c if c < 0 else 0.0
        v = intensity * c
        if gaussian:
            x0 = points[j, 0] + points[j, 1] * tan_i
            v = v * np.exp(-0.5 * ((x0 - center) / width) ** 2)
        out[j] = v
    return out


@njit(cache=True)
def beam_observables(theta, ends, frozen, h, length):
    """``(mid-height, antisymmetric amplitude)`` of a beam (:func:`rodsim.scenes.snap.mid_height`,
    :func:`rodsim.scenes.clamped.antisym_amplitude`)."""
    x = positions(theta, ends, frozen, h)
    n = x.shape[0]
    sm = 0.5 * (n - 1)
    i = int(np.floor(sm))
    f = sm - i
    mid = x[i, 1] if f == 0.0 else (1 - f) * x[i, 1] + f * x[i + 1, 1]
    s = np.arange(n) * h
    y = np.interp(np.array([0.25 * length, 0.75 * length]), s, x[:, 1])
    return mid, 0.5 * (y[0] - y[1])


# --------------------------------------------------------------------------- the ring's contact


@njit(cache=True)
def periodic_spline(y, h):
    """Second derivatives ``M`` (at the ``n + 1`` knots, ``M_n = M_0``) of the periodic cubic
    spline through ``y[0..n]`` (``y[n] = y[0]``) on a uniform grid of step ``h``:
    ``M_{i-1} + 4 M_i + M_{i+1} = 6 (y_{i+1} - 2 y_i + y_{i-1}) / h^2`` (cyclic), solved by
    Sherman-Morrison on the diagonally dominant cyclic system (no pivoting needed)."""
    n = y.shape[0] - 1
    dim = y.shape[1]
    out = np.empty((n + 1, dim))
    # cyclic tridiagonal (1, 4, 1) = T + u v^T with T's corners removed (gamma = -4)
    gamma = -4.0
    diag = np.full(n, 4.0)
    diag[0] -= gamma
    diag[n - 1] -= 1.0 / gamma
    off = np.ones(n - 1)
    rhs = np.empty((n, dim + 1))
    for i in range(n):
        for q in range(dim):
            rhs[i, q] = 6.0 * (y[(i + 1) % n, q] - 2.0 * y[i, q] + y[(i - 1) % n, q]) / (h * h)
        rhs[i, dim] = 0.0
    rhs[0, dim] = gamma
    rhs[n - 1, dim] = 1.0
    sol, _ = gtsv(off, diag, off, rhs)
    z = sol[:, dim]
    denom = 1.0 + z[0] + z[n - 1] / gamma
    for q in range(dim):
        f = (sol[0, q] + sol[n - 1, q] / gamma) / denom
        for i in range(n):
            out[i, q] = sol[i, q] - f * z[i]
        out[n, q] = out[0, q]
    return out


@njit(cache=True)
def spline_at(y, m2, h, s):
    """The spline of :func:`periodic_spline` and its first two derivatives at ``s``."""
    n = y.shape[0] - 1
    i = min(max(int(np.floor(s / h)), 0), n - 1)
    t = (s - i * h) / h
    u = 1.0 - t
    p = u * y[i] + t * y[i + 1] + h * h / 6.0 * ((u**3 - u) * m2[i] + (t**3 - t) * m2[i + 1])
    dp = (y[i + 1] - y[i]) / h + h / 6.0 * (-(3 * u * u - 1) * m2[i] + (3 * t * t - 1) * m2[i + 1])
    ddp = u * m2[i] + t * m2[i + 1]
    return p, dp, ddp


@njit(cache=True)
def _contact_newton(y, m2, ref_y, ref_m2, ref_c, c, s, h, length):
    """Newton on ``d/ds |p(s) - c|^2 / 2`` minus the undeformed polygon's spline wiggle
    (:func:`rodsim.scenes.ring._contact_newton`): ``(s, found)``."""
    for _ in range(40):
        p, dp, ddp = spline_at(y, m2, h, s)
        p0, dp0, ddp0 = spline_at(ref_y, ref_m2, h, s)
        g0 = np.sum(dp0 * (p0 - ref_c))
        gp0 = np.sum(ddp0 * (p0 - ref_c)) + np.sum(dp0 * dp0)
        g = np.sum(dp * (p - c)) - g0
        if abs(g) <= 1e-14 * length * length:
            return s, True
        gp = np.sum(ddp * (p - c)) + np.sum(dp * dp) - gp0
        if gp <= 1e-12:
            return s, False
        big = max(2 * h, 0.01 * length)  # a step of two segments, or of 1% of L on fine meshes
        step = min(max(g / gp, -big), big)
        s = (s - step) % length
        if abs(step) < 1e-13 * length:
            return s, True
    return s, False


@njit(cache=True)
def _downhill(r2, i):
    n = r2.size
    walked = 0
    for _ in range(n):
        a, b = (i - 1) % n, (i + 1) % n
        nxt = a if r2[a] <= r2[b] else b
        if r2[nxt] >= r2[i]:
            break
        i = nxt
        walked += 1
    return i, walked


@njit(cache=True)
def ring_frame(
    theta, ends, frozen, h, length, s_guess, node_shift, ref_y, ref_m2, ref_c, dist, jump_walk
):
    """The contact of a ring and its lab pose (:func:`rodsim.scenes.ring.find_contact`,
    :func:`rodsim.scenes.ring.lab_pose`, :func:`rodsim.scenes.ring._roundness`).

    Returns ``(lab positions, lab tangents, s_c, ok, jumped, roundness)``; ``dist`` is the
    distance rolled (the contact's lab ``x``).
    """
    x = positions(theta, ends, frozen, h)
    n = x.shape[0] - 1
    x[n] = x[0]
    c = np.zeros(2)
    for i in range(n):
        c += 0.5 * (x[i] + x[i + 1])
    c /= n
    r2 = np.empty(n)
    r = np.empty(n)
    for i in range(n):
        r2[i] = (x[i, 0] - c[0]) ** 2 + (x[i, 1] - c[1]) ** 2
        r[i] = np.sqrt(r2[i])
    roundness = (np.max(r) - np.min(r)) / np.mean(r)
    start = int(round(s_guess / h)) % n
    ok, jumped = True, False
    if node_shift:
        i, walked = _downhill(r2, start)
        s, p = i * h, x[i].copy()
        jumped = walked > jump_walk
    else:
        m2 = periodic_spline(x, h)
        s, ok = _contact_newton(x, m2, ref_y, ref_m2, ref_c, c, s_guess % length, h, length)
        if not ok:
            i, _ = _downhill(r2, start)
            s, ok = _contact_newton(x, m2, ref_y, ref_m2, ref_c, c, i * h, h, length)
            jumped = True
        p, _, _ = spline_at(x, m2, h, s)
    d = c - p
    alpha = 0.5 * np.pi - np.arctan2(d[1], d[0])
    ca, sa = np.cos(alpha), np.sin(alpha)
    lab = np.empty((n + 1, 2))
    xs = positions(theta, ends, frozen, h)
    for i in range(n + 1):
        dx, dy = xs[i, 0] - p[0], xs[i, 1] - p[1]
        lab[i, 0] = ca * dx - sa * dy + dist
        lab[i, 1] = sa * dx + ca * dy
    tangents = node_tangents(theta, ends, frozen, True) + alpha
    return lab, tangents, s, ok, jumped, roundness


@njit(cache=True)
def residual_floor(theta, natural_turning, jst, ends, h, factor):
    """``factor`` times the round-off level of ``|grad L|_inf / h``
    (:func:`rodsim.equilibrium.residual_floor`)."""
    th = 1.0
    if theta.size:
        th = max(th, np.max(np.abs(theta)))
    for i in range(2):
        if not np.isnan(ends[i]):
            th = max(th, abs(ends[i]))
    nt = np.max(np.abs(natural_turning)) if natural_turning.size else 0.0
    return factor * 2.0 * EPS * np.max(jst) * (th + nt) / h


@njit(cache=True)
def solve_from(theta, lam, kappa_prev, kappa0, blocks, predict, cap, stiffness, rodt, cont, tolt):
    """The tangent predictor from an accepted state ``(theta, lam, kappa_prev)`` with KKT
    blocks ``(wd, off, a)``, then :func:`newton` at ``kappa0``
    (:meth:`rodsim.dynamics.QuasiStatic.equilibrium`): one call for the whole solve.

    ``tolt`` is :func:`newton`'s with the floor's *factor* in place of the floor.  Returns
    :func:`newton`'s tuple and the largest ``|theta - theta_accepted|``.
    """
    wd, off, a = blocks
    jst, jl, _, _, ends = rodt
    minimize, gtol, c_tol, maxiter, force_unit, floor_factor, window = tolt
    theta0, lam0 = theta, lam
    if predict:
        dk = kappa0 - kappa_prev
        if np.any(dk != 0.0):
            x, y, ok = predictor(wd, off, a, dk, stiffness, ends)
            if ok and np.all(np.isfinite(x)) and np.max(np.abs(x)) < cap:
                theta0, lam0 = theta + x, lam + y
    floor = residual_floor(theta0, jl * kappa0, jst, ends, cont[1], floor_factor)
    out = newton(
        theta0,
        lam0,
        kappa0,
        rodt,
        cont,
        (minimize, gtol, c_tol, maxiter, force_unit, floor, window),
    )
    jump = np.max(np.abs(out[0] - theta)) if theta.size else 0.0
    return out, jump


# --------------------------------------------------------------------------- a block of steps

BLOCK_COLUMNS = 8  # t, mid-height, force x, force y, mu1, energy, antisym, mean kappa0


@njit(cache=True)
def _beam_target(theta, ends, frozen, h, nodes, light):
    """The light target of :func:`rodsim.backend.light_target` for the beam's own frame;
    ``light = (on, intensity, theta_I, face, gaussian, center, width)``."""
    on, intensity, theta_i, face, gaussian, center, width = light
    if not on or intensity == 0.0:
        return np.zeros(nodes.size)
    phi = node_tangents(theta, ends, frozen, False)
    pts = np.zeros((nodes.size, 2))
    if gaussian:
        pts = positions(theta, ends, frozen, h)[nodes]
    return light_target(phi[nodes], pts, intensity, theta_i, int(face), gaussian, center, width)


@njit(cache=True)
def _target_derivative(theta, d_theta, ends, frozen, nodes, light):
    """``dT`` at the joints for a change ``d_theta`` of the angles: the uniform Lambert
    target differentiated along the node tangents
    (:func:`rodsim.global_error.target_derivative`)."""
    on, intensity, theta_i, face, _, _, _ = light
    out = np.zeros(nodes.size)
    if not on or intensity == 0.0:
        return out
    phi = node_tangents(theta, ends, frozen, False)
    d_phi = node_tangents(theta + d_theta, ends, frozen, False) - phi
    for j in range(nodes.size):
        d = phi[nodes[j]] - theta_i
        c = np.cos(d)
        if face == 2 or (face == 0 and c > 0) or (face == 1 and c < 0):
            out[j] = -intensity * np.sin(d) * d_phi[nodes[j]]
    return out


@njit(cache=True)
def _carried(w, step, decay, y, rate, y1, rate1, theta, blocks, light, geom, ends):
    """The global error's part ``w`` after an exponential-Euler step
    (:meth:`rodsim.global_error.ErrorCarrier.step`): ``e^{-h} w + (1 - e^{-h}) J w - d``."""
    stiffness, frozen, nodes, _ = geom
    jw = np.zeros(w.size)
    if np.any(w != 0.0):
        x, _, ok = predictor(blocks[0], blocks[1], blocks[2], w, stiffness, ends)
        if not ok or not np.all(np.isfinite(x)):
            return w * np.nan
        jw = _target_derivative(theta, x, ends, frozen, nodes, light)
    phi = (step - 1.0 + decay) / step
    return decay * w + (1.0 - decay) * jw - phi * ((rate1 + y1) - (rate + y))


@njit(cache=True)
def _beam_step(
    exponential, t, step, y, rate, theta, lam, blocks, v, bounds, light, geom, rodt, cont, tolt
):
    """One step of :func:`beam_block`: ``(ok, y1, rate1, theta1, lam1, energy, blocks1, v1,
    mu, local, nit)``; ``bounds = (kappa_bound, jump_tol, cap)``, ``geom = (stiffness,
    frozen, nodes, length)``."""
    kappa_bound, jump_tol, cap = bounds
    stiffness, frozen, nodes, _ = geom
    ends, h = rodt[4], cont[1]
    if exponential:
        decay = np.exp(-step)
        y1 = decay * y + (1.0 - decay) * (rate + y)
    else:
        y1 = y + step * rate
    fail = (False, y1, rate, theta, lam, 0.0, blocks, v, 0.0, 0.0, 0)
    if not np.all(np.isfinite(y1)) or np.max(np.abs(y1)) > kappa_bound:
        return fail
    out, jump = solve_from(theta, lam, y, y1, blocks, True, cap, stiffness, rodt, cont, tolt)
    theta1, lam1, energy1, nit, status, wd1, a1, _, _ = out
    if status > 2 or jump > jump_tol:
        return fail
    rate1 = _beam_target(theta1, ends, frozen, h, nodes, light) - y1
    if exponential:
        local = (step - 1.0 + np.exp(-step)) / step * np.max(np.abs((rate1 + y1) - (rate + y)))
    else:
        local = 0.5 * step * np.max(np.abs(rate1 - rate))
    mu, v1, below = lowest_mode(wd1, blocks[1], a1, v, 1e-10)
    if below != 0 or not mu > 0:
        return fail
    return True, y1, rate1, theta1, lam1, energy1, (wd1, blocks[1], a1), v1, mu, local, nit


@njit(cache=True)
def beam_block(
    exponential, carry, t, dt, stops, max_rows, state, err, bounds, light, geom, rodt, cont, tolt
):
    """Accept ordinary steps of the beam until something needs the Python loop: the same
    kernel calls, in the same order, as one :func:`rodsim.timeloop.integrate` step each of
    :class:`rodsim.steppers.ExponentialEuler` (or forward Euler), the quasi-static solve, the
    light target, the stability check and the time-series row.

    ``stops = (next_stop, next_shape)``; ``state = (y, rate, theta, lam, (wd, off, a), v, w)``,
    ``w`` the global error's part the block carries when ``carry`` (exponential Euler:
    :class:`rodsim.global_error.ErrorCarrier`).
    Stops (``stop``) before a step that lands on ``next_stop`` (1: a breakpoint or t_end),
    before a step that fails (2: diverged, no equilibrium, off the branch or unstable, which
    the loop then takes itself), after a step at or past ``next_shape`` (3) or after
    ``max_rows`` steps (4).  Returns ``(n, stop, rows, log, state, nit)``.
    """
    next_stop, next_shape = stops
    y, rate, theta, lam, blocks, v, w = state
    ends, frozen, h, length = rodt[4], geom[1], cont[1], geom[3]
    rows = np.empty((max_rows, BLOCK_COLUMNS))
    log = np.empty((max_rows, 2))  # error estimate, max |kappa0|
    n, stop, nit_total, nit, energy = 0, 4, 0, 0, 0.0
    while n < max_rows:
        nominal = min(dt, next_stop - t)
        if nominal >= next_stop - t - 1e-14 * max(1.0, abs(t)):
            stop = 1
            break
        step = (t + nominal) - t
        ok, y1, rate1, theta1, lam1, energy1, blocks1, v1, mu, local, nit = _beam_step(
            exponential,
            t,
            step,
            y,
            rate,
            theta,
            lam,
            blocks,
            v,
            bounds,
            light,
            geom,
            rodt,
            cont,
            tolt,
        )
        if not ok:
            stop = 2
            break
        err = np.exp(-step) * err + local
        if carry:
            w = _carried(
                w, step, np.exp(-step), y, rate, y1, rate1, theta, blocks, light, geom, ends
            )
        t = t + step
        y, rate, theta, lam, blocks, v, energy = y1, rate1, theta1, lam1, blocks1, v1, energy1
        nit_total += nit
        mid, antisym = beam_observables(theta, ends, frozen, h, length)
        rows[n] = (t, mid, -lam[0], -lam[1], mu, energy, antisym, np.mean(y))
        log[n] = (err, np.max(np.abs(y)))
        n += 1
        if t >= next_shape - 1e-12:
            stop = 3
            break
    end = (t, y, rate, theta, lam, blocks[0], blocks[2], v, energy, err, nit, w)
    return n, stop, rows[:n].copy(), log[:n].copy(), end, nit_total


# --------------------------------------------------------------------------- a table's text
#
# The shortest decimal that reads back as the same double, as Python's ``repr`` writes it:
# Ryu (Adams, "Ryu: fast float-to-string conversion", PLDI 2018, its d2s.c), then repr's
# layout (exponent when the decimal point lies before the 4th digit after it or beyond the
# 16th digit, ``float_repr_style`` short).  For :mod:`rodsim.table_text`: repr costs
# 0.6 us a value, and a run's tables are tens of thousands of them.

_POW5_INV_BITS = 125
_POW5_BITS = 125


def _pow5_tables() -> tuple[np.ndarray, np.ndarray]:
    """Ryu's 125-bit tables, as (low, high) 64-bit words: ``ceil(2^(len(5^i) - 1 + 125) /
    5^i)`` for i < 342 and the top 125 bits of ``5^i`` for i < 326 (exact integers)."""
    inverse = np.zeros((342, 2), dtype=np.uint64)
    for i in range(342):
        v = (1 << ((5**i).bit_length() - 1 + _POW5_INV_BITS)) // 5**i + 1
        inverse[i] = (v & (2**64 - 1), v >> 64)
    direct = np.zeros((326, 2), dtype=np.uint64)
    for i in range(326):
        n = (5**i).bit_length()
        v = 5**i >> (n - _POW5_BITS) if n >= _POW5_BITS else 5**i << (_POW5_BITS - n)
        direct[i] = (v & (2**64 - 1), v >> 64)
    return inverse, direct


_POW5_INV, _POW5 = _pow5_tables()
_U0, _U1, _U2, _U5, _U10 = (np.uint64(k) for k in (0, 1, 2, 5, 10))
_LOW32, _U32, _U64 = np.uint64(0xFFFFFFFF), np.uint64(32), np.uint64(64)


@njit(cache=True)
def _umul128(a, b):
    """The 128-bit product of two uint64, as (low, high) words."""
    a_lo, a_hi, b_lo, b_hi = a & _LOW32, a >> _U32, b & _LOW32, b >> _U32
    b00 = a_lo * b_lo
    mid1 = a_hi * b_lo + (b00 >> _U32)
    mid2 = a_lo * b_hi + (mid1 & _LOW32)
    return (mid2 << _U32) | (b00 & _LOW32), a_hi * b_hi + (mid1 >> _U32) + (mid2 >> _U32)


@njit(cache=True)
def _mul_shift(m, low, high, j):
    """``(m * (high 2^64 + low)) >> j`` for 64 < j < 128 (Ryu's mulShift64)."""
    lo0, hi0 = _umul128(m, low)
    lo2, hi2 = _umul128(m, high)
    s = hi0 + lo2
    hi = hi2 + (_U1 if s < hi0 else _U0)
    d = np.uint64(j - 64)
    return (hi << (_U64 - d)) | (s >> d)


@njit(cache=True)
def _pow5_factor(v):
    count = 0
    while v % _U5 == _U0:
        v = v // _U5
        count += 1
    return count


@njit(cache=True)
def _pow5_bits(e):
    """``ceil(log2(5^e))`` (1 for e = 0), for 0 <= e <= 3528."""
    return ((e * 1217359) >> 19) + 1


@njit(cache=True)
def _ryu_bounds(m2, e2, mm_shift):
    """Ryu's steps 2 and 3: the interval ``(vm, vp)`` of decimals that round to the double
    ``m2 2^e2``, its centre ``vr``, all scaled by ``10^-e10``, and whether the low end and the
    centre drop only zeros when digits are removed."""
    accept = (m2 & _U1) == _U0
    mv = np.uint64(4) * m2
    mm = mv - _U1 - np.uint64(mm_shift)
    vm_tz = False
    vr_tz = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)
        e10 = q
        i = -e2 + q + _POW5_INV_BITS + _pow5_bits(q) - 1
        low, high = _POW5_INV[q, 0], _POW5_INV[q, 1]
        vr, vp = _mul_shift(mv, low, high, i), _mul_shift(mv + _U2, low, high, i)
        vm = _mul_shift(mm, low, high, i)
        if q <= 21:
            if mv % _U5 == _U0:
                vr_tz = _pow5_factor(mv) >= q
            elif accept:
                vm_tz = _pow5_factor(mm) >= q
            elif _pow5_factor(mv + _U2) >= q:
                vp = vp - _U1
    else:
        q = (((-e2) * 732923) >> 20) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        j = q - (_pow5_bits(i) - _POW5_BITS)
        low, high = _POW5[i, 0], _POW5[i, 1]
        vr, vp = _mul_shift(mv, low, high, j), _mul_shift(mv + _U2, low, high, j)
        vm = _mul_shift(mm, low, high, j)
        if q <= 1:
            vr_tz = True
            if accept:
                vm_tz = mm_shift == 1
            else:
                vp = vp - _U1
        elif q < 63:
            vr_tz = (mv & ((_U1 << np.uint64(q)) - _U1)) == _U0
    return vr, vp, vm, e10, vm_tz, vr_tz, accept


@njit(cache=True)
def _ryu_digits(vr, vp, vm, vm_tz, vr_tz, accept):
    """Ryu's step 4: the shortest digits in ``(vm, vp)``, correctly rounded (half to even);
    returns (digits, the number of digits removed)."""
    removed = 0
    if vm_tz or vr_tz:  # the general case
        last = _U0
        while vp // _U10 > vm // _U10:
            vm_tz = vm_tz and vm % _U10 == _U0
            vr_tz = vr_tz and last == _U0
            last = vr % _U10
            vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
            removed += 1
        if vm_tz:
            while vm % _U10 == _U0:
                vr_tz = vr_tz and last == _U0
                last = vr % _U10
                vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
                removed += 1
        if vr_tz and last == _U5 and vr % _U2 == _U0:
            last = np.uint64(4)  # exactly half way: round to even
        up = (vr == vm and (not accept or not vm_tz)) or last >= _U5
        return vr + (_U1 if up else _U0), removed
    up = False  # the common case: no trailing zeros to track
    hundred = np.uint64(100)
    if vp // hundred > vm // hundred:
        up = vr % hundred >= np.uint64(50)
        vr, vp, vm = vr // hundred, vp // hundred, vm // hundred
        removed += 2
    while vp // _U10 > vm // _U10:
        up = vr % _U10 >= _U5
        vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
        removed += 1
    return vr + (_U1 if (vr == vm or up) else _U0), removed


@njit(cache=True)
def _shortest(bits):
    """(digits, e10): the shortest decimal ``digits 10^e10`` that reads back as the positive
    finite double of IEEE bits ``bits`` (Ryu's d2d)."""
    ieee_m = bits & 0xFFFFFFFFFFFFF
    ieee_e = (bits >> 52) & 0x7FF
    m2 = np.uint64(ieee_m)
    if ieee_e == 0:
        e2 = -1076
    else:
        e2 = ieee_e - 1077
        m2 = m2 | (_U1 << np.uint64(52))
    mm_shift = 1 if (ieee_m != 0 or ieee_e <= 1) else 0
    vr, vp, vm, e10, vm_tz, vr_tz, accept = _ryu_bounds(m2, e2, mm_shift)
    digits, removed = _ryu_digits(vr, vp, vm, vm_tz, vr_tz, accept)
    return digits, e10 + removed


@njit(cache=True)
def _n_digits(v):
    """How many decimal digits the uint64 ``v`` has (1 for 0)."""
    n = 1
    while v >= _U10:
        v = v // _U10
        n += 1
    return n


@njit(cache=True)
def _put_digits(out, pos, v):
    """The decimal digits of the uint64 ``v`` at ``out[pos:]``; returns the end."""
    n = _n_digits(v)
    for k in range(n - 1, -1, -1):
        out[pos + k] = 48 + np.uint8(v % _U10)
        v = v // _U10
    return pos + n


@njit(cache=True)
def _put_two(out, pos, a, b):
    """The two characters of codes ``a``, ``b`` at ``out[pos:]``; returns the end."""
    out[pos] = a
    out[pos + 1] = b
    return pos + 2


@njit(cache=True)
def _put_scientific(out, pos, digits, n, decpt):
    """``d.ddde-XX`` (repr's exponent form: at least two exponent digits)."""
    end = _put_digits(out, pos + 1, digits)
    out[pos] = out[pos + 1]
    if n > 1:
        out[pos + 1] = 46
        pos = end
    else:
        pos += 1
    ex = decpt - 1
    pos = _put_two(out, pos, 101, 45 if ex < 0 else 43)  # e- or e+
    ex = abs(ex)
    if ex < 10:
        out[pos] = 48
        pos += 1
    return _put_digits(out, pos, np.uint64(ex))


@njit(cache=True)
def _put_positional(out, pos, digits, n, decpt):
    """``ddd.ddd``, ``0.000ddd`` or ``ddd000.0``: the decimal point ``decpt`` digits in."""
    if decpt <= 0:
        pos = _put_two(out, pos, 48, 46)  # 0.
        for _ in range(-decpt):
            out[pos] = 48
            pos += 1
        return _put_digits(out, pos, digits)
    if decpt < n:
        end = _put_digits(out, pos + 1, digits)
        for k in range(decpt):
            out[pos + k] = out[pos + 1 + k]
        out[pos + decpt] = 46
        return end
    pos = _put_digits(out, pos, digits)
    for _ in range(decpt - n):
        out[pos] = 48
        pos += 1
    return _put_two(out, pos, 46, 48)  # .0


@njit(cache=True)
def put_repr(out, pos, bits):
    """``repr`` of the double of IEEE bits ``bits`` (an int64) at ``out[pos:]``, NaN written
    empty (a table's missing value); returns the end."""
    b = bits & 0x7FFFFFFFFFFFFFFF
    if (b >> 52) == 0x7FF and b & 0xFFFFFFFFFFFFF:
        return pos
    if bits < 0:
        out[pos] = 45
        pos += 1
    if (b >> 52) == 0x7FF:
        out[pos] = 105  # i
        return _put_two(out, pos + 1, 110, 102)  # nf
    if b == 0:
        out[pos] = 48  # 0
        return _put_two(out, pos + 1, 46, 48)  # .0
    digits, e10 = _shortest(b)
    n = _n_digits(digits)
    decpt = n + e10  # the value is 0.DIGITS 10^decpt
    if decpt <= -4 or decpt > 16:
        return _put_scientific(out, pos, digits, n, decpt)
    return _put_positional(out, pos, digits, n, decpt)


@njit(cache=True)
def csv_rows(bits, integer, out):
    """The CSV lines of a table of numbers: ``bits[r, c]`` the IEEE bits of a float (an
    int64 view) or, where ``integer[c]``, the integer itself; fields joined by commas, each
    line ended by a newline, into ``out`` (at least ``rows (26 columns + 1)`` bytes: a field
    is at most 24).  Returns the number of bytes written."""
    rows, cols = bits.shape
    pos = 0
    for r in range(rows):
        for c in range(cols):
            if c:
                out[pos] = 44
                pos += 1
            v = bits[r, c]
            if integer[c] == 0:
                pos = put_repr(out, pos, v)
            elif v < 0:
                out[pos] = 45
                pos = _put_digits(out, pos + 1, np.uint64(-v))
            else:
                pos = _put_digits(out, pos, np.uint64(v))
        out[pos] = 10
        pos += 1
    return pos
