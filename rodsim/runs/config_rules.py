"""The config's rules: every key's default, type and range (:data:`DEFAULTS`, :data:`RULES`;
the scenes add their sections from :data:`rodsim.core.registry.SCENES`), the limits that
follow from the machine (:data:`MAX_SHAPE_ROWS`, :data:`MAX_STEADY_NODES`), and
:class:`ConfigError`.  Applying them is :mod:`rodsim.runs.validation`; reading and resolving a
config, :mod:`rodsim.runs.config`.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from rodsim import scenes  # noqa: F401 - importing the scenes registers them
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

__all__ = [
    "ACCURACY_FLOOR",
    "ConfigError",
    "DEFAULTS",
    "DRIVES",
    "ERROR_ESTIMATES",
    "MAX_CONFIG_BYTES",
    "MAX_SHAPE_ROWS",
    "MAX_STEADY_NODES",
    "MEMORY_GB",
    "MODEL_VERSION",
    "RULES",
    "SCENE_DEFAULTS",
    "SECTIONS",
    "SHAPE_ROW_BYTES",
    "memory_bytes",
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


def memory_bytes() -> int:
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


MEMORY_GB = memory_bytes() / 2**30
"""This machine's memory (GiB), which the largest output follows."""


MAX_SHAPE_ROWS = int(min(20_000_000, memory_bytes() // 4 // SHAPE_ROW_BYTES))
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


ACCURACY_FLOOR = 1e-10
"""The smallest ``time.accuracy`` (:data:`rodsim.runs.accuracy_plan.FLOOR`)."""


MAX_CONFIG_BYTES = 1 << 20
"""The largest config document read (1 MiB; a config is a few hundred bytes)."""


MODEL_VERSION = "rodsim-model-3"  # bumped: the beam's embedded error estimate
"""Bumped whenever a change alters results; part of every config key."""
