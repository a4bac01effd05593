"""Hard and degenerate cases (issue 7): sensible, symmetric, no spurious snap, clear status."""

import numpy as np
import pytest
from conftest import beam, ring

from rodsim.mechanics.light import Light
from rodsim.mechanics.prescribed import Patch
from rodsim.scenes.clamped import clamped_problem


@pytest.mark.parametrize("lam", [10.0, -10.0])
def test_vertical_light_exactly_is_symmetric_and_static(lam):
    run = beam(
        clamped_problem(41, 0.95),
        light=Light(theta_I=0.0, intensity=lam, faces="top"),
        t_end=8.0,
        dt=0.02,
    )
    assert run.events == [] and run.summary["regime"] == "static"
    assert max(abs(r["antisym_amplitude"]) for r in run.timeseries) < 1e-10
    assert max(abs(r["force_y"]) for r in run.timeseries) < 1e-8


def test_zero_intensity_changes_nothing():
    run = beam(
        clamped_problem(41, 0.95),
        light=Light(theta_I=0.7, intensity=0.0),
        t_end=3.0,
        dt=0.1,
    )
    h = [r["mid_height"] for r in run.timeseries]
    assert np.ptp(h) == 0.0 and run.summary["regime"] == "static"


def test_nearly_straight_beam_works():
    run = beam(
        clamped_problem(61, 0.999),
        light=Light(theta_I=np.pi / 4, intensity=10.0),
        t_end=6.0,
        dt=0.02,
    )
    assert run.summary["status"] == "ok"
    assert all(np.isfinite(r["mid_height"]) for r in run.timeseries)


def test_very_slow_ramp_through_a_fold():
    # off-centre patch: a fold (limit point), approached with critical slowing down
    prog = Patch(center=0.35, width=0.2, amplitude=30.0, rate=0.05)
    run = beam(clamped_problem(61, 0.99), program=prog, t_end=120.0, dt=0.25)
    assert len(run.events) >= 1
    ev = run.events[0]
    assert ev["lowest_eigenvalue_before"] < 1e-3 * run.timeseries[0]["lowest_eigenvalue"]
    after = [r for r in run.timeseries if r["t"] > ev["t"]][0]
    assert after["lowest_eigenvalue"] > 0  # the post-snap state is stable


def test_forward_euler_beyond_its_stability_limit_is_reported():
    run = beam(
        clamped_problem(31, 0.95),
        light=Light(theta_I=0.7, intensity=10.0),
        t_end=20.0,
        dt=2.5,
        integrator="euler",
    )
    assert run.summary["status"] == "unstable" and "dt >= 2" in run.summary["reason"]


def _beam(dt, integrator, n=31, t_end=8.0):
    return beam(
        clamped_problem(n, 0.95),
        light=Light(theta_I=np.pi / 4, intensity=10.0, faces="top"),
        t_end=t_end,
        dt=dt,
        integrator=integrator,
    )


@pytest.fixture(scope="module")
def beam_reference():
    ref = _beam(0.002, "exponential")  # first order: ~3e-4 relative error
    assert ref.summary["status"] == "ok" and ref.summary["kappa_rel_error"] < 1e-3
    return ref.summary


def _no_nan(rows):
    for r in rows:
        for v in r.values():
            if isinstance(v, float):
                assert np.isfinite(v), r


@pytest.mark.parametrize("integrator", ["euler", "exponential", "rk23"])
def test_coarse_step_is_accurate_or_says_why(integrator, beam_reference):
    run = _beam(1.0, integrator)
    s = run.summary
    _no_nan(run.timeseries)
    if s["status"] == "ok":
        err = abs(s["first_snap_time"] / beam_reference["first_snap_time"] - 1)
        assert err <= 0.05 and err <= 3 * max(s["kappa_rel_error"], 1e-4), (err, s)
    else:
        assert s["status"] in ("inaccurate", "unstable") and s["reason"], s
        assert "time.dt" in s["reason"] or "dt >= 2" in s["reason"]
    if integrator == "rk23":  # adaptive: dt is only the first step
        assert s["status"] == "ok"


@pytest.mark.parametrize("dt", [0.2, 0.05])
def test_time_step_error_estimate_is_honest(dt, beam_reference):
    # the estimate must track the true error of the observables, not just bound it loosely
    s = _beam(dt, "exponential").summary
    for key in ("first_snap_time", "period"):
        err = abs(s[key] / beam_reference[key] - 1)
        assert 0.2 * s["kappa_rel_error"] <= err <= 3 * s["kappa_rel_error"], (key, err, s)


def test_coarse_ring_step_is_flagged_and_rk23_is_accurate():

    def rolling(dt, integrator):
        light = Light(theta_I=0.3, intensity=1.0, faces="outer")
        return ring(41, light, t_end=16.0, dt=dt, integrator=integrator, window=4).summary

    fine = rolling(0.05, "rk23")
    assert fine["status"] == "ok" and fine["regime"] == "rolling"
    for integrator in ("euler", "exponential"):
        s = rolling(1.0, integrator)
        err = abs(s["steady_velocity"] / fine["steady_velocity"] - 1)
        assert err > 0.1  # dt = 1 really is inaccurate here (42% for exponential) ...
        assert s["status"] == "inaccurate" and "time.dt" in s["reason"], s  # ... and says so
    s = rolling(1.0, "rk23")
    assert s["status"] == "ok"
    assert abs(s["steady_velocity"] / fine["steady_velocity"] - 1) < 1e-3


def test_fine_mesh_needs_the_same_newton_iterations_per_step():
    per_step = {}
    for n in (101, 1601):
        light = Light(theta_I=np.pi / 4, intensity=10.0, faces="top")
        run = beam(clamped_problem(n, 0.95), light=light, t_end=0.2, dt=0.01)
        assert run.summary["status"] == "incomplete" and run.events == []  # 0.2 tau: no verdict
        per_step[n] = run.summary["newton_iterations"] / (len(run.timeseries) - 1)
    assert per_step[1601] <= per_step[101] + 0.1, per_step


@pytest.mark.parametrize("dt", [0.05, 0.0125])
def test_ring_without_quasi_static_rolling_is_reported_as_tumbling(dt):
    # expanding lit outer face: the resting minimum vanishes at every step, so the ring
    # "rolls" a fixed arc per step (v ~ 0.17 L / dt before this check): no steady velocity

    light = Light(theta_I=0.3, intensity=-0.5, faces="outer")
    run = ring(41, light, t_end=16.0, dt=dt, window=4)
    s = run.summary
    assert s["contact_jumps"] > 10, s
    # never a silent "ok, rolling": either tumbling, or flagged inaccurate (estimate ~1)
    if s["status"] == "ok":
        assert s["regime"] == "tumbling" and not s["steady"], s
    else:
        assert s["status"] == "inaccurate" and "jumped" in s["reason"], s


@pytest.mark.parametrize(("theta_i", "lam"), [(0.0, 5.0), (0.3, 0.0)])
def test_degenerate_ring_rests(theta_i, lam):

    light = Light(theta_I=theta_i, intensity=lam, faces="outer")
    s = ring(41, light, t_end=12.0, dt=0.05, integrator="rk23", window=4).summary
    assert s["status"] == "ok" and s["regime"] == "resting", s
    assert abs(s["steady_velocity"]) < 1e-10 and s["contact_jumps"] == 0
