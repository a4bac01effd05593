"""Scene: the closed ring (supplement, section A.1) -- static part.

The ring of ``N - 1`` distinct segments freezes segment 1 at angle 0 and imposes closure
``x_N = x_1`` (:meth:`rodsim.rod.Rod.ring`, :func:`rodsim.constraints.closure`).  It is
initialised as a circle: ``theta^i = (i - 1) h / R`` with ``R = L / (2 pi)``, which closes
exactly.
"""

from __future__ import annotations

import numpy as np

from rodsim.constraints import closure
from rodsim.equilibrium import EquilibriumProblem
from rodsim.rod import Rod

__all__ = ["ring_problem", "circle_angles"]


def ring_problem(n_nodes: int, length: float = 1.0, stiffness: float = 1.0) -> EquilibriumProblem:
    """Ring rod with its closure constraint."""
    rod = Rod.ring(n_nodes, length, stiffness)
    return EquilibriumProblem(rod, (closure(rod),))


def circle_angles(rod: Rod) -> np.ndarray:
    """Free angles of the circle of perimeter ``L`` (segment 1 horizontal)."""
    radius = rod.length / (2 * np.pi)
    i = np.arange(1, rod.n_free + 1)
    return i * rod.h / radius
