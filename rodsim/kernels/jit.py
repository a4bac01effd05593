"""The compiled kernels by numba's JIT (``cache=True``): every entry point of
:mod:`rodsim.kernels.signatures`, and the kernels the tests compare with their numpy
references, gathered from the modules that hold them.

Importing this module loads numba (a second or more): :func:`rodsim.kernels.backend.kernels`
does so only where the kernels are not built ahead of time (:mod:`rodsim.kernels.aot`).

These are the same algorithms as the numpy reference, written as loops so that numba can
compile them; each function names its reference:

* :mod:`~rodsim.kernels.tridiagonal` -- LAPACK's ``dgtsv`` ported line by line (partial
  pivoting, the same choices as :func:`rodsim.mechanics.linalg.solve_kkt`), the bordered
  solve by Schur complement, Sturm counts of ``W - mu I`` (Golub & Van Loan section 8.4.1)
  with LAPACK's ``pivmin`` guard, and the reduced bases of the stability check;
* :mod:`~rodsim.kernels.newton` -- the rod (eq. 33-34) and its end-position constraint, the
  constrained Newton iteration with its line search
  (:func:`rodsim.mechanics.equilibrium.solve_equilibrium`), the tangent predictor
  (:class:`rodsim.stepping.dynamics.QuasiStatic`), the lowest reduced eigenpair by
  Rayleigh-quotient iteration certified by a count
  (:func:`rodsim.mechanics.stability.lowest_modes`);
* :mod:`~rodsim.kernels.geometry` -- node tangents and the Lambert target with local
  shadowing (:mod:`rodsim.mechanics.light`);
* :mod:`~rodsim.kernels.contact` -- the ring's contact point on a periodic cubic spline
  (:mod:`rodsim.scenes.ring_contact`);
* :mod:`~rodsim.kernels.beam_block` -- a block of the beam's time steps;
* :mod:`~rodsim.kernels.float_text` -- a table's CSV text (Ryu).

The rod is passed as arrays: joint stiffness ``jst`` and lengths ``jl``, the boundary angles
``ends = (left, right)`` (NaN for a free end) and the number of frozen segments at each end.
"""

from __future__ import annotations

from rodsim.kernels.beam_block import BLOCK_COLUMNS, beam_block
from rodsim.kernels.contact import periodic_spline, ring_frame, spline_at
from rodsim.kernels.float_text import csv_rows, put_repr
from rodsim.kernels.geometry import beam_observables, light_target, node_tangents, positions
from rodsim.kernels.newton import lowest_mode, newton, predictor, solve_from
from rodsim.kernels.tridiagonal import (
    gtsv,
    kkt_solve,
    lowest_eigenvalue,
    reduced_count,
    row_basis,
    sturm_count,
)

__all__ = [
    "BLOCK_COLUMNS",
    "beam_block",
    "beam_observables",
    "csv_rows",
    "gtsv",
    "kkt_solve",
    "light_target",
    "lowest_eigenvalue",
    "lowest_mode",
    "newton",
    "node_tangents",
    "periodic_spline",
    "positions",
    "predictor",
    "put_repr",
    "reduced_count",
    "ring_frame",
    "row_basis",
    "solve_from",
    "spline_at",
    "sturm_count",
]
