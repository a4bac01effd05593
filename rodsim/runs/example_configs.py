"""The example configs shipped with rodsim: ``rodsim init`` (no click here).

The examples are the YAML files of ``configs/``, installed as the package ``rodsim.configs``;
an example is named by its file's stem (``ring_rolling``) or by a short name
(:data:`SHORT_NAMES`: ``beam``, ``ring``).  Its description is its first comment paragraph.
"""

from __future__ import annotations

import difflib
import errno
import os
import tempfile
import textwrap
from importlib.resources import files
from pathlib import Path

from rodsim.core.provenance import process_umask
from rodsim.core.table import pd

__all__ = [
    "SHORT_NAMES",
    "description",
    "example_name",
    "example_text",
    "examples",
    "examples_text",
    "write_example",
]

SHORT_NAMES: dict[str, str] = {"beam": "default", "ring": "ring_rolling"}
"""Short names of examples (``rodsim init beam``) and the stems they stand for."""

PACKAGE = "rodsim.configs"
"""The package that holds the example configs."""


def _configs() -> dict[str, str]:
    """The text of every shipped config, by stem (sorted)."""
    root = files(PACKAGE)
    texts = {p.name[:-5]: p for p in root.iterdir() if p.name.endswith(".yaml")}
    return {stem: texts[stem].read_text(encoding="utf-8") for stem in sorted(texts)}


def description(text: str) -> str:
    """The first comment paragraph of a config, as one line (``""`` if it has none): the
    ``#`` lines at its top, up to a blank or a bare ``#`` line."""
    lines = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line.startswith("#"):
            break
        body = line.lstrip("#").strip()
        if not body:
            break
        lines.append(body)
    return " ".join(" ".join(lines).split())


def examples() -> pd.DataFrame:
    """The shipped example configs, those with a short name first.

    Returns
    -------
    pandas.DataFrame
        Columns ``name`` (the stem), ``short`` (its short name, ``""`` if none),
        ``description`` (the first comment paragraph) and ``text`` (the YAML).
    """
    shipped = _configs()
    short = {stem: s for s, stem in SHORT_NAMES.items()}
    order = [s for s in SHORT_NAMES.values() if s in shipped]
    order += [s for s in shipped if s not in order]
    rows = [
        {
            "name": stem,
            "short": short.get(stem, ""),
            "description": description(shipped[stem]),
            "text": shipped[stem],
        }
        for stem in order
    ]
    return pd.DataFrame(rows, columns=["name", "short", "description", "text"])


def example_name(name: str) -> str:
    """The stem of the example ``name`` names: a short name, a stem, or a stem with its
    ``.yaml`` suffix.

    Raises
    ------
    ValueError
        No such example; the message suggests the closest name (difflib).
    """
    shipped = _configs()
    bare = name[:-5] if name.endswith(".yaml") else name
    stem = SHORT_NAMES.get(bare, bare)
    if stem in shipped:
        return stem
    hint = difflib.get_close_matches(bare, [*SHORT_NAMES, *shipped], n=1)
    raise ValueError(f"{name}: no such example" + (f" (did you mean {hint[0]!r}?)" if hint else ""))


def example_text(name: str) -> str:
    """The YAML text of an example (see :func:`example_name`; ``ValueError`` if none)."""
    return _configs()[example_name(name)]


def write_example(name: str, output: str | Path | None = None) -> Path:
    """Write an example config to a new file, and return its path.

    Parameters
    ----------
    name : str
        The example (:func:`example_name`).
    output : str or Path, optional
        The file to write; ``NAME.yaml`` in the current directory by default.

    Raises
    ------
    ValueError
        No such example (with a "did you mean").
    FileExistsError
        ``output`` exists (a file, a directory or a symbolic link, even a dangling one): an
        existing file is never overwritten.
    OSError
        The file cannot be written (its folder is missing, or read-only).
    """
    text = example_text(name)
    bare = name[:-5] if name.endswith(".yaml") else name
    target = Path(output) if output is not None else Path(f"{bare}.yaml")
    if os.path.lexists(target):
        what = (
            "a symbolic link"
            if target.is_symlink()
            else "a directory"
            if target.is_dir()
            else "a file"
        )
        raise FileExistsError(f"{target}: exists ({what}); rodsim never overwrites it")
    _write_new(target, text)
    return target


def _write_new(target: Path, text: str) -> None:
    """Write ``text`` as the new file ``target``, whole or not at all: into a temporary
    beside it, then linked to its name (which fails if the name exists: nothing is ever
    overwritten).  A full disk leaves no empty config behind."""
    target = Path(target)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.tmp-{os.getpid()}-", dir=target.parent)
    tmp = Path(name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~process_umask())
        try:
            os.link(tmp, target)
        except FileExistsError:  # created meanwhile, or a dangling symbolic link
            raise FileExistsError(f"{target}: exists; rodsim never overwrites it") from None
        except OSError as exc:  # no hard links here (FAT, some network mounts)
            if exc.errno not in (errno.EPERM, errno.EXDEV, errno.ENOTSUP, errno.EMLINK):
                raise
            _write_exclusive(target, text)
    finally:
        tmp.unlink(missing_ok=True)


def _write_exclusive(target: Path, text: str) -> None:
    """``open(target, "x")`` and write, removing the file again if the write fails."""
    try:
        fh = open(target, "x", encoding="utf-8", newline="")
    except FileExistsError:
        raise FileExistsError(f"{target}: exists; rodsim never overwrites it") from None
    try:
        with fh:
            fh.write(text)
    except BaseException:
        target.unlink(missing_ok=True)
        raise


def examples_text(width: int = 100) -> str:
    """The examples as a list for a terminal (``rodsim init --list``): each one's name, its
    short name beside it, and its whole description wrapped to ``width`` columns."""
    table = examples()
    labels = [
        n + (f" ({s})" if s else "") for n, s in zip(table["name"], table["short"], strict=True)
    ]
    indent = max(len(lab) for lab in labels) + 2 if labels else 2
    body = max(int(width) - indent, 30)
    out = []
    for label, desc in zip(labels, table["description"], strict=True):
        lines = textwrap.wrap(desc, body) or ["(no description)"]
        out.append(label.ljust(indent) + lines[0])
        out += [" " * indent + line for line in lines[1:]]
    return "\n".join(out) + ("\n" if out else "")
