"""The flapping cycle from Python: :func:`cycle` (the return map's fixed point,
:mod:`rodsim.bifurcation.cycle`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from rodsim.api.configs import configure
from rodsim.api.runs import Run, finished_run
from rodsim.files.outputs import check_run_dir
from rodsim.runs.arguments import check_flag, check_number, check_path
from rodsim.runs.config_rules import ConfigError
from rodsim.stepping.accuracy import judged_by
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


def cycle(
    config: Any,
    overrides: Any = None,
    *,
    tol: float = 1e-8,
    errors: bool = True,
    output: str | Path | None = None,
    force: bool = False,
) -> Run:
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
        Solve the two companions for the step's and the mesh's errors (three cycles' work);
        without them the headlines have no error and the result is not ``ok``.
    output : path, optional
        Write the run directory there (as ``rodsim cycle -o``): ``summary.csv``, the cycle's
        ``timeseries.csv`` (one period), ``events.csv`` (its two snaps), ``shapes.csv``
        (before and after each snap), ``multipliers.csv``, ``config.yaml``, ``meta.json``.
    force : bool
        Replace an earlier run of another config there.

    Returns
    -------
    Run
        ``headline``: ``period`` and ``snap_interval`` (the section's snap to the opposite
        one, tau), ``errors`` theirs; ``summary``: the parts of the errors, the leading
        multiplier's modulus, ``stable``; ``tables["multipliers"]``; ``ok`` only when each
        error is within ``time.tolerance``.

    Raises
    ------
    ConfigError
        On a config or argument the cycle cannot take, naming the key and the reason.
    """
    output, force = check_path("output", output), check_flag("force", force)
    tol = check_number("tol", tol, lo=CYCLE_RESOLUTION, hi=0.1)
    errors = check_flag("errors", errors)
    cfg = configure(config, overrides)
    check_cycle(cfg)
    options = {"tol": tol, "errors": errors}
    target = check_run_dir(Path(output), cfg, force, options) if output is not None else None
    t0 = time.perf_counter()
    from rodsim.bifurcation.cycle import cycle_result, solve_cycle  # deferred: scipy.sparse

    found = solve_cycle(cfg, tol, errors)
    tolerance = judged_by(cfg["time"])[1] if errors else 0.0
    result = cycle_result(found, tolerance)
    return finished_run(cfg, result, time.perf_counter() - t0, options, target, force)
