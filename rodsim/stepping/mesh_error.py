"""The mesh error of a run's headlines: the same run on coarser meshes, and Richardson.

A headline ``H_N`` computed on a mesh of ``N`` nodes (``h = L / (N - 1)``) has the error
expansion ``H_N = H + a h^p + b h^(p+1) + ...`` with ``p = 2`` for both scenes: the rod's
finite differences and the beam's clamps (``rod.clamp: second-order``) are second order
(``tests/test_equilibrium.py``, ``tests/test_ring.py``).  The same run on a coarser mesh of
``N'`` nodes, ``r = (N - 1) / (N' - 1)``, gives Richardson's estimate of the error of ``H_N``
(Richardson 1911; Roache, *Verification and validation in computational science and
engineering*, 1998, section 5.4)::

    e_mesh(H_N) = F |H_N - H_N'| / (r^p - 1)

with Roache's safety factor ``F = 1.25`` (:data:`SAFETY`).  The beam's headlines converge as a
clean power series (``h^2``, with ratios of successive differences 3.99 and 4.00 from N = 21
to 321 on the default beam), so that one coarser mesh suffices, ``N' = (N + 1) // 2``.  The
ring's do not: the edges of its lit face fall between the joints, and ``(v_N - v) N^2`` swings
with ``N`` (docs/accuracy.md), so that one coarser mesh may agree with ``N`` by chance; the
ring takes the largest estimate over three meshes ``N' + (-1, 0, 1)`` (the lit edges at three
places between the joints, as its steady wave and its boundary do), ``N' = (N + 1) // 2``
where that has at least :data:`MIN_COARSE` nodes and ``N' - 1 = (N - 1) / sqrt 2`` below
(so that the coarser rings still roll steadily down to N = 21: a ring of 15 facets does
not).  Each scene names its offsets and its ratio
(``MESH_PROBES``, ``MESH_REFINEMENT``).

The time-step error of ``H_N'`` and ``H_N`` is about the same (the coarser run takes the same
time settings), so that their difference is the mesh's; the run's time-step estimate
(:mod:`rodsim.stepping.accuracy`) is added to it.

**Extrapolation** (:func:`extrapolate`): with three meshes ``N'' < N' < N`` at ratio 2, the
extrapolant ``R = H_N + (H_N - H_N') / (r^p - 1)`` is of order ``p + 2`` for a symmetric
expansion (``h^2, h^4``: the beam's, whose differences fall by 3.99 and 4.00 from N = 21 to
321 and whose extrapolants by 17 and more), and its error is estimated by the difference of
two extrapolants, ``F |R(N', N) - R(N'', N')| / (r^(p+2) - 1)``.  The estimate is refused
when the three values are not in the asymptotic range (a ratio of their differences outside
``r^p (1 +- 0.25)``): the run then keeps its unextrapolated value and error.

Where the expansion breaks (near a fold, where the outcome itself changes with the mesh; a
snap that grazes a stability boundary; the kinks of the Lambert law, which the ring's three
meshes cover), the meshes disagree on the regime or the estimate is large: the run then says
``inaccurate`` and names the ``rod.nodes`` to try.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = [
    "MESH_ORDER",
    "MIN_NODES",
    "SAFETY",
    "Extrapolated",
    "coarse_nodes",
    "extrapolate",
    "mesh_errors",
    "nodes_for",
    "ratio",
]

MESH_ORDER = 2
"""The order ``p`` of the mesh error of every headline (``h^2``)."""

SAFETY = 1.25
"""Roache's safety factor of the grid convergence index (three meshes or more; 1.25)."""

MIN_NODES = 6
"""The coarsest mesh a mesh error is estimated on (five segments)."""

MIN_COARSE = 31
"""A coarser mesh of a ratio below 2 (the ring's) is no finer than half the segments once that
has this many nodes: a ring of 30 facets rolls steadily (one of 15 does not)."""

ASYMPTOTIC = 0.25
"""Three meshes are in the asymptotic range when the ratio of their differences is within
``r^p (1 +- ASYMPTOTIC)``."""


def coarse_nodes(nodes: int, offsets: Sequence[int] = (0,), refinement: float = 2.0) -> list[int]:
    """The coarser meshes of a mesh of ``nodes``: ``1 + round((nodes - 1) / refinement) + j``
    for ``j`` in ``offsets``, at least :data:`MIN_NODES` and fewer than ``nodes``.  With
    ``refinement = 2`` the coarser mesh is odd, ``(nodes + 1) // 2`` or the next: an even
    mesh has no node at the beam's middle, and its mid-height is not on the smooth series of
    the odd meshes' (``r = 2`` exactly for ``nodes = 1 mod 4``)."""
    if refinement == 2.0:  # an odd mesh: the beam's mid-height is a node's only then
        base = (nodes + 1) // 2
        base += base % 2 == 0 and base + 1 < nodes
    else:  # about h' = refinement h, but no finer than half the segments and MIN_COARSE
        base = 1 + round((nodes - 1) / refinement)
        base = min(base, max((nodes + 1) // 2, MIN_COARSE))
    return sorted({base + j for j in offsets if MIN_NODES <= base + j < nodes})


def ratio(nodes: int, coarse: int) -> float:
    """The refinement ratio ``r = h' / h = (N - 1) / (N' - 1)``."""
    return (nodes - 1) / (coarse - 1)


def mesh_errors(
    headlines: Mapping[str, float],
    coarse: Mapping[int, Mapping[str, float]],
    nodes: int,
    order: int = MESH_ORDER,
    safety: float = SAFETY,
    spread: Mapping[int, Mapping[str, float]] | None = None,
) -> dict[str, float]:
    """Richardson's estimate of each headline's mesh error (see the module).

    Parameters
    ----------
    headlines : mapping
        The run's headlines on its mesh of ``nodes`` nodes.
    coarse : mapping
        ``{N': headlines on N'}`` for the coarser meshes.
    nodes : int
        ``N``.
    order, safety : float
        ``p`` and ``F``.
    spread : mapping, optional
        ``{N': measurement errors on N'}``: how well each coarser run measured its headline
        (a ring's window), added to its difference.

    Returns
    -------
    dict
        The largest estimate over the coarser meshes, in the headline's unit; ``inf`` for a
        headline that a coarser mesh lacks (its mesh error is unknown), or without a coarser
        mesh at all.
    """
    out = {}
    for name, h in headlines.items():
        est = []
        for n, heads in coarse.items():
            hc = heads.get(name, math.nan)
            if not (math.isfinite(h) and math.isfinite(hc)):
                est.append(math.inf)
                continue
            m = (spread or {}).get(n, {}).get(name, 0.0)
            est.append((abs(h - hc) + m) / (ratio(nodes, n) ** order - 1.0))
        out[name] = safety * max(est) if est else math.inf
    return out


def nodes_for(nodes: int, rel_error: float, target: float, order: int = MESH_ORDER) -> int:
    """The ``rod.nodes`` at which a mesh error of ``rel_error`` on ``nodes`` falls to
    ``target``: ``h`` scaled by ``(target / rel_error)^(1/p)``, rounded up to an odd count."""
    if not (math.isfinite(rel_error) and rel_error > 0):
        return 2 * nodes - 1
    n = 1 + math.ceil((nodes - 1) * (rel_error / target) ** (1.0 / order))
    return max(n + (n % 2 == 0), MIN_NODES)


@dataclass(frozen=True)
class Extrapolated:
    """A headline extrapolated in the mesh (:func:`extrapolate`)."""

    value: float  # R(N', N)
    error: float  # its estimated error (inf: not in the asymptotic range)
    order: float  # the observed order of the differences
    note: str = ""  # why the extrapolation is not trusted, if it is not


def extrapolate(
    values: Sequence[float],
    nodes: Sequence[int],
    order: int = MESH_ORDER,
    safety: float = SAFETY,
) -> Extrapolated:
    """Richardson's extrapolant of ``values`` on three meshes and its error (the module).

    Parameters
    ----------
    values : sequence of 3 floats
        The headline on the meshes ``nodes`` (coarse to fine, ``N'' < N' < N``).
    nodes : sequence of 3 ints
        Their node counts, each ``h`` about twice the next.
    """
    (h2, h1, h0), (n2, n1, n0) = values, nodes
    r1, r2 = ratio(n0, n1), ratio(n1, n2)
    d1, d2 = h0 - h1, h1 - h2
    fine = h0 + d1 / (r1**order - 1.0)
    coarse = h1 + d2 / (r2**order - 1.0)
    if not all(math.isfinite(v) for v in values):
        return Extrapolated(fine, math.inf, math.nan, "a mesh has no value")
    if d1 == 0.0:
        return Extrapolated(h0, safety * abs(fine - coarse), math.inf)
    seen = d2 / d1
    if not (1 - ASYMPTOTIC) * r1**order <= seen <= (1 + ASYMPTOTIC) * r1**order:
        note = (
            f"the meshes rod.nodes {n2}, {n1}, {n0} are not in the asymptotic range "
            f"(their differences fall by {seen:.3g}, not about {r1**order:.3g})"
        )
        return Extrapolated(fine, math.inf, math.nan, note)
    q = order + 2.0  # the extrapolants' order: the expansion is symmetric (h^2, h^4, ...)
    err = safety * abs(fine - coarse) / (r1**q - 1.0)
    return Extrapolated(fine, err, math.log(abs(seen)) / math.log(r1))
