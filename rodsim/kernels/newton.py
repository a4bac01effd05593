"""The compiled rod (numba): its energy gradient and constraints, the constrained Newton
iteration with its line search, the tangent predictor, and the lowest reduced mode."""

from __future__ import annotations

import numpy as np
from numba import njit

from rodsim.kernels.tridiagonal import (
    combine,
    kkt_solve,
    lowest_eigenvalue,
    reduced_count,
    row_basis,
    rows_dot,
    small_solve,
    tridiag_matvec,
)

__all__ = [
    "EPS",
    "divergence",
    "end_position",
    "energy_gradient",
    "extended",
    "lowest_mode",
    "newton",
    "newton_step",
    "predictor",
    "residual_floor",
    "solve_from",
]

EPS = np.finfo(np.float64).eps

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
    (:func:`rodsim.mechanics.rod.joint_divergence`)."""
    has_l, has_r = not np.isnan(ends[0]), not np.isnan(ends[1])
    mm = np.zeros(mom.size + int(not has_l) + int(not has_r))
    i0 = 0 if has_l else 1
    mm[i0 : i0 + mom.size] = mom
    return mm[:-1] - mm[1:]


@njit(cache=True)
def energy_gradient(theta, natural_turning, jst, ends):
    """``(E, dE/dtheta)`` of eq. 33-34 (:func:`rodsim.mechanics.rod.energy_and_gradient`)."""
    r = np.diff(extended(theta, ends)) - natural_turning
    mom = jst * r
    return 0.5 * np.sum(mom * r), divergence(mom, ends)


@njit(cache=True)
def end_position(theta, lam, h, offset):
    """Value, Jacobian rows and ``d^2 (lam . c)`` of ``x_N - x_1 = target``
    (:meth:`rodsim.mechanics.constraints.EndPosition.evaluate`)."""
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
    y, _ = small_solve(g, rows_dot(a, d))
    return d - combine(y, a)


@njit(cache=True)
def newton_step(wd, off, a, g, lam, c, minimize, eta, scale_diag, rho, slack):
    """The regularised Newton step of :func:`rodsim.mechanics.equilibrium._newton_step`:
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
    """Backtracking of :meth:`rodsim.mechanics.equilibrium._Newton.line_search`:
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
    """:func:`rodsim.mechanics.equilibrium.solve_equilibrium` without the stability check.

    ``rodt = (jst, jl, hdiag0, hoff, ends)``, ``cont = (n_con, h, offset)`` (one end-position
    constraint or none), ``tolt = (minimize, gtol, c_tol, maxiter, force_unit, g_floor,
    window)``.  ``rho0`` and ``nit0`` resume an iteration (the merit's penalty and the
    iterations spent, after a step off a saddle).  Returns ``(theta, lam, energy, nit, status,
    wd, a, residuals, rho)``; ``status`` is a :class:`rodsim.core.status.SolveStatus` value (1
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
    (:meth:`rodsim.stepping.dynamics.QuasiStatic.equilibrium`); ``(d theta, d lam, ok)``."""
    rhs = divergence(stiffness * dk, ends)
    x, y, _, ok = kkt_solve(wd, off, a, rhs, np.zeros(a.shape[0]), 0.0)
    return x, y, ok


# --------------------------------------------------------------------------- stability


@njit(cache=True)
def _rqi(diag, off, a, v, mu, tol, maxiter=30):
    """Constrained Rayleigh-quotient iteration (:func:`rodsim.mechanics.stability._rqi`)."""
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
            r = r - combine(rows_dot(a, r), a)
        if np.sqrt(np.sum(r * r)) <= tol * scale:
            return v, mu, True
    return v, mu, False


@njit(cache=True)
def lowest_mode(diag, off, a_rows, v0, tol):
    """The lowest reduced eigenpair and the number of negative reduced eigenvalues
    (:func:`rodsim.mechanics.stability.lowest_modes` with ``n = 1``); ``v0`` empty: no guess.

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
        v = v - combine(rows_dot(a, v), a)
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


@njit(cache=True)
def residual_floor(theta, natural_turning, jst, ends, h, factor):
    """``factor`` times the round-off level of ``|grad L|_inf / h``
    (:func:`rodsim.mechanics.equilibrium.residual_floor`)."""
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
    (:meth:`rodsim.stepping.dynamics.QuasiStatic.equilibrium`): one call for the whole solve.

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
