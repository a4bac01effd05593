"""Stability of constrained equilibria (supplement, section B).

An equilibrium ``theta`` with multipliers ``lam`` is stable when the Lagrangian Hessian

``W = Hess E + sum_i lam_i Hess c_i``

is positive definite on the tangent space ``T = {u : A u = 0}`` of the constraints
(``A = dc/dtheta``).  The supplement projects with a Gram-Schmidt projector ``P`` and takes the
eigenvalues of ``P W P``, dropping the ``m`` structural zeros; a non-positive remaining
eigenvalue means the state can snap.

Here ``W`` is tridiagonal and ``A`` has a few rows, so we never form ``P W P``:

* :func:`reduced_count` counts the reduced eigenvalues below ``mu`` exactly, with Sylvester's
  inertia of the bordered matrix ``[W - mu I, A^T; A, 0]`` (Haynsworth:
  ``count = neg(W - mu I) + pos(A (W - mu I)^{-1} A^T) - k``), ``O(N)``;
* :func:`lowest_modes` finds the lowest eigenpairs by constrained Rayleigh-quotient
  iteration (each step one ``O(N)`` bordered solve), certified by :func:`reduced_count`, with
  bisection on the count when the iteration lands on a higher eigenvalue.  Further modes are
  found by adding the previous ones as extra rows of ``A`` (their orthogonal complement).

:func:`projected_eigenvalues_dense` is the supplement's dense construction, kept as the
reference for tests and small problems.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rodsim.mechanics.linalg import SingularKKT, solve_kkt, sturm_count, tridiag_matvec

__all__ = [
    "Modes",
    "row_basis",
    "lowest_modes",
    "projected_eigenvalues_dense",
    "reduced_count",
]


def _n_positive(s: np.ndarray) -> int:
    k = s.shape[0]
    if k == 0:
        return 0
    if k == 1:
        return int(s[0, 0] > 0)
    if k == 2:
        tr = s[0, 0] + s[1, 1]
        det = s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]
        if det < 0:
            return 1
        return 2 if tr > 0 else 0
    return int(np.sum(np.linalg.eigvalsh(0.5 * (s + s.T)) > 0))


def row_basis(a: np.ndarray, rtol: float = 1e-10) -> np.ndarray:
    """Orthonormal basis of the row space of ``A`` (``k x M``, ``k`` small), ``O(M k^2)``.

    Modified Gram-Schmidt with one re-orthogonalisation pass ("twice is enough", Giraud et
    al., Numer. Math. 101, 2005), the supplement's own construction (section B).  Dependent
    or vanishing constraint gradients (e.g. ``dc_x/dtheta = 0`` on a straight beam) are
    dropped: a row whose remainder is below ``rtol`` times the largest row norm.
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    if a.shape[0] == 0:
        return a
    norms = np.sqrt(np.einsum("ij,ij->i", a, a))
    floor = rtol * max(float(norms.max()), 1e-300)
    basis: list[np.ndarray] = []
    for row, nrm in zip(a, norms, strict=True):
        if nrm <= floor:
            continue
        v = row / nrm
        for _ in range(2):
            for b in basis:
                v = v - (v @ b) * b
        nv = float(np.sqrt(v @ v))
        if nv * nrm <= floor:
            continue
        basis.append(v / nv)
    return np.array(basis) if basis else np.zeros((0, a.shape[1]))


def reduced_count(diag: np.ndarray, off: np.ndarray, a: np.ndarray, mu: float = 0.0) -> int:
    """Number of eigenvalues below ``mu`` of ``W`` reduced to ``{u : A u = 0}``.

    Parameters
    ----------
    diag, off : ndarray
        Tridiagonal Lagrangian Hessian ``W``.
    a : ndarray, shape (k, M)
        Constraint Jacobian (dependent rows are dropped).
    mu : float
        Shift.

    Returns
    -------
    int
        ``neg(W - mu I) + pos(A (W - mu I)^{-1} A^T) - k``.
    """
    return _count(diag, off, row_basis(a), mu)


def _count(diag, off, basis, mu):
    """:func:`reduced_count` for an orthonormal ``basis`` of the constraint rows."""
    k = basis.shape[0]
    shift = mu
    for attempt in range(4):
        try:
            d = diag - shift
            sol = solve_kkt(d, off, basis, np.zeros(diag.size), np.zeros(k))
            return sturm_count(diag, off, shift) + _n_positive(sol.schur) - k
        except SingularKKT:
            shift = mu - (1e-13 * (1 + abs(mu))) * 10.0**attempt
    raise SingularKKT("cannot count reduced eigenvalues: shifted matrix singular")


@dataclass
class Modes:
    """Lowest eigenpairs of the reduced Lagrangian Hessian.

    Attributes
    ----------
    values : ndarray, shape (n,)
        Eigenvalues in increasing order (units of energy per rad^2, ``B / L``).
    vectors : ndarray, shape (M, n)
        Unit eigenvectors in the free angles (tangent to the constraints).
    count_below_zero : int
        Number of negative reduced eigenvalues (0 means stable).
    """

    values: np.ndarray
    vectors: np.ndarray
    count_below_zero: int


def _rqi(diag, off, a, v, mu, tol, maxiter=30):
    """Constrained Rayleigh-quotient iteration from (v, mu)."""
    k = a.shape[0]
    zeros = np.zeros(k)
    scale = max(1.0, float(np.max(np.abs(diag))))
    for _ in range(maxiter):
        try:
            sol = solve_kkt(diag - mu, off, a, v, zeros)
        except SingularKKT:
            mu = mu + 1e-12 * scale
            continue
        w = sol.x
        nw = np.linalg.norm(w)
        if not np.isfinite(nw) or nw == 0:
            break
        v = w / nw
        wv = tridiag_matvec(diag, off, v)
        mu_new = float(v @ wv)
        # residual projected on the tangent space
        r = wv - mu_new * v
        r = r - (a @ r) @ a if k else r  # rows of a orthonormal (row_basis)
        mu = mu_new
        if np.linalg.norm(r) <= tol * scale:
            return v, mu, True
    return v, mu, False


def lowest_modes(
    diag: np.ndarray,
    off: np.ndarray,
    a: np.ndarray,
    n: int = 1,
    v0: np.ndarray | None = None,
    tol: float = 1e-10,
) -> Modes:
    """Lowest ``n`` eigenpairs of ``W`` restricted to ``{u : A u = 0}``, in ``O(N)`` each.

    Parameters
    ----------
    diag, off : ndarray
        Tridiagonal Lagrangian Hessian ``W`` (``M`` and ``M - 1`` entries).
    a : ndarray, shape (k, M)
        Constraint Jacobian.
    n : int
        Number of modes wanted.
    v0 : ndarray, optional
        Starting guess for the lowest mode (e.g. the previous time step's), shape ``(M,)``.
    tol : float
        Relative tolerance on the projected residual ``|P (W v - mu v)| / max|W|``.

    Returns
    -------
    Modes
    """
    m = diag.size
    a = row_basis(np.atleast_2d(np.asarray(a, dtype=float)).reshape(-1, m))
    values, vectors = [], []
    aa = a
    lo_bound = float(np.min(diag) - 2 * np.max(np.abs(off), initial=0.0))
    hi_bound = float(np.max(diag) + 2 * np.max(np.abs(off), initial=0.0))
    for j in range(n):
        if j == 0 and v0 is not None:
            v = np.asarray(v0, dtype=float).copy()
        else:
            s = (np.arange(m) + 0.5) / m
            v = np.sin(np.pi * (j + 1) * s) + 0.1 * np.cos(np.pi * (j + 2) * s)
        if aa.shape[0]:
            v = v - (aa @ v) @ aa
        v /= np.linalg.norm(v)
        mu = float(v @ tridiag_matvec(diag, off, v))
        v, mu, ok = _rqi(diag, off, aa, v, mu, tol)
        eps = 1e-9 * max(1.0, abs(mu), hi_bound - lo_bound) * 1e-3
        # certify it is the lowest: nothing below mu - eps
        lo, hi = lo_bound, mu - eps
        certified = ok and _count(diag, off, aa, hi) == 0
        if not certified:
            if not ok:
                hi = hi_bound
            # bisection on the count to isolate the lowest eigenvalue, then RQI from there
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if _count(diag, off, aa, mid) >= 1:
                    hi = mid
                else:
                    lo = mid
                if hi - lo <= 1e-6 * max(1.0, abs(hi)):
                    break
            mu = 0.5 * (lo + hi)
            # inverse iteration at that shift, then RQI
            for _ in range(3):
                try:
                    w = solve_kkt(
                        diag - (mu - 1e-7 * max(1, abs(mu))), off, aa, v, np.zeros(aa.shape[0])
                    ).x
                except SingularKKT:
                    break
                v = w / np.linalg.norm(w)
            v, mu, ok = _rqi(diag, off, aa, v, float(v @ tridiag_matvec(diag, off, v)), tol)
        values.append(mu)
        vectors.append(v)
        if j == 0:
            # nothing below mu - eps (certified): then nothing below 0 either if that is lower
            count0 = 0 if certified and hi >= 0.0 else _count(diag, off, a, 0.0)
        aa = row_basis(np.vstack((aa, v[None, :])))
    return Modes(np.array(values), np.column_stack(vectors), count0)


def projected_eigenvalues_dense(diag: np.ndarray, off: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Reference: the supplement's ``P W P`` with a Gram-Schmidt projector (section B).

    ``v_1 = grad c_1 / |grad c_1|``, ``v_k`` = Gram-Schmidt of ``grad c_k``,
    ``P = I - sum v_i v_i^T``.  Of the eigenvalues of ``P W P`` the ``k`` belonging to
    ``range(A^T)`` (structural zeros) are dropped; the rest are returned sorted.
    Dense ``O(M^3)``: for tests and small problems only.
    """
    m = diag.size
    w = np.diag(diag) + np.diag(off, 1) + np.diag(off, -1)
    basis = []
    for row in np.atleast_2d(a):
        v = row.astype(float).copy()
        for b in basis:
            v -= (v @ b) * b
        basis.append(v / np.linalg.norm(v))
    p = np.eye(m)
    for b in basis:
        p -= np.outer(b, b)
    vals, vecs = np.linalg.eigh(p @ w @ p)
    if basis:
        vb = np.array(basis)
        weight = np.linalg.norm(vb @ vecs, axis=0)
        keep = np.argsort(weight)[: m - len(basis)]
        vals = vals[keep]
    return np.sort(vals)
