"""The planar inextensible discrete rod: geometry, bending energy and its derivatives.

Model (supplement, section A, eqs. 33-34)
-----------------------------------------
A rod of length ``L`` is cut into ``N - 1`` segments of equal length ``h = L / (N - 1)``
by ``N`` nodes at arc lengths ``S_n = (n - 1) h``.  The unknowns are the segment angles
``theta^i`` (counter-clockwise from ``e1``, see :mod:`rodsim.core.conventions`); positions follow
from inextensibility, ``x_n = x_1 + sum_{i<n} h (cos theta^i, sin theta^i)``.

Bending lives at *joints* (nodes).  Joint ``j`` joins two consecutive angles of the
*extended* angle list ``[a_L, theta^1, ..., theta^M, a_R]`` (the boundary angles ``a_L``,
``a_R`` are present only where the rod has a prescribed end) and carries

``E = sum_j 1/2 J_j (dtheta_j - l_j kappa0_j)^2,   J_j = B / l_j,``

where ``dtheta_j`` is the turning angle across the joint, ``kappa0_j`` the natural curvature
(1/L) and ``l_j`` the length attached to the joint (``h`` inside the rod).  Because the
natural turning angle is ``l_j kappa0_j``, ``E`` converges to
``int 1/2 B (theta' - kappa0(s))^2 ds``.

End conditions (:class:`End`)
-----------------------------
* ``End.clamp()`` -- *second-order clamp* (the default): the tangent at the end node is
  prescribed and the boundary joint links it to the first segment through a half-length
  joint, ``l = h/2`` (equivalently a mirrored ghost segment).  Heights, forces, moments and
  energy converge at ``O(h^2)``.
* ``End.seed_clamp()`` -- the supplement's clamp (section A.2): the end segment is frozen at
  the clamp angle and the first interior joint has ``l = h``.  The beam is effectively one
  segment shorter; first order in ``h``.  Kept for comparison.
* A ring (section A.1) freezes segment 1 at angle 0 and closes with a right boundary angle
  of ``2 pi`` (one full turn), see :meth:`Rod.ring`; positions close with a constraint.

The bending Hessian is tridiagonal and constant (independent of ``theta`` and ``kappa0``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rodsim.core import registry
from rodsim.core.conventions import DEFAULT_LENGTH, DEFAULT_STIFFNESS

__all__ = [
    "End",
    "Rod",
    "energy",
    "energy_and_gradient",
    "gradient",
    "joint_divergence",
    "hessian",
    "moments",
    "node_tangents",
    "turning",
    "segment_angles",
    "positions",
]


@dataclass(frozen=True)
class End:
    """A prescribed end of the rod.

    Parameters
    ----------
    angle : float
        Prescribed angle (rad) on the far side of the boundary joint.
    joint_length : float or None
        Length ``l`` attached to the boundary joint.  ``None`` means "derive it from the
        scheme": ``h/2`` for the second-order clamp, ``h`` when a segment is frozen.
    frozen_segments : int
        Number of end segments frozen at ``angle`` (0 or 1).
    """

    angle: float = 0.0
    joint_length: float | None = None
    frozen_segments: int = 0

    @classmethod
    def clamp(cls, angle: float = 0.0) -> End:
        """Second-order clamp: half-length boundary joint, no frozen segment."""
        return cls(angle=angle, joint_length=None, frozen_segments=0)

    @classmethod
    def seed_clamp(cls, angle: float = 0.0) -> End:
        """The supplement's clamp: the end segment frozen at ``angle`` (first order)."""
        return cls(angle=angle, joint_length=None, frozen_segments=1)


@dataclass(frozen=True)
class Rod:
    """Static description of a discrete rod (no state).

    Parameters
    ----------
    n_nodes : int
        Number of nodes ``N`` (``N - 1`` segments of length ``h = L / (N - 1)``).
    length : float
        Rod length ``L``.
    stiffness : float
        Bending stiffness ``B``.
    left, right : End or None
        Prescribed ends; ``None`` is a free end.
    closed : bool
        True for a ring (node ``N`` coincides with node 1; closure is a constraint).
    """

    n_nodes: int
    length: float = DEFAULT_LENGTH
    stiffness: float = DEFAULT_STIFFNESS
    left: End | None = None
    right: End | None = None
    closed: bool = False
    # derived, filled in __post_init__
    h: float = field(init=False, repr=False)
    n_free: int = field(init=False, repr=False)
    joint_lengths: np.ndarray = field(init=False, repr=False)
    joint_stiffness: np.ndarray = field(init=False, repr=False)
    joint_nodes: np.ndarray = field(init=False, repr=False)
    hess_diag: np.ndarray = field(init=False, repr=False)
    hess_off: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if int(self.n_nodes) != self.n_nodes or self.n_nodes < 3:
            raise ValueError(f"n_nodes must be an integer >= 3, got {self.n_nodes!r}")
        if not np.isfinite(self.length) or self.length <= 0:
            raise ValueError(f"length must be finite and > 0, got {self.length!r}")
        if not np.isfinite(self.stiffness) or self.stiffness <= 0:
            raise ValueError(f"stiffness must be finite and > 0, got {self.stiffness!r}")
        h = self.length / (self.n_nodes - 1)
        fl = self.left.frozen_segments if self.left else 0
        fr = self.right.frozen_segments if self.right else 0
        m = self.n_nodes - 1 - fl - fr
        if m < 2:
            raise ValueError("the rod needs at least two free segments")
        lengths = [h] * (m - 1)
        nodes = list(range(1 + fl, m + fl))
        if self.left is not None:
            lengths.insert(0, self._boundary_length(self.left, h))
            nodes.insert(0, fl)
        if self.right is not None:
            lengths.append(self._boundary_length(self.right, h))
            nodes.append(m + fl)
        lj = np.asarray(lengths, dtype=float)
        jj = self.stiffness / lj
        # Tridiagonal bending Hessian in the free angles (supplement, Hessian after eq. 34).
        diag = self._hessian_diag(jj, m)
        off = -jj[1:m] if self.left is not None else -jj[: m - 1]
        set_ = object.__setattr__
        set_(self, "h", h)
        set_(self, "n_free", m)
        set_(self, "joint_lengths", lj)
        set_(self, "joint_stiffness", jj)
        set_(self, "joint_nodes", np.asarray(nodes, dtype=int))
        set_(self, "hess_diag", diag)
        set_(self, "hess_off", np.ascontiguousarray(off))
        for a in (lj, jj, diag, off, self.joint_nodes):
            a.setflags(write=False)

    def _hessian_diag(self, jj: np.ndarray, m: int) -> np.ndarray:
        # joint k joins ext[k] and ext[k+1]; free angle i is ext[i + (left is not None)]
        shift = 1 if self.left is not None else 0
        n_ext = m + shift + (1 if self.right is not None else 0)
        d = np.zeros(n_ext)
        d[:-1] += jj
        d[1:] += jj
        return np.ascontiguousarray(d[shift : shift + m])

    @staticmethod
    def _boundary_length(end: End, h: float) -> float:
        if end.joint_length is not None:
            return float(end.joint_length)
        return h if end.frozen_segments else 0.5 * h

    # ------------------------------------------------------------------ factories
    @classmethod
    def clamped(
        cls,
        n_nodes: int,
        length: float = DEFAULT_LENGTH,
        stiffness: float = DEFAULT_STIFFNESS,
        scheme: str = "second-order",
    ) -> Rod:
        """Rod clamped horizontally at both ends (``scheme``: ``second-order`` or ``seed``)."""
        end = _end_for_scheme(scheme)
        return cls(n_nodes, length, stiffness, left=end, right=end)

    @classmethod
    def cantilever(
        cls,
        n_nodes: int,
        length: float = DEFAULT_LENGTH,
        stiffness: float = DEFAULT_STIFFNESS,
        scheme: str = "second-order",
        angle: float = 0.0,
    ) -> Rod:
        """Rod clamped at its left end at ``angle``, free at its right end."""
        end = _end_for_scheme(scheme)
        return cls(n_nodes, length, stiffness, left=End(angle, None, end.frozen_segments))

    @classmethod
    def ring(
        cls, n_nodes: int, length: float = DEFAULT_LENGTH, stiffness: float = DEFAULT_STIFFNESS
    ) -> Rod:
        """Closed ring of ``N - 1`` distinct segments (node ``N`` is node 1).

        Segment 1 is frozen at angle 0 (the supplement's ``theta^1 = 0``, section A.1), and
        the last joint closes onto it after one full turn (right boundary angle ``2 pi``).
        All joints have ``l = h``.  Closure ``x_N = x_1`` is imposed by
        :class:`rodsim.mechanics.constraints.EndPosition` with target ``(0, 0)``.
        """
        h = length / (n_nodes - 1)
        return cls(
            n_nodes,
            length,
            stiffness,
            left=End(0.0, h, 1),
            right=End(2.0 * np.pi, h, 0),
            closed=True,
        )

    # ------------------------------------------------------------------ helpers
    @property
    def n_joints(self) -> int:
        return int(self.joint_lengths.size)

    @property
    def joint_s(self) -> np.ndarray:
        """Arc length of each joint (node), in units of L."""
        return self.joint_nodes * self.h

    @property
    def segment_s(self) -> np.ndarray:
        """Arc length of the midpoint of each of the ``N - 1`` segments."""
        return (np.arange(self.n_nodes - 1) + 0.5) * self.h

    @property
    def free_slice(self) -> slice:
        """Where the free angles sit in the list of all ``N - 1`` segment angles."""
        fl = self.left.frozen_segments if self.left else 0
        return slice(fl, fl + self.n_free)

    def frozen_offset(self) -> np.ndarray:
        """``h * sum (cos, sin)`` of the frozen segments (their share of ``x_N - x_1``)."""
        off = np.zeros(2)
        for end in (self.left, self.right):
            if end is not None and end.frozen_segments:
                off += (
                    end.frozen_segments * self.h * np.array([np.cos(end.angle), np.sin(end.angle)])
                )
        return off

    def kappa0_at_nodes(self, kappa0: np.ndarray) -> np.ndarray:
        """Natural curvature at the ``N`` nodes, linear between the joints (1/L).

        A ring is periodic: node 1 (and ``N``, the same point) carries the last joint's value.
        """
        s = np.arange(self.n_nodes) * self.h
        if self.closed:
            return np.interp(s, np.r_[0.0, self.joint_s], np.r_[kappa0[-1], kappa0])
        return np.interp(s, self.joint_s, kappa0)

    def discretize_curvature(self, kappa0_of_s) -> np.ndarray:
        """Sample a natural curvature ``kappa0(s)`` (1/L) at the joints."""
        return np.asarray(kappa0_of_s(self.joint_s), dtype=float) * np.ones(self.n_joints)


CLAMP_SCHEMES = registry.CLAMP_SCHEMES
"""The clamp discretisations (a config's ``rod.clamp``)."""
CLAMP_SCHEMES.register("second-order", doc="a half-length end joint (second order)")
CLAMP_SCHEMES.register("seed", doc="the supplement's frozen end segment (first order)")


def _end_for_scheme(scheme: str) -> End:
    if scheme == "second-order":
        return End.clamp()
    if scheme == "seed":
        return End.seed_clamp()
    raise ValueError(f"unknown clamp scheme {scheme!r}: expected one of {CLAMP_SCHEMES}")


def _extended(rod: Rod, theta: np.ndarray) -> np.ndarray:
    parts = []
    if rod.left is not None:
        parts.append((rod.left.angle,))
    parts.append(theta)
    if rod.right is not None:
        parts.append((rod.right.angle,))
    return np.concatenate(parts) if len(parts) > 1 else np.asarray(theta, dtype=float)


def turning(rod: Rod, theta: np.ndarray) -> np.ndarray:
    """Turning angle ``dtheta_j`` across each joint (rad); shape ``(n_joints,)``."""
    return np.diff(_extended(rod, theta))


def moments(rod: Rod, theta: np.ndarray, kappa0: np.ndarray) -> np.ndarray:
    """Bending moment at each joint, ``M_j = J_j (dtheta_j - l_j kappa0_j)`` (units B/L).

    ``M_j`` approximates ``B (theta' - kappa0)`` at the joint's node.
    """
    return rod.joint_stiffness * (turning(rod, theta) - rod.joint_lengths * kappa0)


def energy(rod: Rod, theta: np.ndarray, kappa0: np.ndarray) -> float:
    """Bending energy ``E = sum_j 1/2 J_j (dtheta_j - l_j kappa0_j)^2`` (eq. 33), units B/L."""
    r = turning(rod, theta) - rod.joint_lengths * kappa0
    return 0.5 * float(np.dot(rod.joint_stiffness * r, r))


def energy_and_gradient(rod: Rod, theta: np.ndarray, natural_turning: np.ndarray):
    """``(E, dE/dtheta)`` in one pass, given ``natural_turning = l_j kappa0_j`` (hot path)."""
    r = np.diff(_extended(rod, theta))
    r -= natural_turning
    m = rod.joint_stiffness * r
    e = 0.5 * float(m @ r)
    if rod.left is not None and rod.right is not None:  # fast path: no padding
        return e, m[:-1] - m[1:]
    return e, joint_divergence(rod, m)


def joint_divergence(rod: Rod, m: np.ndarray) -> np.ndarray:
    """Map joint quantities to angles: ``out_i = m_{left joint of i} - m_{right joint of i}``.

    ``dE/dtheta = joint_divergence(M)`` (eq. 34) and, since ``d(grad E)/d kappa0_j`` is
    ``-B`` times the same pattern, ``-d(grad E)/d kappa0 . dk = joint_divergence(B dk)``.
    """
    zero = np.zeros((1, *np.shape(m)[1:]))  # ``m`` may hold several columns (axis 1)
    if rod.left is None:
        m = np.concatenate((zero, m))
    if rod.right is None:
        m = np.concatenate((m, zero))
    return m[:-1] - m[1:]


def gradient(rod: Rod, theta: np.ndarray, kappa0: np.ndarray) -> np.ndarray:
    """``dE/dtheta^i = M_{left joint of i} - M_{right joint of i}`` (eq. 34)."""
    return joint_divergence(rod, moments(rod, theta, kappa0))


def hessian(rod: Rod) -> tuple[np.ndarray, np.ndarray]:
    """Tridiagonal bending Hessian ``(diag, off)`` (constant, read-only arrays)."""
    return rod.hess_diag, rod.hess_off


def segment_angles(rod: Rod, theta: np.ndarray) -> np.ndarray:
    """All ``N - 1`` segment angles, the frozen ones included."""
    fl = rod.left.frozen_segments if rod.left else 0
    fr = rod.right.frozen_segments if rod.right else 0
    if not fl and not fr:
        return np.asarray(theta, dtype=float)
    parts = []
    if fl:
        parts.append(np.full(fl, rod.left.angle))
    parts.append(theta)
    if fr:
        parts.append(np.full(fr, rod.right.angle))
    return np.concatenate(parts)


def node_tangents(rod: Rod, theta: np.ndarray) -> np.ndarray:
    """Tangent angle at each of the ``N`` nodes (rad).

    Interior nodes: the average of the two adjacent segment angles (supplement, after
    eq. 35, ``theta_i = ave(theta^i, theta^{i-1})``).  A prescribed end node carries its
    prescribed angle; a free end node carries its segment's angle.  For a ring the closing
    node ``N`` equals node 1 plus ``2 pi``.
    """
    th = segment_angles(rod, theta)
    left = rod.left.angle if rod.left is not None else th[0]
    if rod.closed:
        right = th[0] + 2.0 * np.pi
        first = 0.5 * (th[-1] - 2.0 * np.pi + th[0])
        ext = np.concatenate(((th[-1] - 2.0 * np.pi,), th, (right,)))
        out = 0.5 * (ext[:-1] + ext[1:])
        out[0] = first
        out[-1] = first + 2.0 * np.pi
        return out
    right = rod.right.angle if rod.right is not None else th[-1]
    out = np.empty(th.size + 1)
    out[1:-1] = 0.5 * (th[:-1] + th[1:])
    out[0] = left
    out[-1] = right
    return out


def positions(rod: Rod, theta: np.ndarray, origin=(0.0, 0.0)) -> np.ndarray:
    """Node positions ``x_n = x_1 + sum_{i<n} h (cos theta^i, sin theta^i)``; shape ``(N, 2)``."""
    th = segment_angles(rod, theta)
    x = np.empty((th.size + 1, 2))
    x[0] = origin
    np.cumsum(rod.h * np.cos(th), out=x[1:, 0])
    np.cumsum(rod.h * np.sin(th), out=x[1:, 1])
    x[1:] += x[0]
    return x
