"""The compiled kernels ahead of time: extension modules built once from :mod:`rodsim.kernels.jit`,
loaded in a millisecond, with no numba in the process.

numba's JIT costs a run, on every new process, about 0.6 s to import numba, 0.5 s to set up
its compiler and 0.1 s to load each cached kernel: more than the default run's compute.  The
same kernels compiled ahead of time (numba's ``pycc``, for the generic model of the machine's
architecture, so that the code and its results do not depend on the CPU it was built on) are
plain extension modules.  ``make kernels`` builds them (``python -m rodsim.kernels.build``, about
half a minute on two cores, the modules of :data:`~rodsim.kernels.signatures.GROUPS` in
parallel).

Each module's file name carries a digest of the kernels' source and of their signatures: a
module built from other source is never loaded.  Where none is built for this source, or
``$RODSIM_KERNELS=jit``, the backend uses numba's JIT as before
(:func:`rodsim.kernels.backend.kernels`).

A call whose arguments are not of the declared types (:mod:`rodsim.kernels.signatures`) goes to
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

from rodsim.kernels.signatures import ENTRIES, GROUPS, Spec

__all__ = [
    "CHOICES",
    "ENV",
    "build_dir",
    "check_source",
    "checker",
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
SOURCES = (
    *("tridiagonal.py", "newton.py", "geometry.py", "contact.py", "beam_block.py"),
    *("float_text.py", "jit.py", "signatures.py", "build.py"),
)
"""The files of this folder a built module is compiled from (the kernels, their signatures and
the build): a change to any of them is a new digest."""


@cache
def digest() -> str:
    """The first 16 hex digits of the SHA-256 of the kernels' source, their signatures, the
    build and numpy's version: what a built module must have been built from (once per
    process)."""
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

_SCALARS: dict[str, frozenset] = {
    "f8": frozenset({float, int, np.float64, np.float32, np.int64, np.int32}),
    "i8": frozenset({int, np.int64, np.int32}),
    "b1": frozenset({bool, np.bool_}),
}
_ARRAYS: dict[str, tuple[str, int]] = {
    "F1": ("_F8", 1),
    "F2": ("_F8", 2),
    "I1": ("_I8", 1),
    "I2": ("_I8", 2),
    "U1": ("_U8", 1),
}
_NAMES = {
    "_nd": np.ndarray,
    "_F8": np.dtype(np.float64),
    "_I8": np.dtype(np.int64),
    "_U8": np.dtype(np.uint8),
    **{f"_{k}": v for k, v in _SCALARS.items()},
}


def check_source(spec: Spec, expr: str) -> str:
    """A Python expression, true when ``expr`` is of type ``spec``
    (:mod:`rodsim.kernels.signatures`): a scalar of one of the exact types of
    :data:`_SCALARS` (a bool is no number), a C-contiguous array of the exact dtype and
    dimension (writable unless read only is declared), a tuple of these."""
    if isinstance(spec, tuple):
        parts = [f"type({expr}) is tuple", f"len({expr}) == {len(spec)}"]
        parts += [check_source(s, f"{expr}[{i}]") for i, s in enumerate(spec)]
        return "(" + " and ".join(parts) + ")"
    if spec in _SCALARS:
        return f"type({expr}) in _{spec}"
    dtype, ndim = _ARRAYS[spec.rstrip("r")]
    writable = "" if spec.endswith("r") else " and _f.writeable"
    return (
        f"(type({expr}) is _nd and {expr}.dtype == {dtype} and {expr}.ndim == {ndim} "
        f"and (_f := {expr}.flags).c_contiguous{writable})"
    )


def checker(name: str) -> Callable[..., bool]:
    """``check(*args)``: whether the arguments are of the declared types of ``name``, one
    flat expression compiled once (a kernel is called thousands of times a run)."""
    spec = ENTRIES[name][0]
    args = [f"a{i}" for i in range(len(spec))]
    body = " and ".join(check_source(s, a) for s, a in zip(spec, args, strict=True))
    return eval(f"lambda {', '.join(args)}: {body}", dict(_NAMES))  # noqa: S307 - our own text


def wrap(name: str, compiled: Callable, jit: Callable) -> Callable:
    """``compiled`` for a call whose arguments are of the declared types of ``name``, else
    ``jit()`` (the JIT kernel, loaded then)."""
    n_args, check = len(ENTRIES[name][0]), checker(name)

    def call(*args):
        if len(args) == n_args and check(*args):
            return compiled(*args)
        return jit()(*args)

    call.__name__ = call.__qualname__ = name
    call.__doc__ = f"rodsim.kernels.jit.{name}, compiled ahead of time."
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
    if not all(hasattr(module, entry) for entry in GROUPS[group]):
        return None
    return module


def _jit(name: str) -> Callable[[], Callable]:
    def get():
        from rodsim.kernels import (
            jit as kernels,  # deferred: numba, for a call the built modules cannot take
        )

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
                    f"{module_path(group)} is missing or damaged): "
                    "run `python -m rodsim.kernels.build`"
                )
            return None
        for name in names:
            functions[name] = wrap(name, getattr(module, name), _jit(name))
    return types.SimpleNamespace(**functions, ahead_of_time=True)
