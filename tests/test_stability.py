"""Stability: reduced Hessian eigenvalues (supplement B) against references."""

import numpy as np
import pytest
from scipy.optimize import brentq

from rodsim.mechanics.equilibrium import solve_equilibrium
from rodsim.mechanics.stability import lowest_modes, projected_eigenvalues_dense, reduced_count
from rodsim.scenes.clamped import buckled_state, clamped_problem, mid_height


def straight_beam_lowest(n, p):
    """Lowest reduced eigenvalue of the straight clamped beam under compression P."""
    prob = clamped_problem(n, 0.5)  # the target is irrelevant for the Hessian at theta = 0
    theta = np.zeros(prob.rod.n_free)
    lam = np.array([p, 0.0])  # reaction -lam: the support pushes with -P e1
    d, o, a = prob.lagrangian_hessian(theta, lam)
    return lowest_modes(d, o, a).values[0], (d, o, a)


def test_straight_beam_loses_stability_at_euler_load():
    euler = 4 * np.pi**2
    for n in (101, 201):
        lo, _ = straight_beam_lowest(n, 0.9 * euler)
        hi, _ = straight_beam_lowest(n, 1.1 * euler)
        assert lo > 0 > hi
        p_crit = brentq(
            lambda p, n=n: straight_beam_lowest(n, p)[0], 0.9 * euler, 1.1 * euler, xtol=1e-10
        )
        assert p_crit / euler == pytest.approx(1.0, abs=2e-3 * (101 / n) ** 2)


def test_lowest_modes_match_the_dense_gram_schmidt_reference(rng):
    prob = clamped_problem(41, 0.8)
    res = buckled_state(prob)
    d, o, a = prob.lagrangian_hessian(res.theta, res.multipliers)
    ref = projected_eigenvalues_dense(d, o, a)
    modes = lowest_modes(d, o, a, n=3)
    np.testing.assert_allclose(modes.values, ref[:3], rtol=1e-8, atol=1e-10 * np.max(d))
    # shifts between eigenvalues: at an eigenvalue itself round-off decides the count (the
    # shift ref[5] counted 6 under another BLAS kernel and numba target, 5 here)
    for mu in (0.0, ref[1] * 0.5 + ref[2] * 0.5, ref[5] * 0.5 + ref[6] * 0.5):
        assert reduced_count(d, o, a, mu) == int(np.sum(ref < mu))
    # eigenvectors lie in the tangent space
    np.testing.assert_allclose(a @ modes.vectors, 0.0, atol=1e-10)
    # random symmetric tridiagonal + random constraints
    m = 30
    d2 = rng.normal(size=m) * 3
    o2 = rng.normal(size=m - 1)
    a2 = rng.normal(size=(3, m))
    ref2 = projected_eigenvalues_dense(d2, o2, a2)
    np.testing.assert_allclose(lowest_modes(d2, o2, a2, n=2).values, ref2[:2], atol=1e-8)
    assert reduced_count(d2, o2, a2, 0.0) == int(np.sum(ref2 < 0))


def test_first_buckled_mode_stable_second_unstable():
    prob = clamped_problem(101, 0.9)
    first = buckled_state(prob)
    assert first.stable and first.n_negative == 0
    d, o, a = prob.lagrangian_hessian(first.theta, first.multipliers)
    assert lowest_modes(d, o, a).values[0] > 0
    # second (antisymmetric, S-shaped) mode: theta ~ 1 - cos(...)-type guess, Newton mode
    s = prob.rod.segment_s
    # the antisymmetric clamped mode has theta symmetric about s = 1/2 with zero mean:
    # theta ~ cos(q (s - 1/2)) - cos(q / 2), q = 2.8606 pi (root of tan(q/2) = q/2)
    guess = 0.5 * (np.cos(2.8606 * np.pi * (s - 0.5)) - np.cos(2.8606 * np.pi * 0.5))
    second = solve_equilibrium(prob, np.zeros(101), guess, mode="newton")
    assert second.success
    assert abs(mid_height(prob.rod, second.theta)) < 1e-8  # antisymmetric shape
    assert second.stable is False and second.n_negative >= 1
    # its end load is the second clamped-clamped load, > the first (8.18 pi^2 vs 4 pi^2)
    assert -second.force[0] > 1.8 * (-first.force[0])
    # minimize mode started on it escapes to a stable (first-mode) state
    esc = solve_equilibrium(prob, np.zeros(101), second.theta, second.multipliers)
    assert esc.success and esc.stable and esc.escapes >= 1
    assert abs(mid_height(prob.rod, esc.theta)) == pytest.approx(
        abs(mid_height(prob.rod, first.theta)), rel=1e-6
    )


def test_sturm_count_equals_the_dense_eigenvalue_count(rng):
    from rodsim.mechanics.linalg import sturm_count

    for _ in range(200):
        n = int(rng.integers(1, 60))
        d = rng.standard_normal(n) * rng.choice([1e-3, 1.0, 1e3])
        e = rng.standard_normal(n - 1) * rng.choice([1e-3, 1.0, 1e3])
        if n > 2:
            e[rng.integers(0, n - 1)] = 0.0  # a split matrix
        mu = float(rng.standard_normal())
        ev = np.linalg.eigvalsh(np.diag(d) + np.diag(e, 1) + np.diag(e, -1))
        if np.min(np.abs(ev - mu)) > 1e-9 * max(1.0, np.abs(ev).max()):
            assert sturm_count(d, e, mu) == int(np.sum(ev < mu))
