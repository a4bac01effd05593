"""Equilibrium solver: exact elastica, convergence order, invariances, Newton behaviour."""

import numpy as np
import pytest

from rodsim.mechanics import rod as R
from rodsim.mechanics.constraints import EndPosition, FixedAngle
from rodsim.mechanics.elastica import clamped_first_mode
from rodsim.mechanics.equilibrium import EquilibriumProblem, solve_equilibrium
from rodsim.mechanics.rod import Rod
from rodsim.scenes.clamped import buckled_state, clamped_problem, mid_height
from rodsim.scenes.ring_contact import circle_angles, ring_problem

RATIOS = [0.99, 0.95, 0.8, 0.65, 0.5]


def observables(n, lf, scheme="second-order"):
    prob = clamped_problem(n, lf, scheme=scheme)
    res = buckled_state(prob)
    assert res.success, res.message
    assert res.stable
    rod = prob.rod
    m = R.moments(rod, res.theta, np.zeros(rod.n_joints))
    return np.array([mid_height(rod, res.theta), -res.force[0], abs(m[0]), res.energy]), res


def exact(lf):
    e = clamped_first_mode(lf)
    return np.array([e.mid_height, e.force, e.clamp_moment, e.energy])


@pytest.mark.parametrize("lf", RATIOS)
def test_buckled_beam_matches_exact_elastica_at_n101(lf):
    obs, res = observables(101, lf)
    rel = np.abs(obs / exact(lf) - 1)
    assert np.all(rel <= 5e-4), rel
    assert abs(res.force[1]) < 1e-9  # symmetric mode: no vertical end force


@pytest.mark.parametrize("lf", [0.99, 0.8, 0.5])
def test_second_order_convergence(lf):
    ref = exact(lf)
    errs = np.array([np.abs(observables(n, lf)[0] / ref - 1) for n in (41, 81, 161)])
    # h halves from N=41 to 81 to 161
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(orders >= 1.9), orders


def test_seed_clamps_are_first_order_only():
    lf = 0.9
    ref = exact(lf)
    errs = np.array([np.abs(observables(n, lf, "seed")[0] / ref - 1) for n in (41, 81, 161)])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all((orders > 0.85) & (orders < 1.2)), orders
    # and at equal N the second-order clamp is at least 20x more accurate
    e2 = np.abs(observables(81, lf)[0] / ref - 1)
    assert np.all(e2 * 20 < errs[1])


def test_clamp_as_fixed_angle_constraints_equals_frozen_segments():
    """The seed's clamp written with FixedAngle constraints gives the frozen-segment result."""
    n, lf = 41, 0.9
    frozen = observables(n, lf, "seed")[1]
    rod = Rod(n)  # free-free, clamps as constraints
    cons = (EndPosition(rod, (lf, 0.0)), FixedAngle(0, 0.0), FixedAngle(n - 2, 0.0))
    s = rod.segment_s
    res = solve_equilibrium(
        EquilibriumProblem(rod, cons),
        np.zeros(rod.n_joints),
        0.6 * np.sin(2 * np.pi * s),
    )
    assert res.success and res.stable
    np.testing.assert_allclose(res.theta[1:-1], frozen.theta, atol=1e-9)
    np.testing.assert_allclose(res.force, frozen.force, rtol=1e-8, atol=1e-9)
    assert res.energy == pytest.approx(frozen.energy, rel=1e-10)


def test_uniform_kappa0_between_clamps_changes_nothing():
    prob = clamped_problem(61, 0.9)
    base = buckled_state(prob)
    for c in (-7.0, 3.0, 25.0):
        res = solve_equilibrium(prob, np.full(prob.rod.n_joints, c), base.theta, base.multipliers)
        assert res.success and res.stable
        np.testing.assert_allclose(res.theta, base.theta, atol=1e-10)
        np.testing.assert_allclose(res.force, base.force, rtol=1e-9, atol=1e-9)


def test_free_rod_settles_at_integral_of_kappa0():
    rod = Rod.cantilever(81, length=1.5)
    s = rod.joint_s
    kappa0 = 2.0 * np.cos(3 * s) + s**2
    res = solve_equilibrium(EquilibriumProblem(rod), kappa0, np.zeros(rod.n_free))
    assert res.success and res.stable and res.nit == 1  # quadratic energy: one Newton step
    assert res.energy == pytest.approx(0.0, abs=1e-20)
    # theta at segment midpoints = int_0^s kappa0 (second-order quadrature)
    sm = rod.segment_s
    exact_theta = (2.0 / 3.0) * np.sin(3 * sm) + sm**3 / 3
    err = np.max(np.abs(res.theta - exact_theta))
    assert err < 2e-4
    rod2 = Rod.cantilever(161, length=1.5)
    res2 = solve_equilibrium(
        EquilibriumProblem(rod2),
        2.0 * np.cos(3 * rod2.joint_s) + rod2.joint_s**2,
        np.zeros(rod2.n_free),
    )
    sm2 = rod2.segment_s
    err2 = np.max(np.abs(res2.theta - ((2.0 / 3.0) * np.sin(3 * sm2) + sm2**3 / 3)))
    assert err / err2 > 3.6  # second order


@pytest.mark.parametrize("m", [2, 3, 5])
def test_ring_with_closing_natural_curvature_is_stress_free(m):
    prob = ring_problem(121, length=2.0)
    rod = prob.rod
    rad = rod.length / (2 * np.pi)
    eps = 0.3
    # natural turning angles integrated exactly over each joint's cell, so they sum to 2 pi
    s = rod.joint_s
    a, b = s - rod.h / 2, s + rod.h / 2
    turn = (b - a) / rad + (eps / m) * (np.sin(m * b / rad) - np.sin(m * a / rad))
    kappa0 = turn / rod.joint_lengths
    res = solve_equilibrium(prob, kappa0, circle_angles(rod))
    assert res.success and res.stable
    assert res.energy < 1e-6 * (rod.stiffness / rod.length)
    np.testing.assert_allclose(res.force, 0.0, atol=1e-3)


def test_ring_m1_stays_circular_with_internal_force():
    prob = ring_problem(201, length=1.0)
    rod = prob.rod
    rad = rod.length / (2 * np.pi)
    eps = 0.2
    kappa0 = (1 / rad) * (1 + eps * np.cos(rod.joint_s / rad))
    res = solve_equilibrium(prob, kappa0, circle_angles(rod))
    assert res.success and res.stable
    # stays circular: every turning angle is h/R
    np.testing.assert_allclose(np.diff(np.r_[0.0, res.theta]), rod.h / rad, atol=1e-9)
    # internal force of magnitude eps B / R^2
    assert np.linalg.norm(res.force) == pytest.approx(eps * rod.stiffness / rad**2, rel=2e-3)


def test_newton_converges_quadratically():
    prob = clamped_problem(101, 0.9)
    base = buckled_state(prob)
    kappa0 = 0.5 * np.exp(-(((prob.rod.joint_s - 0.3) / 0.1) ** 2))
    res = solve_equilibrium(prob, kappa0, base.theta, base.multipliers)
    assert res.success
    r = np.array([max(d, c) for d, c in res.residuals])
    # up to and including the first iterate below 1e-9 (the round-off floor is ~1e-10 here)
    r = r[: int(np.argmax(r < 1e-9)) + 1]
    assert len(r) >= 4 and r[-1] < 1e-9
    # quadratic: r_{k+1} <= C r_k^2 with C bounded, and the contraction accelerates
    ratios = r[1:] / r[:-1] ** 2
    assert np.all(ratios < 1.0), ratios
    contraction = r[1:] / r[:-1]
    assert np.all(np.diff(contraction) < 0) and contraction[-1] < 1e-4, contraction


def test_failed_solve_says_why():
    prob = clamped_problem(101, 0.6)
    s = prob.rod.segment_s
    res = solve_equilibrium(prob, np.zeros(101), 0.1 * np.sin(2 * np.pi * s), maxiter=2)
    assert not res.success and res.status == 4 and "iterations" in res.message
    # a straight start is a degenerate critical point for l_f < L: fail, never "succeed"
    straight = solve_equilibrium(prob, np.zeros(101), np.zeros(100))
    assert not straight.success and straight.message
    bad = solve_equilibrium(prob, np.full(101, np.nan), np.zeros(100))
    assert not bad.success and "non-finite" in bad.message


def test_input_shapes_checked():
    prob = clamped_problem(21, 0.9)
    with pytest.raises(ValueError, match="kappa0"):
        solve_equilibrium(prob, np.zeros(5), np.zeros(20))
    with pytest.raises(ValueError, match="theta0"):
        solve_equilibrium(prob, np.zeros(21), np.zeros(3))
    with pytest.raises(ValueError, match="end_distance"):
        clamped_problem(21, 1.2)


@pytest.mark.parametrize("n", [1601, 3201])
def test_fine_meshes_converge_to_the_elastica(n):
    # cond(W) grows like N^3 here (the axial load sits near an eigenvalue of the free bending
    # operator); solving for lam+ instead of its increment stalled N = 1601 at continuation step 1
    obs, res = observables(n, 0.95)
    rel = np.abs(obs / exact(0.95) - 1)
    assert np.all(rel <= 2e-6 * (1601 / n) ** 2), rel  # second order: 1.3e-6 at N = 1601
    assert res.residuals[-1][0] <= 1e-9 * abs(res.multipliers[0])
