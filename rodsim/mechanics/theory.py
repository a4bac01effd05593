"""Analytic references for the rolling ring: the small-``Lambda`` linear theory.

A ring of radius ``R = L / (2 pi)``, lit on its outer face with local shadowing, rolls toward
``+e1`` at angular speed ``omega``.  With the lab angle ``psi`` measured counter-clockwise from
the contact, material points move as ``d psi/dt = -omega``, so the natural curvature, steady
in the lab frame, obeys

``-omega kappa0' + kappa0 = Lambda F(psi)``,   ``F = min(0, cos(psi - theta_I))``.

With Fourier coefficients ``F_m = F0_m e^{-i m theta_I}`` (``F0`` those of ``min(0, cos)``),
``kappa0_m = Lambda F_m / (1 - i m omega)``.  An inextensible ring is unchanged by the modes
``m = 0, 1`` of ``kappa0`` and takes the curvature change ``kappa0_m`` for ``m >= 2``, i.e. the
radial displacement ``w_m = R^2 kappa0_m / (m^2 - 1)``.  It rests where the distance to the
centre of mass is stationary, ``w'(0) = 0``:

``sum_{m >= 2} m / (m^2 - 1) Im[F0_m e^{-i m theta_I} / (1 - i m omega)] = 0``,

independent of ``Lambda``; the velocity is ``v = omega R``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from rodsim.core.roots import brentq

__all__ = ["light_modes", "linear_theory_velocity", "steady_profile"]


@lru_cache(maxsize=4)
def light_modes(n: int = 8192) -> np.ndarray:
    """Fourier coefficients of ``min(0, cos psi)`` on ``n`` points: ``f_m`` for the FFT's
    ``m`` (``m mod n``), the lit outer face's target ``Lambda f(psi)`` in modes (read only:
    computed once per ``n``)."""
    psi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    modes = np.fft.fft(np.minimum(0.0, np.cos(psi))) / n
    modes.setflags(write=False)
    return modes


@lru_cache(maxsize=4096)
def linear_theory_velocity(theta_I: float, length: float = 1.0, modes: int = 400) -> float:
    """Small-``Lambda`` steady rolling velocity of the ring (L/tau); see the module docstring.

    A pure function of its arguments, remembered (a figure asks for the same ``theta_I`` once
    per run).

    Parameters
    ----------
    theta_I : float
        The light's angle from the downward vertical (rad).
    length : float
        The ring's length ``L``.
    modes : int
        Fourier modes kept.

    Returns
    -------
    float
        ``omega R``, the root of the rest condition nearest zero (0 at ``theta_I = 0``; NaN if
        there is none in ``|omega| <= 5``).
    """
    if theta_I == 0.0:
        return 0.0
    f0 = light_modes()
    m = np.arange(2, modes)

    lit = f0[m] * np.exp(-1j * m * theta_I)

    def rest(om):
        """The rest condition at ``omega`` (a float, or a column of them: one sum per row)."""
        cm = lit / (1 - 1j * m * om)
        return np.sum(m / (m**2 - 1) * cm.imag, axis=-1)

    grid = np.linspace(-5, 5, 1001)
    vals = rest(grid[:, None])  # the whole grid at once, to bracket the roots
    idx = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    if len(idx) == 0:
        return float("nan")
    roots = [brentq(lambda om: float(rest(om)), grid[i], grid[i + 1]) for i in idx]
    return min(roots, key=abs) * length / (2 * np.pi)


def steady_profile(
    psi: np.ndarray, theta_I: float, velocity: float, length: float = 1.0, modes: int = 400
) -> np.ndarray:
    """The lab-steady ``kappa0 / Lambda`` around a near-circular ring rolling at ``velocity``.

    The periodic solution of ``-omega k' + k = F(psi)``:
    ``k = sum_m F_m e^{i m psi} / (1 - i m omega)``, ``omega = 2 pi velocity / L``.
    """
    f0 = light_modes()
    om = 2 * np.pi * velocity / length
    m = np.arange(-modes, modes + 1)
    cm = f0[m % f0.size] * np.exp(-1j * m * theta_I) / (1 - 1j * m * om)
    return np.real(np.exp(1j * np.outer(np.asarray(psi), m)) @ cm)
