"""Compiled geometry and light (numba): segment angles, positions, node tangents, the
Lambert target with local shadowing, the beam's observables."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "EPS",
    "beam_observables",
    "light_target",
    "node_tangents",
    "positions",
    "segment_angles",
]

EPS = np.finfo(np.float64).eps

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
    """Node positions from ``x_1 = 0`` (:func:`rodsim.mechanics.rod.positions`)."""
    th = segment_angles(theta, ends, frozen)
    x = np.zeros((th.size + 1, 2))
    x[1:, 0] = np.cumsum(h * np.cos(th))
    x[1:, 1] = np.cumsum(h * np.sin(th))
    return x


@njit(cache=True)
def node_tangents(theta, ends, frozen, closed):
    """Tangent angle at each node (:func:`rodsim.mechanics.rod.node_tangents`)."""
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
    (:func:`rodsim.mechanics.light.target` with local shadowing); ``faces``: 0 top, 1 bottom or
    outer, 2 both."""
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
