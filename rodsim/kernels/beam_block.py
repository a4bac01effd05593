"""A block of the beam's time steps, compiled (numba): the steps, their error estimates
and the recorded observables, in one call."""

from __future__ import annotations

import numpy as np
from numba import njit

from rodsim.kernels.geometry import beam_observables, light_target, node_tangents, positions
from rodsim.kernels.newton import lowest_mode, predictor, solve_from

__all__ = [
    "BLOCK_COLUMNS",
    "EPS",
    "beam_block",
]

EPS = np.finfo(np.float64).eps

# --------------------------------------------------------------------------- a block of steps

BLOCK_COLUMNS = 8  # t, mid-height, force x, force y, mu1, energy, antisym, mean kappa0


@njit(cache=True)
def _beam_target(theta, ends, frozen, h, nodes, light):
    """The light target of :func:`rodsim.kernels.backend.light_target` for the beam's own frame;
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
    (:func:`rodsim.stepping.global_error.target_derivative`)."""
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
    (:meth:`rodsim.stepping.global_error.ErrorCarrier.step`): ``e^{-h} w + (1 - e^{-h}) J w -
    d``."""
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
    kernel calls, in the same order, as one :func:`rodsim.stepping.timeloop.integrate` step each of
    :class:`rodsim.stepping.steppers.ExponentialEuler` (or forward Euler), the quasi-static solve,
    the light target, the stability check and the time-series row.

    ``stops = (next_stop, next_shape)``; ``state = (y, rate, theta, lam, (wd, off, a), v, w)``,
    ``w`` the global error's part the block carries when ``carry`` (exponential Euler:
    :class:`rodsim.stepping.global_error.ErrorCarrier`).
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
