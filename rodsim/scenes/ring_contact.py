"""The ring's geometry: its circle, its centre of mass, and its contact with the ground.

Shared by the time-stepping ring (:mod:`rodsim.scenes.ring`) and the travelling wave
(:mod:`rodsim.bifurcation.travelling`), which rest the same ring on the same ground (supplement,
section A.1).

The ring of ``N - 1`` distinct segments freezes segment 1 at angle 0 and imposes closure
``x_N = x_1`` (:meth:`rodsim.mechanics.rod.Rod.ring`, :func:`rodsim.mechanics.constraints.closure`).
 Its circle
is ``theta^i = (i - 1) h / R`` with ``R = L / (2 pi)``, which closes exactly.

Pose.  The shape comes from the equilibrium in the material frame (segment 1 at angle 0).  It
rests on the ground at the point ``p(s_c)`` of the curve that lies directly below the centre of
mass ``c`` (uniform line density) at a *local minimum* of the distance ``|p(s) - c|``: the
stationarity ``p'(s_c) . (p(s_c) - c) = 0`` says the ground (tangent at ``s_c``) is normal to
``c - p``, and the minimum makes that rest point stable (gravity only selects the orientation).
The lab pose rotates ``c - p(s_c)`` to vertical (:func:`rest_angle`) and puts ``p(s_c)`` at
``(X, 0)``.

``contact="continuous"`` (default) finds ``s_c`` between nodes, by Newton's method on the
stationarity condition for a periodic cubic spline through the nodes, started from the previous
contact.  ``contact="node-shift"`` is the supplement's scheme: the contact is the node nearest to
the centre of mass, so it moves in steps of ``h``.

Rolling without slip: the distance travelled is the arc length rolled over,
``X(t) = s_c(t) - s_c(t_0)`` (unwrapped), from the time ``t_0`` when the ring stops being
round (before, a circle rests anywhere).  The ring is traversed counter-clockwise, so an
increasing ``s_c`` rolls it toward ``+e1``.  :class:`ContactTracker` follows the contact and
the distance rolled from one accepted state to the next.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from rodsim.core import registry
from rodsim.kernels import backend
from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.constraints import closure
from rodsim.mechanics.equilibrium import EquilibriumProblem
from rodsim.mechanics.rod import Rod

__all__ = [
    "CONTACTS",
    "Contact",
    "ContactTracker",
    "centre_of_mass",
    "circle_angles",
    "circle_reference",
    "find_contact",
    "lab_pose",
    "rest_angle",
    "ring_problem",
    "roundness",
]


def ring_problem(n_nodes: int, length: float = 1.0, stiffness: float = 1.0) -> EquilibriumProblem:
    """Ring rod with its closure constraint."""
    rod = Rod.ring(n_nodes, length, stiffness)
    return EquilibriumProblem(rod, (closure(rod),))


def circle_angles(rod: Rod) -> np.ndarray:
    """Free angles of the circle of perimeter ``L`` (segment 1 horizontal)."""
    radius = rod.length / (2 * np.pi)
    i = np.arange(1, rod.n_free + 1)
    return i * rod.h / radius


def centre_of_mass(x: np.ndarray) -> np.ndarray:
    """Centre of mass of a closed polygon of equal segments (nodes ``x``, last = first)."""
    return 0.5 * (x[:-1] + x[1:]).mean(axis=0)


@lru_cache(maxsize=16)
def circle_reference(n_nodes: int, length: float):
    """The periodic spline of the undeformed ring's polygon, for the contact's wiggle term
    (the compiled contact: ``(nodes, spline second derivatives, centre of mass)``)."""
    rod = Rod.ring(n_nodes, length)
    x = rodmod.positions(rod, circle_angles(rod))
    x[-1] = x[0]
    return x, backend.kernels().periodic_spline(x, rod.h), centre_of_mass(x)


def rest_angle(c: np.ndarray, p: np.ndarray) -> float:
    """The rotation (rad, counter-clockwise) that puts the centre of mass ``c`` straight above
    the contact point ``p``: ``alpha = pi/2 - atan2(c_y - p_y, c_x - p_x)``."""
    return 0.5 * np.pi - np.arctan2(c[1] - p[1], c[0] - p[0])


class Contact(NamedTuple):
    """Result of :func:`find_contact`."""

    s: float  # contact arc length in [0, L)
    point: np.ndarray  # material-frame contact point p(s_c)
    com: np.ndarray  # material-frame centre of mass
    ok: bool  # a local minimum of |p(s) - c| was found
    jumped: bool  # the minimum tracked from the guess had vanished: the contact jumped


CONTACTS = registry.CONTACTS
"""The contact schemes (a config's ``ring.contact``)."""
CONTACTS.register("continuous", doc="between nodes: Newton on a periodic spline through the nodes")
CONTACTS.register("node-shift", doc="the node nearest the centre of mass (the supplement's)")

ROUND_TOL = 1e-3
"""Relative spread of the radius below which the ring counts as round (contact neutral)."""

CONTACT_STEP = 0.01
"""The largest Newton step of the contact, as a fraction of L, or two segments if more: a
step bounded by segments alone (40 of them) could not follow a contact that moved more than
80 segments in one time step, which on a fine mesh (N = 10001: 0.8% of L) is an ordinary
step of rolling, and reported it as a jump (a tumble)."""

NODE_SHIFT_JUMP = 3
"""node-shift: a walk of more than this many nodes in one call counts as a jump."""


def find_contact(
    rod: Rod, theta: np.ndarray, s_guess: float, method: str = "continuous"
) -> Contact:
    """Contact arc length ``s_c`` in ``[0, L)`` and the material-frame contact point and COM.

    The contact follows the local minimum of ``|p(s) - c|`` tracked from ``s_guess`` (the
    previous contact).  If that minimum has vanished -- Newton from the guess leaves the
    convex basin -- the ring rolls downhill to the nearest other minimum and ``jumped`` is
    True: a finite roll in no time, the ring's analogue of a snap, which the quasi-static
    model cannot resolve (the ring tumbles, or the step is too coarse to follow a fast roll).
    ``ok`` is False when no local minimum was found at all.
    """
    L = rod.length
    x = rodmod.positions(rod, theta)
    x[-1] = x[0]
    c = centre_of_mass(x)
    s_nodes = np.arange(rod.n_nodes) * rod.h
    r2_nodes = np.sum((x[:-1] - c) ** 2, axis=1)
    if method == "node-shift":
        n = rod.n_nodes - 1
        # walk downhill from the previous contact node (local minimum of the node distance)
        i, walked = _downhill(r2_nodes, int(round(s_guess / rod.h)) % n)
        return Contact(s_nodes[i], x[i], c, True, walked > NODE_SHIFT_JUMP)
    spl = _periodic_spline(s_nodes, x)
    curve = (spl, spl.derivative(1), spl.derivative(2))
    ref = _circle_spline(rod.n_nodes, L)
    s, ok = _contact_newton(curve, ref, c, s_guess % L, rod.h, L)
    jumped = False
    if not ok:
        # the tracked minimum vanished: roll downhill (node distances) from the guess
        i, _ = _downhill(r2_nodes, int(round(s_guess / rod.h)) % (rod.n_nodes - 1))
        s, ok = _contact_newton(curve, ref, c, s_nodes[i], rod.h, L)
        jumped = True
    return Contact(s, spl(s), c, ok, jumped)


def _periodic_spline(s: np.ndarray, x: np.ndarray):
    """scipy's periodic ``CubicSpline`` through ``x(s)``: the numpy reference's spline,
    independent of the kernels' own (:func:`rodsim.kernels.jit.periodic_spline`)."""
    # deferred: scipy.interpolate imports scipy.optimize (0.7 s), which only this path needs
    from scipy.interpolate import CubicSpline

    return CubicSpline(s, x, bc_type="periodic")


def _contact_newton(curve, ref, c: np.ndarray, s: float, h: float, L: float):
    """Newton on the stationarity of ``|p(s) - c|^2 / 2`` from ``s``: ``(s, found)``.

    The same quantity for the spline of the undeformed polygon is subtracted: its O(h^4)
    wiggle between nodes is not a property of the shape, and on a nearly round ring it would
    pick the contact (node to node).  ``found`` is False when ``s`` is not at a minimum.
    """
    spl, d1, d2 = curve
    for _ in range(40):
        p, dp, ddp = spl(s), d1(s), d2(s)
        g0, gp0 = _wiggle(ref, s)
        g = dp @ (p - c) - g0
        if abs(g) <= 1e-14 * L * L:
            return s, True  # stationary (a circle is neutral everywhere: keep the guess)
        gp = ddp @ (p - c) + dp @ dp - gp0
        if gp <= 1e-12:
            return s, False  # not a minimum of the distance here
        big = max(2 * h, CONTACT_STEP * L)
        step = float(np.clip(g / gp, -big, big))
        s = (s - step) % L
        if abs(step) < 1e-13 * L:
            return s, True
    return s, False


def _downhill(r2_nodes: np.ndarray, i: int) -> tuple[int, int]:
    """Walk from node ``i`` to the local minimum of ``r2_nodes`` downhill of it (periodic).

    Returns the node and the number of nodes walked.
    """
    n = r2_nodes.size
    walked = 0
    for _ in range(n):
        nxt = min(((i - 1) % n, (i + 1) % n), key=lambda j: r2_nodes[j])
        if r2_nodes[nxt] >= r2_nodes[i]:
            break
        i = nxt
        walked += 1
    return i, walked


@lru_cache(maxsize=16)
def _circle_spline(n_nodes: int, length: float):
    """Periodic spline through the nodes of the undeformed ring (a regular polygon)."""
    rod = Rod.ring(n_nodes, length)
    x = rodmod.positions(rod, circle_angles(rod))
    x[-1] = x[0]
    spl = _periodic_spline(np.arange(n_nodes) * rod.h, x)
    return spl, spl.derivative(1), spl.derivative(2), centre_of_mass(x)


def _wiggle(ref, s: float) -> tuple[float, float]:
    """``d/ds`` and ``d^2/ds^2`` of ``|p0(s) - c0|^2 / 2`` for the undeformed ring's spline."""
    spl, d1, d2, c0 = ref
    p, dp, ddp = spl(s), d1(s), d2(s)
    return float(dp @ (p - c0)), float(ddp @ (p - c0) + dp @ dp)


def roundness(rod: Rod, theta: np.ndarray) -> float:
    """Relative spread of the node distances to the centre of mass (0 for a circle)."""
    x = rodmod.positions(rod, theta)
    r = np.linalg.norm(x[:-1] - centre_of_mass(x), axis=1)
    return float((r.max() - r.min()) / r.mean())


def lab_pose(rod: Rod, theta: np.ndarray, s_c: float, p: np.ndarray, c: np.ndarray, X: float):
    """Lab-frame node positions and tangents, resting on ``(X, 0)`` below the COM."""
    alpha = rest_angle(c, p)
    ca, sa = np.cos(alpha), np.sin(alpha)
    rot = np.array([[ca, -sa], [sa, ca]])
    x = rodmod.positions(rod, theta)
    lab = (x - p) @ rot.T + np.array([X, 0.0])
    return lab, rodmod.node_tangents(rod, theta) + alpha, alpha


class ContactTracker:
    """The contact point and the distance rolled, followed from one accepted state to the next.

    Parameters
    ----------
    rod : Rod
    method : {"continuous", "node-shift"}
    s_c : float
        The initial contact arc length.
    backend : {"numpy", "compiled"}
    """

    def __init__(self, rod: Rod, method: str, s_c: float, backend: str = "numpy") -> None:
        self.rod, self.method, self.backend = rod, method, backend
        self.s_c, self.X = s_c, 0.0
        self.settled = False  # the ring has stopped being round: X counts from then
        self.tumbled = False  # the resting contact was lost on a deformed ring
        self.jumps: list[float] = []  # times of contact jumps on a deformed ring
        self.round_jumps: list[float] = []  # ... and on a nearly round one

    def _compiled(self, theta: np.ndarray, dist: float):
        """``(lab, tangents, s, ok, jumped, roundness)`` from the kernel."""
        rod, ra = self.rod, backend.rod_arrays(self.rod)
        ref = circle_reference(rod.n_nodes, rod.length)
        return backend.kernels().ring_frame(
            theta,
            ra["ends"],
            ra["frozen"],
            rod.h,
            rod.length,
            self.s_c,
            self.method == "node-shift",
            ref[0],
            ref[1],
            ref[2],
            dist,
            NODE_SHIFT_JUMP,
        )

    def frame(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lab positions and tangents of ``theta`` resting on the tracked contact (the
        light's frame; nothing is updated)."""
        if self.backend == "compiled":
            return self._compiled(theta, self.X)[:2]
        s, pp, cc, _, _ = find_contact(self.rod, theta, self.s_c, self.method)
        lab, tang, _ = lab_pose(self.rod, theta, s, pp, cc, self.X)
        return lab, tang

    def update(self, t: float, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Move the contact to ``theta``'s; returns the lab positions, tangents and ``s_c``."""
        rod = self.rod
        if self.backend == "compiled":
            lab, tang, s, ok, jumped, spread = self._compiled(theta, 0.0)
        else:
            s, pp, cc, ok, jumped = find_contact(rod, theta, self.s_c, self.method)
            spread = roundness(rod, theta)
        round_now = spread <= ROUND_TOL
        if jumped and t > 0:
            # on a nearly round ring the contact is ill-defined: its jumps are not tumbles
            (self.round_jumps if round_now else self.jumps).append(t)
        if not ok and not round_now:
            # a nearly circular ring is nearly neutral: the contact is then ill-defined at the
            # level of the spline's O(h^2) artefacts, which is harmless; a lost minimum on a
            # clearly deformed ring means it tumbles
            self.tumbled = True
        # the distance rolled counts from the moment the ring stops being round: before, its
        # rest point is undefined (a circle rests anywhere) and moving it is no rolling
        self.settled = self.settled or not round_now
        if self.settled:
            self.X += ((s - self.s_c + 0.5 * rod.length) % rod.length) - 0.5 * rod.length
        self.s_c = s
        if self.backend == "compiled":
            lab[:, 0] += self.X
        else:
            lab, tang, _ = lab_pose(rod, theta, s, pp, cc, self.X)
        return lab, tang, s
