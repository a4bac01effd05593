"""A config checked against its rules (:mod:`rodsim.runs.config_rules`): :func:`validate` coerces
each value to its type (numbers written ``1e-3`` or ``pi/2``, booleans only where one is
expected) and lists every problem, each naming the dotted key, the value and the rule: unknown
keys (with a "did you mean"), values out of range, settings that contradict each other, a run
beyond the step or memory budget.
"""

from __future__ import annotations

import copy
import difflib
import math
import numbers
import re
from fractions import Fraction
from typing import Any

import numpy as np

from rodsim import scenes  # noqa: F401 - importing the scenes registers them
from rodsim.core.registry import (
    Rule,
)
from rodsim.mechanics.prescribed import Table, TableError
from rodsim.runs.config_rules import (
    ACCURACY_FLOOR,
    DEFAULTS,
    MAX_SHAPE_ROWS,
    MAX_STEADY_NODES,
    MEMORY_GB,
    RULES,
    SCENE_DEFAULTS,
    SHAPE_ROW_BYTES,
    ConfigError,
)

__all__ = [
    "flatten",
    "set_dotted",
    "unknown_key_problem",
    "validate",
]

_PI = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)?)\s*\*?\s*pi\s*(?:/\s*(\d+\.?\d*))?\s*$")


def _parse_number(text: str) -> float | None:
    """A number, as PyYAML may leave it in a string (``1e-3``), or a multiple of pi
    (``pi/4``, ``-0.5*pi``, ``2pi``); ``inf`` is accepted where the rule allows it."""
    t = text.strip()
    try:
        return float(t)
    except ValueError:
        pass
    m = _PI.match(t.lower())
    if not m:
        return None
    coef = m.group(1)
    c = 1.0 if coef in ("", "+") else -1.0 if coef == "-" else float(coef)
    div = float(m.group(2)) if m.group(2) else 1.0
    return c * math.pi / div if div else None  # pi/0 is no number


def set_dotted(d: dict, dotted: str, value: Any) -> str | None:
    """Set ``d[a][b]... = value`` for ``dotted = "a.b..."``; a problem string if a parent is a
    value rather than a section."""
    parts = dotted.split(".")
    for i, p in enumerate(parts[:-1]):
        if d.get(p) is None:
            d[p] = {}
        elif not isinstance(d[p], dict):
            parent = ".".join(parts[: i + 1])
            return f"{dotted}: {parent} is a value ({d[p]!r}), not a section with keys"
        d = d[p]
    d[parts[-1]] = value
    return None


def flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    """Dotted-key view of a nested mapping (``{"a": {"b": 1}} -> {"a.b": 1}``)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))  # an empty section adds nothing
        else:
            out[key] = v
    return out


def _degrees_hint(value: float, rule: Rule) -> str:
    """`` (radians: 45 degrees is pi/4 = 0.785398)`` for an angle out of range that reads as
    degrees; ``""`` otherwise."""
    if rule.unit != "rad" or not math.pi < abs(value) <= 360.0:
        return ""
    rad = math.radians(value)
    frac = Fraction(value / 180.0).limit_denominator(36)
    text = f"{rad:.6g}"
    if float(frac) * 180.0 == value and frac != 0:
        num = "" if frac.numerator == 1 else "-" if frac.numerator == -1 else f"{frac.numerator}*"
        text = f"{num}pi" + (f"/{frac.denominator}" if frac.denominator != 1 else "") + f" = {text}"
    return f" (the unit is radians: {value:g} degrees is {text})"


def _coerce(key: str, value: Any, rule: Rule, problems: list[str]) -> Any:
    def bad(msg: str) -> None:
        problems.append(f"{key}: {value!r} {msg}")

    if rule.kind in ("int", "float"):
        if isinstance(value, (bool, np.bool_)):
            bad("is a boolean, expected a number")
            return None
        if isinstance(value, str):
            value_num = _parse_number(value)
            if value_num is None:
                bad("is not a number")
                return None
        elif isinstance(value, numbers.Real):  # int, float and numpy's scalars
            try:
                value_num = float(value)
            except OverflowError:
                bad(f"is too large (limit {rule.hi:g})" if rule.hi is not None else "is too large")
                return None
        else:
            bad("is not a number")
            return None
        if math.isnan(value_num) or (math.isinf(value_num) and not rule.allow_inf):
            bad("must be a finite number")
            return None
        if rule.kind == "int":
            if value_num != int(value_num):
                bad("must be an integer")
                return None
            value_num = int(value_num)
        if rule.lo is not None and (value_num < rule.lo or (rule.lo_open and value_num == rule.lo)):
            hint = _degrees_hint(value_num, rule)
            bad(f"must be {'>' if rule.lo_open else '>='} {rule.lo:g}{hint}")
            return None
        if rule.hi is not None and (value_num > rule.hi or (rule.hi_open and value_num == rule.hi)):
            hint = _degrees_hint(value_num, rule)
            bad(f"must be {'<' if rule.hi_open else '<='} {rule.hi:g}{hint}")
            return None
        return value_num
    if rule.kind == "choice":
        if not isinstance(value, str) or value not in rule.choices:
            bad(f"must be one of {', '.join(rule.choices)}")
            return None
        return value
    if rule.kind == "str":
        if not isinstance(value, str):
            bad("must be a string")
            return None
        return value
    if rule.kind == "bool":
        if isinstance(value, bool):
            return value
        bad("must be true or false")
        return None
    raise AssertionError(rule.kind)


def _section_problems(raw: dict) -> list[str]:
    """A section (``rod``, ``light``, ...) given as something other than a mapping."""
    out = []
    for key, value in raw.items():
        if isinstance(DEFAULTS.get(key), dict) and not isinstance(value, dict):
            got = "null" if value is None else f"{value!r}"
            out.append(f"{key}: must be a mapping of keys (got {got})")
    return out


def _cross_problems(resolved: dict, bad_keys: set[str]) -> list[str]:
    """Rules that involve several keys (after the defaults are in place)."""
    problems = []
    scene, lt = resolved["scene"], resolved["light"]
    if not bad_keys & {"clamped.end_distance", "rod.length"}:
        lf, length = resolved["clamped"]["end_distance"], resolved["rod"]["length"]
        if scene == "clamped" and not lf < length:
            problems.append(
                f"clamped.end_distance: {lf!r} must be < rod.length ({length!r}) to buckle"
            )
    n = resolved["rod"]["nodes"]
    steady = scene == "ring" and resolved.get("ring", {}).get("method") == "steady"
    if steady and "rod.nodes" not in bad_keys and n > MAX_STEADY_NODES:
        problems.append(
            f"rod.nodes: {n}; the steady wave (ring.method: steady) is solved on at most "
            f"{MAX_STEADY_NODES} nodes (its Newton systems are dense, memory O(N^2), and take "
            "minutes there); ring.method: time takes any mesh"
        )
    if not bad_keys & {"light.t_on", "light.t_off"} and not lt["t_off"] > lt["t_on"]:
        problems.append(f"light.t_off: {lt['t_off']!r} must be > light.t_on ({lt['t_on']!r})")
    if scene == "ring" and resolved["drive"] == "light" and "light.faces" not in bad_keys:
        if lt["faces"] == "top":
            problems.append(
                "light.faces: 'top' is the ring's inner face, which the light never reaches "
                "(the ring's lit face is 'outer', its default)"
            )
        elif lt["faces"] == "both" and lt["shadowing"] == "local":
            problems.append(
                "light.faces: 'both' with local shadowing lights the inside of the ring; use "
                "'outer' (the default) or light.shadowing: raycast"
            )
    problems += _unused_drive_problems(resolved, bad_keys)
    problems += _table_problems(resolved, bad_keys)
    problems += _steady_problems(resolved, bad_keys)
    if not bad_keys & {"time.t_end", "time.dt", "time.max_steps", "output.shape_every"}:
        problems += _budget_problems(resolved)
    acc = resolved["time"]["accuracy"]
    if "time.accuracy" not in bad_keys and 0 < acc < ACCURACY_FLOOR:
        problems.append(
            f"time.accuracy: {acc!r} is below what a headline resolves, {ACCURACY_FLOOR:g} "
            "(round-off: its solves converge to 1e-10 to 1e-12); ask for 1e-10 or more"
        )
    return problems


def _unused_drive_problems(resolved: dict, bad_keys: set[str]) -> list[str]:
    """A beam with ``time.t_end: 0`` computes its static buckled state, without its drive: a
    drive that would act is refused rather than silently ignored."""
    if resolved["scene"] != "clamped" or resolved["time"]["t_end"] > 0 or "time.t_end" in bad_keys:
        return []
    lt = resolved["light"]
    if resolved["drive"] == "light" and lt["intensity"] != 0 and "light.intensity" not in bad_keys:
        what = f"light.intensity is {lt['intensity']:g}"
    elif resolved["drive"] == "prescribed":
        what = f"drive is prescribed ({resolved['prescribed']['program']})"
    else:
        return []
    return [
        f"time.t_end: 0 (the default) computes the beam's static buckled state without its "
        f"drive, but {what}: set time.t_end (e.g. time.t_end=20) for the drive to act"
    ]


def _steady_problems(resolved: dict, bad_keys: set[str]) -> list[str]:
    """What ``ring.method: steady`` models: a ring under uniform light that stays on."""
    if resolved["scene"] != "ring" or resolved["ring"]["method"] != "steady":
        return []
    lt, why = resolved["light"], "ring.method: steady"
    checks = [
        ("drive", resolved["drive"] == "light", "needs drive: light (a steady rolling wave)"),
        ("light.profile", lt["profile"] == "uniform", "needs light.profile: uniform"),
        (
            "light.shadowing",
            lt["shadowing"] == "local",
            "needs light.shadowing: local (exact for the convex ring)",
        ),
        ("light.t_off", lt["t_off"] == float("inf"), "needs the light on for ever (light.t_off)"),
    ]
    return [f"{key}: {why} {msg}" for key, ok, msg in checks if key not in bad_keys and not ok]


def _table_problems(resolved: dict, bad_keys: set[str]) -> list[str]:
    pr = resolved["prescribed"]
    if resolved["drive"] != "prescribed" or pr["program"] != "table":
        return []
    if "prescribed.file" in bad_keys:
        return []
    if not pr["file"]:
        return ["prescribed.file: a table program needs a CSV file (t, s, kappa0)"]
    try:
        Table(pr["file"])
    except TableError as exc:
        return [f"prescribed.file: {exc}"]
    return []


def _budget_problems(resolved: dict) -> list[str]:
    """Refuse runs that would take for ever or fill the disk, before they start."""
    tm = resolved["time"]
    # rk23 starts at dt and takes steps of about dt (at most dt on the beam): t_end / dt
    # counts the steps of every scheme, and the loop stops at time.max_steps whatever happens
    steps = tm["t_end"] / tm["dt"]
    fixed = resolved["scene"] == "clamped" or tm["integrator"] != "rk23"
    problems = []
    if steps > tm["max_steps"]:
        about = "" if fixed else " (rk23: steps of about dt)"
        problems.append(
            f"time.dt: t_end / dt = {tm['t_end']:g} / {tm['dt']:g} = {steps:.3g} steps"
            f"{about} exceeds time.max_steps ({tm['max_steps']}): use a larger time.dt or a "
            "shorter time.t_end, or raise time.max_steps"
        )
    every = resolved["output"]["shape_every"]
    if every > 0 and tm["t_end"] > 0:
        frames = min(tm["t_end"] / every, steps if fixed else tm["max_steps"]) + 2
        rows = frames * resolved["rod"]["nodes"]
        if rows > MAX_SHAPE_ROWS:
            problems.append(
                f"output.shape_every: {every:g} tau would write about {rows:.3g} shape rows "
                f"(at most {MAX_SHAPE_ROWS:.3g} on this machine, {MEMORY_GB:.0f} GB of memory "
                f"at {SHAPE_ROW_BYTES} bytes a row held): use a larger output.shape_every"
            )
    return problems


def validate(raw: Any, source: str = "config") -> dict[str, Any]:
    """Validate a raw mapping against the schema and return the resolved config.

    Raises
    ------
    ConfigError
        Listing every problem (dotted key, value, rule).
    """
    if not isinstance(raw, dict):
        raise ConfigError(
            [f"{source}: the top level must be a mapping of keys, got {type(raw).__name__}"]
        )
    problems = _section_problems(raw)
    sections = {p.split(":")[0] for p in problems}
    flat = flatten({k: v for k, v in raw.items() if k not in sections})
    resolved = copy.deepcopy(DEFAULTS)
    for key, value in flat.items():
        if key not in RULES:
            problems.append(unknown_key_problem(key, raw))
            continue
        v = _coerce(key, value, RULES[key], problems)
        if v is not None:
            set_dotted(resolved, key, v)
    bad_keys = {p.split(":")[0] for p in problems}
    scene = resolved["scene"]
    for key, value in SCENE_DEFAULTS.get(scene, {}).items():
        if key not in flat or key in bad_keys:
            set_dotted(resolved, key, value(resolved) if callable(value) else value)
    problems += _cross_problems(resolved, bad_keys)
    if problems:
        raise ConfigError(problems)
    return resolved


def unknown_key_problem(key: str, raw: dict) -> str:
    """The problem of a key that has no rule: a value given as a mapping, or a typo."""
    parts = key.split(".")
    for i in range(1, len(parts)):
        head = ".".join(parts[:i])
        if head in RULES:
            value = raw
            for p in parts[:i]:
                value = value.get(p) if isinstance(value, dict) else None
            rule = RULES[head]
            want = {"int": "a whole number", "float": "a number", "str": "a string"}.get(
                rule.kind, "true or false" if rule.kind == "bool" else "one of the choices"
            )
            if rule.kind == "choice":
                want = "one of " + ", ".join(rule.choices)
            return f"{head}: {value!r} is a mapping of keys, expected {want}"
    hint = difflib.get_close_matches(key, RULES.keys(), n=1)
    return f"{key}: unknown key" + (f" (did you mean {hint[0]!r}?)" if hint else "")
