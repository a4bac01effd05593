"""The flapping onset of the clamped beam: the smallest ``|Lambda|`` at which the lit static
beam starts to snap, at a fixed ``theta_I``.

Each probe is a whole run of the config at one ``Lambda`` (:func:`rodsim.runs.runner.simulate`,
stopped once its answer has converged): the beam starts buckled with ``kappa0 = 0`` and the
light is switched on at ``t = 0``, as in any run, so the onset is the one a user would see
by sweeping ``Lambda``.  A probe snaps (``n_snaps > 0``), is static (no snap, ``kappa0``
relaxed), or is undecided (no snap, ``kappa0`` still changing at ``t_end``).

The search scans ``|Lambda| = max_intensity * j / scan`` (``j = 1 .. scan``) upward to the
first probe that snaps, so that of several transitions the lowest the scan resolves is
found (raise ``scan`` for finer), then bisects the
bracket between it and the static probe below it (``Lambda = 0`` is static: no light, no
change) until its half-width is at most ``tol``.  The onset is the bracket's midpoint.  Its
error (:func:`onset_errors`) is the half-width (the search's) plus the time step's and the
mesh's: the same search near the onset with the time companion's step and on the mesh of
half the segments, each companion bracketed about the onset found (a few probes each).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rodsim.core.status import BeamRegime
from rodsim.core.table import pd, table_result
from rodsim.runs import runner
from rodsim.stepping import accuracy, mesh_error

__all__ = ["ONSET_COLUMNS", "Onset", "OnsetErrors", "find_onset", "onset_errors", "onset_result"]

ONSET_COLUMNS = ["intensity", "snaps", "regime", "n_snaps", "first_snap_time", "status", "solves"]
"""The columns of ``onset.csv``: one row per probe, in the order they were run."""


@dataclass
class Onset:
    """What :func:`find_onset` found: ``intensity`` (1/L, signed) with its error (the
    bracket's half-width), the bracket ``(lo, hi)`` in ``|Lambda|``, and the probes."""

    status: str = "ok"
    reason: str = ""
    intensity: float = math.nan
    error: float = math.nan
    lo: float = math.nan
    hi: float = math.nan
    probes: list[dict[str, Any]] = field(default_factory=list)


def _verdict(summary: dict[str, Any]) -> bool | None:
    """True if the probe snapped, False if it is static, None if undecided or failed.  A
    probe that snapped and then ran out of time (``incomplete``: not yet periodic) has
    answered its question: it snaps."""
    status = summary.get("status")
    if status == "incomplete" and summary.get("n_snaps", 0) > 0:
        return True
    if status != "ok":
        return None
    if summary.get("n_snaps", 0) > 0:
        return True
    return False if summary.get("regime") == BeamRegime.STATIC.value else None


def find_onset(
    cfg: dict[str, Any],
    sign: int = +1,
    max_intensity: float = 20.0,
    tol: float = 1e-3,
    scan: int = 8,
    simulate: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
    near: tuple[float, float] | None = None,
) -> Onset:
    """The flapping onset of the clamped-beam config ``cfg`` (see the module docstring).

    Parameters
    ----------
    cfg : dict
        A resolved clamped-beam config with ``drive: light``; its ``light.intensity`` is
        replaced by each probe's.
    sign : {+1, -1}
        The sign of ``Lambda``: a contracting (+1) or expanding (-1) lit face.
    max_intensity : float
        The largest ``|Lambda|`` searched (1/L).
    tol : float
        The half-width of the final bracket (1/L).
    scan : int
        Probes of the first, uniform scan.
    simulate : callable, optional
        ``cfg -> result`` (default :func:`rodsim.runs.runner.simulate`).
    progress : callable, optional
        Called with each probe's row (:data:`ONSET_COLUMNS`) as it is done.
    near : (float, float), optional
        ``(|Lambda|, width)``: instead of the scan, a bracket ``|Lambda| -+ width`` widened
        until it holds the onset (:func:`_near`): the search of a companion, near the
        onset it estimates the error of.

    Returns
    -------
    Onset
        ``status`` ``ok`` (with ``intensity``, or with ``reason`` "no onset" when the beam is
        static up to ``max_intensity``) or ``failed`` (a probe failed or was undecided).
    """
    if simulate is None:
        simulate = runner.simulate
    out = Onset()

    def probe(lam: float) -> bool | None:
        c = copy.deepcopy(cfg)
        c["light"]["intensity"] = sign * lam
        c["clamped"]["stop_when_converged"] = True
        s = simulate(c)["summary"]
        verdict = _verdict(s)
        out.probes.append(_row(sign * lam, verdict, s))
        if progress is not None:
            progress(out.probes[-1])
        if verdict is None:
            why = s.get("reason") or s.get("regime")
            if s.get("status") in ("ok", "incomplete"):  # no snap, still changing
                why += " (undecided)"
            out.status, out.reason = "failed", f"the probe at Lambda = {sign * lam:.6g}: {why}"
        return verdict

    if near is not None:
        found = _near(probe, near, max_intensity)
        if found is None:
            return out
        lo, hi = found
    else:
        lo, hi = 0.0, None
        for j in range(1, scan + 1):
            lam = max_intensity * j / scan
            verdict = probe(lam)
            if verdict is None:
                return out
            if verdict:
                hi = lam
                break
            lo = lam
    if hi is None:
        out.reason = f"no onset: static up to |Lambda| = {max_intensity:g} /L"
        out.lo = lo
        return out
    while hi - lo > 2 * tol:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:  # down to floating-point resolution: no Lambda lies inside
            break
        verdict = probe(mid)
        if verdict is None:
            return out
        lo, hi = (lo, mid) if verdict else (mid, hi)
    out.lo, out.hi = lo, hi
    out.intensity, out.error = sign * 0.5 * (lo + hi), 0.5 * (hi - lo)
    return out


def _near(
    probe: Callable[[float], bool | None], near: tuple[float, float], max_intensity: float
) -> tuple[float, float | None] | None:
    """A bracket ``(lo static, hi snaps)`` about ``near = (|Lambda|, width)``, widened by
    doubling ``width`` until it holds the onset; ``(lo, None)`` when no snap is found up to
    ``max_intensity``, None when a probe failed."""
    centre, width = near
    lo, hi = max(0.0, centre - width), min(max_intensity, centre + width)
    while True:
        v_lo = False if lo == 0.0 else probe(lo)
        if v_lo is None:
            return None
        if v_lo:  # it snaps already: the onset lies lower
            hi, lo = lo, max(0.0, lo - 2 * width)
            width *= 2
            continue
        v_hi = probe(hi)
        if v_hi is None:
            return None
        if v_hi:
            return lo, hi
        if hi >= max_intensity:
            return lo, None
        lo, hi, width = hi, min(max_intensity, hi + 2 * width), 2 * width


MESH_SAFETY = 1.25
"""Roache's safety factor on the onset's Richardson mesh estimate
(:mod:`rodsim.stepping.mesh_error`)."""


@dataclass
class OnsetErrors:
    """The parts of an onset's error (1/L): the search's, the time step's, the mesh's."""

    search: float
    time: float
    mesh: float
    time_label: str = ""
    mesh_label: str = ""
    reason: str = ""  # why a part is unknown, if one is

    @property
    def total(self) -> float:
        return self.search + self.time + self.mesh


def onset_errors(
    cfg: dict[str, Any],
    found: Onset,
    sign: int,
    max_intensity: float,
    tol: float,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> OnsetErrors:
    """The time-step and mesh parts of an onset's error: the same search, near the onset
    found, with the time companion's step (:func:`rodsim.stepping.accuracy.companion`: ``|L - L_c| /
    D``) and on the mesh of ``(N + 1) // 2`` nodes (Richardson, ``F |L - L'| / (r^2 - 1)``);
    each companion's bracket half-width is added to its difference."""
    lam = abs(found.intensity)
    width = max(4 * tol, 0.02 * lam)
    out = OnsetErrors(found.error, math.inf, math.inf)
    comp = accuracy.companion(cfg["time"])
    tcfg = copy.deepcopy(cfg)
    tcfg["time"].update(comp.overrides)
    t = find_onset(tcfg, sign, max_intensity, tol, progress=progress, near=(lam, width))
    out.time_label = f"time {comp.label}"
    if t.status == "ok" and math.isfinite(t.intensity):
        out.time = abs(abs(t.intensity) - lam) / comp.divisor + t.error
    else:
        out.reason = f"the time companion's search ({comp.label}) found no onset: {t.reason}"
    n = int(cfg["rod"]["nodes"])
    coarse = mesh_error.coarse_nodes(n)
    if not coarse:
        out.reason = out.reason or f"rod.nodes {n} has no coarser mesh to estimate the error on"
        return out
    m = find_onset(
        runner.coarse_config(cfg, coarse[0]),
        sign,
        max_intensity,
        tol,
        progress=progress,
        near=(lam, width),
    )
    out.mesh_label = f"rod.nodes={coarse[0]}"
    if m.status == "ok" and math.isfinite(m.intensity):
        r2 = mesh_error.ratio(n, coarse[0]) ** mesh_error.MESH_ORDER - 1.0
        out.mesh = MESH_SAFETY * abs(abs(m.intensity) - lam) / r2 + m.error
    else:
        out.reason = out.reason or (
            f"the search on the coarser mesh rod.nodes={coarse[0]} found no onset: {m.reason}"
        )
    return out


def _row(lam: float, verdict: bool | None, s: dict[str, Any]) -> dict[str, Any]:
    return {
        "intensity": lam,
        "snaps": pd.NA if verdict is None else verdict,
        "regime": s.get("regime", ""),
        "n_snaps": s.get("n_snaps", 0),
        "first_snap_time": s.get("first_snap_time", math.nan),
        "status": s.get("status", ""),
        "solves": s.get("solves", 0),
    }


def onset_result(
    found: Onset,
    max_intensity: float,
    tol: float,
    errors: OnsetErrors | None = None,
    tolerance: float = math.inf,
) -> dict[str, Any]:
    """``found`` in the form of :func:`rodsim.runs.runner.run`'s result (its probes as the
    ``onset`` table), for :func:`rodsim.files.outputs.run_files`; with its ``errors``
    (:func:`onset_errors`), ``ok`` only when their sum is within ``tolerance`` of the
    onset."""
    probes = pd.DataFrame(found.probes, columns=ONSET_COLUMNS)
    e = errors or OnsetErrors(found.error, math.nan, math.nan)
    status, reason = found.status, found.reason
    lam = abs(found.intensity)
    if status == "ok" and errors is not None and math.isfinite(lam):
        if e.reason:
            status, reason = "inaccurate", e.reason
        elif not e.total <= tolerance * lam:
            status = "inaccurate"
            reason = (
                f"estimated relative error of the onset {e.total / lam:.2g} (search "
                f"{e.search / lam:.2g}, time step {e.time / lam:.2g}, mesh {e.mesh / lam:.2g}) "
                f"exceeds {tolerance:g}: a smaller --tol, time.dt or a larger rod.nodes"
            )
    summary = {
        "status": status,
        "reason": reason,
        "onset_intensity": found.intensity,
        "onset_error": e.total if errors is not None else found.error,
        "onset_search_error": e.search,
        "onset_time_error": e.time,
        "onset_mesh_error": e.mesh,
        "error_companion": e.time_label,
        "mesh_companion": e.mesh_label,
        "onset_lo": found.lo,
        "onset_hi": found.hi,
        "max_intensity": max_intensity,
        "tol": tol,
        "probes": len(found.probes),
        "solves": int(probes["solves"].sum()) if len(probes) else 0,
    }
    return table_result(summary, onset=probes)
