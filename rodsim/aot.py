"""The compiled kernels ahead of time: extension modules built once from :mod:`rodsim.kernels`,
loaded in a millisecond, with no numba in the process.

numba's JIT costs a run, on every new process, about 0.6 s to import numba, 0.5 s to set up
its compiler and 0.1 s to load each cached kernel: more than the default run's compute.  The
same kernels compiled ahead of time (numba's ``pycc``, for the generic model of the machine's
architecture, so that the code and its results do not depend on the CPU it was built on) are
plain extension modules.  ``make install`` builds them (``python -m rodsim.aot_build``, about
half a minute on two cores, the modules of :data:`~rodsim.kernel_signatures.GROUPS` in
parallel).

Each module's file name carries a digest of the kernels' source and of their signatures: a
module built from other source is never loaded.  Where none is built for this source, or
``$RODSIM_KERNELS=jit``, the backend uses numba's JIT as before (:func:`rodsim.backend.kernels`).

A call whose arguments are not of the declared types (:mod:`rodsim.kernel_signatures`) goes to
the JIT kernel, which takes any types: ahead-of-time code never sees an array of another layout
or type.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import sysconfig
import types
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np

from rodsim.kernel_signatures import ENTRIES, GROUPS, Spec

__all__ = [
    "CHOICES",
    "ENV",
    "build_dir",
    "choice",
    "digest",
    "load",
    "load_module",
    "module_path",
    "wrap",
]

ENV = "RODSIM_KERNELS"
"""``jit``: numba's JIT kernels; ``aot``: the built modules, an error where they are not built;
``auto`` (or unset): the built modules where they are built, else the JIT."""

CHOICES = ("auto", "aot", "jit")

DIR_ENV = "RODSIM_KERNEL_DIR"
"""Where the modules are built and looked for (default: ``_build`` in the package)."""

HERE = Path(__file__).resolve().parent
SOURCES = ("kernels.py", "kernel_signatures.py", "aot_build.py")


def digest() -> str:
    """The first 16 hex digits of the SHA-256 of the kernels' source, their signatures, the
    build and numpy's version: what a built module must have been built from."""
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((HERE / name).read_bytes())
    h.update(np.__version__.encode())
    return h.hexdigest()[:16]


def build_dir() -> Path:
    """The directory of the built modules."""
    return Path(os.environ.get(DIR_ENV) or HERE / "_build")


def module_name(group: str) -> str:
    return f"_kernels_{group}_{digest()}"


def module_path(group: str) -> Path:
    """Where the module of ``group`` for the current source is (or would be) built."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    return build_dir() / f"{module_name(group)}{suffix}"


# --------------------------------------------------------------------------- argument checks

_SCALARS: dict[str, tuple[type, ...]] = {
    "f8": (float, int, np.floating, np.integer),
    "i8": (int, np.integer),
    "b1": (bool, np.bool_),
}
_ARRAYS: dict[str, tuple[np.dtype, int]] = {
    "F1": (np.dtype(np.float64), 1),
    "F2": (np.dtype(np.float64), 2),
    "I1": (np.dtype(np.int64), 1),
}


def _matches(spec: Spec, value) -> bool:
    """Whether ``value`` is of type ``spec`` (:mod:`rodsim.kernel_signatures`)."""
    if isinstance(spec, tuple):
        return (
            isinstance(value, tuple)
            and len(value) == len(spec)
            and all(_matches(s, v) for s, v in zip(spec, value, strict=True))
        )
    if spec in _SCALARS:
        return isinstance(value, _SCALARS[spec]) and not (
            spec != "b1" and isinstance(value, (bool, np.bool_))
        )
    dtype, ndim = _ARRAYS[spec.rstrip("r")]
    return (
        type(value) is np.ndarray
        and value.dtype == dtype
        and value.ndim == ndim
        and value.flags.c_contiguous
        and (spec.endswith("r") or value.flags.writeable)
    )


def wrap(name: str, compiled: Callable, jit: Callable) -> Callable:
    """``compiled`` for a call whose arguments are of the declared types of ``name``, else
    ``jit()`` (the JIT kernel, loaded then)."""
    spec = ENTRIES[name][0]

    def call(*args):
        if len(args) == len(spec) and all(_matches(s, a) for s, a in zip(spec, args, strict=True)):
            return compiled(*args)
        return jit()(*args)

    call.__name__ = call.__qualname__ = name
    call.__doc__ = f"rodsim.kernels.{name}, compiled ahead of time."
    return call


def load_module(group: str):
    """The built module of ``group`` for the current source, or None if there is none or it
    does not load (a damaged file)."""
    path = module_path(group)
    if not path.is_file():
        return None
    name = module_name(group)
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    try:
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except (ImportError, OSError):
        return None
    if not all(hasattr(module, name) for name in GROUPS[group]):
        return None
    return module


def _jit(name: str) -> Callable[[], Callable]:
    def get():
        from rodsim import kernels  # deferred: numba, for a call the built modules cannot take

        return getattr(kernels, name)

    return get


def choice() -> str:
    """``$RODSIM_KERNELS`` (:data:`CHOICES`; ``auto`` if unset)."""
    value = os.environ.get(ENV, "").strip().lower() or "auto"
    if value not in CHOICES:
        raise ValueError(f"{ENV}={value!r}: expected one of {', '.join(CHOICES)}")
    return value


@cache
def load() -> types.SimpleNamespace | None:
    """The built kernels, one function per entry of :data:`ENTRIES`, or None if a module is
    missing for the current source (or ``$RODSIM_KERNELS`` is ``jit``).

    Raises
    ------
    RuntimeError
        ``$RODSIM_KERNELS`` is ``aot`` and a module is not built for the current source.
    """
    if choice() == "jit":
        return None
    functions = {}
    for group, names in GROUPS.items():
        module = load_module(group)
        if module is None:
            if choice() == "aot":
                raise RuntimeError(
                    f"{ENV}=aot, but the kernels are not built for this source ("
                    f"{module_path(group)} is missing or damaged): run `python -m rodsim.aot_build`"
                )
            return None
        for name in names:
            functions[name] = wrap(name, getattr(module, name), _jit(name))
    return types.SimpleNamespace(**functions, ahead_of_time=True)
