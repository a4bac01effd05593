"""O(N) linear algebra for tridiagonal-plus-few-constraints KKT systems.

The Newton step of the constrained equilibrium solves

``[W  A^T] [x]   [r]``
``[A   0 ] [y] = [c]``

with ``W`` symmetric tridiagonal (``M x M``) and ``A`` a ``k x M`` matrix, ``k`` small.  By
block elimination (Schur complement on the ``k`` constraint rows),

``W [x0, X] = [r, A^T]``,  ``S = A X``,  ``S y = A x0 - c``,  ``x = x0 - X y``,

one banded LU (LAPACK ``dgttrf``/``dgttrs``, partial pivoting, so ``W`` may be indefinite) with
``1 + k`` right-hand sides and a ``k x k`` dense solve: ``O(N k)`` work, no ``M x M``
matrix anywhere.  The inertia of ``K`` follows from Haynsworth's formula,
``In(K) = In(W) + In(-S)``, so the number of negative eigenvalues of the Hessian reduced to
the tangent space ``{u : A u = 0}`` is ``neg(W) + pos(S) - k`` (Nocedal & Wright, Numerical
Optimization, 2nd ed., Thm 16.3 and section 16.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

__all__ = [
    "KKTSolution",
    "SingularKKT",
    "lowest_eigenvalue",
    "solve_kkt",
    "sturm_count",
    "tridiag_matvec",
]

_dgttrf = lapack.dgttrf
_dgttrs = lapack.dgttrs
_EPS = float(np.finfo(float).eps)


class SingularKKT(np.linalg.LinAlgError):
    """The tridiagonal block ``W`` or the Schur complement ``S`` is singular."""


@dataclass
class KKTSolution:
    x: np.ndarray
    y: np.ndarray
    schur: np.ndarray  # S = A W^{-1} A^T, k x k
    refinements: int = 0


def solve_kkt(
    diag: np.ndarray,
    off: np.ndarray,
    a: np.ndarray,
    r: np.ndarray,
    c: np.ndarray,
    dual_reg: float = 0.0,
    max_refine: int = 3,
) -> KKTSolution:
    """Solve the bordered tridiagonal system above in ``O(M k)``.

    ``W`` itself may be nearly singular while the KKT matrix is not: a buckled beam carries
    an axial load close to an eigenvalue of the unconstrained bending operator, and
    ``cond(W)`` grows like ``N^3`` (3e8 at ``N = 1601``).  The block elimination then loses
    ``log10 cond(W)`` digits, so the solution is polished by iterative refinement on the full
    bordered system, reusing the LU factors (Higham, Accuracy and Stability of Numerical
    Algorithms, 2nd ed., ch. 12): while the residual exceeds ``64 eps`` times the scale of
    the terms, solve for a correction (at most ``max_refine`` times).  Each refinement is one
    extra ``O(M)`` triangular solve.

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
    max_refine : int
        Cap on refinement steps (0 disables them).

    Returns
    -------
    KKTSolution
        ``x``, ``y``, the Schur complement ``S = A W^{-1} A^T`` (used for the inertia) and
        ``refinements``, the number of refinement steps taken.

    Raises
    ------
    SingularKKT
        If ``W`` or ``S`` is numerically singular.
    """
    k = a.shape[0]
    dl, d, du, du2, ipiv, info = _dgttrf(off, diag, off)
    if info != 0:
        raise SingularKKT(f"tridiagonal block singular (dgttrf info={info})")
    rhs = np.empty((diag.size, 1 + k))
    rhs[:, 0] = r
    rhs[:, 1:] = a.T
    sol, info = _dgttrs(dl, d, du, du2, ipiv, rhs)
    x0 = sol[:, 0]
    if k == 0:
        s = np.zeros((0, 0))
        x, y = x0, np.zeros(0)
    else:
        xa = sol[:, 1:]
        s = a @ xa
        if dual_reg:
            s = s + dual_reg * np.eye(k)
        sinv = _inverse(s)
        y = sinv @ (a @ x0 - c)
        x = x0 - xa @ y
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise SingularKKT("KKT system singular (non-finite solution)")
    refinements = 0
    if max_refine:
        # residual of the bordered system, and the scale of its terms (for the stopping test)
        scale_r = float(np.abs(diag).max()) * float(np.abs(x).max()) + float(np.abs(r).max())
        for _ in range(max_refine):
            r1 = r - tridiag_matvec(diag, off, x)
            if k:
                r1 -= y @ a
                r2 = c - a @ x
                if dual_reg:
                    r2 += dual_reg * y
            if float(np.abs(r1).max()) <= 64 * _EPS * scale_r and (
                not k
                or float(np.abs(r2).max())
                <= 64 * _EPS * (float(np.abs(c).max()) + 1e-300)
                + 64 * _EPS * float(np.abs(a).max()) * float(np.abs(x).max())
            ):
                break
            z, _ = _dgttrs(dl, d, du, du2, ipiv, r1)
            if k:
                dy = sinv @ (a @ z - r2)
                x = x + (z - xa @ dy)
                y = y + dy
            else:
                x = x + z
            refinements += 1
    return KKTSolution(x, y, s, refinements)


def _inverse(s: np.ndarray) -> np.ndarray:
    """Inverse of the small Schur complement (closed form for ``k <= 2``)."""
    k = s.shape[0]
    if k == 1:
        if s[0, 0] == 0.0:
            raise SingularKKT("Schur complement singular")
        return 1.0 / s
    if k == 2:  # the common case: one end-position or closure constraint
        det = s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]
        if det == 0.0 or not np.isfinite(det):
            raise SingularKKT("Schur complement singular")
        return np.array([[s[1, 1], -s[0, 1]], [-s[1, 0], s[0, 0]]]) / det
    try:
        return np.linalg.inv(s)
    except np.linalg.LinAlgError as exc:  # pragma: no cover - exact singularity
        raise SingularKKT("Schur complement singular") from exc


def tridiag_matvec(diag: np.ndarray, off: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``W v`` for a symmetric tridiagonal ``W = (diag, off)``."""
    w = diag * v
    w[:-1] += off * v[1:]
    w[1:] += off * v[:-1]
    return w


def sturm_count(diag: np.ndarray, off: np.ndarray, mu: float = 0.0) -> int:
    """Number of eigenvalues of the tridiagonal ``W`` strictly below ``mu``.

    Sylvester's law of inertia applied to the ``LDL^T`` pivots of ``W - mu I``
    (the Sturm sequence; Golub & Van Loan, Matrix Computations, section 8.4.1).
    """
    d = (diag - mu).tolist()
    e2 = (off * off).tolist()
    tiny = 1e-300
    q = d[0]
    count = 1 if q < 0 else 0
    for i in range(1, len(d)):
        if q == 0.0:
            q = tiny
        q = d[i] - e2[i - 1] / q
        if q < 0:
            count += 1
    return count


def lowest_eigenvalue(diag: np.ndarray, off: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric tridiagonal ``W`` (LAPACK bisection, ``O(N)``)."""
    from scipy.linalg import eigh_tridiagonal

    return float(eigh_tridiagonal(diag, off, eigvals_only=True, select="i", select_range=(0, 0))[0])
