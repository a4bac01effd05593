"""The light at which a clamped beam starts to snap, from Python: :func:`onset` (``rodsim
onset``; the search is :mod:`rodsim.runs.snap_onset`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rodsim.api.configs import configure, with_accuracy
from rodsim.api.runs import Run, finished_run
from rodsim.files.outputs import (
    check_run_dir,
)
from rodsim.runs.arguments import (
    check_callable,
    check_count,
    check_flag,
    check_number,
    check_path,
)
from rodsim.runs.config_rules import ConfigError
from rodsim.stepping.accuracy import judged_by

__all__ = [
    "ONSET_RESOLUTION",
    "as_list",
    "check_onset",
    "onset",
]


def as_list(x: Any) -> list[float]:
    try:
        return [float(v) for v in x]
    except TypeError:
        return [float(x)]


ONSET_RESOLUTION = 1e-14
"""The smallest ``tol``, relative to ``max_intensity``: a few units of round-off of Lambda."""


def check_onset(cfg: dict, sign: int, max_intensity: float, tol: float, scan: int) -> None:
    """Raise :class:`ConfigError` on a config or a search the onset cannot use."""
    problems = []
    if cfg["scene"] != "clamped" or cfg["drive"] != "light":
        problems.append(
            f"scene: onset needs a clamped beam driven by light (scene: clamped, drive: light); "
            f"got scene {cfg['scene']}, drive {cfg['drive']}"
        )
    elif float(cfg["time"]["t_end"]) <= 0:
        problems.append(
            "time.t_end: onset needs a time run (t_end > 0) to see whether the beam snaps"
        )
    if sign not in (1, -1):
        problems.append(f"sign {sign!r}: must be +1 or -1")
    if not (math.isfinite(max_intensity) and 0 < max_intensity <= 1000):
        problems.append(f"--max {max_intensity:g}: must be in (0, 1000] (1/L)")
    elif not (math.isfinite(tol) and 0 < tol < max_intensity / 2):
        problems.append(f"--tol {tol:g}: must be > 0 and below half of --max")
    elif tol < ONSET_RESOLUTION * max_intensity:
        problems.append(
            f"--tol {tol:g}: below the floating-point resolution of Lambda up to --max "
            f"{max_intensity:g} (at least {ONSET_RESOLUTION * max_intensity:.3g})"
        )
    if not (isinstance(scan, int) and 1 <= scan <= 100):
        problems.append(f"--scan {scan}: must be from 1 to 100")
    if problems:
        raise ConfigError(problems)


def onset(
    config: Any,
    overrides: Any = None,
    *,
    sign: int = +1,
    max_intensity: float = 20.0,
    tol: float = 1e-3,
    scan: int = 8,
    output: str | Path | None = None,
    force: bool = False,
    progress: Callable[[dict], None] | None = None,
    accuracy: float | None = None,
) -> Run:
    """The ``|Lambda|`` at which the static beam of ``config`` starts to snap
    (:func:`rodsim.onset.find_onset`: a scan up to ``max_intensity``, then bisection to
    ``tol``).

    Returns
    -------
    Run
        Its ``headline`` is ``onset_intensity`` (1/L, signed), its error the bracket's
        half-width plus the time step's and the mesh's parts
        (:func:`rodsim.runs.snap_onset.onset_errors`); ``tables["onset"]`` lists the probes.
        With ``accuracy`` (``time.accuracy``), it is ``ok`` only within that relative error,
        and the search narrows to a third of it.
    """
    output, force = check_path("output", output), check_flag("force", force)
    sign = check_count("sign", sign, -1, 1)
    max_intensity = check_number("max_intensity", max_intensity, 0.0, 1000.0, lo_open=True)
    tol = check_number("tol", tol, 0.0, lo_open=True)
    scan = check_count("scan", scan, 1, 100)
    progress = check_callable("progress", progress)
    cfg = configure(config, with_accuracy(overrides, accuracy))
    check_onset(cfg, sign, max_intensity, tol, scan)
    options = {"sign": "+" if sign > 0 else "-", "max": max_intensity, "tol": tol, "scan": scan}
    target = check_run_dir(Path(output), cfg, force, options) if output is not None else None
    t0 = time.perf_counter()
    from rodsim.runs.snap_onset import (
        find_onset,
        onset_errors,
        onset_result,
    )  # deferred: see the imports

    acc = float(cfg["time"]["accuracy"])
    found = find_onset(cfg, sign, max_intensity, tol, scan, progress=progress)
    if acc > 0 and found.status == "ok" and found.error > acc * abs(found.intensity) / 3:
        # the search to a third of the accuracy asked for, from its bracket
        tol = acc * abs(found.intensity) / 3
        near = (abs(found.intensity), found.error)
        finer = find_onset(cfg, sign, max_intensity, tol, progress=progress, near=near)
        finer.probes = found.probes + finer.probes
        found = finer
    errors = None
    if found.status == "ok" and math.isfinite(found.intensity):
        errors = onset_errors(cfg, found, sign, max_intensity, tol, progress)
    result = onset_result(found, max_intensity, tol, errors, judged_by(cfg["time"])[1])
    return finished_run(cfg, result, time.perf_counter() - t0, options, target, force)
