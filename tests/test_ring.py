"""Rolling ring (issue 4): symmetry, mirror, linear theory, invariant, kinematics, contact."""

import numpy as np
import pytest
from conftest import ring

from rodsim.mechanics.light import Light
from rodsim.mechanics.prescribed import Travelling
from rodsim.mechanics.theory import linear_theory_velocity


def test_no_rolling_under_vertical_light():
    r = ring(101, Light(theta_I=0.0, intensity=1.0, faces="outer"), t_end=12, dt=0.05, window=4)
    assert r.summary["steady"] and r.summary["direction"] == 0
    assert abs(r.summary["steady_velocity"]) < 1e-10
    assert max(abs(x["distance"]) for x in r.timeseries) < 1e-9


def test_mirror_reverses_velocity_and_mirrors_shapes():
    a = ring(
        101,
        Light(theta_I=0.25, intensity=1.0, faces="outer"),
        t_end=16,
        dt=0.05,
        window=4,
        shape_every=4.0,
    )
    b = ring(
        101,
        Light(theta_I=-0.25, intensity=1.0, faces="outer"),
        t_end=16,
        dt=0.05,
        window=4,
        shape_every=4.0,
    )
    va, vb = a.summary["steady_velocity"], b.summary["steady_velocity"]
    assert va > 0 and vb == pytest.approx(-va, rel=1e-8)
    assert a.summary["direction"] == 1 and b.summary["direction"] == -1
    # final lab shapes are mirror images about the vertical through the contact
    ta = max(r["t"] for r in a.shapes)
    xa = np.array(
        [(r["x"] - a.timeseries[-1]["distance"], r["y"]) for r in a.shapes if r["t"] == ta]
    )
    xb = np.array(
        [(r["x"] - b.timeseries[-1]["distance"], r["y"]) for r in b.shapes if r["t"] == ta]
    )
    mirrored = xb * np.array([-1.0, 1.0])
    d = np.linalg.norm(xa[:, None, :] - mirrored[None, :, :], axis=2).min(axis=1)
    assert d.max() < 1e-3 * 0.16  # same point set (up to node relabelling), to 1e-3 R


@pytest.mark.parametrize("theta_I", [0.1, 0.2])
def test_small_lambda_velocity_matches_linear_theory(theta_I):
    theory = linear_theory_velocity(theta_I)
    got = {}
    for lam in (0.1, 1.0):
        r = ring(
            101,
            Light(theta_I=theta_I, intensity=lam, faces="outer"),
            t_end=30,
            dt=0.05,
            integrator="rk23",
        )
        assert r.summary["steady"]
        got[lam] = r.summary["steady_velocity"]
    err = {lam: abs(v / theory - 1) for lam, v in got.items()}
    assert err[0.1] < 0.005, (got, theory)  # measured: ~0.1% (rk23, N = 101 and 201)
    assert err[0.1] < err[1.0]  # converges as Lambda -> 0
    # and the velocity is insensitive to the intensity (a ten-fold range changes it < 5%)
    assert abs(got[1.0] / got[0.1] - 1) < 0.05


def test_mean_kappa0_is_lambda_times_shadow_width():
    lam, th = 1.5, 0.3
    r = ring(
        201,
        Light(theta_I=th, intensity=lam, faces="outer"),
        t_end=20,
        dt=0.05,
        window=4,
        shape_every=20.0,
    )
    tl = max(x["t"] for x in r.shapes)
    pts = np.array([(x["x"], x["y"]) for x in r.shapes if x["t"] == tl])
    q = np.array([np.cos(th), np.sin(th)])  # transverse to the beam
    width = np.ptp(pts @ q)
    mean_k = r.timeseries[-1]["mean_kappa0"]
    assert mean_k == pytest.approx(-lam * width, rel=3e-3)
    assert abs(mean_k) == pytest.approx(lam / np.pi, rel=0.03)  # near-circular ring


def test_travelling_pattern_rolls_at_its_speed():
    c = 0.07
    prog = Travelling(speed=c, amplitude=3.0, mode=2)
    r = ring(101, None, program=prog, t_end=6.0, dt=0.05, window=2)
    t = np.array([x["t"] for x in r.timeseries])
    X = np.array([x["distance"] for x in r.timeseries])
    late = t > 1.0
    slope = np.polyfit(t[late], X[late], 1)[0]
    # the pattern is sampled at fixed joints, so the discrete shape is rigidly rotating only
    # to O(h^2): the rolling speed equals c to ~4e-4 at N = 101
    assert slope == pytest.approx(c, rel=1e-3)
    assert np.all(np.diff(X[late]) > 0)


def test_continuous_contact_beats_node_shift():
    light = Light(theta_I=0.2, intensity=1.0, faces="outer")
    ref = 0.0329145  # N = 201, rk23 (measured), continuous contact
    cont = ring(51, light, t_end=30, dt=0.05, integrator="rk23").summary
    node = ring(51, light, t_end=30, dt=0.05, integrator="rk23", contact="node-shift").summary
    e_cont = abs(cont["steady_velocity"] / ref - 1)
    e_node = abs(node["steady_velocity"] / ref - 1)
    assert e_cont < 1e-3 and e_node > 10 * e_cont  # measured: 3.9e-4 vs 2.8e-2


def test_fine_meshes_run_and_the_velocity_converges_with_n():
    # N >= 1201 used to stop at the first equilibrium (gtol below the gradient's round-off
    # floor, which grows like N^2); the velocity now converges at second order in h
    light = Light(theta_I=0.3, intensity=1.0, faces="outer")
    v = {}
    for n in (101, 401, 1601, 3201):
        s = ring(n, light, t_end=8, dt=0.05, integrator="exponential", window=2).summary
        assert s["status"] == "ok" and s["regime"] == "rolling", (n, s)
        v[n] = s["steady_velocity"]
    d1, d2, d3 = abs(v[401] - v[101]), abs(v[1601] - v[401]), abs(v[3201] - v[1601])
    assert d2 < d1 / 8 and d3 < d2 / 2, v  # measured: 5.7e-7, 1.9e-8 (order 2.5)
