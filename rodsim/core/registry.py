"""What a config can name: the registries, and the rules of a config key.

A registry is a read-only mapping from a name (what a config writes, ``ring.contact:
node-shift``) to what the name stands for (a class, or the name itself) and one line of
documentation.  Each registry is filled by the module that implements its entries, when that
module is imported:

==================  ==================  =================================
registry            config key          filled by
==================  ==================  =================================
:data:`SCENES`      ``scene``           ``scenes/clamped.py``, ``scenes/ring.py``
:data:`BACKENDS`    ``solver.backend``  ``backend.py``
:data:`STEPPERS`    ``time.integrator`` ``steppers.py``
:data:`CONTACTS`    ``ring.contact``    ``ring_contact.py``
:data:`RING_METHODS` ``ring.method``    ``scenes/ring.py``
:data:`FACES`       ``light.faces``     ``light.py``
:data:`SHADOWING`   ``light.shadowing`` ``light.py``
:data:`PROFILES`    ``light.profile``   ``light.py``
:data:`PROGRAMS`    ``prescribed.program`` ``prescribed.py``
:data:`PATCH_SHAPES` ``prescribed.shape`` ``prescribed.py``
:data:`CLAMP_SCHEMES` ``rod.clamp``     ``rod.py``
==================  ==================  =================================

A scene registers itself with its config section (:class:`Section`: the section's defaults,
the :class:`Rule` of each key, and the defaults it gives keys of other sections), so that
:mod:`rodsim.runs.config` validates against the registries and never against the modules that fill
them: this module sits below the config and below the scenes (``docs/architecture.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "BACKENDS",
    "CLAMP_SCHEMES",
    "CONTACTS",
    "FACES",
    "PATCH_SHAPES",
    "PROFILES",
    "PROGRAMS",
    "RING_METHODS",
    "SCENES",
    "SHADOWING",
    "STEPPERS",
    "Entry",
    "Registry",
    "Rule",
    "Section",
    "rule",
]


@dataclass(frozen=True)
class Rule:
    """What a config key accepts, and what it means (for ``rodsim schema``).

    ``kind`` is one of ``int``, ``float``, ``choice``, ``str``, ``bool``; numbers are bounded
    by ``lo`` and ``hi`` (open bounds with ``lo_open``, ``hi_open``); a choice takes one of
    ``choices`` (a tuple, or a :class:`Registry` read when the config is validated).
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: Any = ()
    allow_inf: bool = False
    doc: str = ""
    unit: str = ""


def rule(kind: str, doc: str, unit: str = "", **kw: Any) -> Rule:
    """A :class:`Rule` written as ``rule("float", "what it is", "len", lo=0.0)``."""
    return Rule(kind, doc=doc, unit=unit, **kw)


POSITIVE: dict[str, Any] = {"lo": 0.0, "lo_open": True}
"""The bounds of a strictly positive number: ``rule("float", ..., **POSITIVE)``."""


@dataclass(frozen=True)
class Section:
    """A scene's config section.

    Parameters
    ----------
    name : str
        The section's key (``clamped``, ``ring``).
    defaults : dict
        Its keys' defaults.
    rules : dict
        The :class:`Rule` of each of its keys, by dotted key (``ring.window``).
    scene_defaults : dict
        Defaults this scene gives keys of other sections where the config leaves them unset,
        by dotted key; a callable is given the resolved config, and its docstring says what
        it computes (for the schema).
    unused : tuple of str
        Keys (dotted) or whole sections of the core config that this scene never reads
        (``rod.clamp`` for the ring, which has no clamps).

    What a scene reads follows from these declarations: the core config but its ``unused``
    keys, and its own section, never another scene's.  ``rodsim show`` prints only that
    (:func:`rodsim.runs.config.scene_view`).
    """

    name: str
    defaults: dict[str, Any]
    rules: dict[str, Rule]
    scene_defaults: dict[str, Any | Callable[[dict], Any]] = field(default_factory=dict)
    unused: tuple[str, ...] = ()


@dataclass(frozen=True)
class Entry:
    """One registered name: what it stands for, and its one line of documentation."""

    name: str
    value: Any
    doc: str
    section: Section | None = None


class Registry(Mapping):
    """The names a config key takes, in the order they were registered.

    A read-only mapping ``name -> value``; :meth:`register` adds a name (a name is registered
    once: a second registration of the same name is a programming error).
    """

    def __init__(self, key: str, what: str) -> None:
        self.key, self.what = key, what
        self._entries: dict[str, Entry] = {}

    def register(
        self, name: str, value: Any = None, doc: str = "", section: Section | None = None
    ) -> Any:
        """Register ``name`` (standing for ``value``, the name itself by default); returns
        ``value``, so that a class can be registered where it is defined."""
        if name in self._entries:
            raise ValueError(f"{self.key}: {name!r} is registered twice")
        value = name if value is None else value
        self._entries[name] = Entry(name, value, doc, section)
        return value

    def entry(self, name: str) -> Entry:
        """The :class:`Entry` of ``name`` (a ``KeyError`` naming the choices otherwise)."""
        try:
            return self._entries[name]
        except KeyError:
            raise KeyError(
                f"{self.key}: unknown {self.what} {name!r} (one of {', '.join(self)})"
            ) from None

    def entries(self) -> list[Entry]:
        return list(self._entries.values())

    def __getitem__(self, name: str) -> Any:
        return self.entry(name).value

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return repr(tuple(self._entries))


SCENES = Registry("scene", "scene")
BACKENDS = Registry("solver.backend", "backend")
STEPPERS = Registry("time.integrator", "integrator")
CONTACTS = Registry("ring.contact", "contact model")
RING_METHODS = Registry("ring.method", "ring method")
FACES = Registry("light.faces", "photo-active face")
SHADOWING = Registry("light.shadowing", "shadowing model")
PROFILES = Registry("light.profile", "light profile")
PROGRAMS = Registry("prescribed.program", "prescribed program")
PATCH_SHAPES = Registry("prescribed.shape", "patch shape")
CLAMP_SCHEMES = Registry("rod.clamp", "clamp discretisation")
