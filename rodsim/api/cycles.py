"""The flapping cycle from Python: :func:`cycle` (the return map's fixed point,
:mod:`rodsim.bifurcation.cycle`)."""

from __future__ import annotations

from typing import Any

from rodsim.api.configs import configure
from rodsim.bifurcation.cycle import Cycle, solve_cycle
from rodsim.runs.arguments import check_flag, check_number
from rodsim.runs.config_rules import ConfigError
from rodsim.stepping.steppers import STEPPERS

__all__ = ["CYCLE_RESOLUTION", "check_cycle", "cycle"]

CYCLE_RESOLUTION = 1e-12
"""The smallest ``tol``: the period's convergence below it is round-off of the snap's
bracket (:data:`rodsim.bifurcation.cycle_map.MAP_XTOL` moves the period by about 1e-10 tau
against 1e-11; the iteration's own estimate is what it reaches)."""


def check_cycle(cfg: dict[str, Any]) -> None:
    """Raise :class:`ConfigError` on a config whose cycle cannot be solved."""
    problems = []
    if cfg["scene"] != "clamped" or cfg["drive"] != "light":
        problems.append(
            "scene: a cycle needs a clamped beam driven by light (scene: clamped, drive: "
            f"light); got scene {cfg['scene']}, drive {cfg['drive']}"
        )
    integrator = cfg["time"]["integrator"]
    if STEPPERS[integrator].adaptive:
        problems.append(
            f"time.integrator: {integrator} adapts its steps, so that its return map is not "
            "smooth in the natural curvature; the cycle takes a fixed-step scheme "
            "(exponential or euler)"
        )
    if float(cfg["time"]["t_end"]) <= 0:
        problems.append("time.t_end: the cycle's longest map is 4 t_end: it must be > 0")
    if problems:
        raise ConfigError(problems)


def cycle(config: Any, overrides: Any = None, *, tol: float = 1e-8, errors: bool = True) -> Cycle:
    """The lit beam's flapping cycle, solved as a periodic orbit (no waiting for it).

    The fixed point of the return map from a snap to the next in the same direction
    (Newton-Picard), its Floquet multipliers (Arnoldi) and the period's errors: the step's
    and the mesh's from the same cycle at twice the step and on the coarser mesh, and the
    iteration's (:mod:`rodsim.bifurcation.cycle`).

    Parameters
    ----------
    config, overrides
        As for :func:`rodsim.run`: a clamped beam under light, with a fixed-step scheme.
    tol : float
        The period's relative convergence, from :data:`CYCLE_RESOLUTION` to 0.1.
    errors : bool
        Solve the two companions for the step's and the mesh's errors (three cycles' work).

    Returns
    -------
    Cycle
        ``period``, ``half`` (tau), ``errors``, ``multipliers``, ``stable``, ``point`` (the
        natural curvature and shapes at the snaps), ``ok`` and ``why``.

    Raises
    ------
    ConfigError
        On a config or argument the cycle cannot take, naming the key and the reason.
    """
    cfg = configure(config, overrides)
    check_number("tol", tol, lo=CYCLE_RESOLUTION, hi=0.1)
    check_flag("errors", errors)
    check_cycle(cfg)
    return solve_cycle(cfg, float(tol), bool(errors))
