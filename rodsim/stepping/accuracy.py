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
  adaptive ``rk23``, whose error goes as ``rtol^0.7`` (:data:`ADAPTIVE_ORDER`), so that
  ``D = 10^0.7 - 1 = 4.0``. The companion costs about half a run.  If it ends in another regime
  (static against periodic, rolling against tumbling) the run is ``inaccurate``: its outcome depends
  on the step.
* ``kappa_rel_error`` is the run's own a posteriori estimate of the natural curvature's
  time-step error (:mod:`rodsim.stepping.timeloop`); it is a second, independent
  estimate (within 1.5x of the beam's headline errors; it under-reads the ring's velocity,
  whose phase is neutral, which Richardson does not).
* ``m(H)`` is the headline's own measurement error: the change of the ring's velocity between
  its last two windows; the bisection width and the cycle-to-cycle spread of the beam's snap
  times.

These are the *time-step* part of the error, ``<headline>_time_error``.  Every run adds its
*mesh* part, ``<headline>_mesh_error``, from the same run on coarser meshes
(:mod:`rodsim.stepping.mesh_error`, Richardson), and ``<headline>_error`` is their sum: a run is
``ok`` only when the sum is within ``time.tolerance`` (:func:`error_verdict`), and when the
coarser meshes and the companion end in the run's regime (:func:`mesh_verdict`,
:func:`outcome_verdict`).  The steady method's errors cover Newton and its mesh
(:mod:`rodsim.bifurcation.steady_ring`).  Prescribed ``kappa0`` programs have no time-step error.

:func:`format_headline` and :func:`format_value` print a headline with its error, in its
units; :func:`status_note` says why a run has no headline.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rodsim.core.status import BeamRegime, RingRegime
from rodsim.stepping.mesh_error import nodes_for
from rodsim.stepping.steppers import STEPPERS as INTEGRATORS

__all__ = [
    "HEADLINE_LABELS",
    "NO_HEADLINE_REGIMES",
    "ROUND_OFF",
    "Companion",
    "companion",
    "format_error",
    "format_headline",
    "format_value",
    "error_verdict",
    "headline_errors",
    "judged_by",
    "mesh_verdict",
    "outcome_verdict",
    "kappa_verdict",
    "status_note",
]

ADAPTIVE_FACTOR = 10.0
"""The adaptive companion loosens ``rtol`` and ``atol`` by this factor."""

ADAPTIVE_ORDER = 0.7
"""The global error of rk23 goes as ``rtol^0.7`` on these problems, not as ``rtol``: the
default beam's period falls 5.0 times from rtol 1e-6 to 1e-7 and 6.2 times from 1e-7 to 1e-8
(N = 41, against rtol 1e-10), so that its companion's divisor is ``10^0.7 - 1 = 4.0``, not 9."""


@dataclass(frozen=True)
class Companion:
    """The coarser twin of a run that its headline errors are estimated against."""

    overrides: dict[str, Any]  # time.* settings of the companion
    divisor: float  # D in err = |H - H_c| / D
    label: str  # e.g. "dt=0.02" (for messages)


EMBEDDED_SAFETY = 1.5
"""The embedded estimate's headline errors are its first-order differences times this: it
reads 0.82 to 1.6 of the true error in a survey of 66 headlines (theta_I 0.3 to 1.4, Lambda
-20 to 20 / L, dt 0.05 and 0.2, N = 31), the higher orders it leaves out."""

EMBEDDED = Companion({}, 1.0 / EMBEDDED_SAFETY, "embedded")
"""The run's own estimate (:mod:`rodsim.stepping.global_error`): the headlines of the exact solution
to first order in the step, ``D = 1 / EMBEDDED_SAFETY``; its label in ``error_companion``."""


def companion(time_cfg: dict[str, Any]) -> Companion:
    """The companion of a run with time settings ``time_cfg`` (the ``time`` section)."""
    method = INTEGRATORS[time_cfg["integrator"]]
    if method.adaptive:
        f = ADAPTIVE_FACTOR
        rtol, atol = time_cfg["rtol"] * f, time_cfg["atol"] * f
        label = f"rtol={rtol:g}, atol={atol:g}"
        return Companion({"rtol": rtol, "atol": atol}, f**ADAPTIVE_ORDER - 1.0, label)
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

    A headline the companion lacks gets ``inf`` (no estimate: not accurate).  A run that
    asked for an accuracy (``time.accuracy``) passes ``kappa_rel_error = 0``: the estimate of
    the natural curvature's field bounds its headlines from above (20 times the rk23 beam's
    at rtol 3e-7), and the companion measures the headline itself.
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


def outcome_verdict(
    time_cfg: dict[str, Any],
    comp: Companion,
    regimes: tuple[str, str],
    companion_status: str,
) -> tuple[str, str] | None:
    """``("inaccurate", reason)`` when the time companion cannot vouch for the headline: it
    failed, or it ended in another regime (the outcome depends on the step); else None.

    ``regimes`` is (run's, companion's); ``companion_status`` the companion's status.
    """
    tol = time_cfg["tolerance"]
    if companion_status != "ok":
        return (
            "inaccurate",
            f"the companion run ({comp.label}) that estimates the time-step error ended with "
            f"status {companion_status}: the error is unknown; " + _hint(time_cfg, math.inf, tol),
        )
    if regimes[0] != regimes[1]:
        return (
            "inaccurate",
            f"the outcome depends on the time step: regime {regimes[0]} here, {regimes[1]} "
            f"with {comp.label}; " + _hint(time_cfg, math.inf, tol),
        )
    return None


def mesh_verdict(
    summary: Mapping[str, Any], coarse: Mapping[int, Mapping[str, Any]], nodes: int
) -> tuple[str, str] | None:
    """``("inaccurate", reason)`` when a coarser mesh cannot vouch for the headline: its run
    failed, or ended in another regime (the outcome depends on the mesh); else None."""
    finer = f"raise rod.nodes (to about {2 * nodes - 1})"
    for n, other in coarse.items():
        # a coarser run that measured its headline, if not to its own criterion, still
        # estimates the error (its measurement error is added to its difference)
        if other.get("status") not in ("ok", "inaccurate", "incomplete"):
            return (
                "inaccurate",
                f"the same run on the coarser mesh rod.nodes={n}, which estimates the mesh "
                f"error, ended with status {other.get('status')}: the mesh error is unknown; "
                + finer,
            )
        if str(other.get("regime")) != str(summary.get("regime")):
            return (
                "inaccurate",
                f"the outcome depends on the mesh: regime {summary.get('regime')} at "
                f"rod.nodes={nodes}, {other.get('regime')} at rod.nodes={n}; " + finer,
            )
    return None


def error_verdict(
    cfg: dict[str, Any],
    headlines: dict[str, float],
    time_errors: dict[str, float],
    mesh_errors: dict[str, float],
    tolerance: float,
) -> tuple[str, str]:
    """``("inaccurate", reason)`` for a headline whose total error exceeds ``tolerance``: the
    estimate, its parts and what to change (the step, the mesh, or both)."""
    rel_t, rel_m = relative(headlines, time_errors), relative(headlines, mesh_errors)
    total = relative(headlines, {k: time_errors[k] + mesh_errors[k] for k in headlines})
    hints = {
        _hint(cfg["time"], rel_t, tolerance): rel_t,
        f"raise rod.nodes to about {nodes_for(int(cfg['rod']['nodes']), rel_m, 0.5 * tolerance)}": (
            rel_m
        ),
    }
    what = [h for h, rel in hints.items() if not rel <= 0.5 * tolerance]
    # both parts within half the tolerance, the sum not: the larger one
    what = what or [max(hints, key=hints.get)]
    key, _ = judged_by(cfg["time"])
    asked = key == "time.accuracy"
    return (
        "inaccurate",
        f"estimated relative error of the headline {total:.2g} (time step {rel_t:.2g}, mesh "
        f"{rel_m:.2g}) exceeds {key} {tolerance:g}: "
        + "; ".join(what)
        + ("" if asked else " (or set time.accuracy, rodsim run --accuracy, which chooses them)"),
    )


def judged_by(time_cfg: dict[str, Any]) -> tuple[str, float]:
    """``(key, value)`` a run's headline error is judged by: ``time.accuracy`` when it asked
    for one, else ``time.tolerance``."""
    if time_cfg["accuracy"] > 0:
        return "time.accuracy", float(time_cfg["accuracy"])
    return "time.tolerance", float(time_cfg["tolerance"])


def kappa_verdict(
    rel_error: float, tolerance: float, time_cfg: dict[str, Any]
) -> tuple[str, str] | None:
    """``("inaccurate", reason)`` when the natural curvature's own estimate exceeds
    ``tolerance`` (:mod:`rodsim.stepping.timeloop`), else None."""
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


# ----------------------------------------------------------------------------- printing

NO_HEADLINE_REGIMES = (
    BeamRegime.OTHER.value,
    RingRegime.TUMBLING.value,
    RingRegime.NOT_STEADY.value,
    RingRegime.NO_WAVE.value,
    RingRegime.UNSTABLE_WAVE.value,
    RingRegime.NONE.value,
)
"""Regimes of an ``ok`` run that carry no headline value: the reason is always shown."""

HEADLINE_LABELS: dict[str, tuple[str, str, str]] = {
    "first_snap_time": ("first snap", "tau", "first_snap_time_error"),
    "period": ("period", "tau", "period_error"),
    "snap_interval": ("snap interval", "tau", "snap_interval_error"),
    "steady_velocity": ("velocity", "L/tau", "steady_velocity_error"),
    "onset_intensity": ("onset Lambda", "1/L", "onset_error"),
    "mid_height": ("mid-height", "L", "mid_height_error"),
}
"""Each headline column: its label, its unit and the column of its absolute error."""

ROUND_OFF = 1e-12
"""The resolution of a printed number: ``ROUND_OFF * max(|x|, 1)`` in the config's units
(tau, L, 1/L, whose natural scale is 1).  About 5000 units of round-off of a double: the
headlines come out of solves converged to ``1e-10`` to ``1e-12``, so that nothing below
this is a digit of the answer.  A number below it prints as ``0``."""

MAX_DIGITS = 7
"""The most significant digits a value is printed with, however small its error."""


def _finite(x: Any) -> bool:
    """A finite real number (numpy's too, as read from a table); not a bool, NA or text."""
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)


def format_value(x: float, error: float = math.nan) -> str:
    """``x`` printed to the resolution of its absolute ``error``.

    The value is rounded at the place of the second significant digit of ``r = max(error,
    ROUND_OFF max(|x|, 1))`` (the convention of the GUM, JCGM 100:2008, 7.2.6: an error to two
    significant digits, the value to the same place), to at most :data:`MAX_DIGITS`
    significant digits; a value that rounds to zero there, i.e. ``|x| < r / 20`` about, prints
    ``0``.  Without an error (NaN or inf) the value has six significant digits, and below
    :data:`ROUND_OFF` it prints ``0``.  ``-`` when ``x`` is not finite.

    >>> format_value(1.0214147, 0.0026), format_value(3e-13, 1e-5), format_value(2.5e-16)
    ('1.0214', '0', '0')
    """
    if not _finite(x):
        return "-"
    floor = ROUND_OFF * max(abs(x), 1.0)
    if not (_finite(error) and error >= 0):
        return "0" if abs(x) < floor else f"{x:.6g}"
    place = math.floor(math.log10(max(error, floor))) - 1  # the error's second digit
    if abs(x) < 0.5 * 10.0**place:
        return "0"
    top = math.floor(math.log10(abs(x)))  # the value's first digit
    place = max(place, top - MAX_DIGITS + 1)
    if -3 <= top < 6:
        return f"{x:.{max(0, -place)}f}"
    return f"{x:.{top - place}e}"


def format_error(error: float, value: float = math.nan) -> str:
    """An absolute error to two significant digits; ``0`` below :data:`ROUND_OFF` ``max(|value|,
    1)`` (round-off, not an error of the answer), ``-`` when it is not finite (no
    estimate)."""
    if not (_finite(error) and error >= 0):
        return "-"
    scale = max(abs(value), 1.0) if _finite(value) else 1.0
    return "0" if error < ROUND_OFF * scale else f"{error:.2g}"


def unit_text(unit: str, length_unit: str = "L") -> str:
    """A unit written with the config's unit of length: ``L/tau`` as ``len/tau`` when
    ``rod.length`` is not 1 (:mod:`rodsim.core.conventions`: lengths are in the unit
    ``rod.length`` is given in, which is ``L`` itself only when it is 1)."""
    return unit.replace("L", length_unit)


def length_unit(length: float) -> str:
    """``L`` when the strip's length is the unit of length (``rod.length`` 1), else ``len``."""
    return "L" if float(length) == 1.0 else "len"


def _one_headline(summary: Mapping[str, Any], name: str, length: str = "L") -> str | None:
    """``first snap 1.0214 tau (error 0.0026 tau, relative 0.26%)``, or None if there is no
    value; the steady wave's mesh part is named (``steady_velocity_mesh_error``).  A value
    within its error of zero (a resting ring's velocity) says so, not its relative error."""
    label, unit, err_col = HEADLINE_LABELS[name]
    unit = unit_text(unit, length)
    x, err = summary.get(name), summary.get(err_col, math.nan)
    if not _finite(x):
        return None
    text = f"{label} {format_value(x, err)} {unit}"
    if not (_finite(err) and err >= 0):
        return text
    shown = format_error(err, x)
    detail = [f"error {shown} {unit}"]
    if format_value(x, err) != "0" and err < abs(x):
        rel = 0.0 if shown == "0" else err / abs(x)
        detail.append(f"relative {100 * rel:.2g}%")
    elif shown != "0":
        detail.append("zero within its error")
    mesh = summary.get(f"{name}_mesh_error")
    if _finite(mesh):
        detail.append(f"of which mesh {format_error(mesh, x)} {unit}")
    return f"{text} ({', '.join(detail)})"


def _end_of_rolling(summary: Mapping[str, Any]) -> str | None:
    """``rolling ends at theta_I = 0.9312 (error 2.1e-04)``: the steady ring's end of
    rolling along theta_I, where its branch found it."""
    end = summary.get("end_theta_I")
    if not _finite(end):
        return None
    err = summary.get("end_theta_I_error", math.nan)
    text = f"rolling ends at theta_I = {format_value(end, err)}"
    if _finite(err) and err >= 0:
        text += f" (error {format_error(err, end)})"
    return text


def _kappa_text(summary: Mapping[str, Any]) -> str | None:
    """The natural curvature's own time-step estimate, for a run without a headline error."""
    rel = summary.get("kappa_rel_error")
    if not _finite(rel) or summary.get("status") not in ("ok", "inaccurate"):
        return None
    pct = "0" if rel < ROUND_OFF else f"{100 * rel:.2g}"
    return f"kappa0 time-step error {pct}% of max |kappa0|"


def format_headline(summary: Mapping[str, Any], scene: str | None = None, length: str = "L") -> str:
    """What a run found and how well, in its units: one phrase per headline with its error.

    ``first snap 1.0214 tau (error 0.0026 tau, relative 0.26%)``, ``velocity 0.0329140 L/tau
    (error 2.2e-05 L/tau, relative 0.067%, of which mesh 2.2e-05 L/tau)``.  The errors are the
    summary's absolute estimates (``<headline>_error``, :func:`headline_errors`; the steady
    wave's Newton and mesh errors, :mod:`rodsim.bifurcation.steady_ring`), the relative error their
    ratio to the value.  A beam gives its snap count first; a run with no headline error gives the
    natural curvature's relative time-step estimate (``kappa_rel_error``) instead; the static
    beam (``time.t_end: 0``) its mid-height beside the continuum elastica's.  Numbers are
    rounded by :func:`format_value` and :func:`format_error`.

    Parameters
    ----------
    summary : mapping
        A ``summary.csv`` or ``results.csv`` row.
    scene : {"clamped", "ring"}, optional
        Inferred from the columns when omitted.
    length : str
        The unit of length the units are written in (:func:`length_unit`).
    """
    scene = scene or str(summary.get("scene", ""))
    parts = []
    mid = summary.get("mid_height")
    if _finite(mid) and not _finite(summary.get("n_snaps")):  # the static beam
        exact = summary.get("exact_mid_height")
        text = _one_headline(summary, "mid_height", length)
        text = text or f"mid-height {format_value(mid)} {length}"
        if _finite(exact):
            text += f" (continuum elastica {format_value(exact)} {length})"
        return text
    if _finite(summary.get("n_snaps")) and scene != "ring":
        n = int(summary["n_snaps"])
        spread = summary.get("n_snaps_error")
        sure = f" (+-{int(spread)})" if _finite(spread) and spread > 0 else ""
        parts.append(f"{n} snap{'' if n == 1 else 's'}{sure}")
    heads = [
        _one_headline(summary, k, length)
        for k in HEADLINE_LABELS
        if k in summary and k != "mid_height"
    ]
    parts += [h for h in heads if h is not None]
    end = _end_of_rolling(summary)
    parts += [end] if end else []
    errors = [summary.get(HEADLINE_LABELS[k][2]) for k in HEADLINE_LABELS if k in summary]
    if not any(_finite(e) for e in errors):
        kappa = _kappa_text(summary)
        parts += [kappa] if kappa else []
    return ", ".join(parts)


def status_note(summary: Mapping[str, Any], ok: bool | None = None) -> str | None:
    """Why a run is not ok (``status inaccurate: <reason>``), or why an ok run has no
    headline value (``regime no-wave: <reason>``, :data:`NO_HEADLINE_REGIMES`); None
    otherwise.  ``ok`` defaults to ``status == "ok"``."""
    reason = summary.get("reason")
    reason = reason if isinstance(reason, str) and reason else "(no reason given)"
    if ok is None:
        ok = summary.get("status") == "ok"
    if not ok:
        return f"status {summary.get('status', '?')}: {reason}"
    regime = summary.get("regime")
    if regime in NO_HEADLINE_REGIMES:
        return f"regime {regime}: {reason}"
    return None
