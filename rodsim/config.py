"""Run configuration: load YAML safely, validate, resolve defaults (no click here).

A config is a nested mapping; every problem found is reported as one
:class:`ConfigError` line naming the dotted key, the value and the rule.  Unknown keys are
rejected with a "did you mean" suggestion.  PyYAML 1.1 quirks are handled: numbers written as
``1e-3`` (read as strings by PyYAML) are coerced to float, and ``on``/``off``/``yes``/``no``
are only accepted where a boolean is expected.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = ["ConfigError", "DEFAULTS", "load_config", "validate", "apply_overrides"]


class ConfigError(ValueError):
    """One or more problems in a configuration; ``problems`` lists them."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


DEFAULTS: dict[str, Any] = {
    "scene": "clamped",
    "rod": {"nodes": 101, "length": 1.0, "stiffness": 1.0, "clamp": "second-order"},
    "clamped": {
        "end_distance": 0.95,
        "continuation_steps": 8,
        "direction": "up",
        "snap_xtol": 1e-7,
    },
    "ring": {"contact": "continuous", "window": 5.0, "steady_rtol": 1e-2},
    "drive": "light",
    "light": {
        "theta_I": 0.0,
        "intensity": 0.0,
        "faces": "top",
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
    },
    "output": {"shape_every": 0.0},
}


@dataclass(frozen=True)
class Rule:
    kind: str  # "int", "float", "choice", "bool"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    allow_inf: bool = False


RULES: dict[str, Rule] = {
    "scene": Rule("choice", choices=("clamped", "ring")),
    "ring.contact": Rule("choice", choices=("continuous", "node-shift")),
    "ring.window": Rule("float", lo=0.0, lo_open=True),
    "ring.steady_rtol": Rule("float", lo=0.0, lo_open=True),
    "drive": Rule("choice", choices=("light", "prescribed")),
    "light.theta_I": Rule("float", lo=-np.pi / 2, hi=np.pi / 2),
    "light.intensity": Rule("float"),
    "light.faces": Rule("choice", choices=("top", "bottom", "both", "outer")),
    "light.shadowing": Rule("choice", choices=("local", "raycast")),
    "light.profile": Rule("choice", choices=("uniform", "gaussian")),
    "light.center": Rule("float"),
    "light.width": Rule("float", lo=0.0, lo_open=True),
    "light.t_on": Rule("float", lo=0.0),
    "light.t_off": Rule("float", lo=0.0, lo_open=True, allow_inf=True),
    "prescribed.program": Rule("choice", choices=("patch", "table", "travelling")),
    "prescribed.speed": Rule("float"),
    "prescribed.mode": Rule("int", lo=0, hi=1000),
    "prescribed.base": Rule("float"),
    "prescribed.center": Rule("float"),
    "prescribed.width": Rule("float", lo=0.0, lo_open=True),
    "prescribed.amplitude": Rule("float"),
    "prescribed.rate": Rule("float", lo=0.0),
    "prescribed.shape": Rule("choice", choices=("tophat", "cosine", "gaussian")),
    "prescribed.file": Rule("str"),
    "time.t_end": Rule("float", lo=0.0),
    "time.dt": Rule("float", lo=0.0, lo_open=True),
    "time.integrator": Rule("choice", choices=("euler", "exponential", "rk23")),
    "time.rtol": Rule("float", lo=0.0, lo_open=True),
    "time.atol": Rule("float", lo=0.0, lo_open=True),
    "time.tolerance": Rule("float", lo=0.0, lo_open=True),
    "output.shape_every": Rule("float", lo=0.0),
    "clamped.snap_xtol": Rule("float", lo=0.0, lo_open=True),
    "rod.nodes": Rule("int", lo=11, hi=100001),
    "rod.length": Rule("float", lo=0.0, lo_open=True),
    "rod.stiffness": Rule("float", lo=0.0, lo_open=True),
    "rod.clamp": Rule("choice", choices=("second-order", "seed")),
    "clamped.end_distance": Rule("float", lo=0.0, lo_open=True),
    "clamped.continuation_steps": Rule("int", lo=1, hi=10000),
    "clamped.direction": Rule("choice", choices=("up", "down")),
}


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
    return c * math.pi / (float(m.group(2)) if m.group(2) else 1.0)


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _set(d: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value


def _coerce(key: str, value: Any, rule: Rule, problems: list[str]) -> Any:
    def bad(msg: str) -> None:
        problems.append(f"{key}: {value!r} {msg}")

    if rule.kind in ("int", "float"):
        if isinstance(value, bool):
            bad("is a boolean, expected a number")
            return None
        if isinstance(value, str):
            value_num = _parse_number(value)
            if value_num is None:
                bad("is not a number")
                return None
        elif isinstance(value, (int, float)):
            value_num = float(value)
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
            bad(f"must be {'>' if rule.lo_open else '>='} {rule.lo:g}")
            return None
        if rule.hi is not None and (value_num > rule.hi or (rule.hi_open and value_num == rule.hi)):
            bad(f"must be {'<' if rule.hi_open else '<='} {rule.hi:g}")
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
    problems: list[str] = []
    flat = _flatten(raw)
    resolved = copy.deepcopy(DEFAULTS)
    for key, value in flat.items():
        if key not in RULES:
            hint = difflib.get_close_matches(key, RULES.keys(), n=1)
            problems.append(
                f"{key}: unknown key" + (f" (did you mean {hint[0]!r}?)" if hint else "")
            )
            continue
        v = _coerce(key, value, RULES[key], problems)
        if v is not None:
            _set(resolved, key, v)
    bad_keys = {p.split(":")[0] for p in problems}
    if not bad_keys & {"clamped.end_distance", "rod.length"}:
        lf = resolved["clamped"]["end_distance"]
        length = resolved["rod"]["length"]
        if resolved["scene"] == "clamped" and not lf < length:
            problems.append(
                f"clamped.end_distance: {lf!r} must be < rod.length ({length!r}) to buckle"
            )
    if not bad_keys & {"light.t_on", "light.t_off"}:
        lt = resolved["light"]
        if not lt["t_off"] > lt["t_on"]:
            problems.append(f"light.t_off: {lt['t_off']!r} must be > light.t_on ({lt['t_on']!r})")
    pr = resolved["prescribed"]
    if (
        resolved["drive"] == "prescribed"
        and pr["program"] == "table"
        and "prescribed.file" not in bad_keys
    ):
        from rodsim.prescribed import Table, TableError

        try:
            Table(pr["file"]) if pr["file"] else None
        except TableError as exc:
            problems.append(f"prescribed.file: {exc}")
        if not pr["file"]:
            problems.append("prescribed.file: a table program needs a CSV file (t, s, kappa0)")
    if problems:
        raise ConfigError(problems)
    return resolved


def _parse_scalar(text: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """Apply ``KEY=VALUE`` overrides (dotted keys, YAML scalars) to a raw config."""
    out = copy.deepcopy(raw)
    problems = []
    for item in overrides:
        if "=" not in item:
            problems.append(f"{item}: override must look like KEY=VALUE")
            continue
        key, text = item.split("=", 1)
        _set(out, key.strip(), _parse_scalar(text))
    if problems:
        raise ConfigError(problems)
    return out


def load_config(path: str | Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Read a YAML file with the safe loader, apply overrides and validate."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError([f"{p}: file not found"]) from None
    except OSError as exc:
        raise ConfigError([f"{p}: cannot read file ({exc.strerror})"]) from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError([f"{p}: not valid YAML ({str(exc).splitlines()[0]})"]) from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError([f"{p}: the top level must be a mapping of keys"])
    raw = apply_overrides(raw, overrides or [])
    # a table file is relative to the config file's folder
    pres = raw.get("prescribed")
    if isinstance(pres, dict) and isinstance(pres.get("file"), str) and pres["file"]:
        f = Path(pres["file"])
        if not f.is_absolute():
            pres["file"] = str((p.parent / f).resolve())
    return validate(raw, source=str(p))
