"""Discrete rod: energy, gradient and Hessian against finite differences; geometry."""

import numpy as np
import pytest
from conftest import fd_gradient, fd_jacobian

from rodsim.mechanics import rod as R
from rodsim.mechanics.rod import End, Rod

RODS = {
    "clamped-2nd": lambda: Rod.clamped(12, scheme="second-order"),
    "clamped-seed": lambda: Rod.clamped(12, scheme="seed"),
    "cantilever": lambda: Rod.cantilever(12, angle=0.3),
    "ring": lambda: Rod.ring(13),
    "stiff-long": lambda: Rod.clamped(9, length=2.5, stiffness=3.0),
    "free-free": lambda: Rod(10),
}


def dense(diag, off):
    return np.diag(diag) + np.diag(off, 1) + np.diag(off, -1)


@pytest.mark.parametrize("name", RODS)
def test_gradient_and_hessian_match_finite_differences(name, rng):
    rod = RODS[name]()
    theta = rng.normal(size=rod.n_free)
    kappa0 = rng.normal(size=rod.n_joints) * 3
    g = R.gradient(rod, theta, kappa0)
    g_fd = fd_gradient(lambda t: R.energy(rod, t, kappa0), theta)
    np.testing.assert_allclose(g, g_fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(g)))
    h_fd = fd_jacobian(lambda t: R.gradient(rod, t, kappa0), theta)
    np.testing.assert_allclose(dense(*R.hessian(rod)), h_fd, atol=1e-5 * np.max(np.abs(h_fd)))


@pytest.mark.parametrize("name", RODS)
def test_kappa0_enters_as_natural_turning_angle(name, rng):
    """E = 0 exactly when every turning angle equals l_j kappa0_j."""
    rod = RODS[name]()
    theta = rng.normal(size=rod.n_free)
    kappa0 = R.turning(rod, theta) / rod.joint_lengths
    assert R.energy(rod, theta, kappa0) == pytest.approx(0.0, abs=1e-24)
    np.testing.assert_allclose(R.gradient(rod, theta, kappa0), 0.0, atol=1e-10)
    # and the energy is quadratic in kappa0 with weight J_j l_j^2 = B l_j
    dk = np.zeros(rod.n_joints)
    dk[1] = 1e-3
    assert R.energy(rod, theta, kappa0 + dk) == pytest.approx(
        0.5 * rod.stiffness * rod.joint_lengths[1] * 1e-6, rel=1e-9
    )


def test_joint_layout_and_lengths():
    r2 = Rod.clamped(11)
    assert r2.n_free == 10 and r2.n_joints == 11
    np.testing.assert_allclose(r2.joint_lengths[[0, -1]], r2.h / 2)
    np.testing.assert_allclose(r2.joint_s, np.linspace(0, 1, 11))
    assert r2.joint_lengths.sum() == pytest.approx(1.0)
    rs = Rod.clamped(11, scheme="seed")
    assert rs.n_free == 8 and rs.n_joints == 9
    np.testing.assert_allclose(rs.joint_s, np.linspace(0, 1, 11)[1:-1])
    ring = Rod.ring(11)
    assert ring.n_free == 9 and ring.n_joints == 10
    np.testing.assert_allclose(ring.joint_s, np.linspace(0, 1, 11)[1:])
    assert ring.joint_lengths.sum() == pytest.approx(1.0)


def test_positions_inextensible_and_seed_frozen_segments(rng):
    rod = Rod.clamped(15, length=2.0, scheme="seed")
    theta = rng.normal(size=rod.n_free)
    x = R.positions(rod, theta, origin=(0.5, -1.0))
    np.testing.assert_allclose(x[0], (0.5, -1.0))
    np.testing.assert_allclose(np.linalg.norm(np.diff(x, axis=0), axis=1), rod.h)
    # frozen end segments are horizontal
    assert x[1, 1] == pytest.approx(x[0, 1]) and x[-1, 1] == pytest.approx(x[-2, 1])


def test_invalid_rods_raise():
    with pytest.raises(ValueError, match="n_nodes"):
        Rod(2)
    with pytest.raises(ValueError, match="length"):
        Rod(10, length=-1.0)
    with pytest.raises(ValueError, match="scheme"):
        Rod.clamped(10, scheme="third-order")
    with pytest.raises(ValueError, match="free segments"):
        Rod(3, left=End.seed_clamp(), right=End.seed_clamp())


def test_node_tangents(rng):
    rod = Rod.clamped(9)
    theta = rng.normal(size=rod.n_free)
    t = R.node_tangents(rod, theta)
    assert t[0] == 0.0 and t[-1] == 0.0
    np.testing.assert_allclose(t[1:-1], 0.5 * (theta[:-1] + theta[1:]))
    ring = Rod.ring(11)
    from rodsim.scenes.ring_contact import circle_angles

    tr = R.node_tangents(ring, circle_angles(ring))
    # a circle: node n sits at arc length n h, its tangent is (n h - h/2)/R... averaged = n h / R
    np.testing.assert_allclose(tr, np.arange(11) * ring.h * 2 * np.pi - 0.5 * ring.h * 2 * np.pi)
