"""Load the compiled kernels before the work starts: what starts processes does this.

numba compiles a kernel on its first call (about a minute for all of them on a 2-core
machine) and caches it on disk; a process that loads the cache still pays about a second.
``make install`` warms the cache once (``python -m rodsim.sweeps.warmup``), and a sweep's worker
server (:mod:`rodsim.sweeps.worker`) warms itself before it forks its workers, so that no run pays
either.  The kernels themselves load on first use (:func:`rodsim.kernels.backend.kernels`).
"""

from __future__ import annotations

from rodsim.runs.runner import simulate
from rodsim.runs.validation import validate

__all__ = ["warm"]

WARM_CONFIGS: tuple[dict, ...] = (
    {  # a short beam run with a snap: the beam's block kernel, the stability, the snap
        "rod": {"nodes": 21},
        "light": {"theta_I": 0.8, "intensity": 10.0},
        "time": {"t_end": 1.2, "dt": 0.05},
        "solver": {"backend": "compiled"},
    },
    {  # a short ring run: the contact and the ring's frame
        "scene": "ring",
        "rod": {"nodes": 21},
        "light": {"theta_I": 0.3, "intensity": 1.0},
        "time": {"t_end": 0.3, "dt": 0.05},
        "solver": {"backend": "compiled"},
    },
    {  # a steady ring: the travelling wave's first calls
        "scene": "ring",
        "rod": {"nodes": 21},
        "light": {"theta_I": 0.3, "intensity": 1.0},
        "time": {"t_end": 0.3, "dt": 0.05},
        "ring": {"method": "steady"},
        "solver": {"backend": "compiled"},
    },
)
"""Small runs that together call every kernel the runs use."""


def warm() -> None:
    """Compile (or load from numba's cache) every kernel the runs use, by running
    :data:`WARM_CONFIGS` on the compiled backend."""
    for raw in WARM_CONFIGS:
        simulate(validate(raw))


if __name__ == "__main__":
    warm()
