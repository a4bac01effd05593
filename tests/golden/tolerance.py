"""How well each golden quantity is determined, and so how closely two runs must agree.

A golden table records one CPU, one BLAS kernel and one code-generation target.  Another
machine changes the last bits of every floating-point operation; what that moves a quantity
by depends on how the quantity is determined, not on the CPU.  Each column is compared to a
tolerance that follows from that (:func:`tolerance`):

* **exact**: statuses, regimes, reasons, modes, directions, snap and cycle counts.  Round-off
  cannot change them without changing the behaviour.
* **counters** (``solves``, ``newton_iterations``): 5% (at least 3).  The last Newton
  iteration stops at a residual threshold, and rk23 accepts a step at an error threshold:
  round-off can add or save one of either.
* **event times** (a snap's ``t``, ``first_snap_time``, ``period``, ``period_std``,
  ``t_stop``): 3 ``clamped.snap_xtol``.  A snap is located by bisection to a bracket of width
  ``snap_xtol``; a round-off change may flip one bisection decision and move the time by up to
  that width, and each later snap starts from a state moved as much.
* **the lowest eigenvalue before a snap**: within a factor of two (same sign).  It is taken at
  the bracket's left end, where it goes like ``sqrt(t* - t)`` with ``t* - t < snap_xtol``: it
  is determined only to its own size.
* **error estimates** (``*_error``, ``kappa_rel_error``, ``window_change``,
  ``window_scatter``): 10% of their value.  An estimate is a difference of two runs, which
  cancels most digits.
* **everything else**: 1e-6 of the column's scale (its largest magnitude), plus 1e-9 absolute.
  Measured round-off differences between BLAS kernels (``OPENBLAS_CORETYPE``) and numba
  targets (``NUMBA_CPU_NAME=generic``) are below 1e-10 of scale; a change of the model at the
  1e-6 level fails (``tests/test_golden.py::test_a_small_change_of_the_model_fails``).
* **adaptive runs** (``time.integrator: rk23``): the accepted steps depend on round-off, so the
  timeseries is compared on the golden's own times by linear interpolation, to 100 ``rtol`` of
  scale plus the interpolation error, and headlines to 10% of their stated error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

COUNTERS = {"solves", "newton_iterations", "jacobian_products"}
EVENT_TIMES = {"first_snap_time", "period", "period_std", "t_stop"}
FOLD_EIGENVALUES = {"lowest_eigenvalue_before"}
ESTIMATES = {"kappa_error", "kappa_rel_error", "headline_rel_error", "window_change"}
ESTIMATES |= {"window_scatter"}
HEADLINE_OF = {"first_snap_time": "first_snap_time_error", "period": "period_error"}
HEADLINE_OF["steady_velocity"] = "steady_velocity_error"
GRID_TIMES = {"time_to_steady"}
"""Times read off the step grid (the first step end after which...)."""
PERIODIC = {"contact_s": "rod.length"}
"""Columns that are coordinates on a circle, and their period."""
RTOL, ATOL = 1e-6, 1e-9
COUNTER_RTOL = 0.05
ESTIMATE_RTOL = 0.1
HEADLINE_FRACTION = 0.1


@dataclass(frozen=True)
class Run:
    """What the tolerances need of a case's resolved config and its golden summary."""

    xtol: float
    adaptive: bool
    rtol: float
    dt: float
    length: float
    summary: dict[str, Any]

    @classmethod
    def of(cls, cfg: dict[str, Any], golden_summary: dict[str, Any]) -> Run:
        return cls(
            xtol=float(cfg["clamped"]["snap_xtol"]),
            adaptive=cfg["time"]["integrator"] == "rk23",
            rtol=float(cfg["time"]["rtol"]),
            dt=float(cfg["time"]["dt"]),
            length=float(cfg["rod"]["length"]),
            summary=golden_summary,
        )


def _exact(col: str, new: pd.Series, old: pd.Series) -> bool:
    """Compared exactly: text and booleans, and whole numbers that are not counters."""
    kinds = {new.dtype.kind, old.dtype.kind}
    return not kinds <= set("fi") or (kinds <= set("iu") and col not in COUNTERS)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float, np.number)) and isinstance(b, (int, float, np.number)):
        return a == b or (math.isnan(float(a)) and math.isnan(float(b)))
    return str(a) == str(b)


def tolerance(run: Run, table: str, col: str, scale: float) -> tuple[str, float]:
    """``(kind, tol)`` of a float column: ``kind`` is ``abs`` (|new - old| <= tol),
    ``factor2`` (same sign, within a factor of two, ``tol`` absolute slack), ``counter``
    (relative ``tol``) or ``estimate`` (relative ``tol`` of the value, see the module
    docstring)."""
    if col in COUNTERS:
        return "counter", COUNTER_RTOL
    if col in FOLD_EIGENVALUES:
        return "factor2", 1e-9
    if col.endswith("_error") or col in ESTIMATES:
        return "estimate", ESTIMATE_RTOL
    if run.adaptive and col in HEADLINE_OF:
        err = float(run.summary.get(HEADLINE_OF[col], math.nan))
        if math.isfinite(err):
            return "abs", HEADLINE_FRACTION * err + ATOL
    if run.adaptive and (col in GRID_TIMES or (table == "events" and col == "t")):
        return "abs", 2 * run.dt + ATOL
    if (table == "events" and col == "t") or col in EVENT_TIMES:
        return "abs", 3 * run.xtol
    return "abs", RTOL * scale + ATOL


def _close(kind: str, tol: float, new: float, old: float, period: float | None) -> bool:
    if math.isnan(old) or math.isnan(new):
        return math.isnan(old) and math.isnan(new)
    if math.isinf(old) or math.isinf(new):
        return new == old
    d = abs(new - old)
    if period:
        d = min(d % period, period - d % period)
    if kind == "abs":
        return d <= tol
    if kind == "counter":
        return d <= max(3.0, tol * abs(old))
    if kind == "estimate":
        return d <= tol * max(abs(old), abs(new)) + ATOL
    if kind == "factor2":
        same = np.sign(new) == np.sign(old) or max(abs(new), abs(old)) <= tol
        return bool(same) and d <= 0.5 * max(abs(new), abs(old)) + tol
    raise AssertionError(kind)


def _scale(series: pd.Series) -> float:
    v = series.to_numpy(float)
    v = v[np.isfinite(v)]
    return float(np.max(np.abs(v))) if len(v) else 0.0


def compare_column(run: Run, table: str, col: str, new: pd.Series, old: pd.Series) -> str | None:
    """The first difference of one column beyond its tolerance (a message), or None."""
    if _exact(col, new, old):
        for i, (a, b) in enumerate(zip(new, old, strict=True)):
            if not _same(a, b):
                return f"{table}.{col}[{i}]: {a!r} != {b!r}"
        return None
    kind, tol = tolerance(run, table, col, _scale(old))
    period = run.length if col in PERIODIC else None
    for i, (a, b) in enumerate(zip(new.to_numpy(float), old.to_numpy(float), strict=True)):
        if not _close(kind, tol, float(a), float(b), period):
            return f"{table}.{col}[{i}]: {a!r} != {b!r} ({kind} tolerance {tol:.3g})"
    return None


def _on_golden_times(new: pd.DataFrame, old: pd.DataFrame) -> pd.DataFrame:
    """An adaptive run's timeseries interpolated onto the golden's times (``t``)."""
    t_new, t_old = new["t"].to_numpy(float), old["t"].to_numpy(float)
    out = {"t": t_old}
    for col in new.columns:
        if col == "t" or new[col].dtype.kind not in "fi":
            continue
        out[col] = np.interp(t_old, t_new, new[col].to_numpy(float))
    return pd.DataFrame(out)


def _interpolation_slack(old: pd.DataFrame, col: str) -> float:
    """What linear interpolation between an adaptive run's steps may err by: the largest
    change of the column over one golden step."""
    v = old[col].to_numpy(float)
    return float(np.nanmax(np.abs(np.diff(v)))) if len(v) > 1 else 0.0


def compare_adaptive_timeseries(run: Run, new: pd.DataFrame, old: pd.DataFrame) -> list[str]:
    """An adaptive run's timeseries against the golden one, on the golden's times."""
    if abs(new["t"].iloc[-1] - old["t"].iloc[-1]) > 1e-9 * max(1.0, abs(old["t"].iloc[-1])):
        return [f"timeseries: ends at t={new['t'].iloc[-1]!r}, golden {old['t'].iloc[-1]!r}"]
    interp = _on_golden_times(new, old)
    bad = []
    for col in old.columns:
        if col == "t" or col not in interp or col in PERIODIC or col == "velocity":
            continue  # the contact wraps round; velocity is a difference quotient of steps
        tol = 100 * run.rtol * _scale(old[col]) + _interpolation_slack(old, col) + ATOL
        d = np.abs(interp[col].to_numpy(float) - old[col].to_numpy(float))
        if np.nanmax(d) > tol:
            i = int(np.nanargmax(d))
            bad.append(
                f"timeseries.{col} at t={old['t'].iloc[i]:.6g}: off by {d[i]:.3g} > {tol:.3g}"
            )
    return bad


def compare_tables(
    run: Run, table: str, new: pd.DataFrame, old: pd.DataFrame, skip: set[str], added: set[str]
) -> list[str]:
    """The differences of one table beyond the tolerances (a list of messages).

    ``skip``: columns not compared (moved, with a reason); ``added``: columns the golden
    may lack."""
    extra = [c for c in new.columns if c not in old.columns]
    bad = [f"{table}: new columns {extra}"] if set(extra) - added else []
    if [c for c in new.columns if c in old.columns] != list(old.columns):
        return bad + [f"{table}: columns {list(new.columns)} != {list(old.columns)}"]
    if table == "timeseries" and run.adaptive and len(old):
        return bad + compare_adaptive_timeseries(run, new, old)
    if len(new) != len(old):
        return bad + [f"{table}: {len(new)} rows, golden {len(old)}"]
    for col in old.columns:
        if col in skip:
            continue
        msg = compare_column(run, table, col, new[col], old[col])
        if msg:
            bad.append(msg)
    return bad
