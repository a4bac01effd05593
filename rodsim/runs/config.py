"""A config resolved: read (YAML, safely), overridden (``KEY=VALUE``), validated against its
rules and completed with the defaults (no click here); its key, its views and its schema.

A config is a nested mapping; every problem found is reported as one
:class:`~rodsim.runs.config_rules.ConfigError` line naming the dotted key, the value and the
rule (:mod:`rodsim.runs.validation` applies the rules of :mod:`rodsim.runs.config_rules`).
Unknown keys are rejected with a "did you mean" suggestion.  Files are read by
:mod:`rodsim.core.safeyaml` (duplicate keys, alias bombs and non-text input are refused).

Defaults that depend on the scene (:data:`SCENE_DEFAULTS`) are filled in after validation:
the ring lights its outer face, the beam its top face.  A run whose fixed step count
``t_end / dt`` exceeds ``time.max_steps`` is refused before it starts.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import yaml

from rodsim import scenes  # noqa: F401 - importing the scenes registers them
from rodsim.core import safeyaml
from rodsim.runs.config_rules import (
    DEFAULTS,
    DRIVES,
    MAX_CONFIG_BYTES,
    MODEL_VERSION,
    RULES,
    SCENE_DEFAULTS,
    SECTIONS,
    ConfigError,
)
from rodsim.runs.validation import flatten, set_dotted, validate

__all__ = [
    "apply_overrides",
    "config_key",
    "config_yaml",
    "describe",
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
]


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
            why = set_dotted(out, k, v)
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
