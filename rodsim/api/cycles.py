"""The flapping cycle from Python: :func:`cycle` (the return map's fixed point,
:mod:`rodsim.bifurcation.cycle`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rodsim.api.boundaries import parse_along
from rodsim.api.configs import configure
from rodsim.api.runs import Run, finished_run
from rodsim.core.table import table_result
from rodsim.files.outputs import check_run_dir
from rodsim.runs.arguments import check_callable, check_flag, check_number, check_path
from rodsim.runs.config_rules import ConfigError
from rodsim.stepping.accuracy import companion, judged_by
from rodsim.stepping.mesh_error import coarse_nodes
from rodsim.stepping.steppers import STEPPERS

__all__ = [
    "CYCLE_KEYS",
    "CYCLE_RESOLUTION",
    "MAX_CYCLE_POINTS",
    "check_cycle",
    "configs_along",
    "cycle",
]

CYCLE_KEYS = ("light.intensity", "light.theta_I", "clamped.end_distance")
"""The keys a cycle is followed along (``along``)."""

MAX_CYCLE_POINTS = 500
"""The most values a cycle is followed along: each point is some 10 to 30 maps (about 1 s)."""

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
    along: Any = None,
    progress: Callable[[Any], None] | None = None,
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
    along : str, mapping or (key, values), optional
        Follow the cycle along one of :data:`CYCLE_KEYS` (``"light.intensity=linspace(10,
        6, 17)"``, as ``rodsim boundary --along``): each point from the previous two by the
        secant (:mod:`rodsim.bifurcation.cycle_branch`), until the last value or where the
        cycle ends, with each point's errors from the same branch at twice the step and on
        the coarser mesh (with ``errors``).
    progress : callable, optional
        Told of each point of a followed cycle as it is found (its ``BranchPoint``).

    Returns
    -------
    Run
        ``headline``: ``period`` and ``snap_interval`` (the section's snap to the opposite
        one, tau), ``errors`` theirs; ``summary``: the parts of the errors, the leading
        multiplier's modulus, ``stable``; ``tables["multipliers"]``; ``ok`` only when each
        error is within ``time.tolerance``.  Followed ``along``: ``tables["cycle_branch"]``
        (:data:`rodsim.bifurcation.cycle_branch.BRANCH_COLUMNS`), and ``summary["end"]``
        why it stopped before the last value (empty when it reached it).

    Raises
    ------
    ConfigError
        On a config or argument the cycle cannot take, naming the key and the reason.
    """
    output, force = check_path("output", output), check_flag("force", force)
    tol = check_number("tol", tol, lo=CYCLE_RESOLUTION, hi=0.1)
    errors = check_flag("errors", errors)
    progress = check_callable("progress", progress)
    cfg = configure(config, overrides)
    check_cycle(cfg)
    options: dict[str, Any] = {"tol": tol, "errors": errors}
    if along is not None:
        key, values = parse_along(along)
        configs = configs_along(cfg, key, values)
        options["along"] = f"{key}={list(values)}"
    target = check_run_dir(Path(output), cfg, force, options) if output is not None else None
    t0 = time.perf_counter()
    tolerance = judged_by(cfg["time"])[1] if errors else 0.0
    if along is not None:
        result = _branch_result(cfg, key, configs, tol, errors, tolerance, progress)
    else:
        from rodsim.bifurcation.cycle import cycle_result, solve_cycle  # deferred: scipy

        result = cycle_result(solve_cycle(cfg, tol, errors), tolerance)
    return finished_run(cfg, result, time.perf_counter() - t0, options, target, force)


def configs_along(cfg: dict, key: str, values: list[float]) -> dict[float, dict]:
    """The config at each value (every one validated before anything is computed)."""
    problems = []
    if key not in CYCLE_KEYS:
        problems.append(f"along {key}: a cycle is followed along {', '.join(CYCLE_KEYS)}")
    if not 1 <= len(values) <= MAX_CYCLE_POINTS:
        problems.append(f"along {key}: {len(values)} values; from 1 to {MAX_CYCLE_POINTS}")
    if problems:
        raise ConfigError(problems)
    return {v: configure(cfg, {key: v}) for v in values}


def _branch_result(cfg, key, configs, tol, errors, tolerance, progress) -> dict[str, Any]:
    """The result of a cycle followed along ``key`` (its table, and why it ended)."""
    from rodsim.bifurcation.cycle_branch import (  # deferred: scipy
        CycleBranch,
        branch_table,
        follow,
    )

    values = list(configs)
    main = follow(configs.__getitem__, values, tol, progress=progress)
    time_b = mesh_b = CycleBranch([])
    comp, nodes = companion(cfg["time"]), int(cfg["rod"]["nodes"])
    coarse = (coarse_nodes(nodes) or [nodes])[0]
    done = [p.value for p in main.points]
    if errors and done:
        twice = {
            v: configure(c, {f"time.{k}": x for k, x in comp.overrides.items()})
            for v, c in configs.items()
            if v in done
        }
        time_b = follow(twice.__getitem__, done, tol, krylov=0)
        if coarse < nodes:
            on = {v: configure(c, {"rod.nodes": coarse}) for v, c in configs.items() if v in done}
            mesh_b = follow(on.__getitem__, done, tol, krylov=0)
    table = branch_table(main, time_b, mesh_b, comp.divisor, nodes, coarse, tolerance)
    n = len(table)
    status = "other" if n == 0 else ("ok" if (table["status"] == "ok").all() else "inaccurate")
    reason = (
        main.end
        if n == 0
        else (
            ""
            if status == "ok"
            else f"a point's error exceeds time.tolerance {tolerance:g}: see cycle_branch.csv"
        )
    )
    summary = {
        "status": status,
        "reason": reason,
        "regime": "periodic" if n else "other",
        "along": key,
        "points": n,
        "first_value": values[0],
        "last_value": done[-1] if done else math.nan,
        "end": main.end,
    }
    return table_result(summary, cycle_branch=table)
