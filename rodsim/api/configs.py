"""A config from Python: :func:`configure` (a path, a YAML string or a dict, with overrides) and
what ``rodsim show``, ``schema``, ``examples`` and ``init`` print or write.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rodsim.core.table import pd
from rodsim.runs import schema_table
from rodsim.runs.arguments import (
    check_path,
    check_plain,
)
from rodsim.runs.config import config_yaml, parse_config_bytes, read_raw, resolve
from rodsim.runs.config_rules import ConfigError

__all__ = [
    "config_source",
    "configure",
    "examples",
    "init",
    "looks_like_yaml",
    "schema",
    "show",
    "split_overrides",
    "with_accuracy",
    "working_dir",
]


def split_overrides(overrides: Any) -> tuple[list[str], dict[str, Any]]:
    """``(KEY=VALUE strings, {dotted key or section: value})`` of the overrides given."""
    if overrides is None:
        return [], {}
    if isinstance(overrides, Mapping):
        bad = [k for k in overrides if not isinstance(k, str) or not k]
        if bad:
            raise ConfigError([f"{k!r}: an override key must be a dotted config key" for k in bad])
        return [], dict(overrides)
    if isinstance(overrides, str):
        return [overrides], {}
    if isinstance(overrides, Sequence) and all(isinstance(o, str) for o in overrides):
        return list(overrides), {}
    raise ConfigError(
        [
            f"overrides: {type(overrides).__name__} given; expected a dict of config keys "
            "or a list of KEY=VALUE strings"
        ]
    )


def with_accuracy(overrides: Any, accuracy: Any) -> Any:
    """``overrides`` with ``time.accuracy`` set to ``accuracy`` (the ``accuracy=`` of
    :func:`run`, :func:`sweep`, :func:`onset` and :func:`boundary`), if it is given; the
    config's rule checks the value as any other's."""
    if accuracy is None:
        return overrides
    if overrides is None:
        return {"time.accuracy": accuracy}
    if isinstance(overrides, Mapping):
        return {**overrides, "time.accuracy": accuracy}
    if isinstance(overrides, str):
        return [overrides, f"time.accuracy={accuracy!r}"]
    if isinstance(overrides, Sequence):
        return [*overrides, f"time.accuracy={accuracy!r}"]
    return overrides  # refused by configure, with its type


def config_source(config: Any) -> tuple[dict, str, Path | None]:
    """``(raw mapping, source name, folder a table file is relative to)`` of a config."""
    if isinstance(config, Mapping):
        if not config:
            raise ConfigError(["config: config is empty (start from `rodsim init`)"])
        return copy.deepcopy(dict(config)), "config", working_dir()
    if isinstance(config, Path) or (
        isinstance(config, str) and "\n" not in config and not looks_like_yaml(config)
    ):
        p = Path(config)
        return read_raw(p), str(p), p.parent
    if isinstance(config, str):
        return parse_config_bytes(config.encode(), "<string>"), "<string>", working_dir()
    raise ConfigError(
        [f"config: {type(config).__name__} given; expected a path, a YAML string or a dict"]
    )


def working_dir() -> Path | None:
    """The folder a relative table file is read from: the working directory, or None where it
    was removed (an absolute path still works; a relative one is then refused as missing)."""
    try:
        return Path.cwd()
    except OSError:
        return None


def looks_like_yaml(text: str) -> bool:
    """A one-line string is YAML (``"scene: ring"``) rather than a path if it holds ``: ``
    or a flow mapping and names no file."""
    if not (": " in text or text.strip().startswith("{")):
        return False
    try:
        return not Path(text).exists()
    except OSError:  # not a possible file name (too long): text
        return True


def configure(config: Any, overrides: Any = None) -> dict[str, Any]:
    """The resolved config: defaults filled in, overrides applied, everything validated.

    Parameters
    ----------
    config : str, Path or dict
        A YAML file, a YAML document (``"scene: ring\\nlight: {intensity: 1}"``) or a
        mapping.
    overrides : dict or list of str, optional
        Dotted keys (``{"light.intensity": -6}``), sections (``{"light": {...}}``, merged)
        or ``KEY=VALUE`` strings.

    Raises
    ------
    ConfigError
        Listing every problem (dotted key, value, rule).
    """
    if isinstance(config, Mapping):
        check_plain("config", config)
    if isinstance(overrides, (Mapping, list, tuple)):
        check_plain("overrides", overrides)
    strings, values = split_overrides(overrides)
    raw, source, base = config_source(config)
    return resolve(raw, strings, source, base, values=values)


def show(config: Any, overrides: Any = None, all: bool = False) -> str:
    """The resolved config as YAML (``rodsim show``): only the keys its run reads (not the
    other scene's section, nor the other drive's), or every key with ``all``.  The text is a
    config: :func:`run` of it runs the same."""
    return config_yaml(configure(config, overrides), all=all)


def schema(filter: str | None = None, json: bool = False) -> pd.DataFrame | dict:
    """Every config key (``rodsim schema``): a table of key, section, type, default, unit,
    allowed values and description, or with ``json`` the JSON Schema.  ``filter``: a
    section, a dotted key or a word of the keys' names or descriptions; ``ValueError`` with
    a suggestion when nothing matches."""
    return schema_table.schema_json(filter) if json else schema_table.schema(filter)


def examples() -> pd.DataFrame:
    """The example configs shipped with rodsim (``rodsim init --list``): name, short name,
    description and text."""
    from rodsim.runs import example_configs  # deferred: see the imports

    return example_configs.examples()


def init(name: str, output: str | Path | None = None) -> Path:
    """Write the example config ``name`` (``beam``, ``ring`` or a name of :func:`examples`) to
    ``output`` (default ``NAME.yaml`` here), never over an existing file (``FileExistsError``);
    ``ValueError`` with a suggestion for an unknown name."""
    from rodsim.runs import example_configs  # deferred: see the imports

    if not isinstance(name, str):
        raise ConfigError([f"name: {type(name).__name__} given; expected an example's name"])
    return example_configs.write_example(name, check_path("output", output))
