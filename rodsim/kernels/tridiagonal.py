"""Compiled linear algebra of the rod's KKT systems (numba): the tridiagonal solve, the
bordered solve, Sturm counts and the reduced bases of the stability check."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "EPS",
    "combine",
    "gtsv",
    "kkt_solve",
    "lowest_eigenvalue",
    "reduced_count",
    "row_basis",
    "rows_dot",
    "small_solve",
    "sturm_count",
    "tridiag_matvec",
]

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
def small_solve(s, r):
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
    """``[W A^T; A 0] [x; y] = [r; c]`` by block elimination
    (:func:`rodsim.mechanics.linalg.solve_kkt`).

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
        y, ok = small_solve(sr, rhs_y)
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
def rows_dot(a, v):
    """``A v`` for the few rows of ``A``."""
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        out[i] = np.sum(a[i] * v)
    return out


@njit(cache=True)
def combine(y, a):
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
    :func:`rodsim.mechanics.stability.row_basis`)."""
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
    """Reduced eigenvalues below ``mu`` (Haynsworth; :func:`rodsim.mechanics.stability._count`);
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
