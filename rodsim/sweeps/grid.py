"""Sweep expressions: ``KEY=EXPR`` axes parsed (no ``eval``) and expanded into the runs'
overrides, with the bound on how many runs a sweep may expand to.

* ``KEY=a,b,c`` -- a list of YAML scalars;
* ``KEY=range(start,stop,step)`` -- like Python's range, floats allowed, ``stop`` excluded;
* ``KEY=linspace(a,b,n)`` -- ``n`` evenly spaced values, both ends included;
* ``KEY=geomspace(a,b,n)`` -- ``n`` values evenly spaced in ``log``, both ends included
  (``a`` and ``b`` of one sign, not 0).

The Cartesian product of all axes is expanded in a stable order (first axis slowest); keys
named with ``zip`` are zipped together (equal lengths) and count as one axis.
:data:`MAX_RUNS` bounds what a sweep may expand to, counted before anything is built.

Apart from :mod:`rodsim.sweeps.executors` (which runs the points) so that what parses a sweep, and
the API that names its errors, load no process pool: a single run does not need one.
"""

from __future__ import annotations

import itertools
import math
import re
from typing import Any

import yaml

from rodsim.core import safeyaml

__all__ = ["MAX_RUNS", "SweepError", "expand", "expand_axes", "parse_axis"]

MAX_RUNS = 10_000
"""Default cap on the number of runs one sweep may expand to (``--max-runs``)."""

_RANGE = re.compile(r"^\s*(range|linspace|geomspace)\s*\((.*)\)\s*$")


class SweepError(ValueError):
    """A malformed sweep expression or option (message names the key)."""


def _number(key: str, text: str) -> float:
    try:
        v = float(text.strip())
    except ValueError:
        raise SweepError(f"{key}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise SweepError(f"{key}: {text.strip()!r} must be finite")
    return v


def _too_many(key: str, n: float, limit: int) -> SweepError:
    return SweepError(
        f"{key}: expands to {n:.6g} values, more than the sweep limit of {limit} runs "
        "(raise it with --max-runs)"
    )


def _spaced(key: str, kind: str, args: list[str], expr: str, limit: int) -> list[float]:
    """The values of ``linspace(a, b, n)`` or ``geomspace(a, b, n)``."""
    if len(args) != 3:
        raise SweepError(f"{key}: {kind} takes (start, stop, n), got {expr!r}")
    a, b, n = _number(key, args[0]), _number(key, args[1]), _number(key, args[2])
    if n < 1 or not float(n).is_integer():
        raise SweepError(f"{key}: {kind} n must be a positive integer, got {args[2]!r}")
    n = int(n)
    if n > limit:
        raise _too_many(key, n, limit)
    if kind == "geomspace":
        if a == 0 or b == 0 or (a < 0) != (b < 0):
            raise SweepError(f"{key}: geomspace needs start and stop of one sign, not 0")
        r = b / a
        return [a * r ** (i / (n - 1)) for i in range(n - 1)] + [b] if n > 1 else [a]
    return [a + (b - a) * i / (n - 1) for i in range(n)] if n > 1 else [a]


def parse_axis(item: str, limit: int = MAX_RUNS) -> tuple[str, list[Any]]:
    """Parse ``KEY=EXPR`` into ``(key, values)``; raises :class:`SweepError`.

    ``limit``: an axis longer than this is refused before its values are built.
    """
    if "=" not in item:
        raise SweepError(f"{item}: a sweep axis must look like KEY=a,b,c or KEY=range(...)")
    key, expr = (s.strip() for s in item.split("=", 1))
    if not key:
        raise SweepError(f"{item}: missing key")
    m = _RANGE.match(expr)
    if m:
        kind, args = m.group(1), [a for a in m.group(2).split(",")]
        if kind == "range":
            if len(args) not in (2, 3):
                raise SweepError(f"{key}: range takes (start, stop[, step]), got {expr!r}")
            start, stop = _number(key, args[0]), _number(key, args[1])
            step = _number(key, args[2]) if len(args) == 3 else 1.0
            if step == 0:
                raise SweepError(f"{key}: range step must not be 0")
            count = (stop - start) / step - 1e-12  # may overflow to inf: checked before ceil
            if not count <= limit:
                raise _too_many(key, count, limit)
            n = max(0, math.ceil(count))
            vals = [start + i * step for i in range(n)]
            if all(float(v).is_integer() for v in [start, step]):
                vals = [int(round(v)) for v in vals]
        else:
            vals = _spaced(key, kind, args, expr, limit)
        if not vals:
            raise SweepError(f"{key}: {expr!r} expands to no values")
        return key, vals
    if "(" in expr or ")" in expr:
        raise SweepError(
            f"{key}: cannot parse {expr!r} (use a,b,c, range(...), linspace(...) or geomspace(...))"
        )
    parts = [p.strip() for p in expr.split(",")]
    if len(parts) > limit:
        raise _too_many(key, len(parts), limit)
    if any(p == "" for p in parts):
        raise SweepError(f"{key}: empty value in {expr!r}")
    vals = []
    for p in parts:
        try:
            vals.append(safeyaml.load(p))
        except safeyaml.SexagesimalError as exc:
            raise SweepError(f"{key}: {exc}") from None
        except (yaml.YAMLError, safeyaml.YamlInputError):
            vals.append(p)
    return key, vals


def expand(
    axes: list[str], zip_keys: list[str] | None = None, max_runs: int = MAX_RUNS
) -> tuple[list[str], list[dict]]:
    """Expand ``KEY=EXPR`` axes into a stable list of override dicts; returns
    ``(keys, points)`` (see :func:`expand_axes`)."""
    return expand_axes([parse_axis(a, max_runs) for a in axes], zip_keys, max_runs)


def expand_axes(
    parsed: list[tuple[str, list]], zip_keys: list[str] | None = None, max_runs: int = MAX_RUNS
) -> tuple[list[str], list[dict]]:
    """Expand ``[(key, values), ...]`` into a stable list of override dicts; returns
    ``(keys, points)``: the product of the axes, the ``zip_keys`` advancing together.

    Raises :class:`SweepError` when the product would exceed ``max_runs`` (checked on the axis
    lengths, before any point is built).
    """
    keys = [k for k, _ in parsed]
    if len(set(keys)) != len(keys):
        raise SweepError(
            "a key is swept twice: " + ", ".join(sorted(k for k in keys if keys.count(k) > 1))
        )
    values = dict(parsed)
    zip_keys = zip_keys or []
    for k in zip_keys:
        if k not in values:
            raise SweepError(f"--zip {k}: not a swept key")
    groups: list[list[str]] = []
    if zip_keys:
        lens = {len(values[k]) for k in zip_keys}
        if len(lens) != 1:
            raise SweepError(
                "--zip keys must have equal lengths: "
                + ", ".join(f"{k}={len(values[k])}" for k in zip_keys)
            )
    placed_zip = False
    for k in keys:
        if k in zip_keys:
            if not placed_zip:
                groups.append(list(zip_keys))
                placed_zip = True
        else:
            groups.append([k])
    total = math.prod(len(values[g[0]]) for g in groups)
    if total > max_runs:
        raise SweepError(
            f"the sweep expands to {total} runs, more than the limit of {max_runs} "
            "(raise it with --max-runs)"
        )
    choices = []
    for g in groups:
        choices.append(
            [dict(zip(g, row, strict=True)) for row in zip(*(values[k] for k in g), strict=True)]
        )
    points = []
    for combo in itertools.product(*choices):
        d: dict = {}
        for part in combo:
            d.update(part)
        points.append(d)
    return keys, points
