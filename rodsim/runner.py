"""Run one resolved config: config -> scene -> the time loop -> records and tables.

:data:`SCENES` is the registry of scenes (:mod:`rodsim.registry`); :func:`simulate` runs a
config's scene once, and :func:`run` adds the error estimate of its headline quantities by a
companion run (:mod:`rodsim.accuracy`).  No printing and no files here: :mod:`rodsim.outputs`
writes them.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any

from rodsim import accuracy, scenes  # noqa: F401 - importing scenes registers them
from rodsim.config import DEFAULTS, ConfigError
from rodsim.records import EVENT_COLUMNS
from rodsim.registry import SCENES
from rodsim.scenes.base import TimeSettings, run_scene
from rodsim.scenes.ring import is_steady
from rodsim.table import Table, as_frame

__all__ = ["EVENT_COLUMNS", "HEADLINES", "SCENES", "run", "simulate"]

HEADLINES = {name: cls.HEADLINES for name, cls in SCENES.items()}
"""The headline quantities of each scene, whose errors each run estimates."""


def _check_resolved(cfg: Any) -> None:
    """A config the runner can take: resolved (:func:`rodsim.config.validate`), not raw."""
    missing = [k for k in DEFAULTS if not isinstance(cfg, dict) or k not in cfg]
    if missing:
        raise ConfigError(
            [
                f"not a resolved config (no {', '.join(missing[:3])}): pass it through "
                "rodsim.configure or rodsim.config.validate first, or call rodsim.run"
            ]
        )


TABLES = ("timeseries", "events", "shapes")
"""The tables of every run's result."""


def simulate(
    cfg: dict[str, Any], progress: Callable | None = None, frames: bool = True
) -> dict[str, Any]:
    """Run a validated config *without* the headline error estimate (references,
    benchmarks, companions); ``progress(t, t_end)`` is called as time advances.

    Returns
    -------
    dict
        ``summary`` (dict), ``timeseries``, ``events``, ``shapes`` (DataFrames with stable
        columns; with ``frames`` False, :class:`rodsim.table.Table`, and pandas is not
        imported), ``ok`` (bool) and, for a time-stepped run, ``estimate``: its headlines
        at the exact solution as its embedded error estimate sees them, or None
        (:meth:`rodsim.scenes.base.Scene.headline_estimate`).
    """
    _check_resolved(cfg)
    if is_steady(cfg):  # the steady rolling wave, solved directly
        from rodsim.steady_ring import solve_branch  # deferred: only for ring.method steady

        return solve_branch([cfg])[0]
    cls = SCENES[cfg["scene"]]
    scene = cls.from_config(cfg)
    if cfg["time"]["t_end"] == 0 and hasattr(scene, "static"):
        out = scene.static()
        result = {
            "summary": out["summary"],
            "timeseries": Table(cls.TIMESERIES_COLUMNS),
            "events": Table(cls.EVENT_COLUMNS),
            "shapes": out["shapes"],
            "ok": out["summary"]["status"] == "ok",
        }
    else:
        res = run_scene(scene, TimeSettings.from_config(cfg), progress)
        result = {
            "summary": res.summary,
            "timeseries": res.timeseries,
            "events": res.events,
            "shapes": res.shapes,
            "ok": res.ok,
            "estimate": res.estimate,
        }
    return _framed(result) if frames else result


def _framed(result: dict[str, Any]) -> dict[str, Any]:
    """``result`` with its tables as DataFrames."""
    return {k: as_frame(v) if k in TABLES else v for k, v in result.items()}


def _scaled(progress: Callable | None, t_end: float, lo: float, hi: float) -> Callable | None:
    """``progress(fraction)`` for the part ``[lo, hi]`` of the whole job, from ``(t, t_end)``."""
    if progress is None or t_end <= 0:
        return None
    return lambda t, _end: progress(lo + (hi - lo) * min(1.0, t / t_end))


def _estimate_headline_errors(
    cfg: dict[str, Any],
    result: dict[str, Any],
    progress: Callable | None,
    estimate: dict[str, float] | None,
) -> None:
    """Add each headline's error estimate to the summary; downgrade the status when it fails."""
    cls, s = SCENES[cfg["scene"]], result["summary"]
    s.update({f"{k}_error": math.nan for k in cls.HEADLINES})
    s.update(headline_rel_error=math.nan, error_companion="")
    heads, meas = cls.headlines(s), cls.measurement_errors(cfg, s)
    if cfg["drive"] == "prescribed":  # kappa0 is given: no time-step error
        errs = {k: meas.get(k, 0.0) for k in heads}
        s.update({f"{k}_error": v for k, v in errs.items()})
        s["headline_rel_error"] = accuracy.relative(heads, errs)
        return
    if s.get("status") not in ("ok", "inaccurate"):
        return  # the run did not finish: there is no headline to vouch for
    if estimate is not None:  # the run's own estimate (rodsim.global_error)
        comp = accuracy.EMBEDDED
        other = {**s, **estimate, "status": "ok"}
    else:
        comp = accuracy.companion(cfg["time"])
        ccfg = copy.deepcopy(cfg)
        # the companion is judged by its headline, not by its own (coarser) kappa0 estimate
        ccfg["time"].update(comp.overrides, tolerance=math.inf)
        other = simulate(ccfg, _scaled(progress, cfg["time"]["t_end"], 2 / 3, 1.0), frames=False)[
            "summary"
        ]
    errs = accuracy.headline_errors(
        heads, cls.headlines(other), meas, comp.divisor, float(s.get("kappa_rel_error", 0.0))
    )
    rel = accuracy.relative(heads, errs)
    s.update({f"{k}_error": v for k, v in errs.items()})
    s.update(headline_rel_error=rel, error_companion=comp.label)
    verdict = accuracy.headline_verdict(
        rel,
        cfg["time"]["tolerance"],
        cfg["time"],
        comp,
        (str(s.get("regime")), str(other.get("regime"))),
        str(other.get("status")),
    )
    if verdict is not None and s["status"] == "ok":
        s["status"], s["reason"] = verdict
        s["reason"] += cls.headline_note(s)
        result["ok"] = False


def run(
    cfg: dict[str, Any], progress: Callable | None = None, frames: bool = True
) -> dict[str, Any]:
    """Run a validated config, with the error estimate of its headline quantities.

    ``progress(fraction)``, if given, is called as the work advances (0 to 1).

    Returns
    -------
    dict
        As :func:`simulate` (``frames`` as there), the summary completed with
        ``<headline>_error``, ``headline_rel_error`` and ``error_companion``.
    """
    _check_resolved(cfg)
    t_end = float(cfg["time"]["t_end"])
    result = simulate(cfg, _scaled(progress, t_end, 0.0, 2 / 3), frames=frames)
    estimate = result.pop("estimate", None)  # the errors go into the summary
    if t_end > 0 and not is_steady(cfg):  # a steady wave carries Newton's estimate
        _estimate_headline_errors(cfg, result, progress, estimate)
    if progress is not None:
        progress(1.0)
    return result
