"""Pseudo-arclength continuation (rodsim.bifurcation.continuation) through a fold, on a problem
with the
wave model's interface whose branch is known: the ring's branches have no fold to test it on.
"""

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest

from rodsim.bifurcation.continuation import follow
from rodsim.bifurcation.travelling import Wave

NO_EQ = SimpleNamespace(theta=None, multipliers=None)


@dataclass
class _Point:
    F: np.ndarray
    G: float
    eq: object = field(default_factory=lambda: NO_EQ)
    jac: object = None

    @property
    def vector(self) -> np.ndarray:
        return np.r_[self.F, self.G]


class Parabola:
    """``F = K^2 - (1 - theta_I) = 0`` and ``G = v - K = 0``: the branch ``K = +-sqrt(1 -
    theta_I)`` folds at ``theta_I = 1``."""

    n = 1

    def __init__(self) -> None:
        self.jvps = self.solves = 0

    def evaluate(self, K, v, theta_I, intensity, guess):
        self.solves += 1
        return _Point(np.array([K[0] ** 2 - (1.0 - theta_I)]), float(v - K[0]))

    def dense(self) -> bool:
        return True

    def jacobian(self, p, v, theta_I, intensity):
        K = v - p.G
        return np.array([[2.0 * K, 0.0, 1.0, 0.0], [-1.0, 1.0, 0.0, 0.0]])

    def precondition(self, v, r):
        return r

    def margin(self, p) -> float:
        return 1.0


def test_a_fold_is_located_and_the_targets_beyond_it_are_on_the_next_branch():
    start = Wave(np.array([1.0]), 1.0, 0.0, 1.0, NO_EQ, 0.0, success=True, v_error=0.0)
    targets = [0.0, 0.5, 0.9, 1.5]  # 1.5 lies beyond the fold: the path must turn back
    branch = follow(Parabola(), "theta_I", start, targets, check=False, ds=0.05)
    assert branch.folds == [pytest.approx(1.0, abs=1e-7)]
    assert [e.kind for e in branch.events] == ["fold"]
    assert "left the range after the fold" in branch.message
    for p in (0.0, 0.5, 0.9):
        assert branch.at[p].wave.K[0] == pytest.approx(np.sqrt(1 - p), abs=1e-9)
        assert branch.at[p].branch == 0
        assert branch.beyond[p].wave.K[0] == pytest.approx(-np.sqrt(1 - p), abs=1e-9)
        assert branch.beyond[p].branch == 1
    assert 1.5 not in branch.at and 1.5 not in branch.beyond
    params = [pt.param for pt in branch.path]
    assert max(params) == pytest.approx(1.0, abs=1e-7)  # the path turns at the fold
