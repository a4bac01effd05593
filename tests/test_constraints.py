"""Constraints: values, Jacobians and Hessians against finite differences."""

import numpy as np
import pytest
from conftest import fd_jacobian

from rodsim.mechanics import rod as R
from rodsim.mechanics.constraints import EndPosition, FixedAngle, closure, stack
from rodsim.mechanics.rod import Rod

CASES = {
    "end-2nd": lambda: (Rod.clamped(12), lambda r: EndPosition(r, (0.7, 0.1))),
    "end-seed": lambda: (Rod.clamped(12, scheme="seed"), lambda r: EndPosition(r, (0.7, 0.0))),
    "closure": lambda: (Rod.ring(15), closure),
    "angle": lambda: (Rod.cantilever(10), lambda r: FixedAngle(3, 0.4)),
}


@pytest.mark.parametrize("name", CASES)
def test_constraint_derivatives(name, rng):
    rod, make = CASES[name]()
    con = make(rod)
    theta = rng.normal(size=rod.n_free)
    lam = rng.normal(size=con.size)
    np.testing.assert_allclose(con.jacobian(theta), fd_jacobian(con.value, theta), atol=1e-8)
    # Hessian of lam.c: diagonal, equal to the FD Jacobian of A^T lam
    hfd = fd_jacobian(lambda t: con.jacobian(t).T @ lam, theta)
    np.testing.assert_allclose(np.diag(con.hessian_diag(theta, lam)), hfd, atol=1e-8)
    c, a, hd = con.evaluate(theta, lam)
    np.testing.assert_allclose(c, con.value(theta))
    np.testing.assert_allclose(a, con.jacobian(theta))
    np.testing.assert_allclose(0.0 if hd is None else hd, con.hessian_diag(theta, lam))


@pytest.mark.parametrize("name", ["end-2nd", "end-seed", "closure"])
def test_end_position_is_node_geometry(name, rng):
    rod, make = CASES[name]()
    con = make(rod)
    theta = rng.normal(size=rod.n_free)
    x = R.positions(rod, theta)
    np.testing.assert_allclose(con.value(theta), x[-1] - x[0] - con.target, atol=1e-13)


def test_stack_concatenates(rng):
    rod = Rod.clamped(10)
    cons = (EndPosition(rod, (0.9, 0.0)), FixedAngle(0, 0.1), FixedAngle(4, -0.2))
    theta = rng.normal(size=rod.n_free)
    lam = rng.normal(size=4)
    c, a, hd = stack(cons, theta, lam)
    assert c.shape == (4,) and a.shape == (4, rod.n_free)
    np.testing.assert_allclose(hd, cons[0].hessian_diag(theta, lam[:2]))
