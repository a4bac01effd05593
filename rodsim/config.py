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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
    "clamped": {"end_distance": 0.95, "continuation_steps": 8, "direction": "up"},
}


@dataclass(frozen=True)
class Rule:
    kind: str  # "int", "float", "choice", "bool"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()


RULES: dict[str, Rule] = {
    "scene": Rule("choice", choices=("clamped",)),
    "rod.nodes": Rule("int", lo=11, hi=100001),
    "rod.length": Rule("float", lo=0.0, lo_open=True),
    "rod.stiffness": Rule("float", lo=0.0, lo_open=True),
    "rod.clamp": Rule("choice", choices=("second-order", "seed")),
    "clamped.end_distance": Rule("float", lo=0.0, lo_open=True),
    "clamped.continuation_steps": Rule("int", lo=1, hi=10000),
    "clamped.direction": Rule("choice", choices=("up", "down")),
}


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
            try:
                value_num = float(value.strip())
            except ValueError:
                bad("is not a number")
                return None
        elif isinstance(value, (int, float)):
            value_num = float(value)
        else:
            bad("is not a number")
            return None
        if not math.isfinite(value_num):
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
    return validate(apply_overrides(raw, overrides or []), source=str(p))
