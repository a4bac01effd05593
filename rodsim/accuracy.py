"""Error estimates of a run's headline quantities, and the accuracy verdict.

A run's *headline* is what a user reads off it: the beam's first snap time and period, the
ring's steady velocity.  Each run states an estimate of each headline's error, obtained on the
headline itself, and is ``ok`` only when the largest relative estimate is within
``time.tolerance``:

``err(H) = max(|H - H_c| / D, kappa_rel_error |H|) + m(H)``

* ``H_c`` is the headline of a **companion run**, the same config at a coarser time
  resolution (:func:`companion`): twice the step for the fixed-step methods, whose error is
  ``C dt^p`` (``p`` their order), so that ``D = 2^p - 1`` (Richardson extrapolation; Hairer,
  Norsett & Wanner, *Solving ODEs I*, section II.4); ten times ``rtol`` and ``atol`` for the
  adaptive ``rk23``, whose error is about proportional to the tolerance, so that ``D = 9``.
  The companion costs about half a run.  If it ends in another regime (static against
  periodic, rolling against tumbling) the run is ``inaccurate``: its outcome depends on the
  step.
* ``kappa_rel_error`` is the run's own a posteriori estimate of the natural curvature's
  time-step error (:mod:`rodsim.timeloop`); it is a second, independent
  estimate (within 1.5x of the beam's headline errors; it under-reads the ring's velocity,
  whose phase is neutral, which Richardson does not).
* ``m(H)`` is the headline's own measurement error: the change of the ring's velocity between
  its last two windows; the bisection width and the cycle-to-cycle spread of the beam's snap
  times.

Estimates cover the time step, not the mesh (``rod.nodes``).  Prescribed ``kappa0`` programs
have no time-step error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from rodsim.steppers import STEPPERS as INTEGRATORS

__all__ = ["Companion", "companion", "headline_errors", "kappa_verdict", "headline_verdict"]

ADAPTIVE_FACTOR = 10.0
"""The adaptive companion loosens ``rtol`` and ``atol`` by this factor."""


@dataclass(frozen=True)
class Companion:
    """The coarser twin of a run that its headline errors are estimated against."""

    overrides: dict[str, Any]  # time.* settings of the companion
    divisor: float  # D in err = |H - H_c| / D
    label: str  # e.g. "dt=0.02" (for messages)


def companion(time_cfg: dict[str, Any]) -> Companion:
    """The companion of a run with time settings ``time_cfg`` (the ``time`` section)."""
    method = INTEGRATORS[time_cfg["integrator"]]
    if method.adaptive:
        f = ADAPTIVE_FACTOR
        rtol, atol = time_cfg["rtol"] * f, time_cfg["atol"] * f
        return Companion({"rtol": rtol, "atol": atol}, f - 1.0, f"rtol={rtol:g}, atol={atol:g}")
    dt = 2.0 * time_cfg["dt"]
    return Companion({"dt": dt}, 2.0**method.order - 1.0, f"dt={dt:g}")


def headline_errors(
    headlines: dict[str, float],
    companion_headlines: dict[str, float],
    measurement: dict[str, float],
    divisor: float,
    kappa_rel_error: float,
) -> dict[str, float]:
    """Absolute error estimate of each headline (see the module docstring).

    A headline the companion lacks gets ``inf`` (no estimate: not accurate).
    """
    out = {}
    for name, h in headlines.items():
        hc = companion_headlines.get(name, math.nan)
        if not (math.isfinite(h) and math.isfinite(hc)):
            out[name] = math.inf
            continue
        step = max(abs(h - hc) / divisor, kappa_rel_error * abs(h))
        out[name] = step + measurement.get(name, 0.0)
    return out


def relative(headlines: dict[str, float], errors: dict[str, float]) -> float:
    """Largest relative error over the headlines (0 when there is none)."""
    rel = [errors[k] / abs(v) if v else math.inf for k, v in headlines.items()]
    return max(rel, default=0.0)


def _hint(time_cfg: dict[str, Any], rel_error: float, tolerance: float) -> str:
    method = time_cfg["integrator"]
    if INTEGRATORS[method].adaptive:
        # rk23's error is about proportional to rtol: aim at half the tolerance
        f = 0.5 * tolerance / rel_error if math.isfinite(rel_error) else 0.01
        return f"tighten time.rtol to about {time_cfg['rtol'] * f:.2g} (and time.atol)"
    order = INTEGRATORS[method].order
    f = (0.5 * tolerance / rel_error) ** (1.0 / order) if math.isfinite(rel_error) else 0.1
    return f"reduce time.dt to about {time_cfg['dt'] * f:.2g} or use rk23"


def headline_verdict(
    rel_error: float,
    tolerance: float,
    time_cfg: dict[str, Any],
    comp: Companion,
    regimes: tuple[str, str],
    companion_status: str,
) -> tuple[str, str] | None:
    """``("inaccurate", reason)`` when the headline estimate fails, else None.

    ``regimes`` is (run's, companion's); ``companion_status`` the companion's status.
    """
    method = time_cfg["integrator"]
    if companion_status != "ok":
        return (
            "inaccurate",
            f"the companion run ({comp.label}) that estimates the time-step error ended with "
            f"status {companion_status}: the error is unknown; "
            + _hint(time_cfg, math.inf, tolerance),
        )
    if regimes[0] != regimes[1]:
        return (
            "inaccurate",
            f"the outcome depends on the time step: regime {regimes[0]} here, {regimes[1]} "
            f"with {comp.label}; " + _hint(time_cfg, math.inf, tolerance),
        )
    if rel_error <= tolerance:
        return None
    return (
        "inaccurate",
        f"estimated relative error of the headline {rel_error:.2g} exceeds time.tolerance "
        f"{tolerance:g} ({method}, compared with {comp.label}): "
        + _hint(time_cfg, rel_error, tolerance),
    )


def kappa_verdict(
    rel_error: float, tolerance: float, time_cfg: dict[str, Any]
) -> tuple[str, str] | None:
    """``("inaccurate", reason)`` when the natural curvature's own estimate exceeds
    ``tolerance`` (:mod:`rodsim.timeloop`), else None."""
    if not math.isfinite(rel_error):
        return "inaccurate", "the time-step error estimate of kappa0 is not finite"
    if rel_error <= tolerance:
        return None
    method = time_cfg["integrator"]
    return (
        "inaccurate",
        f"estimated relative time-step error of kappa0 {rel_error:.2g} exceeds "
        f"time.tolerance {tolerance:g} ({method}, dt={time_cfg['dt']:g}): "
        + _hint(time_cfg, rel_error, tolerance),
    )
