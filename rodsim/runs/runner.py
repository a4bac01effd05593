"""Run one resolved config: config -> scene -> the time loop -> records and tables.

:data:`SCENES` is the registry of scenes (:mod:`rodsim.core.registry`); :func:`simulate` runs a
config's scene once, and :func:`run` adds the error estimate of its headline quantities: the
time step's part, from the run's embedded estimate or a companion run at a coarser step
(:mod:`rodsim.stepping.accuracy`), and the mesh's, from the same run on coarser meshes
(:func:`mesh_part`, :mod:`rodsim.stepping.mesh_error`).  With ``time.accuracy`` it runs to that
accuracy instead (:func:`run_to_accuracy`, :mod:`rodsim.runs.accuracy_plan`).  No printing and no
files here: :mod:`rodsim.files.outputs` writes them.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rodsim import scenes  # noqa: F401 - importing scenes registers them
from rodsim.core.records import EVENT_COLUMNS
from rodsim.core.registry import SCENES
from rodsim.core.table import Table, as_frame
from rodsim.runs import accuracy_plan
from rodsim.runs.config_rules import DEFAULTS, ConfigError
from rodsim.scenes.base import TimeSettings, run_scene
from rodsim.scenes.ring import is_steady
from rodsim.stepping import accuracy, mesh_error

__all__ = [
    "EVENT_COLUMNS",
    "HEADLINES",
    "SCENES",
    "MeshPart",
    "coarse_config",
    "coarse_runs",
    "mesh_part",
    "run",
    "run_to_accuracy",
    "simulate",
]

HEADLINES = {name: cls.HEADLINES for name, cls in SCENES.items()}
"""The headline quantities of each scene, whose errors each run estimates."""


def _check_resolved(cfg: Any) -> None:
    """A config the runner can take: resolved (:func:`rodsim.runs.validation.validate`), not raw."""
    missing = [k for k in DEFAULTS if not isinstance(cfg, dict) or k not in cfg]
    if missing:
        raise ConfigError(
            [
                f"not a resolved config (no {', '.join(missing[:3])}): pass it through "
                "rodsim.configure or rodsim.runs.validation.validate first, or call rodsim.run"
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
        columns; with ``frames`` False, :class:`rodsim.core.table.Table`, and pandas is not
        imported), ``ok`` (bool) and, for a time-stepped run, ``estimate``: its headlines
        at the exact solution as its embedded error estimate sees them, or None
        (:meth:`rodsim.scenes.base.Scene.headline_estimate`).
    """
    _check_resolved(cfg)
    if is_steady(cfg):  # the steady rolling wave, solved directly
        from rodsim.bifurcation.steady_ring import (
            solve_branch,  # deferred: only for ring.method steady
        )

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


def _time_errors(
    cfg: dict[str, Any],
    result: dict[str, Any],
    progress: Callable | None,
    estimate: dict[str, float] | None,
) -> tuple[dict[str, float], tuple[str, str] | None, list[int]]:
    """Each headline's time-step error (with its measurement error), by the run's embedded
    estimate or a companion run at a coarser step (:mod:`rodsim.stepping.accuracy`), a verdict when
    the companion cannot vouch for it (another regime, or a failed companion), and the
    companion's snap count (none without a companion)."""
    cls, s = SCENES[cfg["scene"]], result["summary"]
    heads, meas = cls.headlines(s), cls.measurement_errors(cfg, s)
    if cfg["drive"] == "prescribed" or cfg["time"]["t_end"] == 0:  # no time-step error
        s["error_companion"] = ""
        return {k: meas.get(k, 0.0) for k in heads}, None, []
    if estimate is not None:  # the run's own estimate (rodsim.stepping.global_error)
        comp = accuracy.EMBEDDED
        other = {**s, **estimate, "status": "ok"}
    else:
        comp = accuracy.companion(cfg["time"])
        ccfg = copy.deepcopy(cfg)
        # the companion is judged by its headline, not by its own (coarser) kappa0 estimate
        ccfg["time"].update(comp.overrides, tolerance=math.inf)
        other = simulate(ccfg, _scaled(progress, cfg["time"]["t_end"], 0.4, 0.7), frames=False)[
            "summary"
        ]
    kappa = 0.0 if cfg["time"]["accuracy"] > 0 else float(s.get("kappa_rel_error", 0.0))
    errs = accuracy.headline_errors(heads, cls.headlines(other), meas, comp.divisor, kappa)
    s["error_companion"] = comp.label
    count = [int(other["n_snaps"])] if estimate is None and "n_snaps" in other else []
    verdict = accuracy.outcome_verdict(
        cfg["time"],
        comp,
        (str(s.get("regime")), str(other.get("regime"))),
        str(other.get("status")),
    )
    return errs, verdict, count


def coarse_config(cfg: dict[str, Any], nodes: int) -> dict[str, Any]:
    """``cfg`` on a mesh of ``nodes``, as a mesh companion runs it: the same time settings,
    no verdict of its own (``time.tolerance`` inf), no embedded estimate, no accuracy
    request, and only the shapes it cannot help recording."""
    c = copy.deepcopy(cfg)
    c["rod"]["nodes"] = nodes
    c["time"].update(tolerance=math.inf, error_estimate="companion", accuracy=0.0)
    c["output"]["shape_every"] = 0.0
    return c


def coarse_runs(
    cfg: dict[str, Any], nodes: list[int], progress: Callable | None = None
) -> dict[int, dict[str, Any]]:
    """The summaries of ``cfg`` on the meshes of ``nodes`` (:func:`coarse_config`)."""
    out = {}
    for i, n in enumerate(nodes):
        lo = 0.7 + 0.3 * i / len(nodes)
        hi = 0.7 + 0.3 * (i + 1) / len(nodes)
        t_end = cfg["time"]["t_end"]
        out[n] = simulate(coarse_config(cfg, n), _scaled(progress, t_end, lo, hi), frames=False)[
            "summary"
        ]
    return out


@dataclass
class MeshPart:
    """The mesh part of a run's headline errors (:func:`mesh_part`)."""

    errors: dict[str, float]  # each headline's mesh error
    verdict: tuple[str, str] | None  # when a coarser mesh cannot vouch for the headline
    nodes: list[int]  # the coarser meshes
    extrapolated: dict[str, float] = field(default_factory=dict)  # R(N', N) where trusted
    note: str = ""  # why the extrapolation is not trusted, if it is not
    counts: list[int] = field(default_factory=list)  # the coarser meshes' snap counts


def mesh_part(
    cfg: dict[str, Any],
    summary: dict[str, Any],
    progress: Callable | None = None,
    extrapolate: bool = False,
) -> MeshPart:
    """Each headline's mesh error from the same run on coarser meshes
    (:mod:`rodsim.stepping.mesh_error`); with ``extrapolate`` (a scene whose error is a clean power
    series), also Richardson's extrapolant from a third, coarser mesh, and its error."""
    cls, n = SCENES[cfg["scene"]], int(cfg["rod"]["nodes"])
    heads = cls.headlines(summary)
    nodes = mesh_error.coarse_nodes(n, cls.MESH_PROBES, cls.MESH_REFINEMENT)
    if extrapolate and len(nodes) == 1:
        nodes = mesh_error.coarse_nodes(nodes[0]) + nodes
    if not heads:
        return MeshPart({}, None, nodes)
    coarse = coarse_runs(cfg, nodes, progress)
    use = nodes if len(cls.MESH_PROBES) > 1 else nodes[-1:]  # the third mesh: extrapolation
    half = {k: cls.headlines(coarse[k]) for k in use}
    spread = {k: cls.measurement_errors(cfg, coarse[k]) for k in use}
    out = MeshPart(
        mesh_error.mesh_errors(heads, half, n, spread=spread),
        accuracy.mesh_verdict(summary, {k: coarse[k] for k in use}, n),
        nodes,
        counts=[int(coarse[k]["n_snaps"]) for k in use if "n_snaps" in coarse[k]],
    )
    if not (extrapolate and len(nodes) == 2) or out.verdict is not None:
        return out
    for k, h in heads.items():
        vals = [cls.headlines(coarse[m]).get(k, math.nan) for m in nodes] + [h]
        ex = mesh_error.extrapolate(vals, [*nodes, n])
        if math.isfinite(ex.error) and ex.error < out.errors[k]:
            out.extrapolated[k], out.errors[k] = ex.value, ex.error
        out.note = out.note or ex.note
    return out


def _estimate_headline_errors(
    cfg: dict[str, Any],
    result: dict[str, Any],
    progress: Callable | None,
    estimate: dict[str, float] | None,
    extrapolate: bool = False,
) -> None:
    """Add each headline's error estimate, its time-step and its mesh parts, to the summary
    (``<headline>_error``, ``_time_error``, ``_mesh_error``); downgrade the status when the
    total exceeds ``time.tolerance``, or when the outcome depends on the step or the mesh.
    With ``extrapolate``, a headline whose extrapolant in the mesh is the more accurate is
    replaced by it (its value on the run's mesh is kept as ``<headline>_on_mesh``)."""
    cls, s = SCENES[cfg["scene"]], result["summary"]
    for k in cls.headline_names(s):
        s.update({f"{k}_error": math.nan, f"{k}_time_error": math.nan, f"{k}_mesh_error": math.nan})
    s.update(headline_rel_error=math.nan, error_companion="", mesh_companion="")
    if s.get("status") not in ("ok", "inaccurate"):
        return  # the run did not finish: there is no headline to vouch for
    heads = cls.headlines(s)
    terr, tverdict, count = _time_errors(cfg, result, progress, estimate)
    mesh = mesh_part(cfg, s, progress, extrapolate)
    merr = mesh.errors
    for k, v in mesh.extrapolated.items():
        s[f"{k}_on_mesh"], s[k], heads[k] = s[k], v, v
    errs = {k: terr.get(k, math.nan) + merr.get(k, math.nan) for k in heads}
    for k in heads:
        s.update({f"{k}_error": errs[k], f"{k}_time_error": terr[k], f"{k}_mesh_error": merr[k]})
    label = ", ".join(f"rod.nodes={n}" for n in mesh.nodes)
    s["mesh_companion"] = f"extrapolated from {label}" if mesh.extrapolated else label
    s["headline_rel_error"] = rel = accuracy.relative(heads, errs)
    _count_spread(s, [*count, *mesh.counts])
    _, tol = accuracy.judged_by(cfg["time"])
    verdict = tverdict or mesh.verdict
    if verdict is None and not rel <= tol:
        verdict = accuracy.error_verdict(cfg, heads, terr, merr, tol)
    if verdict is not None and s["status"] == "ok":
        s["status"], s["reason"] = verdict
        s["reason"] += cls.headline_note(s)
        result["ok"] = False


def _count_spread(summary: dict[str, Any], counts: list[int]) -> None:
    """``n_snaps_error``: how far the beam's snap count is from the counts of its companion
    and its coarser meshes, ``counts`` (0: they agree; a snap near ``t_end`` may fall either
    side of it within the errors)."""
    if "n_snaps" not in summary or not isinstance(summary["n_snaps"], (int, float)):
        return
    n = int(summary["n_snaps"])
    summary["n_snaps_error"] = max((abs(n - c) for c in counts), default=0)


def _run_once(
    cfg: dict[str, Any], progress: Callable | None, frames: bool, extrapolate: bool = False
) -> dict[str, Any]:
    """One run of ``cfg`` and its headline errors (see :func:`run`)."""
    t_end = float(cfg["time"]["t_end"])
    result = simulate(cfg, _scaled(progress, t_end, 0.0, 0.4), frames=frames)
    estimate = result.pop("estimate", None)  # the errors go into the summary
    if not is_steady(cfg):  # a steady wave carries Newton's estimate and its mesh's
        _estimate_headline_errors(cfg, result, progress, estimate, extrapolate)
    return result


def _parts(cfg: dict[str, Any], summary: dict[str, Any]) -> tuple[float, float]:
    """The relative time-step and mesh parts of a summary's headline error."""
    cls = SCENES[cfg["scene"]]
    heads = cls.headlines(summary)
    if is_steady(cfg):
        mesh = {"steady_velocity": float(summary.get("steady_velocity_mesh_error", math.nan))}
        total = {"steady_velocity": float(summary.get("steady_velocity_error", math.nan))}
        return accuracy.relative(heads, total) - accuracy.relative(heads, mesh), (
            accuracy.relative(heads, mesh)
        )
    parts = [
        {k: float(summary.get(f"{k}_{p}_error", math.nan)) for k in heads} for p in ("time", "mesh")
    ]
    return accuracy.relative(heads, parts[0]), accuracy.relative(heads, parts[1])


def run_to_accuracy(
    cfg: dict[str, Any], progress: Callable | None = None, frames: bool = True
) -> dict[str, Any]:
    """Run ``cfg`` at the settings that reach ``time.accuracy``, the relative error asked of
    its headline, at the least cost (:mod:`rodsim.runs.accuracy_plan`): rounds of runs, each from
    the last one's stated errors, until the stated error is within the request.

    Returns
    -------
    dict
        As :func:`run`, for the last round's settings; its summary says what was chosen
        (``accuracy_plan``, ``accuracy_rounds``), and ``result["accuracy"]`` is the plan
        for ``meta.json`` (:meth:`rodsim.runs.accuracy_plan.Plan.as_dict`).
    """
    cls = SCENES[cfg["scene"]]
    plan = accuracy_plan.first_plan(cfg, cls.MESH_EXTRAPOLATES)
    while True:
        lo, hi = (plan.round - 1) / accuracy_plan.MAX_ROUNDS, plan.round / accuracy_plan.MAX_ROUNDS
        part = None if progress is None else (lambda f, lo=lo, hi=hi: progress(lo + (hi - lo) * f))
        result = _run_once(plan.config(cfg), part, frames, plan.extrapolate)
        s = result["summary"]
        rel = float(s.get("headline_rel_error", math.nan))
        if s.get("status") not in ("ok", "inaccurate") or rel <= plan.target:
            break
        heads = cls.headlines(s)
        spread = cls.measurement_errors(plan.config(cfg), s) if not is_steady(cfg) else {}
        meas = accuracy.relative(heads, {k: spread.get(k, 0.0) for k in heads})
        if s.get("status") == "inaccurate" and "depends on" in str(s.get("reason")):
            nxt = accuracy_plan.next_plan(cfg, plan, math.inf, math.inf)
        else:
            nxt = accuracy_plan.next_plan(cfg, plan, *_parts(cfg, s), meas)
        if nxt is None:
            break
        plan = nxt
    s.update(accuracy_plan=plan.describe(cfg), accuracy_rounds=plan.round)
    if plan.note and s.get("status") == "inaccurate":
        s["reason"] += f"; time.accuracy {plan.target:g}: {plan.note}"
    result["accuracy"] = plan.as_dict(cfg)
    return result


def run(
    cfg: dict[str, Any], progress: Callable | None = None, frames: bool = True
) -> dict[str, Any]:
    """Run a validated config, with the error estimate of its headline quantities.

    ``progress(fraction)``, if given, is called as the work advances (0 to 1).

    Returns
    -------
    dict
        As :func:`simulate` (``frames`` as there), the summary completed with
        ``<headline>_error`` (the total), ``<headline>_time_error`` and
        ``<headline>_mesh_error`` (its parts), ``headline_rel_error``, ``error_companion``
        (the time-step estimate: ``embedded`` or the companion's step) and ``mesh_companion``
        (the coarser meshes of the mesh error).
    """
    _check_resolved(cfg)
    if cfg["time"]["accuracy"] > 0:
        result = run_to_accuracy(cfg, progress, frames)
    else:
        result = _run_once(cfg, progress, frames)
    if progress is not None:
        progress(1.0)
    return result
