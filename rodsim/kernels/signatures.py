"""The compiled kernels' calling conventions: each entry point of :mod:`rodsim.kernels.jit` that
the backend calls, with the exact types of its arguments and of its result.

numba's JIT finds these types at the first call; compiling ahead of time (:mod:`rodsim.kernels.aot`)
needs them stated.  They are written in a small notation, read both by the build (into numba
types) and by the loader (into the checks that keep a call with other types off the
ahead-of-time code):

* ``f8``, ``i8``, ``b1`` -- a float64, an int64, a bool;
* ``F1``, ``F2``, ``I1``, ``I2``, ``U1`` -- C-contiguous float64 arrays of one and two
  dimensions, int64 arrays of one and two, a uint8 vector (``r`` appended: read only, which
  the kernel must not write; ``a`` appended, in a result only: of any layout);
* a Python tuple of these -- a tuple argument (or result) of those types.

No numba here: importing this module costs nothing.
"""

from __future__ import annotations

__all__ = ["ENTRIES", "GROUPS", "Spec"]

Spec = str | tuple
"""A type in the notation above."""

# the rod as the kernels take it: joint stiffness, joint lengths, the Hessian's diagonal and
# off-diagonal, the boundary angles (rodsim.kernels.backend.rod_arrays, CompiledSolver.rodt)
ROD: tuple = ("F1r", "F1r", "F1r", "F1r", "F1")
CONSTRAINT: tuple = ("i8", "f8", "F1")  # the number of end constraints, the step h, the offset
TOLERANCES: tuple = ("b1", "f8", "f8", "i8", "f8", "f8", "i8")
NEWTON_OUT: tuple = ("F1", "F1", "f8", "i8", "i8", "F1", "F2", "F2", "f8")
BLOCKS: tuple = ("F1r", "F1r", "F2")

ENTRIES: dict[str, tuple[tuple, Spec]] = {
    # name: (argument types, result type)
    "newton": (("F1", "F1", "F1", ROD, CONSTRAINT, TOLERANCES, "f8", "i8"), NEWTON_OUT),
    "solve_from": (
        ("F1", "F1", "F1", "F1", BLOCKS, "b1", "f8", "f8", ROD, CONSTRAINT, TOLERANCES),
        (NEWTON_OUT, "f8"),
    ),
    "predictor": (("F1r", "F1r", "F2r", "F1r", "f8", "F1r"), ("F1a", "F1", "b1")),
    "lowest_mode": (("F1r", "F1r", "F2r", "F1r", "f8"), ("f8", "F1", "i8")),
    "row_basis": (("F2r", "f8"), "F2"),
    "reduced_count": (("F1r", "F1r", "F2r", "f8"), "i8"),
    "node_tangents": (("F1r", "F1r", "I1r", "b1"), "F1"),
    "positions": (("F1r", "F1r", "I1r", "f8"), "F2"),
    "light_target": (("F1r", "F2r", "f8", "f8", "i8", "b1", "f8", "f8"), "F1"),
    "beam_observables": (("F1r", "F1r", "I1r", "f8", "f8"), ("f8", "f8")),
    "beam_block": (
        (
            "b1",
            "b1",
            "f8",
            "f8",
            ("f8", "f8"),
            "i8",
            ("F1", "F1", "F1", "F1", ("F1", "F1r", "F2"), "F1", "F1"),
            "f8",
            ("f8", "f8", "f8"),
            ("b1", "f8", "f8", "i8", "b1", "f8", "f8"),
            ("f8", "I1r", "I1r", "f8"),
            ROD,
            CONSTRAINT,
            TOLERANCES,
        ),
        (
            "i8",
            "i8",
            "F2",
            "F2",
            ("f8", "F1", "F1", "F1", "F1", "F1", "F2", "F1", "f8", "f8", "i8", "F1"),
            "i8",
        ),
    ),
    "periodic_spline": (("F2r", "f8"), "F2"),
    "csv_rows": (("I2r", "I1r", "U1"), "i8"),
    "ring_frame": (
        ("F1r", "F1r", "I1r", "f8", "f8", "f8", "b1", "F2r", "F2r", "F1r", "f8", "i8"),
        ("F2", "F1", "f8", "b1", "b1", "f8"),
    ),
}
"""Each entry point: its argument types and its result type."""

GROUPS: dict[str, tuple[str, ...]] = {
    "beam": ("beam_block", "beam_observables"),
    "text": ("csv_rows",),
    "rod": (
        "newton",
        "solve_from",
        "predictor",
        "lowest_mode",
        "row_basis",
        "reduced_count",
        "node_tangents",
        "positions",
        "light_target",
        "periodic_spline",
        "ring_frame",
    ),
}
"""The extension modules the entry points are built into, one process each: a two-core machine
builds two at once (the beam's block kernel alone takes as long as all the others; a table's
text, :mod:`rodsim.files.table_text`, is the smallest)."""
