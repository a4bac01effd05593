"""What a notebook shows of rodsim's results: the HTML of :class:`rodsim.Run`,
:class:`rodsim.Sweep` and :class:`rodsim.SteadyBranch` (their ``_repr_html_``), a headline
table with the errors of each headline, and a figure shown once (:func:`show_once`).

Numbers are printed as the command line prints them (:func:`rodsim.stepping.accuracy.format_value`:
a value to the resolution of its own error).  No numerics here.
"""

from __future__ import annotations

import html
import io
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from rodsim.stepping.accuracy import HEADLINE_LABELS, format_error, format_value

__all__ = ["MAX_ROWS", "branch_html", "run_html", "show_once", "sweep_html"]

MAX_ROWS = 20
"""The most rows of a sweep's table a notebook shows (the rest: ``sweep.results``)."""

_STYLE = "border-collapse:collapse;font-size:90%"
_CELL = "padding:2px 8px;border-bottom:1px solid #ddd;text-align:right"


def _finite(x: Any) -> bool:
    try:
        return math.isfinite(float(x)) and not isinstance(x, bool)
    except (TypeError, ValueError):
        return False


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    th = "".join(f"<th style='{_CELL}'>{html.escape(str(h))}</th>" for h in head)
    body = "".join(
        "<tr>" + "".join(f"<td style='{_CELL}'>{html.escape(str(c))}</td>" for c in r) + "</tr>"
        for r in rows
    )
    return f"<table style='{_STYLE}'><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def _headline_rows(summary: Mapping[str, Any], names: Sequence[str]) -> list[list[str]]:
    """``[label, value, error, relative, time step, mesh, unit]`` per headline with a value."""
    rows = []
    for k in names:
        x = summary.get(k)
        if not _finite(x):
            continue
        label, unit, err_col = HEADLINE_LABELS.get(k, (k, "", f"{k}_error"))
        err = summary.get(err_col, math.nan)
        rel = f"{100 * float(err) / abs(float(x)):.2g}%" if _finite(err) and float(x) else "-"
        parts = [summary.get(f"{k}_time_error"), summary.get(f"{k}_mesh_error")]
        rows.append(
            [label, format_value(float(x), float(err) if _finite(err) else math.nan),
             format_error(float(err), float(x)) if _finite(err) else "-", rel,
             *(format_error(float(p), float(x)) if _finite(p) else "-" for p in parts), unit]
        )  # fmt: skip
    return rows


HEADLINE_HEAD = ("headline", "value", "error", "relative", "of which time step", "mesh", "unit")


def run_html(scene: str, summary: Mapping[str, Any], names: Sequence[str], path: Any) -> str:
    """A run: its status and regime, its headlines with their errors, why it is not ok."""
    status, regime = summary.get("status", "?"), summary.get("regime", "")
    title = f"<b>rodsim.Run</b> {html.escape(scene)}: status <b>{html.escape(str(status))}</b>"
    if isinstance(regime, str) and regime not in ("", "-"):
        title += f", regime {html.escape(regime)}"
    if _finite(summary.get("n_snaps")) and scene != "ring":
        n = int(summary["n_snaps"])
        title += f", {n} snap{'' if n == 1 else 's'}"
    out = [f"<p>{title}</p>"]
    rows = _headline_rows(summary, names)
    if rows:
        out.append(_table(HEADLINE_HEAD, rows))
    reason = summary.get("reason")
    if isinstance(reason, str) and reason:
        out.append(f"<p style='font-size:90%'>{html.escape(reason)}</p>")
    if path is not None:
        out.append(f"<p style='font-size:80%;color:#666'>{html.escape(str(path))}</p>")
    return "".join(out)


def sweep_html(title: str, rows: Sequence[Mapping[str, Any]], keys: Sequence[str], path) -> str:
    """A sweep: its tally, and per run its swept values, status, regime and headlines."""
    heads = [k for k in HEADLINE_LABELS if any(_finite(r.get(k)) for r in rows)]
    head = ["run", *keys, "status", "regime", *(HEADLINE_LABELS[k][0] for k in heads)]
    table = []
    for r in rows[:MAX_ROWS]:
        cells = [r.get("run_id", ""), *(_plain(r.get(k)) for k in keys)]
        cells += [r.get("run_status", r.get("status", "")), r.get("regime", "")]
        for k in heads:
            x, err = r.get(k), r.get(HEADLINE_LABELS[k][2], math.nan)
            e = float(err) if _finite(err) else math.nan
            cells.append(
                "-"
                if not _finite(x)
                else format_value(float(x), e)
                + (f" ± {format_error(e, float(x))}" if _finite(err) else "")
            )
        table.append(cells)
    more = len(rows) - MAX_ROWS
    note = f"<p style='font-size:80%'>... {more} more runs: sweep.results</p>" if more > 0 else ""
    where = f"<p style='font-size:80%;color:#666'>{html.escape(str(path))}</p>"
    return f"<p><b>rodsim.Sweep</b> {html.escape(title)}</p>" + _table(head, table) + note + where


def _plain(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return "" if v is None else str(v)


def branch_html(title: str, runs: Sequence[Mapping[str, Any]]) -> str:
    """A branch of steady waves: per theta_I asked for, the velocity with its error."""
    rows = []
    for s in runs:
        v, err = s.get("steady_velocity"), s.get("steady_velocity_error", math.nan)
        e = float(err) if _finite(err) else math.nan
        rows.append(
            [_plain(s.get("theta_I")), s.get("status", ""), s.get("regime", ""),
             format_value(float(v), e) if _finite(v) else "-",
             format_error(e, float(v)) if _finite(v) and _finite(err) else "-"]
        )  # fmt: skip
    head = ("theta_I", "status", "regime", "velocity (L/tau)", "error")
    return f"<p><b>rodsim.SteadyBranch</b> {html.escape(title)}</p>" + _table(head, rows)


def show_once(fig: Any) -> None:
    """A figure's ``_ipython_display_``: nothing while pyplot still holds it (the notebook
    shows pyplot's figures at the end of the cell; showing the returned figure too drew it
    twice), else its PNG."""
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None and getattr(fig, "number", None) in plt.get_fignums():
        return
    from IPython.display import Image, display  # a notebook's own: only called from one

    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    display(Image(buf.getvalue()))
