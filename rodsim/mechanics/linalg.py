"""O(N) linear algebra for tridiagonal-plus-few-constraints KKT systems.

The Newton step of the constrained equilibrium solves

``[W  A^T] [x]   [r]``
``[A   0 ] [y] = [c]``

with ``W`` symmetric tridiagonal (``M x M``) and ``A`` a ``k x M`` matrix, ``k`` small.  By
block elimination (Schur complement on the ``k`` constraint rows),

``W [x0, X] = [r, A^T]``,  ``S = A X``,  ``S y = A x0 - c``,  ``x = x0 - X y``,

one banded LU (LAPACK ``dgtsv``, partial pivoting, so ``W`` may be indefinite) with
``1 + k`` right-hand sides and a ``k x k`` dense solve: ``O(N k)`` work, no ``M x M``
matrix anywhere.  The inertia of ``K`` follows from Haynsworth's formula,
``In(K) = In(W) + In(-S)``, so the number of negative eigenvalues of the Hessian reduced to
the tangent space ``{u : A u = 0}`` is ``neg(W) + pos(S) - k`` (Nocedal & Wright, Numerical
Optimization, 2nd ed., Thm 16.3 and section 16.2).

Conditioning: ``W`` alone may be nearly singular while the KKT matrix is not (a buckled beam
carries an axial load close to an eigenvalue of the free bending operator; ``cond(W)`` is
3e8 at ``N = 1601``), and the elimination then loses ``log10 cond(W)`` digits *relative to
the right-hand side*.  Callers therefore solve for increments with a residual on the right
(:func:`rodsim.mechanics.equilibrium.solve_equilibrium`), so that the lost digits are digits of a
small correction.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

__all__ = [
    "KKTSolution",
    "SingularKKT",
    "lowest_eigenvalue",
    "scipy_linalg",
    "solve_kkt",
    "sturm_count",
    "tridiag_matvec",
]


@cache
def scipy_linalg():
    """``scipy.linalg`` (LAPACK's ``dgtsv``, ``dstebz``, the triangular and tridiagonal
    eigen-solvers), imported on first use: the numpy backend and the ring's travelling wave
    call it, a run on the compiled kernels or a command that draws or checks never does, and
    importing it costs 0.2 to 0.4 s."""
    import scipy.linalg  # deferred: see above

    return scipy.linalg


class SingularKKT(np.linalg.LinAlgError):
    """The tridiagonal block ``W`` or the Schur complement ``S`` is singular."""


@dataclass
class KKTSolution:
    x: np.ndarray
    y: np.ndarray
    schur: np.ndarray  # S = A W^{-1} A^T, k x k


def solve_kkt(
    diag: np.ndarray,
    off: np.ndarray,
    a: np.ndarray,
    r: np.ndarray,
    c: np.ndarray,
    dual_reg: float = 0.0,
) -> KKTSolution:
    """Solve the bordered tridiagonal system above in ``O(M k)``.

    Parameters
    ----------
    diag, off : ndarray
        Diagonal (``M``) and off-diagonal (``M - 1``) of the symmetric tridiagonal ``W``.
    a : ndarray, shape (k, M)
        Constraint Jacobian.
    r : ndarray, shape (M,)
    c : ndarray, shape (k,)
    dual_reg : float
        Optional regularisation ``-dual_reg I`` in the (2,2) block (for rank-deficient ``A``):
        the Schur system becomes ``(S + dual_reg I) y = A x0 - c``.

    Returns
    -------
    KKTSolution
        ``x``, ``y`` and the Schur complement ``S = A W^{-1} A^T`` (used for the inertia).

    Raises
    ------
    SingularKKT
        If ``W`` or ``S`` is numerically singular.
    """
    k = a.shape[0]
    rhs = np.empty((diag.size, 1 + k))
    rhs[:, 0] = r
    rhs[:, 1:] = a.T
    _, _, _, sol, info = scipy_linalg().lapack.dgtsv(off, diag, off, rhs)
    if info != 0:
        raise SingularKKT(f"tridiagonal block singular (dgtsv info={info})")
    x0 = sol[:, 0]
    if k == 0:
        return KKTSolution(x0, np.zeros(0), np.zeros((0, 0)))
    xa = sol[:, 1:]
    s = a @ xa
    rhs_y = a @ x0 - c
    if dual_reg:
        s = s + dual_reg * np.eye(k)
    if k == 2:  # closed form, the common case (one end-position or closure constraint)
        det = s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]
        if det == 0.0:
            raise SingularKKT("Schur complement singular")
        y = np.array(
            [
                (s[1, 1] * rhs_y[0] - s[0, 1] * rhs_y[1]) / det,
                (s[0, 0] * rhs_y[1] - s[1, 0] * rhs_y[0]) / det,
            ]
        )
    else:
        try:
            y = np.linalg.solve(s, rhs_y) if k > 1 else rhs_y / s[0]
        except np.linalg.LinAlgError as exc:  # pragma: no cover - exact singularity
            raise SingularKKT("Schur complement singular") from exc
    if not np.all(np.isfinite(y)):
        raise SingularKKT("Schur complement singular")
    return KKTSolution(x0 - xa @ y, y, s)


def tridiag_matvec(diag: np.ndarray, off: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``W v`` for a symmetric tridiagonal ``W = (diag, off)``."""
    w = diag * v
    w[:-1] += off * v[1:]
    w[1:] += off * v[:-1]
    return w


def sturm_count(diag: np.ndarray, off: np.ndarray, mu: float = 0.0) -> int:
    """Number of eigenvalues of the tridiagonal ``W`` below ``mu``.

    Sylvester's law of inertia applied to the ``LDL^T`` pivots of ``W - mu I`` (the Sturm
    sequence; Golub & Van Loan, Matrix Computations, section 8.4.1), evaluated by LAPACK's
    ``dstebz`` (range ``(vl, mu]`` from below the Gershgorin bound; an absolute tolerance wider
    than the interval stops it right after the counts, so no eigenvalue is refined).  An
    eigenvalue exactly at ``mu`` counts; callers use shifts that are not eigenvalues.
    """
    d = np.asarray(diag, dtype=float)
    e = np.asarray(off, dtype=float)
    if d.size == 1:
        return int(d[0] < mu)
    span = float(np.abs(d).max()) + (2.0 * float(np.abs(e).max()) if e.size else 0.0) + 1.0
    lo = min(-2.0 * span, mu - 1.0)
    m, _, _, _, info = scipy_linalg().lapack.dstebz(
        d, e, 1, lo, float(mu), 0, 0, 4.0 * (span + abs(mu)), "B"
    )
    if info != 0:  # pragma: no cover - LAPACK failure
        raise np.linalg.LinAlgError(f"dstebz failed (info={info})")
    return int(m)


def lowest_eigenvalue(diag: np.ndarray, off: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric tridiagonal ``W`` (LAPACK bisection, ``O(N)``)."""
    eigh = scipy_linalg().eigh_tridiagonal
    return float(eigh(diag, off, eigvals_only=True, select="i", select_range=(0, 0))[0])
