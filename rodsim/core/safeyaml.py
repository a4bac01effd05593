"""Strict, bounded YAML loading for configs (no numerics here).

PyYAML's safe loader constructs only plain data, but it still accepts three things a config
must not contain:

* **duplicate keys** -- the last one silently wins; here they are an error naming the key
  and its line;
* **alias bombs** -- aliases share one node, so a 600-byte document can describe a tree of
  billions of nodes, which expands when the config is flattened or copied; here the tree the
  aliases *describe* is measured on the composed node graph (memoised, so the measurement is
  linear in the document) and refused beyond :data:`MAX_NODES` nodes or :data:`MAX_DEPTH`
  levels, before anything is constructed; a recursive alias is refused too;
* **non-text input** -- bytes that are not UTF-8, or contain NUL, are refused instead of
  raising ``UnicodeDecodeError``;
* **base-60 numbers** -- YAML 1.1 reads ``8:20:2`` as ``8 * 3600 + 20 * 60 + 2 = 30002``
  (a sexagesimal integer); no config value is written so, and the habit it comes from
  (MATLAB's ``start:step:stop``) meant a range: refused as :class:`SexagesimalError`, which
  suggests the range.

A malformed document's error names its line and column (:func:`syntax_message`).

The document itself is bounded by :data:`MAX_BYTES`.
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = [
    "MAX_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "SexagesimalError",
    "YamlInputError",
    "decode",
    "load",
    "syntax_message",
]

MAX_BYTES = 1_000_000
"""Largest config document accepted (bytes)."""

MAX_NODES = 10_000
"""Largest number of nodes of the expanded document (a config has about 50)."""

MAX_DEPTH = 32
"""Deepest nesting accepted."""


class YamlInputError(ValueError):
    """A document that cannot be a config: the message says why (no location prefix)."""


class SexagesimalError(YamlInputError):
    """A plain scalar that YAML 1.1 reads as a base-60 number (``8:20:2``)."""

    def __init__(self, text: str) -> None:
        self.text = text
        super().__init__(sexagesimal_hint(text))


def sexagesimal_hint(text: str) -> str:
    """What ``8:20:2`` is read as, and the range it was likely meant to be."""
    parts = text.strip().split(":")
    value = yaml.safe_load(text)
    hint = ""
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        nums = []
    if len(nums) == 3:
        a, b, c = nums
        if all(float(x).is_integer() for x in nums) and c != 0:
            hint = (
                f"; for the values {a:g} to {b:g} in steps of {c:g} write "
                f"range({a:g},{b + (1 if c > 0 else -1):g},{c:g}) in a sweep"
            )
    elif len(nums) == 2:
        a, b = nums
        hint = f"; for values from {a:g} to {b:g} write linspace({a:g},{b:g},5) in a sweep"
    return (
        f"{text!r} is a base-60 number in YAML 1.1 ({value!r}), not a range{hint} "
        "(or quote it if it is text)"
    )


class _StrictLoader(yaml.SafeLoader):
    """Safe loader whose mappings refuse duplicate keys."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False):
    seen: dict[Any, int] = {}
    merges: list[int] = []
    for key_node, _ in node.value:
        if getattr(key_node, "tag", "") == "tag:yaml.org,2002:merge":
            merges.append(key_node.start_mark.line + 1)
            if len(merges) > 1:
                raise YamlInputError(
                    f"two '<<' merge keys in one mapping (line {merges[0]} and line "
                    f"{merges[1]}): the last would win; merge several with <<: [*a, *b]"
                )
            continue
        if not isinstance(key_node, yaml.ScalarNode):
            continue
        key = loader.construct_object(key_node, deep=True)
        line = key_node.start_mark.line + 1
        if key in seen:
            raise YamlInputError(
                f"duplicate key {key!r} (line {seen[key]} and line {line}): keep one of them"
            )
        seen[key] = line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _no_base60(kind: str):
    plain = getattr(yaml.SafeLoader, f"construct_yaml_{kind}")

    def construct(loader: _StrictLoader, node: yaml.ScalarNode):
        if ":" in str(node.value) and node.style is None:
            raise SexagesimalError(str(node.value))
        return plain(loader, node)

    return construct


for _kind in ("int", "float"):
    _StrictLoader.add_constructor(f"tag:yaml.org,2002:{_kind}", _no_base60(_kind))


def syntax_message(exc: yaml.YAMLError) -> str:
    """``expected ',' or ']', but got '<stream end>' at line 4, column 1 (while parsing a
    flow sequence that starts at line 2, column 8)``: the parser's problem, where it is, and
    what it was parsing, for a malformed document."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    text = str(problem) + (f" at {_where(mark)}" if mark is not None else "")
    context, cmark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    if context:
        text += f" ({context}" + (f" that starts at {_where(cmark)}" if cmark else "") + ")"
    return text


def _where(mark) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}"


def _measure(node: yaml.Node) -> None:
    """Refuse a node graph whose expanded tree is too large, too deep or recursive."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    active: set[int] = set()

    def visit(n: yaml.Node) -> None:
        key = id(n)
        if key in size:
            return
        if key in active:
            raise YamlInputError("recursive alias: an anchor refers to itself")
        active.add(key)
        children: list[yaml.Node] = []
        if isinstance(n, yaml.SequenceNode):
            children = list(n.value)
        elif isinstance(n, yaml.MappingNode):
            children = [c for pair in n.value for c in pair]
        for c in children:
            visit(c)
        active.discard(key)
        size[key] = 1 + sum(size[id(c)] for c in children)
        depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
        if size[key] > MAX_NODES:
            raise YamlInputError(
                f"the document expands to more than {MAX_NODES} nodes (aliases repeat "
                "anchored content): a config has a few dozen keys"
            )
        if depth[key] > MAX_DEPTH:
            raise YamlInputError(f"the document is nested more than {MAX_DEPTH} levels deep")

    visit(node)


def decode(data: bytes) -> str:
    """UTF-8 text of a config file (a byte-order mark is allowed), or :class:`YamlInputError`."""
    if len(data) > MAX_BYTES:
        raise YamlInputError(f"file is {len(data)} bytes; a config is at most {MAX_BYTES}")
    if b"\x00" in data:
        raise YamlInputError("binary file (contains NUL bytes), not a YAML config")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise YamlInputError(
            f"not UTF-8 text (invalid byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None


def load(text: str) -> Any:
    """Parse one YAML document strictly (see the module docstring).

    Returns
    -------
    object
        Plain data (``None`` for an empty document).

    Raises
    ------
    YamlInputError
        Duplicate keys, alias bombs, recursion, excessive size or depth.
    yaml.YAMLError
        Malformed YAML.
    """
    if len(text) > MAX_BYTES:
        raise YamlInputError(f"document is {len(text)} characters; a config is at most {MAX_BYTES}")
    loader = _StrictLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:
            raise YamlInputError(
                f"the document is nested more than {MAX_DEPTH} levels deep"
            ) from None
        if node is None:
            return None
        _measure(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()
