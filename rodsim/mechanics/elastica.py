"""Exact elastica solutions used as references (tests, benchmarks, validation by users).

Clamped-clamped first (symmetric) buckling mode
-----------------------------------------------
An inextensible beam of length ``L``, stiffness ``B``, clamped horizontally at both ends, with
end-to-end distance ``l_f < L``.  With a compressive end load ``P`` the moment balance is the
pendulum equation ``B theta'' + P sin theta = 0`` with ``theta(0) = theta(L) = 0``.  The first
mode is one full period of the pendulum over ``L``: with modulus ``k = sin(alpha/2)``
(``alpha`` the largest tangent angle, reached at ``s = L/4``) and ``K(k)``, ``E(k)`` the
complete elliptic integrals of the first and second kind,

* ``sin(theta/2) = k sn(s / lambda, k)``,  ``lambda = sqrt(B/P) = L / (4 K)``,
* ``P = 16 K^2 B / L^2``  (``-> 4 pi^2 B / L^2`` as ``k -> 0``, the Euler load),
* ``l_f / L = 2 E / K - 1``,
* mid-height ``y(L/2) = k L / K``,
* clamp moment ``|M(0)| = B theta'(0) = 8 k K B / L``,
* bending energy ``U = 32 B K (E - (1 - k^2) K) / L``.

These follow from ``dy/ds = 2 k sn dn``, ``cos theta = 1 - 2 k^2 sn^2`` and
``theta'^2 = (4 k^2 / lambda^2) cn^2`` with the standard integrals of ``sn^2`` and ``cn^2``
over a quarter period (Love, *A Treatise on the Mathematical Theory of Elasticity*, 4th ed.,
ch. XIX, sections 263-264; Timoshenko & Gere, *Theory of Elastic Stability*, section 2.7).
They satisfy ``dU/dl_f = -P`` (virtual work), which the tests check too.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from rodsim.core.roots import brentq

__all__ = ["ClampedElastica", "clamped_first_mode"]


@cache
def _special():
    """``scipy.special`` (the complete elliptic integrals and Jacobi's functions), imported on
    first use: only the elastica needs it, and importing it costs 0.1 to 0.4 s."""
    import scipy.special  # deferred: see above

    return scipy.special


@dataclass(frozen=True)
class ClampedElastica:
    """Exact clamped-clamped first-mode elastica (units: L, B)."""

    k: float
    length: float
    stiffness: float

    @property
    def K(self) -> float:
        return float(_special().ellipk(self.k**2))

    @property
    def E(self) -> float:
        return float(_special().ellipe(self.k**2))

    @property
    def end_distance(self) -> float:
        return self.length * (2 * self.E / self.K - 1)

    @property
    def force(self) -> float:
        """Compressive end load ``P`` (> 0), units B/L^2."""
        return 16 * self.K**2 * self.stiffness / self.length**2

    @property
    def mid_height(self) -> float:
        return self.k * self.length / self.K

    @property
    def clamp_moment(self) -> float:
        """``|M(0)| = B theta'(0)``."""
        return 8 * self.k * self.K * self.stiffness / self.length

    @property
    def energy(self) -> float:
        K, E, k = self.K, self.E, self.k
        return 32 * self.stiffness * K * (E - (1 - k**2) * K) / self.length

    def theta(self, s: np.ndarray) -> np.ndarray:
        """Tangent angle along the beam (upward mode: ``theta > 0`` on the first half)."""
        u = np.asarray(s, dtype=float) * 4 * self.K / self.length
        sn, _, _, _ = _special().ellipj(u, self.k**2)
        return 2 * np.arcsin(self.k * sn)

    def height(self, s: np.ndarray) -> np.ndarray:
        """Height ``y(s) = 2 k lambda (1 - cn(s / lambda))``."""
        ell = self.length / (4 * self.K)  # lambda = sqrt(B/P) in the module docstring
        _, cn, _, _ = _special().ellipj(np.asarray(s, dtype=float) / ell, self.k**2)
        return 2 * self.k * ell * (1 - cn)


def clamped_first_mode(
    end_distance: float, length: float = 1.0, stiffness: float = 1.0
) -> ClampedElastica:
    """The exact first-mode elastica with ``x(L) - x(0) = end_distance`` (``0 <= l_f < L``)."""
    ratio = end_distance / length
    if not (-1.0 < ratio < 1.0):
        raise ValueError(f"end_distance / length must be in (-1, 1), got {ratio}")

    def f(k):
        m = k * k
        return 2 * _special().ellipe(m) / _special().ellipk(m) - 1 - ratio

    k = brentq(f, 1e-12, 1 - 1e-15, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return ClampedElastica(k=float(k), length=length, stiffness=stiffness)
