"""Equality constraints ``c(theta) = 0`` on the free segment angles.

Each constraint has a value ``c(theta)`` (shape ``(k,)``), a Jacobian ``A = dc/dtheta``
(shape ``(k, M)``, ``k`` small) and the Hessian of ``lam . c`` in the form the solver needs.
All constraints here are *separable* (sums of functions of one angle), so the Hessian of
``lam . c`` is diagonal and the Lagrangian Hessian stays tridiagonal: this contract keeps
every Newton iteration ``O(N)`` (supplement, section B).

Multipliers ``lam`` enter the Lagrangian as ``E + lam . c``; the reaction exerted on the rod
is ``-lam`` (see :mod:`rodsim.core.conventions`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from rodsim.mechanics.rod import Rod

__all__ = ["Constraint", "EndPosition", "FixedAngle", "closure", "stack"]


class Constraint(Protocol):
    """What the equilibrium solver needs from a constraint."""

    name: str
    size: int
    kind: str  # "force" (a position constraint) or "moment" (an angle constraint)

    def value(self, theta: np.ndarray) -> np.ndarray: ...

    def jacobian(self, theta: np.ndarray) -> np.ndarray: ...

    def hessian_diag(self, theta: np.ndarray, lam: np.ndarray) -> np.ndarray: ...

    def evaluate(self, theta: np.ndarray, lam: np.ndarray):
        """``(value, jacobian, hessian_diag)`` in one pass (the solver's hot path)."""
        ...


class EndPosition:
    """Position of the last node relative to the first: ``x_N - x_1 = target``.

    ``c(theta) = h sum_i (cos theta^i, sin theta^i) + d - target`` where the sum runs over the
    free angles and ``d`` is the share of the frozen segments (supplement, A.2:
    ``x_N = l_f e1``; A.1 ring closure: ``target = 0``).

    ``dc/dtheta^i = h (-sin theta^i, cos theta^i)`` and
    ``d^2 (lam . c) / dtheta^i^2 = -h (lam_x cos theta^i + lam_y sin theta^i)``.

    Parameters
    ----------
    rod : Rod
    target : (2,) array_like
        Prescribed ``x_N - x_1`` (units of L).
    """

    size = 2
    kind = "force"

    def __init__(self, rod: Rod, target, name: str = "end") -> None:
        self.h = rod.h
        self.offset = rod.frozen_offset() - np.asarray(target, dtype=float)
        self.target = np.asarray(target, dtype=float)
        self.name = name

    def value(self, theta: np.ndarray) -> np.ndarray:
        return self.h * np.array([np.sum(np.cos(theta)), np.sum(np.sin(theta))]) + self.offset

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        return self.h * np.vstack((-np.sin(theta), np.cos(theta)))

    def hessian_diag(self, theta: np.ndarray, lam: np.ndarray) -> np.ndarray:
        return -self.h * (lam[0] * np.cos(theta) + lam[1] * np.sin(theta))

    def evaluate(self, theta: np.ndarray, lam: np.ndarray):
        jac = np.empty((2, theta.size))
        np.multiply(np.sin(theta), -self.h, out=jac[0])  # -h sin
        np.multiply(np.cos(theta), self.h, out=jac[1])  # h cos
        val = np.array([jac[1].sum(), -jac[0].sum()]) + self.offset
        hd = lam[1] * jac[0] - lam[0] * jac[1]
        return val, jac, hd


def closure(rod: Rod) -> EndPosition:
    """Ring closure ``x_N = x_1`` (supplement A.1, as one 2-vector constraint)."""
    return EndPosition(rod, (0.0, 0.0), name="closure")


class FixedAngle:
    """A prescribed free angle, ``theta^index = value`` (a clamp imposed as a constraint).

    ``c = theta^index - value``; its Jacobian is a unit row and its Hessian is zero.  The
    multiplier is minus the moment the clamp applies to the segment (units B/L).
    """

    size = 1
    kind = "moment"

    def __init__(self, index: int, value: float = 0.0, name: str | None = None) -> None:
        self.index = int(index)
        self.angle = float(value)
        self.name = name or f"angle[{index}]"

    def value(self, theta: np.ndarray) -> np.ndarray:
        return np.array([theta[self.index] - self.angle])

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        a = np.zeros((1, theta.size))
        a[0, self.index] = 1.0
        return a

    def hessian_diag(self, theta: np.ndarray, lam: np.ndarray) -> np.ndarray:
        return np.zeros(theta.size)

    def evaluate(self, theta: np.ndarray, lam: np.ndarray):
        return self.value(theta), self.jacobian(theta), None


def stack(constraints, theta: np.ndarray, lam: np.ndarray | None = None):
    """Stack values, Jacobians and (if ``lam`` is given) the Hessian diagonal of ``lam . c``.

    Returns ``(c, A, hdiag)`` with ``c`` of shape ``(k,)``, ``A`` of shape ``(k, M)`` and
    ``hdiag`` of shape ``(M,)`` (``None`` when ``lam`` is None).
    """
    if not constraints:
        return np.zeros(0), np.zeros((0, theta.size)), (None if lam is None else 0.0)
    if lam is not None and len(constraints) == 1:
        c, a, hd = constraints[0].evaluate(theta, lam)
        return c, a, (0.0 if hd is None else hd)
    cs, As = [], []
    hd = None if lam is None else np.zeros(theta.size)
    i = 0
    for con in constraints:
        cs.append(con.value(theta))
        As.append(con.jacobian(theta))
        if lam is not None:
            hd += con.hessian_diag(theta, lam[i : i + con.size])
        i += con.size
    return np.concatenate(cs), np.vstack(As), hd
