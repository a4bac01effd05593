"""Run configuration: load YAML safely, validate, resolve defaults (no click here).

A config is a nested mapping; every problem found is reported as one
:class:`ConfigError` line naming the dotted key, the value and the rule.  Unknown keys are
rejected with a "did you mean" suggestion.  PyYAML 1.1 quirks are handled: numbers written as
``1e-3`` (read as strings by PyYAML) are coerced to float, and ``on``/``off``/``yes``/``no``
are only accepted where a boolean is expected.  Files are read by :mod:`rodsim.core.safeyaml`
(duplicate keys, alias bombs and non-text input are refused).

Defaults that depend on the scene (:data:`SCENE_DEFAULTS`) are filled in after validation:
the ring lights its outer face, the beam its top face.  A run whose fixed step count
``t_end / dt`` exceeds ``time.max_steps`` is refused before it starts.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import math
import numbers
import os
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rodsim import scenes  # noqa: F401 - importing the scenes registers them
from rodsim.core import safeyaml
from rodsim.core.registry import (
    BACKENDS,
    CLAMP_SCHEMES,
    FACES,
    PATCH_SHAPES,
    POSITIVE,
    PROFILES,
    PROGRAMS,
    SCENES,
    SHADOWING,
    STEPPERS,
    Rule,
    Section,
    rule,
)
from rodsim.mechanics.prescribed import Table, TableError

__all__ = [
    "ConfigError",
    "DEFAULTS",
    "DRIVES",
    "SCENE_DEFAULTS",
    "MODEL_VERSION",
    "apply_overrides",
    "config_key",
    "config_yaml",
    "describe",
    "flatten",
    "json_schema",
    "load_config",
    "parse_config_bytes",
    "parse_overrides",
    "read_bounded",
    "read_raw",
    "resolve",
    "scene_view",
    "set_values",
    "used_keys",
    "validate",
]


class ConfigError(ValueError):
    """One or more problems in a configuration; ``problems`` lists them."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


DEFAULTS: dict[str, Any] = {
    "scene": "clamped",
    "rod": {"nodes": 101, "length": 1.0, "stiffness": 1.0, "clamp": "second-order"},
    # here: each scene's section (SECTIONS)
    "drive": "light",
    "light": {
        "theta_I": 0.0,
        "intensity": 0.0,
        "faces": None,  # per scene: SCENE_DEFAULTS
        "shadowing": "local",
        "profile": "uniform",
        "center": 0.5,
        "width": 0.2,
        "t_on": 0.0,
        "t_off": float("inf"),
    },
    "prescribed": {
        "program": "patch",
        "center": 0.5,
        "width": 0.3,
        "amplitude": 1.0,
        "rate": 0.0,
        "shape": "tophat",
        "file": "",
        "speed": 0.1,
        "mode": 2,
        "base": 0.0,
    },
    "time": {
        "t_end": 0.0,
        "dt": 0.01,
        "integrator": "exponential",
        "rtol": 1e-5,
        "atol": 1e-7,
        "tolerance": 0.05,
        "accuracy": 0.0,
        "error_estimate": "auto",
        "max_steps": 500_000,
    },
    "output": {"shape_every": 0.0},
    "solver": {"backend": "compiled"},
}


SECTIONS: dict[str, Section] = {
    e.name: e.section for e in SCENES.entries() if e.section is not None
}
"""Each scene's config section, as the scene registered it (:mod:`rodsim.core.registry`)."""


def _with_sections(core: dict[str, Any], after: str, parts: dict[str, Any]) -> dict[str, Any]:
    """``core`` with ``parts`` inserted after the key ``after`` (the order of the tables)."""
    out: dict[str, Any] = {}
    for key, value in core.items():
        out[key] = value
        if key == after:
            out.update(parts)
    return out


DEFAULTS = _with_sections(DEFAULTS, "rod", {n: sec.defaults for n, sec in SECTIONS.items()})

SCENE_DEFAULTS: dict[str, dict[str, Any]] = {n: sec.scene_defaults for n, sec in SECTIONS.items()}
"""Defaults that depend on the scene, applied where the config leaves the key unset (a
callable is given the resolved config)."""

ERROR_ESTIMATES: tuple[str, ...] = ("auto", "companion")
"""The values of ``time.error_estimate`` (:mod:`rodsim.stepping.accuracy`)."""

DRIVES: tuple[str, ...] = ("light", "prescribed")
"""What may set the natural curvature (the key ``drive``); each drive reads the section of its
name, and a run never reads the other drives' sections (:func:`scene_view`)."""


def _memory_bytes() -> int:
    """The machine's physical memory (8 GiB where it cannot be read)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 << 30


MAX_STEADY_NODES = 4001
"""The finest mesh of a steady ring (``ring.method: steady``): its Newton and continuation
systems are dense, ``O(N^2)`` memory (some 130 MB a matrix at N = 4001) and ``O(N^3)``
work (minutes there)."""

SHAPE_ROW_BYTES = 2 * 7 * 8
"""Memory a shape row takes while a run holds it: seven doubles, in the records and again in
the table written from them (the file itself is written in pieces)."""

MEMORY_GB = _memory_bytes() / 2**30
"""This machine's memory (GiB), which the largest output follows."""

MAX_SHAPE_ROWS = int(min(20_000_000, _memory_bytes() // 4 // SHAPE_ROW_BYTES))
"""Largest shapes.csv a run may plan to write (rows): 20 million (about 1 GB of text), or
what a quarter of this machine's memory holds, if less."""


RULES: dict[str, Rule] = {
    "scene": rule(
        "choice",
        "what is simulated: the doubly clamped beam or the ring",
        choices=SCENES,
    ),
    "drive": rule(
        "choice",
        "what sets the natural curvature: light, or a prescribed program",
        choices=DRIVES,
    ),
    "rod.nodes": rule("int", "number of nodes N (N - 1 segments)", lo=11, hi=100001),
    "rod.length": rule(
        "float",
        "strip length L, in the unit every length is given in (len; 1: lengths in units of L)",
        "len",
        lo=1e-6,
        hi=1e6,
    ),
    "rod.stiffness": rule("float", "bending stiffness (the unit of B)", "B", lo=1e-6, hi=1e6),
    "rod.clamp": rule(
        "choice",
        "clamp discretisation: second-order (half-length end joint) or "
        "seed (the supplement's frozen end segment, first order)",
        choices=CLAMP_SCHEMES,
    ),
    "light.theta_I": rule(
        "float",
        "light direction from the downward vertical; > 0 propagates toward +x",
        "rad",
        lo=-np.pi / 2,
        hi=np.pi / 2,
    ),
    "light.intensity": rule(
        "float",
        "Lambda: > 0 a lit face contracts (bends toward the light), < 0 it expands",
        "1/len",
        lo=-1000.0,
        hi=1000.0,
    ),
    "light.faces": rule(
        "choice",
        "photo-active face(s); outer is the ring's outer face",
        choices=FACES,
    ),
    "light.shadowing": rule(
        "choice",
        "local (faces turned away are dark; exact for convex "
        "shapes) or raycast (the rod shadows itself)",
        choices=SHADOWING,
    ),
    "light.profile": rule("choice", "intensity profile along x", choices=PROFILES),
    "light.center": rule("float", "gaussian profile: centre on the ground", "len"),
    "light.width": rule("float", "gaussian profile: standard deviation", "len", **POSITIVE),
    "light.t_on": rule("float", "the light switches on", "tau", lo=0.0),
    "light.t_off": rule(
        "float", "the light switches off (inf: never)", "tau", lo=0.0, lo_open=True, allow_inf=True
    ),
    "prescribed.program": rule(
        "choice",
        "kappa0(s, t): a patch, a table (CSV) or a travelling wave",
        choices=PROGRAMS,
    ),
    "prescribed.center": rule("float", "patch centre (arc length)", "len"),
    "prescribed.width": rule("float", "patch width", "len", **POSITIVE),
    "prescribed.amplitude": rule("float", "patch or wave amplitude", "1/len"),
    "prescribed.rate": rule(
        "float", "patch ramp rate (0: constant amplitude)", "1/(len tau)", lo=0.0
    ),
    "prescribed.shape": rule("choice", "patch shape", choices=PATCH_SHAPES),
    "prescribed.file": rule(
        "str", "table program: CSV with columns t, s, kappa0 (relative to the config file)"
    ),
    "prescribed.speed": rule("float", "travelling wave speed through the material", "len/tau"),
    "prescribed.mode": rule("int", "travelling wave mode number", lo=0, hi=1000),
    "prescribed.base": rule("float", "travelling wave mean", "1/len"),
    "time.t_end": rule(
        "float", "end time (0 with the beam: the static buckled state)", "tau", lo=0.0
    ),
    "time.dt": rule(
        "float", "time step (rk23: the first step and the output cadence)", "tau", **POSITIVE
    ),
    "time.integrator": rule(
        "choice",
        "euler (the supplement's), exponential (any dt) or rk23 (error controlled)",
        choices=tuple(k for k, v in STEPPERS.items() if v.order),  # program: by the drive
    ),
    "time.rtol": rule("float", "rk23 relative tolerance", **POSITIVE),
    "time.atol": rule("float", "rk23 absolute tolerance", "1/len", **POSITIVE),
    "time.tolerance": rule(
        "float",
        "largest estimated relative error of the headline (period, "
        "snap time, velocity) for status ok",
        **POSITIVE,
    ),
    "time.accuracy": rule(
        "float",
        "the relative error of the headline asked for: rodsim chooses rod.nodes, the "
        "integrator, time.dt or time.rtol to reach it at the least cost, extrapolating in "
        "the mesh where that pays, and is ok only within it (0: run as configured, judged "
        "by time.tolerance; rodsim run --accuracy)",
        lo=0.0,
        hi=0.5,
    ),
    "time.error_estimate": rule(
        "choice",
        "how the headline errors are estimated: auto (the run's own embedded estimate where "
        "its scheme has one: the beam with exponential Euler under uniform light; a companion "
        "run elsewhere) or companion (always a companion run at a coarser step)",
        choices=ERROR_ESTIMATES,
    ),
    "time.max_steps": rule("int", "refuse runs of more steps than this", lo=1, hi=10**9),
    "solver.backend": rule(
        "choice",
        "where the hot path runs: compiled kernels or the numpy reference ($RODSIM_BACKEND "
        "overrides)",
        choices=BACKENDS,
    ),
    "output.shape_every": rule(
        "float",
        "shape output cadence (0: first, last and snaps); shapes.csv holds at most 20 "
        "million rows (frames x rod.nodes), fewer where a quarter of the memory holds less "
        f"at {SHAPE_ROW_BYTES} bytes a row",
        "tau",
        lo=0.0,
    ),
}


RULES = _with_sections(
    RULES, "rod.clamp", {k: r for sec in SECTIONS.values() for k, r in sec.rules.items()}
)
"""The rule of every config key: the core's and each scene section's."""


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


def _set(d: dict, dotted: str, value: Any) -> str | None:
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


ACCURACY_FLOOR = 1e-10
"""The smallest ``time.accuracy`` (:data:`rodsim.runs.accuracy_plan.FLOOR`)."""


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
            problems.append(_unknown(key, raw))
            continue
        v = _coerce(key, value, RULES[key], problems)
        if v is not None:
            _set(resolved, key, v)
    bad_keys = {p.split(":")[0] for p in problems}
    scene = resolved["scene"]
    for key, value in SCENE_DEFAULTS.get(scene, {}).items():
        if key not in flat or key in bad_keys:
            _set(resolved, key, value(resolved) if callable(value) else value)
    problems += _cross_problems(resolved, bad_keys)
    if problems:
        raise ConfigError(problems)
    return resolved


def _unknown(key: str, raw: dict) -> str:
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


def _parse_value(text: str) -> Any:
    """An override's value: a YAML scalar or flow mapping, or the text itself.

    Raises
    ------
    safeyaml.SexagesimalError
        ``8:20:2`` (a base-60 number in YAML 1.1, where a range was meant).
    """
    try:
        return safeyaml.load(text)
    except safeyaml.SexagesimalError:
        raise
    except (yaml.YAMLError, safeyaml.YamlInputError):
        return text


def set_values(raw: dict, values: dict[str, Any]) -> dict:
    """A copy of ``raw`` with dotted keys set to parsed values.

    A mapping value is merged into the section it names (``light={intensity: 3}`` sets
    ``light.intensity`` and keeps the rest of ``light``).  Raises :class:`ConfigError` when a
    key runs through a value (``light.intensity.x`` where ``light.intensity`` is a number).
    """
    out = copy.deepcopy(raw)
    problems = []
    for key, value in values.items():
        items = flatten(value, key + ".") if isinstance(value, dict) and value else {key: value}
        for k, v in items.items():
            why = _set(out, k, v)
            if why:
                problems.append(why)
    if problems:
        raise ConfigError(problems)
    return out


def parse_overrides(overrides: list[str]) -> dict[str, Any]:
    """``["a.b=1", ...]`` -> ``{"a.b": 1, ...}`` (values parsed as YAML; the last one wins)."""
    values: dict[str, Any] = {}
    problems = []
    for item in overrides:
        if "=" not in item:
            problems.append(f"{item}: override must look like KEY=VALUE")
            continue
        key, text = item.split("=", 1)
        key = key.strip()
        if not key or any(not part for part in key.split(".")):
            problems.append(f"{item}: override key {key!r} is malformed (use a.b=VALUE)")
            continue
        try:
            values[key] = _parse_value(text)
        except safeyaml.SexagesimalError as exc:
            problems.append(f"{key}: {exc}")
    if problems:
        raise ConfigError(problems)
    return values


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """Apply ``KEY=VALUE`` overrides (dotted keys, YAML values) to a raw config (a copy)."""
    return set_values(raw, parse_overrides(overrides))


def parse_config_bytes(data: bytes, source: str) -> dict:
    """The raw mapping of a config document (before overrides and validation).

    Raises
    ------
    ConfigError
        Not UTF-8 text, not YAML, empty, not a mapping, duplicate keys, alias bombs.
    """
    try:
        raw = safeyaml.load(safeyaml.decode(data))
    except safeyaml.YamlInputError as exc:
        raise ConfigError([f"{source}: {exc}"]) from None
    except yaml.YAMLError as exc:
        raise ConfigError([f"{source}: not valid YAML: {safeyaml.syntax_message(exc)}"]) from None
    if raw is None or raw == {}:
        raise ConfigError([f"{source}: config is empty (start from `rodsim init`)"])
    if not isinstance(raw, dict):
        raise ConfigError([f"{source}: the top level must be a mapping of keys"])
    return raw


MAX_CONFIG_BYTES = 1 << 20
"""The largest config document read (1 MiB; a config is a few hundred bytes)."""


def read_bounded(stream: Any, source: str) -> bytes:
    """The bytes of a config stream (a file, stdin), refused past :data:`MAX_CONFIG_BYTES`
    (endless input such as ``yes |`` or ``/dev/zero`` is not read to the end)."""
    data = stream.read(MAX_CONFIG_BYTES + 1)
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(
            [f"{source}: longer than {MAX_CONFIG_BYTES >> 20} MiB: not a rodsim config"]
        )
    return data


def read_raw(path: str | Path) -> dict:
    """Read a config file into its raw mapping (see :func:`parse_config_bytes`)."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            data = read_bounded(fh, str(p))
    except FileNotFoundError:
        raise ConfigError([f"{p}: file not found"]) from None
    except IsADirectoryError:
        raise ConfigError([f"{p}: is a directory, not a config file"]) from None
    except OSError as exc:
        raise ConfigError([f"{p}: cannot read file ({exc.strerror})"]) from None
    return parse_config_bytes(data, str(p))


def resolve(
    raw: dict,
    overrides: list[str] | None,
    source: str,
    base_dir: Path | None = None,
    values: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Apply overrides (and parsed ``values``, e.g. a sweep point) to a raw config, make a
    table file relative to ``base_dir``, and validate."""
    cfg = set_values(raw, {**parse_overrides(overrides or []), **(values or {})})
    pres = cfg.get("prescribed")
    if base_dir is not None and isinstance(pres, dict):
        f = pres.get("file")
        if isinstance(f, str) and f and not Path(f).is_absolute():
            pres["file"] = str((base_dir / f).resolve())
    return validate(cfg, source=source)


MODEL_VERSION = "rodsim-model-3"  # bumped: the beam's embedded error estimate
"""Bumped whenever a change alters results; part of every config key."""


def config_key(cfg: dict[str, Any]) -> str:
    """The identity of a run: the first 16 hex digits of the SHA-256 of the resolved config
    (sorted JSON), :data:`MODEL_VERSION` and, for a table program, the table's content (an
    edited table is another run).  A sweep's runs live in ``runs/<key>``."""
    payload: dict[str, Any] = {"model": MODEL_VERSION, "config": cfg}
    pr = cfg.get("prescribed") or {}
    if cfg.get("drive") == "prescribed" and pr.get("program") == "table" and pr.get("file"):
        try:
            payload["table_sha256"] = hashlib.sha256(Path(pr["file"]).read_bytes()).hexdigest()
        except OSError:
            payload["table_sha256"] = "unreadable"
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_config(path: str | Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Read a YAML file strictly, apply overrides and validate (a table file is relative to
    the config file's folder)."""
    p = Path(path)
    return resolve(read_raw(p), overrides, str(p), p.parent)


def describe(key: str) -> str:
    """What a config key means: its rule's text, the defaults the scenes give it, and the
    scenes that do not read it (``rodsim schema``, :func:`json_schema`).

    Raises
    ------
    KeyError
        ``key`` is not a config key.
    """
    desc = RULES[key].doc
    per_scene = {
        s: getattr(d[key], "__doc__", None) if callable(d[key]) else d[key]
        for s, d in SCENE_DEFAULTS.items()
        if key in d
    }
    if per_scene:
        desc += "; default per scene: " + ", ".join(f"{v} ({s})" for s, v in per_scene.items())
    ignored = [n for n, sec in SECTIONS.items() if _listed(key, sec.unused)]
    if ignored:
        desc += "; not read by the " + " or the ".join(ignored) + " scene"
    return desc


def _listed(key: str, names: tuple[str, ...] | set[str]) -> bool:
    """Whether a dotted key, or a section above it, is one of ``names``."""
    parts = key.split(".")
    return any(".".join(parts[: i + 1]) in names for i in range(len(parts)))


def used_keys(cfg: dict[str, Any]) -> list[str]:
    """The dotted keys of a resolved config that its run reads, in the config's order.

    A run reads the core config but the keys its scene declares ``unused``
    (:class:`rodsim.core.registry.Section`), its scene's section and not another scene's, and the
    section of its drive (:data:`DRIVES`) and not another drive's.
    """
    scene = cfg.get("scene", DEFAULTS["scene"])
    drive = cfg.get("drive", DEFAULTS["drive"])
    own = SECTIONS.get(scene)
    skip = {n for n in SECTIONS if n != scene} | {d for d in DRIVES if d != drive}
    skip |= set(own.unused if own is not None else ())
    return [k for k in flatten(cfg) if not _listed(k, skip)]


def scene_view(cfg: dict[str, Any]) -> dict[str, Any]:
    """A resolved config restricted to what its run reads (:func:`used_keys`): a ring's
    config without the ``clamped`` section, a light-driven one without ``prescribed``.

    The view is a config: resolving it gives the same view again, and the same resolved
    config when ``cfg`` set none of the keys left out (those take their defaults).
    """
    keep = set(used_keys(cfg))

    def part(node: dict, prefix: str) -> dict:
        out: dict[str, Any] = {}
        for k, v in node.items():
            if isinstance(v, dict):
                sub = part(v, f"{prefix}{k}.")
                if sub:
                    out[k] = sub
            elif f"{prefix}{k}" in keep:
                out[k] = copy.deepcopy(v)
        return out

    return part(cfg, "")


def config_yaml(cfg: dict[str, Any], all: bool = False) -> str:
    """The YAML text of a resolved config (``rodsim show``): its :func:`scene_view`, or every
    key with ``all``.  Valid YAML that reads back as the same config."""
    return yaml.safe_dump(cfg if all else scene_view(cfg), sort_keys=False)


def json_schema() -> dict[str, Any]:
    """JSON schema (draft 2020-12) of a config, built from :data:`RULES` and the defaults."""
    props: dict = {}
    for key, key_rule in RULES.items():
        node = props
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(
                p, {"type": "object", "properties": {}, "additionalProperties": False}
            )["properties"]
        entry: dict = {"str": {"type": "string"}, "bool": {"type": "boolean"}}.get(
            key_rule.kind, {"enum": list(key_rule.choices)}
        )
        if key_rule.kind in ("int", "float"):
            entry = {"type": "integer" if key_rule.kind == "int" else "number"}
            if key_rule.lo is not None:
                entry["exclusiveMinimum" if key_rule.lo_open else "minimum"] = key_rule.lo
            if key_rule.hi is not None:
                entry["exclusiveMaximum" if key_rule.hi_open else "maximum"] = key_rule.hi
        default: Any = DEFAULTS
        for p in parts:
            default = default.get(p) if isinstance(default, dict) else None
        if default is not None and not (isinstance(default, float) and math.isinf(default)):
            entry["default"] = default
        entry["description"] = describe(key)
        if key_rule.unit:
            entry["unit"] = key_rule.unit
        node[parts[-1]] = entry
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "rodsim config",
        "type": "object",
        "properties": props,
        "additionalProperties": False,
    }
