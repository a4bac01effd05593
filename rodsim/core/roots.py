"""Scalar roots by Brent's method, and a light result type: the two things rodsim took from
``scipy.optimize``, whose import (about 0.7 s, for linear programming and all the rest) was a
run's largest start-up cost.

:func:`brentq` is scipy's ``brentq`` line by line (``scipy/optimize/Zeros/brentq.c``, after
Brent, *Algorithms for Minimization without Derivatives*, 1973, ch. 4): the same iterates, so
the same root to the last bit, which ``tests/test_roots.py`` checks against scipy.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["Result", "brentq"]

EPS = 2.220446049250313e-16


class Result(dict):
    """A dict whose keys are also attributes, printed one key per line (the manner of scipy's
    ``OptimizeResult``)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    __setattr__ = dict.__setitem__
    __delattr__ = dict.__delitem__

    def __repr__(self) -> str:
        if not self:
            return f"{type(self).__name__}()"
        width = max(map(len, self)) + 1
        return "\n".join(f"{k.rjust(width)}: {v!r}" for k, v in self.items())

    def __dir__(self):
        return list(self.keys())


def brentq(
    f: Callable[[float], float],
    a: float,
    b: float,
    xtol: float = 2e-12,
    rtol: float = 4 * EPS,
    maxiter: int = 100,
) -> float:
    """A root of ``f`` in ``[a, b]``, where ``f(a)`` and ``f(b)`` differ in sign.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    a, b : float
        The bracket.
    xtol, rtol : float
        The root is returned when it is known within ``(xtol + rtol |x|) / 2``;
        ``rtol >= 4 eps``.
    maxiter : int
        Iterations at most.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        The signs at the ends agree, or a tolerance is out of range.
    RuntimeError
        No convergence within ``maxiter`` iterations.
    """
    if xtol <= 0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if rtol < 4 * EPS:
        raise ValueError(f"rtol too small ({rtol:g} < {4 * EPS:g})")
    xpre, xcur = float(a), float(b)
    fpre, fcur = float(f(xpre)), float(f(xcur))
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    if math.copysign(1.0, fpre) == math.copysign(1.0, fcur):
        raise ValueError("f(a) and f(b) must have different signs")
    xblk = fblk = spre = scur = 0.0
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and math.copysign(1.0, fpre) != math.copysign(1.0, fcur):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        spre, scur = _next_step(xpre, xcur, xblk, fpre, fcur, fblk, spre, scur, sbis, delta)
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0 else -delta)
        fcur = float(f(xcur))
    raise RuntimeError(f"brentq: no convergence in {maxiter} iterations")


def _next_step(xpre, xcur, xblk, fpre, fcur, fblk, spre, scur, sbis, delta):
    """Brent's choice of ``(spre, scur)``: inverse interpolation (secant or inverse quadratic)
    when it is short enough, else bisection."""
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if xpre == xblk:  # interpolate
            stry = -fcur * (xcur - xpre) / (fcur - fpre)
        else:  # extrapolate
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
            return scur, stry  # a good short step
    return sbis, sbis  # bisect
