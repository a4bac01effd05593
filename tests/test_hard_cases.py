"""Hard and degenerate cases (issue 7): sensible, symmetric, no spurious snap, clear status."""

import numpy as np
import pytest

from rodsim.light import Light
from rodsim.prescribed import Patch
from rodsim.scenes.clamped import clamped_problem, simulate_clamped


@pytest.mark.parametrize("lam", [10.0, -10.0])
def test_vertical_light_exactly_is_symmetric_and_static(lam):
    run = simulate_clamped(
        clamped_problem(41, 0.95),
        drive="light",
        light=Light(theta_I=0.0, intensity=lam, faces="top"),
        t_end=8.0,
        dt=0.02,
    )
    assert run.events == [] and run.summary["regime"] == "static"
    assert max(abs(r["antisym_amplitude"]) for r in run.timeseries) < 1e-10
    assert max(abs(r["force_y"]) for r in run.timeseries) < 1e-8


def test_zero_intensity_changes_nothing():
    run = simulate_clamped(
        clamped_problem(41, 0.95),
        drive="light",
        light=Light(theta_I=0.7, intensity=0.0),
        t_end=3.0,
        dt=0.1,
    )
    h = [r["mid_height"] for r in run.timeseries]
    assert np.ptp(h) == 0.0 and run.summary["regime"] == "static"


def test_nearly_straight_beam_works():
    run = simulate_clamped(
        clamped_problem(61, 0.999),
        drive="light",
        light=Light(theta_I=np.pi / 4, intensity=10.0),
        t_end=6.0,
        dt=0.02,
    )
    assert run.summary["status"] == "ok"
    assert all(np.isfinite(r["mid_height"]) for r in run.timeseries)


def test_very_slow_ramp_through_a_fold():
    # off-centre patch: a fold (limit point), approached with critical slowing down
    prog = Patch(center=0.35, width=0.2, amplitude=30.0, rate=0.05)
    run = simulate_clamped(
        clamped_problem(61, 0.99), drive="prescribed", program=prog, t_end=120.0, dt=0.25
    )
    assert len(run.events) >= 1
    ev = run.events[0]
    assert ev["lowest_eigenvalue_before"] < 1e-3 * run.timeseries[0]["lowest_eigenvalue"]
    after = [r for r in run.timeseries if r["t"] > ev["t"]][0]
    assert after["lowest_eigenvalue"] > 0  # the post-snap state is stable


def test_forward_euler_beyond_its_stability_limit_is_reported():
    run = simulate_clamped(
        clamped_problem(31, 0.95),
        drive="light",
        light=Light(theta_I=0.7, intensity=10.0),
        t_end=20.0,
        dt=2.5,
        integrator="euler",
    )
    assert run.summary["status"] == "unstable" and "dt >= 2" in run.summary["reason"]
    ok = simulate_clamped(
        clamped_problem(31, 0.95),
        drive="light",
        light=Light(theta_I=0.7, intensity=10.0),
        t_end=4.0,
        dt=1.0,
        integrator="exponential",
    )
    assert ok.summary["status"] == "ok"  # exponential Euler is stable at dt = 1


def test_fine_mesh_needs_the_same_newton_iterations_per_step():
    from rodsim.dynamics import QuasiStatic, light_target
    from rodsim.integrators import integrate
    from rodsim.scenes.clamped import buckled_state

    per_step = {}
    for n in (101, 1601):
        prob = clamped_problem(n, 0.95)
        base = buckled_state(prob)
        assert base.success, base.message
        light = Light(theta_I=np.pi / 4, intensity=10.0, faces="top")
        k0 = np.zeros(prob.rod.n_joints)
        model = QuasiStatic(
            prob,
            light_target(prob.rod, light),
            base.theta,
            base.multipliers,
            k0,
            solver_options={"mode": "newton"},
        )
        res = integrate(model, k0, 0.0, 0.2, method="exponential", dt=0.01, eq0=base)
        assert res.status == "completed"
        per_step[n] = res.newton_iterations / res.steps
    assert per_step[1601] <= per_step[101] + 0.1, per_step
