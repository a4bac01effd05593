"""The keys of a config as a table: ``rodsim schema`` and ``docs/config.md`` (no click here).

One row per config key (:data:`rodsim.runs.config_rules.RULES`), in the order of the sections: its
type, default, unit, the values it accepts and what it means.  :func:`schema` gives the rows
as a DataFrame (all of them, or those a filter selects), :func:`schema_text` a table for a
terminal, :func:`schema_markdown` the markdown tables and :func:`config_reference` the whole
of ``docs/config.md``; :func:`schema_json` is the JSON Schema
(:func:`rodsim.runs.config.json_schema`)
of the same keys.
"""

from __future__ import annotations

import copy
import difflib
import math
import textwrap
from typing import Any

from rodsim.core.registry import Rule
from rodsim.core.table import pd
from rodsim.runs.config import describe, json_schema
from rodsim.runs.config_rules import DEFAULTS, DRIVES, RULES, SECTIONS
from rodsim.runs.validation import flatten

__all__ = [
    "COLUMNS",
    "config_reference",
    "schema",
    "schema_json",
    "schema_markdown",
    "schema_text",
    "section_of",
]

COLUMNS = ("key", "section", "type", "default", "unit", "allowed", "description")
"""The columns of :func:`schema`."""

TOP = "top level"
"""The group of the keys outside any section (``scene``, ``drive``)."""


def section_of(key: str) -> str:
    """The section of a dotted key (``light`` for ``light.theta_I``; ``""`` for ``scene``)."""
    return key.split(".")[0] if "." in key else ""


def _num(x: float, kind: str = "float") -> str:
    """A bound, written as a multiple of pi where it is one (``pi/2``)."""
    if kind == "int":
        return str(int(x))
    for k in (1, 2, 3, 4, 6):
        m = x * k / math.pi
        if x and abs(m - round(m)) < 1e-12 and abs(round(m)) <= 12:
            n = round(m)
            head = {1: "", -1: "-"}.get(n, f"{n}*")
            return f"{head}pi" + (f"/{k}" if k > 1 else "")
    return f"{x:g}"


def _allowed(r: Rule) -> str:
    """The values a rule accepts, in words (``> 0``, ``11 to 100001``, ``euler, rk23``)."""
    if r.kind == "choice":
        return ", ".join(r.choices)
    if r.kind == "bool":
        return "true, false"
    if r.kind not in ("int", "float"):
        return "any text" if r.kind == "str" else ""
    if r.lo is not None and r.hi is not None and not (r.lo_open or r.hi_open):
        text = f"{_num(r.lo, r.kind)} to {_num(r.hi, r.kind)}"
    else:
        parts = []
        if r.lo is not None:
            parts.append(f"{'>' if r.lo_open else '>='} {_num(r.lo, r.kind)}")
        if r.hi is not None:
            parts.append(f"{'<' if r.hi_open else '<='} {_num(r.hi, r.kind)}")
        text = " and ".join(parts) or "any number"
    return text + (", or inf" if r.allow_inf else "")


def _all_rows() -> pd.DataFrame:
    defaults = flatten(DEFAULTS)
    rows = [
        {
            "key": key,
            "section": section_of(key),
            "type": r.kind,
            "default": defaults.get(key),
            "unit": r.unit,
            "allowed": _allowed(r),
            "description": describe(key),
        }
        for key, r in RULES.items()
    ]
    return pd.DataFrame(rows, columns=list(COLUMNS))


def _suggestion(text: str) -> str | None:
    """The section or key closest to a filter that matched nothing (difflib)."""
    by_name: dict[str, str] = {}
    for key in RULES:
        by_name.setdefault(key.lower(), key)
        by_name.setdefault(key.split(".")[-1].lower(), key)
        if section_of(key):
            by_name.setdefault(section_of(key).lower(), section_of(key))
    hit = difflib.get_close_matches(text.lower(), list(by_name), n=1)
    return by_name[hit[0]] if hit else None


def _select(rows: pd.DataFrame, text: str) -> pd.DataFrame:
    """The rows a filter selects: the key it names, else the section, else the keys whose
    name contains it, else those whose description does (case-insensitive)."""
    f = text.strip().lower()
    if not f:
        raise ValueError("schema: an empty filter (give a section, a key or a word)")
    keys, sections = rows["key"].str.lower(), rows["section"].str.lower()
    for mask in (
        keys == f,
        sections == f,
        keys.str.contains(f, regex=False),
        rows["description"].str.lower().str.contains(f, regex=False),
    ):
        if mask.any():
            return rows[mask].reset_index(drop=True)
    hint = _suggestion(f)
    raise ValueError(
        f"schema {text}: no config key, section or description matches"
        + (f" (did you mean {hint!r}?)" if hint else "")
    )


def schema(filter: str | None = None) -> pd.DataFrame:
    """The keys of a config, one row each (``rodsim schema``).

    Parameters
    ----------
    filter : str, optional
        A section (``light``), a dotted key (``light.theta_I``), or a word that the keys'
        names contain (``theta``) or, if none does, their descriptions (``rk23``); case does
        not matter.  All keys by default.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: ``key`` (dotted), ``section`` (``""`` at the top level),
        ``type`` (``int``, ``float``, ``choice``, ``str`` or ``bool``), ``default`` (the value of
        :data:`rodsim.runs.config_rules.DEFAULTS`; ``None`` where the scene sets it), ``unit`` (of
        lengths ``L``, of times ``tau``; ``""`` if none), ``allowed`` (the values accepted) and
        ``description``.

    Raises
    ------
    ValueError
        The filter matches nothing (the message suggests the closest section or key).
    """
    rows = _all_rows()
    return rows if filter is None else _select(rows, filter)


def schema_json(filter: str | None = None) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a config (:func:`rodsim.runs.config.json_schema`), or of
    the keys a filter selects (:func:`schema`) with the rest left out."""
    doc = json_schema()
    if filter is None:
        return doc
    out = {k: v for k, v in doc.items() if k != "properties"}
    out["description"] = f"the config keys that {filter!r} selects"
    out["properties"] = {}
    for key in schema(filter)["key"]:
        src, dst = doc, out
        for part in key.split("."):
            entry = src["properties"][part]
            if "properties" in entry:
                shell = {k: v for k, v in entry.items() if k != "properties"}
                dst = dst["properties"].setdefault(part, {**shell, "properties": {}})
            else:
                dst["properties"][part] = copy.deepcopy(entry)
            src = entry
    return out


def _default_text(key: str, value: Any) -> str:
    """A default as a config would write it (``per scene`` where the scene sets it)."""
    if value is None:
        return "per scene" if any(key in d for d in _scene_defaults()) else "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        short = f"{value:g}"
        return short if float(short) == value else repr(value)
    if value == "":
        return '""'
    return str(value)


def _scene_defaults() -> list[dict]:
    return [sec.scene_defaults for sec in SECTIONS.values()]


def _read_when(section: str) -> str:
    """When a section is read (``scene: ring``), or ``""`` when it always is."""
    if section in SECTIONS:
        return f"scene: {section}"
    if section in DRIVES:
        return f"drive: {section}"
    return ""


def _groups(rows: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The rows by section, in the order of the table."""
    order = list(dict.fromkeys(rows["section"]))
    return [(s, rows[rows["section"] == s]) for s in order]


def _cells(rows: pd.DataFrame) -> list[tuple[str, str, str, str, str]]:
    """``(key, type, default, unit, description; allowed)`` of each row, as text."""
    out = []
    for r in rows.itertuples(index=False):
        desc = r.description + (f"; allowed: {r.allowed}" if r.allowed else "")
        out.append((r.key, r.type, _default_text(r.key, r.default), r.unit, desc))
    return out


def schema_text(filter: str | None = None, width: int = 100) -> str:
    """The keys as a table for a terminal (``rodsim schema``), grouped by section.

    Parameters
    ----------
    filter : str, optional
        As :func:`schema`.
    width : int
        The terminal's width (columns; at least 60).  Descriptions wrap within it; when the
        table is too narrow for them beside the other columns, each goes under its key.
    """
    rows = schema(filter)
    width = max(int(width), 60)
    cells = _cells(rows)
    head = ("key", "type", "default", "unit", "description")
    widths = [max(len(c[i]) for c in [head, *cells]) for i in range(4)]
    fixed = sum(widths) + 2 * 4
    beside = width - fixed >= 30
    desc_width = width - fixed if beside else width - 4

    def line(parts: tuple[str, ...]) -> str:
        return "".join(p.ljust(w + 2) for p, w in zip(parts, widths, strict=False))

    out = [(line(head[:4]) + (head[4] if beside else "")).rstrip()]
    out.append("-" * (width if beside else fixed - 2))
    by_key = dict(zip(rows["key"], cells, strict=True))
    for section, group in _groups(rows):
        when = _read_when(section)
        out += ["", f"[{section or TOP}]" + (f" read only when {when}" if when else "")]
        for key in group["key"]:
            c = by_key[key]
            wrapped = textwrap.wrap(c[4], desc_width) or [""]
            if beside:
                out.append(line(c[:4]) + wrapped[0])
                out += [" " * fixed + w for w in wrapped[1:]]
            else:
                out.append(line(c[:4]).rstrip())
                out += ["    " + w for w in wrapped]
    return "\n".join(out) + "\n"


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def schema_markdown(filter: str | None = None) -> str:
    """The keys as markdown tables, one per section (the body of ``docs/config.md``)."""
    rows = schema(filter)
    out: list[str] = []
    for section, group in _groups(rows):
        when = _read_when(section)
        title = f"`{section}`" if section else TOP.capitalize()
        out += [f"## {title}" + (f" (read only when `{when}`)" if when else ""), ""]
        out += [
            "| key | type | default | unit | allowed | description |",
            "|---|---|---|---|---|---|",
        ]
        for r in group.itertuples(index=False):
            default = _default_text(r.key, r.default)
            default = default if r.default is None else f"`{default}`"
            cells = [f"`{r.key}`", r.type, default, r.unit, r.allowed, r.description]
            out.append("| " + " | ".join(_md(c) for c in cells) + " |")
        out.append("")
    return "\n".join(out)


REFERENCE_HEAD = """# Config keys

This file is generated by `rodsim schema --markdown > docs/config.md` from the rules in the
code: do not edit it by hand (`tests/test_schema.py` fails when it is not current).

Every key a config may set, by section, with its type, default, unit, the values it accepts
and what it means. `rodsim schema` prints the same table in a terminal (`rodsim schema light`
only the keys of `light`, `rodsim schema --json` the JSON Schema), and `KEY=VALUE` overrides
set any of them ([cli.md](cli.md)). Lengths are in `len`, the unit `rod.length` is given
in: with the default `rod.length: 1` that is the strip's length `L`, so that `Lambda` is in
`1/L`; a config with `rod.length: 20` (a 20 mm strip) gives every length in mm and `Lambda`
in 1/mm, and its physics depends only on `Lambda L` and `l_f / L`. Times are in units of
`tau` ([model.md](model.md)). A section read only by one scene or one drive is ignored by the
others, and `rodsim show` leaves it out.
"""
"""The text of ``docs/config.md`` above the tables."""


def config_reference() -> str:
    """The whole of ``docs/config.md`` (``rodsim schema --markdown``): a heading, what the
    file is, then :func:`schema_markdown` of every key."""
    return REFERENCE_HEAD + "\n" + schema_markdown()
