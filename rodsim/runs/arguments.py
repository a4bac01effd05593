"""The Python API's arguments, checked where they enter (:mod:`rodsim.api`,
:mod:`rodsim.api.drawing`).

The command line parses and checks its own options (click); a Python caller can pass anything.
Each check here names the argument, the value's type or the value, and what is expected, and
raises :class:`rodsim.ConfigError` (a ``ValueError``), the error the config's own keys get, so
that a wrong type never reaches the internals as a ``TypeError`` or ``AttributeError``.  Numbers
may be Python's or numpy's; a bool is not a number, and a float is not a count.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rodsim.core.safeyaml import MAX_DEPTH, MAX_NODES
from rodsim.runs.config_rules import ConfigError

__all__ = [
    "check_callable",
    "check_count",
    "check_flag",
    "check_keys",
    "check_mapping",
    "check_number",
    "check_path",
    "check_plain",
    "check_progress",
]


def _got(value: Any) -> str:
    return f"{type(value).__name__} {value!r}" if len(repr(value)) < 60 else type(value).__name__


def check_path(name: str, value: Any, optional: bool = True) -> Path | None:
    """``value`` as a Path (a ``str`` or ``os.PathLike``); None allowed when ``optional``."""
    if value is None and optional:
        return None
    if isinstance(value, (str, os.PathLike)) and not isinstance(value, bytes):
        text = os.fspath(value)
        if isinstance(text, str) and text and "\x00" not in text:
            return Path(text)
    raise ConfigError([f"{name}: {_got(value)} given; expected a path (str or pathlib.Path)"])


def check_flag(name: str, value: Any) -> bool:
    """``value`` as a bool: only ``True`` or ``False`` (numpy's too), not ``"no"`` or ``1``."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ConfigError([f"{name}: {_got(value)} given; expected True or False"])


def check_count(name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as a whole number in ``[lo, hi]`` (an ``int`` or numpy integer; not a
    bool, not ``2.5``, not ``2.0``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ConfigError([f"{name}: {_got(value)} given; expected a whole number"])
    n = int(value)
    if not lo <= n <= hi:
        raise ConfigError([f"{name}: {n} must be from {lo} to {hi}"])
    return n


def check_number(
    name: str, value: Any, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False
) -> float:
    """``value`` as a finite real number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ConfigError([f"{name}: {_got(value)} given; expected a number"])
    try:
        x = float(value)
    except OverflowError:
        raise ConfigError([f"{name}: {value!r} is too large"]) from None
    low_ok = x > lo if lo_open else x >= lo
    if not (math.isfinite(x) and low_ok and x <= hi):
        bound = f"{'>' if lo_open else '>='} {lo:g}" if math.isfinite(lo) else ""
        bound += (" and " if bound and math.isfinite(hi) else "") + (
            f"<= {hi:g}" if math.isfinite(hi) else ""
        )
        raise ConfigError([f"{name}: {value!r} must be a finite number {bound}".rstrip()])
    return x


def check_progress(name: str, value: Any) -> bool | Callable | None:
    """A progress argument: None, True, False, a callable or a reporter (an object with
    ``on_run``, :class:`rodsim.sweeps.campaign.Reporter`)."""
    if value is None or isinstance(value, (bool, np.bool_)) or callable(value):
        return bool(value) if isinstance(value, np.bool_) else value
    if hasattr(value, "on_run"):
        return value
    raise ConfigError([f"{name}: {_got(value)} given; expected True, False or a callable"])


def check_callable(name: str, value: Any) -> Callable | None:
    """None or a callable (a run's or an onset's progress)."""
    if value is None or callable(value):
        return value
    raise ConfigError([f"{name}: {_got(value)} given; expected a callable"])


def check_keys(name: str, value: Any) -> list[str]:
    """A sequence of config keys (strings): ``("a.b", "c.d")``; a bare string is one key
    too many letters, and refused."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, set, frozenset)):
        raise ConfigError([f"{name}: {_got(value)} given; expected a list of dotted keys"])
    bad = [v for v in value if not isinstance(v, str) or not v]
    if bad:
        raise ConfigError([f"{name}: {bad[0]!r} is not a dotted key (a non-empty string)"])
    return list(value)


def check_mapping(name: str, value: Any) -> Mapping:
    """A mapping (a grid: ``{key: values}``)."""
    if not isinstance(value, Mapping):
        raise ConfigError([f"{name}: {_got(value)} given; expected a dict of key -> values"])
    return value


def check_plain(name: str, value: Any) -> None:
    """Refuse a mapping that holds itself, nests deeper than a YAML config may
    (:data:`rodsim.core.safeyaml.MAX_DEPTH`) or holds more than
    :data:`rodsim.core.safeyaml.MAX_NODES`
    values: what a YAML file would be refused for, before anything walks it recursively (a
    value used twice, not inside itself, is fine)."""
    count = [0]
    active: set[int] = set()

    def walk(node: Any, depth: int) -> None:
        if not isinstance(node, (Mapping, list, tuple)):
            return
        if id(node) in active:
            raise ConfigError([f"{name}: holds itself (a dict or list inside itself)"])
        if depth > MAX_DEPTH:
            raise ConfigError([f"{name}: nested more than {MAX_DEPTH} levels deep"])
        children = list(node.values()) if isinstance(node, Mapping) else list(node)
        count[0] += len(children)
        if count[0] > MAX_NODES:
            raise ConfigError([f"{name}: more than {MAX_NODES} values; a config has a few dozen"])
        active.add(id(node))
        for c in children:
            walk(c, depth + 1)
        active.discard(id(node))

    walk(value, 1)
