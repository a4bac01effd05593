"""Regime boundaries traced as curves, from Python: :func:`boundary` (``rodsim boundary``;
:mod:`rodsim.bifurcation.regime_boundary`), with the limits on its size.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rodsim.api.configs import configure, with_accuracy
from rodsim.api.runs import Run, finished_run
from rodsim.core.status import BEAM_CURVES, BOUNDARY_RTOL
from rodsim.files.outputs import (
    check_run_dir,
)
from rodsim.runs.arguments import (
    check_callable,
    check_count,
    check_flag,
    check_keys,
    check_number,
    check_path,
)
from rodsim.runs.config_rules import ConfigError
from rodsim.sweeps.grid import SweepError

__all__ = [
    "MAX_BOUNDARY_NODES",
    "MAX_BOUNDARY_POINTS",
    "boundary",
    "boundary_options",
    "parse_along",
]


def parse_along(along: Any) -> tuple[str, list[float]]:
    """``(key, values)`` of ``along``: ``"KEY=EXPR"`` (as a sweep's axis), ``{key: values}``
    or ``(key, values)``."""
    if isinstance(along, str) and "=" in along:
        grid = dict([along.split("=", 1)])
    elif isinstance(along, Mapping) and len(along) == 1:
        grid = along
    elif isinstance(along, (tuple, list)) and len(along) == 2 and isinstance(along[0], str):
        grid = {along[0]: along[1]}
    else:
        raise ConfigError([f"along {along!r}: give KEY=EXPR, {{key: values}} or (key, values)"])
    from rodsim.sweeps.campaign import axes_of_grid  # deferred: see the imports

    try:
        key, values = axes_of_grid(grid)[0]
    except SweepError as err:
        raise ConfigError([f"along: {err}"]) from None
    try:
        return key, [float(v) for v in values]
    except (TypeError, ValueError):
        raise ConfigError([f"along {key}: the values must be numbers"]) from None


MAX_BOUNDARY_POINTS = 1000
"""The most values a boundary is traced along: each is one or two Newton solves of an
augmented system, some 0.05 to 0.5 s; a thousand is minutes already."""


MAX_BOUNDARY_NODES = 2001
"""The finest mesh a boundary is traced on: its augmented systems are solved dense, memory
``O(N^2)`` (about 100 MB at N = 2001; N = 20001 would need 10 GB); a finer answer is what
``--accuracy``'s extrapolation in the mesh gives."""


def _boundary_size(cfg: dict, values: Sequence[float]) -> list[str]:
    out = []
    if len(values) > MAX_BOUNDARY_POINTS:
        out.append(
            f"along: {len(values)} values; a boundary is traced along at most "
            f"{MAX_BOUNDARY_POINTS} (each point is a Newton solve)"
        )
    n = int(cfg["rod"]["nodes"])
    if n > MAX_BOUNDARY_NODES:
        out.append(
            f"rod.nodes: {n}; a boundary is traced on at most {MAX_BOUNDARY_NODES} nodes (its "
            "systems are solved dense, memory O(N^2)); --accuracy extrapolates in the mesh"
        )
    return out


def _curves_problems(ring: bool, curves: list[str]) -> list[str]:
    if ring:  # the ring has one curve: say so, not ignore what was asked
        asked = [c for c in curves if c not in ("end-of-rolling",)]
        if asked and list(curves) != list(BEAM_CURVES):
            return [f"curves {', '.join(asked)}: a ring's boundary has one curve, end-of-rolling"]
        return []
    if not curves:
        return [f"curves: none given; give {' and/or '.join(BEAM_CURVES)}"]
    return [
        f"curves {c!r}: expected {' or '.join(BEAM_CURVES)}" for c in curves if c not in BEAM_CURVES
    ]


def boundary_options(key: str, values, sign: int, curves, rtol: float) -> dict[str, Any]:
    """What shapes a boundary's result beside its config (kept in its directory's marker:
    a directory of another ``--along`` is another result)."""
    return {"along": f"{key}={list(values)}", "sign": sign, "curves": list(curves), "rtol": rtol}


def boundary(
    config: Any,
    overrides: Any = None,
    *,
    along: Any,
    sign: int = +1,
    curves: Sequence[str] = BEAM_CURVES,
    rtol: float = BOUNDARY_RTOL,
    max_intensity: float = 100.0,
    output: str | Path | None = None,
    force: bool = False,
    accuracy: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> Run:
    """Regime boundaries traced as curves (``rodsim boundary``;
    :mod:`rodsim.bifurcation.regime_boundary`).

    For a clamped beam: the ``onset`` (the config's arch stops being stable: it must snap)
    and ``return`` (the opposite arch, which it snaps into, stops being stable too: it snaps
    back and flaps) thresholds ``Lambda`` at each value of ``along``, each point one Newton
    solve of a minimally augmented system, with its error (Newton and mesh).  For a ring:
    the ``end-of-rolling`` curve ``theta_H`` along ``light.intensity``,
    each point the wave and its critical eigenvalue solved together
    (:mod:`rodsim.bifurcation.ring_boundary`).

    Parameters
    ----------
    config, overrides
        As :func:`configure`.
    along : str, dict or tuple
        The varied key and its values: ``"light.theta_I=linspace(0.1,1.4,27)"``,
        ``{"clamped.end_distance": [0.9, 0.95]}``.
    sign : {+1, -1}
        The sign of Lambda.
    curves : sequence of {"onset", "return"}
    rtol : float
        A point is ``ok`` when its error is below ``rtol |Lambda|``.  A config with
        ``time.accuracy`` (``rodsim boundary --accuracy``) replaces it by that accuracy, and
        the beam's points are then Richardson's extrapolants from three meshes
        (:func:`rodsim.stepping.mesh_error.extrapolate`, ``extrapolated`` in the table) where those
        are in the asymptotic range.
    max_intensity : float
        The largest ``|Lambda|`` the one-parameter continuation goes to (1/L).
    progress : callable, optional
        Told, as text, of each curve traced on each mesh (the beam's).

    Returns
    -------
    Run
        ``tables["boundary"]`` holds the points
        (:data:`rodsim.bifurcation.regime_boundary.BOUNDARY_COLUMNS`);
        ``summary`` how far each curve got and why it stopped.
    """
    from rodsim.bifurcation import regime_boundary, ring_boundary  # deferred: see the imports

    output, force = check_path("output", output), check_flag("force", force)
    curves = check_keys("curves", curves)
    progress = check_callable("progress", progress)
    sign = check_count("sign", sign, -1, 1)
    rtol = check_number("rtol", rtol, 0.0, 0.5, lo_open=True)
    max_intensity = check_number("max_intensity", max_intensity, 0.0, 1000.0, lo_open=True)
    cfg = configure(config, with_accuracy(overrides, accuracy))
    key, values = parse_along(along)
    ring = cfg["scene"] == "ring"
    problems = (ring_boundary.check_ring if ring else regime_boundary.check_beam)(cfg, key, values)
    problems += _boundary_size(cfg, values) + _curves_problems(ring, curves)
    if sign == 0:
        problems.append("sign 0: +1 or -1")
    if problems:
        raise ConfigError(problems)
    extrapolate = cfg["time"]["accuracy"] > 0  # asked for: rtol is the accuracy, and the
    if extrapolate:  # beam's points are extrapolated from three meshes (rodsim.stepping.mesh_error)
        rtol = float(cfg["time"]["accuracy"])
    options = boundary_options(key, values, sign, ["end-of-rolling"] if ring else curves, rtol)
    target = check_run_dir(Path(output), cfg, force, options) if output is not None else None
    t0 = time.perf_counter()
    if ring:
        result = ring_boundary.ring_result(cfg, key, values, rtol)
    else:
        result = regime_boundary.beam_result(
            cfg, key, values, sign, list(curves), max_intensity, rtol, extrapolate, progress
        )
    return finished_run(cfg, result, time.perf_counter() - t0, options, target, force)
