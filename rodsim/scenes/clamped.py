"""Scene: the doubly clamped buckled beam (supplement, section A.2).

Constraints: both ends clamped horizontally and ``x_N - x_1 = l_f e1`` with ``l_f < L``.
The clamps are the second-order ones of :mod:`rodsim.rod` by default (``scheme="seed"`` gives
the supplement's frozen end segments).

Initial buckled state by continuation (supplement A.2: "decreasing l_f from 1 to its actual
value in small steps"): the end shortening ``L - l_f`` is increased in steps, each solve warm
started from the previous one.  The symmetry between the upward and downward first modes is
broken by the first guess, ``theta = A sin(2 pi s / L)`` with ``A > 0`` (the clamped first mode
``y ~ 1 - cos(2 pi s / L)``, arch *up*), with ``A = 2 sqrt(1 - l_f/L)`` from
``L - l_f ~ int theta^2 / 2``.
"""

from __future__ import annotations

import numpy as np

from rodsim.constraints import EndPosition
from rodsim.equilibrium import EquilibriumProblem, EquilibriumResult, solve_equilibrium
from rodsim.rod import Rod, positions

__all__ = ["clamped_problem", "buckled_state", "mid_height"]


def clamped_problem(
    n_nodes: int,
    end_distance: float,
    length: float = 1.0,
    stiffness: float = 1.0,
    scheme: str = "second-order",
) -> EquilibriumProblem:
    """Rod clamped at both ends with ``x_N - x_1 = (end_distance, 0)``."""
    if not (0.0 < end_distance < length):
        raise ValueError(f"end_distance must satisfy 0 < l_f < L, got {end_distance}")
    rod = Rod.clamped(n_nodes, length, stiffness, scheme=scheme)
    return EquilibriumProblem(rod, (EndPosition(rod, (end_distance, 0.0)),))


def _free_segment_s(rod: Rod) -> np.ndarray:
    return rod.segment_s[rod.free_slice]


def buckled_state(
    problem: EquilibriumProblem,
    kappa0: np.ndarray | None = None,
    steps: int = 8,
    direction: int = +1,
) -> EquilibriumResult:
    """First-mode buckled equilibrium by continuation in the end shortening.

    Parameters
    ----------
    problem : EquilibriumProblem
        From :func:`clamped_problem`.
    kappa0 : ndarray, optional
        Natural curvature at the joints (default zero).
    steps : int
        Continuation steps, uniform in ``sqrt(L - l_f)`` (the amplitude).
    direction : {+1, -1}
        Arch up (+1) or down (-1).

    Returns
    -------
    EquilibriumResult
        The final solve; ``success`` is False if any continuation step failed.
    """
    rod = problem.rod
    (end,) = problem.constraints
    lf, L = float(end.target[0]), rod.length
    k0 = np.zeros(rod.n_joints) if kappa0 is None else np.asarray(kappa0, dtype=float)
    s = _free_segment_s(rod) / L
    theta = None
    lam = None
    res = None
    for j in range(1, steps + 1):
        short = (L - lf) * (j / steps) ** 2
        lf_j = L - short
        prob_j = EquilibriumProblem(rod, (EndPosition(rod, (lf_j, 0.0)),))
        if theta is None:
            theta = direction * 2.0 * np.sqrt(short / L) * np.sin(2 * np.pi * s)
        res = solve_equilibrium(prob_j, k0, theta, lam, check_stability=(j == steps))
        if not res.success:
            res.message = f"continuation step {j}/{steps} (l_f={lf_j:.6g}): {res.message}"
            return res
        theta, lam = res.theta, res.multipliers
    return res


def mid_height(rod: Rod, theta: np.ndarray) -> float:
    """Height of the point at arc length ``L/2`` (linear interpolation between nodes)."""
    x = positions(rod, theta)
    sm = 0.5 * (rod.n_nodes - 1)
    i = int(np.floor(sm))
    f = sm - i
    if f == 0.0:
        return float(x[i, 1])
    return float((1 - f) * x[i, 1] + f * x[i + 1, 1])
