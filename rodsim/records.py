"""Record builders shared by the scenes (scene -> records; the runner turns them into tables)."""

from __future__ import annotations

import numpy as np

__all__ = ["EVENT_COLUMNS", "SHAPE_COLUMNS", "shape_records"]

SHAPE_COLUMNS = ["t", "node", "s", "x", "y", "theta", "kappa0"]
"""The columns of ``shapes.csv``."""

EVENT_COLUMNS = [
    "t",
    "mid_height_before",
    "mid_height_after",
    "direction",
    "energy_released",
    "lowest_eigenvalue_before",
    "mode",
]
"""The columns of ``events.csv`` (a snap: :func:`rodsim.scenes.snap.event_row`)."""


def shape_records(
    t: float, h: float, x: np.ndarray, tangents: np.ndarray, kappa0_nodes: np.ndarray
) -> list[dict]:
    """Long-format shape rows ``t, node, s, x, y, theta, kappa0``, one per node.

    Parameters
    ----------
    t : float
        Time (tau).
    h : float
        Segment length (the node ``i`` is at arc length ``i h``).
    x : ndarray, shape (N, 2)
        Node positions (lab frame).
    tangents : ndarray, shape (N,)
        Node tangent angles (rad, lab frame).
    kappa0_nodes : ndarray, shape (N,)
        Natural curvature at the nodes (1/L).
    """
    return [
        {
            "t": t,
            "node": i,
            "s": i * h,
            "x": float(x[i, 0]),
            "y": float(x[i, 1]),
            "theta": float(tangents[i]),
            "kappa0": float(kappa0_nodes[i]),
        }
        for i in range(x.shape[0])
    ]
