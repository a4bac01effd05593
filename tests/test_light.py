"""Light law: hand-computed values, signs, mirror symmetry, shadowing, profile, schedule."""

import numpy as np
import pytest

from rodsim.mechanics import rod as R
from rodsim.mechanics.light import Light, lit_cosine, raycast_visible, target
from rodsim.mechanics.rod import Rod
from rodsim.scenes.ring_contact import circle_angles

PI = np.pi


@pytest.mark.parametrize(
    "phi, theta_I, faces, expected",
    [
        (0.0, 0.0, "top", 1.0),  # horizontal strip, light straight down: top fully lit
        (0.0, 0.0, "bottom", 0.0),  # bottom face turned away
        (PI / 3, 0.0, "top", 0.5),  # tilted by 60 degrees: cos 60
        (PI / 3, 0.0, "both", 0.5),
        (PI, 0.0, "top", 0.0),  # strip running along -e1: its top face faces down
        (PI, 0.0, "bottom", -1.0),  # bottom face lit: bends the other way (negative)
        (PI, 0.0, "both", -1.0),
        (PI / 4, PI / 4, "top", 1.0),  # face normal points at the oblique source
        (0.0, PI / 3, "top", 0.5),  # oblique light on a flat strip: cos(theta_I)
        (PI / 2 + 0.1, 0.0, "top", 0.0),  # past grazing: dark
        (PI, 0.2, "outer", -np.cos(0.2)),  # top of a CCW ring: outer face lit
        (0.0, 0.2, "outer", 0.0),  # bottom of the ring: in its own shadow
    ],
)
def test_lit_cosine_hand_values(phi, theta_I, faces, expected):
    assert lit_cosine(np.array([phi]), theta_I, faces)[0] == pytest.approx(expected, abs=1e-15)


def test_sign_of_lambda_and_source_direction():
    pts = np.zeros((1, 2))
    up = Light(theta_I=0.0, intensity=3.0, faces="top")
    assert target(up, 0.0, pts, np.array([0.0]))[0] == pytest.approx(3.0)
    down = Light(theta_I=0.0, intensity=-3.0, faces="top")
    assert target(down, 0.0, pts, np.array([0.0]))[0] == pytest.approx(-3.0)
    # theta_I > 0 tilts propagation toward +e1: the source sits up and to the left
    d = Light(theta_I=0.3).source_direction
    assert d[0] < 0 < d[1] and np.hypot(*d) == pytest.approx(1.0)


def test_mirror_symmetry(rng):
    phi = rng.uniform(-2 * PI, 2 * PI, size=200)
    for theta_I in (0.1, 0.7, -1.2):
        for face, mirror in (("top", "bottom"), ("bottom", "top"), ("both", "both")):
            np.testing.assert_allclose(
                lit_cosine(phi, theta_I, face),
                -lit_cosine(PI - phi, -theta_I, mirror),
                atol=1e-14,
            )


def test_profile_and_schedule():
    g = Light(theta_I=0.0, profile="gaussian", center=0.3, width=0.1)
    pts = np.array([[0.3, 0.0], [0.4, 0.0], [0.2, 0.5]])
    np.testing.assert_allclose(g.profile_factor(pts), [1.0, np.exp(-0.5), np.exp(-0.5)])
    oblique = Light(theta_I=PI / 4, profile="gaussian", center=0.0, width=0.1)
    # the ray through (0, 0.1) meets y = 0 at x = 0.1 (light travels toward +e1)
    assert oblique.profile_factor(np.array([[0.0, 0.1]]))[0] == pytest.approx(np.exp(-0.5))
    sched = Light(t_on=1.0, t_off=2.0)
    assert [sched.is_on(t) for t in (0.5, 1.0, 1.5, 2.0)] == [False, True, True, False]
    assert sched.breakpoints() == (1.0, 2.0)
    assert target(sched, 0.5, np.zeros((1, 2)), np.array([0.0]))[0] == 0.0
    with pytest.raises(ValueError, match="faces"):
        Light(faces="left")
    with pytest.raises(ValueError, match="t_off"):
        Light(t_on=2.0, t_off=1.0)


def test_raycast_equals_local_on_convex_ring():
    rod = Rod.ring(201)
    theta = circle_angles(rod)
    x = R.positions(rod, theta)
    phi = R.node_tangents(rod, theta)
    idx = rod.joint_nodes
    for theta_I in (0.0, 0.3, -1.0, 1.4):
        light = Light(theta_I=theta_I, intensity=2.0, faces="outer")
        vis = raycast_visible(x[idx], idx, x, light.source_direction, closed=True)
        local = target(light, 0.0, x[idx], phi[idx])
        ray = target(light, 0.0, x[idx], phi[idx], vis)
        np.testing.assert_array_equal(local, ray)
        assert np.count_nonzero(local) > 50  # about half the ring is lit


def test_raycast_darkens_a_node_under_an_overhang():
    # a hook: along +e1 at y = 0, up, then back over itself at y = 0.3
    n = 61
    s = np.linspace(0, 1, n)
    x = np.where(s < 0.45, s, np.where(s < 0.55, 0.45, 0.45 - (s - 0.55)))
    y = np.where(s < 0.45, 0.0, np.where(s < 0.55, 3 * (s - 0.45), 0.3))
    nodes = np.column_stack([x, y])
    seg = np.diff(nodes, axis=0)
    th = np.arctan2(seg[:, 1], seg[:, 0])
    phi = np.r_[th[0], 0.5 * (th[:-1] + th[1:]), th[-1]]
    light = Light(theta_I=0.0, intensity=1.0, faces="top")
    idx = np.arange(n)
    vis = raycast_visible(nodes, idx, nodes, light.source_direction)
    local = target(light, 0.0, nodes, phi)
    ray = target(light, 0.0, nodes, phi, vis)
    j = 10  # on the lower branch at x = 1/6, under the returning branch
    assert local[j] == pytest.approx(1.0) and ray[j] == 0.0
    assert not vis[j]
    assert vis[50]  # the returning (upper) branch itself sees the sky
