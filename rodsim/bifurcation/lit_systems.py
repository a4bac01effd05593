"""The augmented systems of the lit beam's boundary: each point where its static state ends,
solved as one Newton solve of a minimally augmented system.

An ``elastic`` or ``fold`` point (:func:`locate`) solves ``F = 0`` and ``g = 0`` in ``(x,
Lambda)``, ``g`` the last entry of the bordered system (Govaerts, *Numerical methods for
bifurcations of dynamical equilibria*, SIAM 2000, ch. 4; the fold and Hopf systems of MatCont
and BifurcationKit.jl)::

    [M  b] [v]   [0]          M = K (elastic: the KKT matrix at fixed kappa0, symmetric)
    [c' 0] [g] = [1],             or F_x (fold)

``g = 0`` exactly where ``M`` is singular; ``b``, ``c`` are the previous point's null vectors;
``g_x = -w' M_x[v]`` (``w`` from the transposed system) is one central difference of ``M' w``
along ``v``; ``g_Lambda = 0`` for ``K`` and ``w' P v`` for ``F_x``.  A ``hopf`` point is one
Newton solve of the standard augmented system in ``(x, Lambda, omega, p, q)``
(:func:`locate_hopf`: ``F = 0`` and ``D (p + i q) = i omega (p + i q)``, normalised), with
``d(D v)/dx`` from one KKT solve (:func:`rodsim.bifurcation.lit_state.dynamics_derivative`).
The first Hopf point of a curve (and any the system misses) is the root of the rightmost
eigenvalue's real part, bracketed and found by Brent's method (:func:`bracket_growth`,
:func:`locate_growth`), then solved again by the augmented system (:func:`with_mode`).
Following these points along a parameter is :mod:`rodsim.bifurcation.lit_boundary`.

References: W. Govaerts (2000); Y. A. Kuznetsov, *Elements of applied bifurcation theory*
(2004), ch. 10.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from rodsim.bifurcation import lit_state as ls
from rodsim.core.roots import brentq

__all__ = [
    "BoundaryPoint",
    "GROWTH_NEWTON",
    "KINDS",
    "State",
    "Work",
    "bracket_growth",
    "hopf_point",
    "is_first",
    "locate",
    "locate_growth",
    "locate_hopf",
    "null_guess",
    "with_mode",
]

KINDS = ("elastic", "fold", "hopf", "unstable")
"""How a lit static state can end (see the module)."""


@dataclass
class Work:
    """Work counters: Jacobians formed and linear systems solved (each ``O(N^3)``, dense)."""

    jacobians: int = 0
    solves: int = 0
    steps: int = 0

    def add(self, other: Work) -> None:
        self.jacobians += other.jacobians
        self.solves += other.solves
        self.steps += other.steps


@dataclass
class State:
    """A steady state on the path: ``x``, ``Lambda``, the path's tangent, its stability."""

    x: np.ndarray
    intensity: float
    tangent: np.ndarray
    stab: ls.LitStability

    def indicators(self) -> dict[str, float]:
        return {
            "elastic": self.stab.elastic,
            "fold": float(self.tangent[-1]),
            "growth": self.stab.rightmost.real,
        }


@dataclass
class BoundaryPoint:
    """A point of a boundary: the second parameter ``param``, the threshold ``intensity``
    (1/L), the state there, and the solve's record."""

    param: float
    intensity: float
    kind: str
    x: np.ndarray
    null: np.ndarray
    iterations: int
    converged: bool
    step: float  # the last Newton correction of Lambda (1/L): the solve's error
    work: Work = field(default_factory=Work)
    slope: float = float("nan")  # d(growth rate)/d Lambda at a hopf point (1/tau per 1/L)
    omega: float = float("nan")  # a hopf point's frequency (1/tau)
    mode: np.ndarray | None = None  # and its critical eigenvector (complex, at the joints)


def _kkt_dense(lit: ls.LitRod, x: np.ndarray) -> np.ndarray:
    return ls.kkt_matrix(lit, *lit.split(x))[0]


def _matrix(lit: ls.LitRod, kind: str, x: np.ndarray, intensity: float) -> np.ndarray:
    """The matrix whose singularity is the boundary: ``K`` (elastic) or ``F_x`` (fold)."""
    if kind == "elastic":
        return _kkt_dense(lit, x)
    return ls.jacobian(lit, x, intensity)[0]


def _bordered(m: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    n = m.shape[0]
    out = np.zeros((n + 1, n + 1))
    out[:n, :n], out[:n, n], out[n, :n] = m, b, c
    return out


def _test_function(lit, kind, x, intensity, b, c, work: Work):
    """``(g, v, w, g_x, g_Lambda)`` of the bordered systems at ``(x, Lambda)``."""
    m = _matrix(lit, kind, x, intensity)
    big = _bordered(m, b, c)
    e = np.zeros(m.shape[0] + 1)
    e[-1] = 1.0
    vg = np.linalg.solve(big, e)
    wg = np.linalg.solve(big.T, e)
    work.solves += 2
    v, g, w = vg[:-1], vg[-1], wg[:-1]
    eps = 1e-6 * max(1.0, float(np.max(np.abs(x)))) / max(float(np.max(np.abs(v))), 1e-300)
    mp = _matrix(lit, kind, x + eps * v, intensity)
    mm = _matrix(lit, kind, x - eps * v, intensity)
    work.jacobians += 3
    g_x = -((mp - mm).T @ w) / (2 * eps)
    if kind == "elastic":
        g_lam = 0.0
    else:  # F_x = K - Lambda P: dF_x/dLambda = -P
        p = -(ls.jacobian(lit, x, intensity + 1.0)[0] - m)
        work.jacobians += 1
        g_lam = float(w @ p @ v)
    return g, v, w, g_x, g_lam


def locate(
    lit: ls.LitRod,
    kind: str,
    x: np.ndarray,
    intensity: float,
    null: np.ndarray,
    param: float = float("nan"),
    maxiter: int = 25,
) -> BoundaryPoint:
    """Solve the minimally augmented system of an ``elastic`` or ``fold`` point from a guess
    ``(x, Lambda)`` and an approximate null vector ``null`` of the critical matrix."""
    work = Work()
    x = np.array(x, dtype=float)
    b = c = null / np.linalg.norm(null)
    tol = ls.tolerance(lit)
    step = float("inf")
    for it in range(1, maxiter + 1):
        f = ls.residual(lit, x, intensity)
        fx, fl = ls.jacobian(lit, x, intensity)
        work.jacobians += 1
        g, v, _, g_x, g_lam = _test_function(lit, kind, x, intensity, b, c, work)
        jac = np.zeros((x.size + 1, x.size + 1))
        jac[:-1, :-1], jac[:-1, -1] = fx, fl
        jac[-1, :-1], jac[-1, -1] = g_x, g_lam
        try:
            d = np.linalg.solve(jac, -np.append(f, g))
        except np.linalg.LinAlgError:
            break
        work.solves += 1
        x, intensity, step = x + d[:-1], intensity + d[-1], abs(float(d[-1]))
        if not np.all(np.isfinite(x)):
            break
        b = c = v / np.linalg.norm(v)  # the bordering follows the null vector
        scale = max(1.0, abs(intensity))
        if np.linalg.norm(ls.residual(lit, x, intensity)) < tol and step < 1e-11 * scale:
            return BoundaryPoint(param, intensity, kind, x, b, it, True, step, work)
    return BoundaryPoint(param, intensity, kind, x, b, maxiter, False, step, work)


def null_guess(lit: ls.LitRod, kind: str, state: State) -> np.ndarray:
    """An approximate null vector of the critical matrix at a state near the boundary: the
    lowest elastic mode (with its multipliers' part zero), or the path's tangent."""
    n = lit.n_angles
    if kind == "elastic":
        mode = ls.elastic_modes(lit, state.x)[1][:, 0]
        return np.concatenate((mode, np.zeros(state.x.size - n)))
    return np.asarray(state.tangent[:-1], dtype=float)


def is_first(lit: ls.LitRod, q: BoundaryPoint, work: Work | None = None) -> bool:
    """Whether ``q`` is where the state first loses stability, not a singularity met after
    another loss: just before it (``Lambda (1 - 1e-4)``) the state is stable by every
    indicator, and a ``hopf`` point's state is still an elastic minimum with a complex
    critical pair."""
    work = work if work is not None else Work()
    back = q.intensity * (1 - 1e-4)
    got = ls.solve(lit, q.x, back)
    work.jacobians += got.iterations
    work.solves += got.iterations
    if not got.converged:
        return False
    st = ls.stability(lit, got.x, back)
    if not (st.elastic > 0 and st.rightmost.real < 0):
        return False
    if q.kind == "hopf":
        at = ls.stability(lit, q.x, q.intensity)
        return at.elastic > 0 and abs(at.rightmost.imag) > 1e-9
    return True


def hopf_point(
    lit: ls.LitRod, x: np.ndarray, intensity: float, near: BoundaryPoint, param: float
) -> BoundaryPoint:
    """A ``hopf`` point from a guess ``(x, Lambda)`` and a point ``near`` it: the augmented
    system (:func:`locate_hopf`) from ``near``'s frequency and mode, or, where that does not
    converge (or ``near`` has no mode), the rate's root by :func:`bracket_growth`, then
    polished by the augmented system."""
    spent = Work()
    if near.mode is not None and np.isfinite(near.omega):
        got = locate_hopf(lit, x, intensity, near.omega, near.mode, param)
        if got.converged:
            return got
        spent = got.work
    fallback = bracket_growth(lit, "hopf", x, intensity, param, near.slope)
    fallback.work.add(spent)
    return with_mode(lit, fallback)


def with_mode(lit: ls.LitRod, pt: BoundaryPoint) -> BoundaryPoint:
    """A ``hopf`` point found by its rate's root, given its frequency and critical mode (the
    eigenpair of :func:`rodsim.bifurcation.lit_state.dynamics_matrix` nearest the imaginary axis,
    with ``omega > 0``) and solved again by the augmented system (:func:`locate_hopf`) from them;
    the point as it was where that does not converge."""
    if pt.kind != "hopf" or not pt.converged:
        return pt
    d = ls.dynamics_matrix(lit, pt.x, pt.intensity)
    vals, vecs = np.linalg.eig(d)
    up = np.flatnonzero(vals.imag > 0)
    if not up.size:
        return pt
    k = up[np.argmin(np.abs(vals[up].real))]
    got = locate_hopf(lit, pt.x, pt.intensity, float(vals[k].imag), vecs[:, k], pt.param)
    got.work.add(pt.work)
    if not got.converged or abs(got.intensity - pt.intensity) > 1e-6 * max(1.0, abs(pt.intensity)):
        return replace(pt, omega=float(vals[k].imag), mode=vecs[:, k])
    got.slope = pt.slope
    return got


def _hopf_residual(lit, x, lam, om, p, q, c) -> tuple[np.ndarray, np.ndarray]:
    """``(R, D)``: the augmented Hopf system's residual at ``(x, Lambda, omega, p, q)`` and
    the dynamics matrix there."""
    d = ls.dynamics_matrix(lit, x, lam)
    r = np.concatenate(
        (ls.residual(lit, x, lam), d @ p + om * q, d @ q - om * p, [c @ p - 1.0, c @ q])
    )
    return r, d


def _hopf_jacobian(lit, x, lam, om, p, q, c, d, work: Work) -> np.ndarray:
    """The augmented Hopf system's Jacobian: ``F_x``, ``F_Lambda`` exact; ``d(D v)/dx`` by
    :func:`rodsim.bifurcation.lit_state.dynamics_derivative` (one KKT solve); ``dD/dLambda =
    (D + I) / Lambda`` exact (``D`` is affine in ``Lambda`` through ``-I + Lambda M(x)``)."""
    n, m = x.size, p.size
    fx, fl = ls.jacobian(lit, x, lam)
    jac = np.zeros((n + 2 * m + 2, n + 2 * m + 2))
    jac[:n, :n], jac[:n, n] = fx, fl
    jac[n : n + m, :n], jac[n + m : n + 2 * m, :n] = ls.dynamics_derivative(
        lit, x, lam, np.column_stack((p, q))
    )
    dl = (d + np.eye(m)) / lam
    jac[n : n + m, n], jac[n + m : n + 2 * m, n] = dl @ p, dl @ q
    jac[n : n + m, n + 1], jac[n + m : n + 2 * m, n + 1] = q, -p
    o = n + 2
    jac[n : n + m, o : o + m], jac[n : n + m, o + m :] = d, om * np.eye(m)
    jac[n + m : n + 2 * m, o : o + m], jac[n + m : n + 2 * m, o + m :] = -om * np.eye(m), d
    jac[-2, o : o + m], jac[-1, o + m :] = c, c
    work.jacobians += 2
    return jac


def locate_hopf(
    lit: ls.LitRod,
    x: np.ndarray,
    intensity: float,
    omega: float,
    mode: np.ndarray,
    param: float = float("nan"),
    maxiter: int = 20,
) -> BoundaryPoint:
    """A ``hopf`` point as one Newton solve of the standard augmented system (Govaerts 2000,
    sec. 4.4; Kuznetsov, *Elements of applied bifurcation theory*, sec. 10.2), unknowns
    ``(x, Lambda, omega, p, q)``::

        F(x; Lambda) = 0,   D p + omega q = 0,   D q - omega p = 0,   c'p = 1,   c'q = 0

    ``D`` the dynamics matrix (:func:`rodsim.bifurcation.lit_state.dynamics_matrix`), ``p + i q``
    its eigenvector for ``i omega``, normalised against the real part ``c`` of the first guess
    ``mode``.  Converged when ``F`` is solved to :func:`rodsim.bifurcation.lit_state.tolerance`, the
    eigen-residual to ``1e-10`` (scaled) and the last correction of ``Lambda`` is below
    ``1e-11`` of it; that correction is the point's ``step`` (its error)."""
    work = Work()
    x = np.array(x, dtype=float)
    mode = np.asarray(mode, dtype=complex)
    c = mode.real / max(float(np.linalg.norm(mode.real)), 1e-300)
    scale = c @ mode
    fail = BoundaryPoint(param, intensity, "hopf", x, x, 0, False, float("inf"), work)
    if abs(scale) < 1e-12 or not (np.isfinite(omega) and omega > 0 and intensity != 0):
        return fail
    v = mode / scale
    p, q, lam, om = v.real.copy(), v.imag.copy(), float(intensity), float(omega)
    n, m = x.size, p.size
    tol = ls.tolerance(lit)
    r, d = _hopf_residual(lit, x, lam, om, p, q, c)
    for it in range(1, maxiter + 1):
        jac = _hopf_jacobian(lit, x, lam, om, p, q, c, d, work)
        try:
            step = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            return replace(fail, iterations=it)
        work.solves += 1
        x, lam, om = x + step[:n], lam + step[n], om + step[n + 1]
        p, q = p + step[n + 2 : n + 2 + m], q + step[n + 2 + m :]
        if not (np.all(np.isfinite(step)) and om > 0):
            return replace(fail, iterations=it)
        r, d = _hopf_residual(lit, x, lam, om, p, q, c)
        eig = float(np.linalg.norm(r[n:-2])) / (1.0 + om) / max(float(np.linalg.norm(p)), 1.0)
        dl = abs(float(step[n]))
        if np.linalg.norm(r[:n]) < tol and eig < 1e-10 and dl < 1e-11 * max(1.0, abs(lam)):
            got = BoundaryPoint(param, lam, "hopf", x, x, it, True, dl, work)
            got.omega, got.mode = om, p + 1j * q
            return got
    return replace(fail, x=x, intensity=lam, iterations=maxiter)


GROWTH_NEWTON = 8
"""Newton iterations a warm-started steady solve gets in a search on the growth rate: from a
state that near, Newton converges in a few; one that has not by then is past the end."""


def _growth_at(lit: ls.LitRod, x: np.ndarray, intensity: float, work: Work):
    """``(growth rate, state)`` of the steady state at ``Lambda`` near ``x`` (None: no
    steady state found there).  A state that is no elastic minimum counts as growing, with
    the rate ``+inf``: the rate's jump through infinity at the elastic point is no root."""
    got = ls.solve(lit, x, intensity, maxiter=GROWTH_NEWTON)
    work.jacobians += got.iterations
    work.solves += got.iterations
    if not got.converged:
        return None, x
    st = ls.stability(lit, got.x, intensity)
    return (st.rightmost.real if st.elastic > 0 else np.inf), got.x


def _interpolated(states: list[tuple[float, np.ndarray]], lam: float, x: np.ndarray):
    """A guess of the steady state at ``lam``: the line through the two states found nearest
    it (the nearest alone, or ``x`` when none is found yet)."""
    if not states:
        return x
    near = sorted(states, key=lambda p: abs(p[0] - lam))[:2]
    if len(near) < 2 or near[0][0] == near[1][0]:
        return near[0][1]
    (la, xa), (lb_, xb) = near
    return xa + (lam - la) / (lb_ - la) * (xb - xa)


def locate_growth(
    lit: ls.LitRod,
    kind: str,
    x: np.ndarray,
    lo: float,
    hi: float,
    param: float = float("nan"),
    maxiter: int = 80,
) -> BoundaryPoint:
    """A ``hopf`` (or ``unstable``) point: where the rightmost eigenvalue's real part ``g``
    crosses zero between ``Lambda = lo`` (stable) and ``hi``, by Brent's method
    (:func:`rodsim.core.roots.brentq`) on ``g / (1 + |g|)`` (bounded, the same sign: the rate
    rises like a pole toward the elastic point, where it is ``+inf``), each evaluation a
    steady solve warm started from the nearest state found.  It converges only to a true
    crossing: the rate at both ends of the final bracket (``1e-11`` of Lambda wide) is within
    ``1e-7`` of zero (1/tau); the elastic point, where the rate jumps, is refused
    (``converged`` False)."""
    work = Work()
    seen: list[tuple[float, float, np.ndarray]] = []
    states: list[tuple[float, np.ndarray]] = []  # the steady states found

    def rate(lam: float) -> float:
        g, xs = _growth_at(lit, _interpolated(states, lam, x), lam, work)
        if g is None:
            g = np.inf  # no steady state near: past the end
        else:
            states.append((lam, xs))
        seen.append((lam, g, xs))
        return g / (1 + abs(g)) if np.isfinite(g) else 1.0

    fail = BoundaryPoint(param, 0.5 * (lo + hi), kind, x, x, 0, False, abs(hi - lo), work)
    if not (rate(lo) < 0 <= rate(hi)):
        return fail
    tol = 1e-11 * max(1.0, abs(lo), abs(hi))
    try:
        root = brentq(rate, lo, hi, xtol=tol, maxiter=maxiter)
    except RuntimeError:
        return fail
    below = [p for p in seen if p[1] < 0]
    above = [p for p in seen if p[1] >= 0]
    a = min(below, key=lambda p: abs(p[0] - root))
    b = min(above, key=lambda p: abs(p[0] - root))
    true = np.isfinite(b[1]) and max(abs(a[1]), abs(b[1])) < 1e-7
    got = BoundaryPoint(param, root, kind, b[2], b[2], len(seen), bool(true), abs(b[0] - a[0]),
                        work)  # fmt: skip
    got.slope = (b[1] - a[1]) / (b[0] - a[0]) if true else float("nan")
    return got


def _stable_below(lit: ls.LitRod, x: np.ndarray, lam: float, work: Work, tries: int = 8):
    """``(Lambda, state)`` of a stable steady state at ``lam`` or below it (1%, 3%, 7%, ...
    nearer ``Lambda = 0``), each solve warm started from ``x``; None when none is found."""
    for k in range(tries):
        at = lam * (1 - 0.01 * (2**k - 1))
        g, xs = _growth_at(lit, x, at, work)
        if g is not None and g < 0:
            return at, xs
    return None


def _upper_end(lit: ls.LitRod, xa: np.ndarray, lo: float, hi: float, work: Work, tries: int = 40):
    """``(lo, state at lo, hi)``: a bracket of a loss of stability above the stable ``lo``
    (state ``xa``), from a first guess ``hi`` farther from ``Lambda = 0``: a stable ``hi``
    becomes ``lo`` and the step doubles; a ``hi`` without a steady state (past a fold) is
    halved back; a growing one (or one past the elastic point) ends the search.  None when
    ``tries`` solves find none."""
    for _ in range(tries):
        g, xs = _growth_at(lit, xa, hi, work)
        if g is None:
            hi = 0.5 * (lo + hi)
        elif g < 0:
            lo, xa, hi = hi, xs, hi + 2 * (hi - lo)
        else:
            return lo, xa, hi
        if abs(hi - lo) < 1e-12 * max(1.0, abs(hi)):
            break
    return None


def bracket_growth(
    lit: ls.LitRod,
    kind: str,
    x: np.ndarray,
    guess: float,
    param: float,
    slope: float = float("nan"),
    maxiter: int = 6,
) -> BoundaryPoint:
    """A ``hopf`` point near a predicted ``Lambda``: Newton steps ``-g / s`` on the growth
    rate ``g`` with the previous point's slope ``s`` (a chord method: the slope changes
    little along a curve), updated by the secant of steps longer than ``1e-9`` of Lambda,
    each evaluation a steady solve warm started from the last.  A state past the elastic
    point (``g = +inf``) halves the step back.  It stops when the next step is below
    ``1e-11`` of Lambda with ``|g| < 1e-7``.  Where the rate is too steep for the chord (a
    Hopf point just before the elastic point) or the guess lies past the state's end, a
    bracket is found (a stable state at or below the guess, :func:`_stable_below`, then an
    upper end, :func:`_upper_end`) and :func:`locate_growth` takes over."""
    work = Work()
    lam, seen, above = float(guess), [], []  # above: past the elastic point
    for _ in range(maxiter):
        g, xs = _growth_at(lit, x, lam, work)
        if g is None:
            break
        if not np.isfinite(g):
            above.append(lam)
            lam = 0.5 * (lam + seen[-1][0]) if seen else lam * (1 - 1e-2)
            continue
        if seen and abs(lam - seen[-1][0]) > 1e-9 * abs(lam):
            slope = (g - seen[-1][1]) / (lam - seen[-1][0])
        seen.append((lam, g, xs))
        x = xs
        if not np.isfinite(slope) or slope == 0:
            lam *= 1 - 1e-3 * np.sign(g or 1.0)
            continue
        step = -g / slope
        if abs(step) < 1e-11 * max(1.0, abs(lam)) and abs(g) < 1e-7:
            got = BoundaryPoint(param, lam, kind, x, x, len(seen), True, abs(step), work)
            got.slope = slope
            return got
        lam += float(np.clip(step, -0.05 * abs(lam), 0.05 * abs(lam)))
    sgn = np.sign(guess)
    near = [p for p in seen if p[1] < 0]
    if near:  # the stable state nearest the end
        lo, _, xa = max(near, key=lambda p: p[0] * sgn)
        below = (lo, xa)
    else:
        below = _stable_below(lit, x, guess, work)
    if below is None:
        return BoundaryPoint(param, guess, kind, x, x, 0, False, float("inf"), work)
    lo, xa = below
    ups = [p[0] for p in seen if p[1] >= 0 and (p[0] - lo) * sgn > 0]
    ups += [a for a in above if (a - lo) * sgn > 0]
    if ups:  # a bracket seen already: the nearest growing state above lo
        hi = min(ups, key=lambda a: abs(a - lo))
    else:
        ends = _upper_end(lit, xa, lo, guess * 1.005, work)
        if ends is None:
            return BoundaryPoint(param, guess, kind, x, x, 0, False, float("inf"), work)
        lo, xa, hi = ends
    got = locate_growth(lit, kind, xa, lo, hi, param)
    got.work.add(work)
    return got
