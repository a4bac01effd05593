"""The flapping onset of the clamped beam: the smallest ``|Lambda|`` at which the lit static
beam starts to snap, at a fixed ``theta_I``.

Each probe is a whole run of the config at one ``Lambda`` (:func:`rodsim.runner.simulate`,
stopped once its answer has converged): the beam starts buckled with ``kappa0 = 0`` and the
light is switched on at ``t = 0``, as in any run, so the onset is the one a user would see
by sweeping ``Lambda``.  A probe snaps (``n_snaps > 0``), is static (no snap, ``kappa0``
relaxed), or is undecided (no snap, ``kappa0`` still changing at ``t_end``).

The search scans ``|Lambda| = max_intensity * j / scan`` (``j = 1 .. scan``) upward to the
first probe that snaps, so that of several transitions the lowest the scan resolves is
found (raise ``scan`` for finer), then bisects the
bracket between it and the static probe below it (``Lambda = 0`` is static: no light, no
change) until its half-width is at most ``tol``.  The onset is the bracket's midpoint and its
error the half-width: the error of the search, for the config's mesh and time step (a probe's
regime carries their errors; refine ``rod.nodes`` and ``time.dt`` to see them).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rodsim import runner
from rodsim.status import BeamRegime
from rodsim.table import pd

__all__ = ["ONSET_COLUMNS", "Onset", "find_onset", "onset_result"]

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
    """True if the probe snapped, False if it is static, None if undecided or failed."""
    if summary.get("status") != "ok":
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
        ``cfg -> result`` (default :func:`rodsim.runner.simulate`).
    progress : callable, optional
        Called with each probe's row (:data:`ONSET_COLUMNS`) as it is done.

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
            if s.get("status") == "ok":  # no snap, still changing: undecided
                why += " (undecided: raise time.t_end)"
            out.status, out.reason = "failed", f"the probe at Lambda = {sign * lam:.6g}: {why}"
        return verdict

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


def onset_result(found: Onset, max_intensity: float, tol: float) -> dict[str, Any]:
    """``found`` in the form of :func:`rodsim.runner.run`'s result (its probes as the
    ``onset`` table), for :func:`rodsim.outputs.run_files`."""
    probes = pd.DataFrame(found.probes, columns=ONSET_COLUMNS)
    summary = {
        "status": found.status,
        "reason": found.reason,
        "onset_intensity": found.intensity,
        "onset_error": found.error,
        "onset_lo": found.lo,
        "onset_hi": found.hi,
        "max_intensity": max_intensity,
        "tol": tol,
        "probes": len(found.probes),
        "solves": int(probes["solves"].sum()) if len(probes) else 0,
    }
    empty = pd.DataFrame()
    return {
        "summary": summary,
        "timeseries": empty,
        "events": empty,
        "shapes": empty,
        "onset": probes,
        "ok": found.status == "ok",
    }
