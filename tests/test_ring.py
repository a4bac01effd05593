"""Rolling ring (issue 4): symmetry, mirror, linear theory, invariant, kinematics, contact."""

import numpy as np
import pytest
from scipy.optimize import brentq

from rodsim.light import Light
from rodsim.prescribed import Travelling
from rodsim.scenes.ring import simulate_ring


def linear_theory_velocity(theta_I: float, length: float = 1.0, modes: int = 400) -> float:
    """Small-Lambda steady rolling velocity of the ring (L/tau).

    Ring of radius R = L / (2 pi), lab angle psi measured counter-clockwise from the contact.
    Rolling toward +e1 at angular speed omega, material points move as d psi/dt = -omega, so the
    natural curvature, steady in the lab frame, obeys -omega kappa0' + kappa0 = Lambda F(psi) with
    F = min(0, cos(psi - theta_I)) (outer face, local shadowing).  With Fourier coefficients
    F_m = F0_m e^{-i m theta_I} (F0 = min(0, cos)), kappa0_m = Lambda F_m / (1 - i m omega).
    An inextensible ring is unchanged by the m = 0, 1 modes of kappa0 and takes the curvature
    change kappa0_m for m >= 2, i.e. the radial displacement w_m = R^2 kappa0_m / (m^2 - 1).
    The rest point under the centre of mass is a stationary point of the distance, w'(0) = 0:

        sum_{m >= 2} m / (m^2 - 1) Im[F0_m e^{-i m theta_I} / (1 - i m omega)] = 0,

    independent of Lambda.  v = omega R.
    """
    psi = np.linspace(0, 2 * np.pi, 8192, endpoint=False)
    f0 = np.fft.fft(np.minimum(0.0, np.cos(psi))) / psi.size
    m = np.arange(2, modes)

    def g(om):
        cm = f0[m] * np.exp(-1j * m * theta_I) / (1 - 1j * m * om)
        return float(np.sum(m / (m**2 - 1) * cm.imag))

    grid = np.linspace(-5, 5, 2001)
    vals = [g(o) for o in grid]
    roots = [
        brentq(g, grid[i], grid[i + 1])
        for i in range(len(grid) - 1)
        if np.sign(vals[i]) != np.sign(vals[i + 1])
    ]
    assert len(roots) == 1
    return roots[0] * length / (2 * np.pi)


def test_no_rolling_under_vertical_light():
    r = simulate_ring(
        101, Light(theta_I=0.0, intensity=1.0, faces="outer"), t_end=12, dt=0.05, window=4
    )
    assert r.summary["steady"] and r.summary["direction"] == 0
    assert abs(r.summary["steady_velocity"]) < 1e-10
    assert max(abs(x["distance"]) for x in r.timeseries) < 1e-9


def test_mirror_reverses_velocity_and_mirrors_shapes():
    a = simulate_ring(
        101,
        Light(theta_I=0.25, intensity=1.0, faces="outer"),
        t_end=16,
        dt=0.05,
        window=4,
        shape_every=4.0,
    )
    b = simulate_ring(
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
        r = simulate_ring(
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
    r = simulate_ring(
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
    r = simulate_ring(101, None, program=prog, t_end=6.0, dt=0.05, window=2)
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
    cont = simulate_ring(51, light, t_end=30, dt=0.05, integrator="rk23").summary
    node = simulate_ring(
        51, light, t_end=30, dt=0.05, integrator="rk23", contact="node-shift"
    ).summary
    e_cont = abs(cont["steady_velocity"] / ref - 1)
    e_node = abs(node["steady_velocity"] / ref - 1)
    assert e_cont < 1e-3 and e_node > 10 * e_cont  # measured: 3.9e-4 vs 2.8e-2


def test_fine_meshes_run_and_the_velocity_converges_with_n():
    # N >= 1201 used to stop at the first equilibrium (gtol below the gradient's round-off
    # floor, which grows like N^2); the velocity now converges at second order in h
    light = Light(theta_I=0.3, intensity=1.0, faces="outer")
    v = {}
    for n in (101, 401, 1601, 3201):
        s = simulate_ring(n, light, t_end=8, dt=0.05, integrator="exponential", window=2).summary
        assert s["status"] == "ok" and s["regime"] == "rolling", (n, s)
        v[n] = s["steady_velocity"]
    d1, d2, d3 = abs(v[401] - v[101]), abs(v[1601] - v[401]), abs(v[3201] - v[1601])
    assert d2 < d1 / 8 and d3 < d2 / 2, v  # measured: 5.7e-7, 1.9e-8 (order 2.5)
