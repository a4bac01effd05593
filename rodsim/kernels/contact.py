"""The ring's contact, compiled (numba): a periodic cubic spline of its shape and the
point on it under the centre of mass."""

from __future__ import annotations

import numpy as np
from numba import njit

from rodsim.kernels.geometry import node_tangents, positions
from rodsim.kernels.tridiagonal import gtsv

__all__ = [
    "EPS",
    "periodic_spline",
    "ring_frame",
    "spline_at",
]

EPS = np.finfo(np.float64).eps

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
