"""kappa0 integrators: temporal orders, tolerance, exact decay, stability, events, breakpoints."""

import numpy as np
import pytest

from rodsim.dynamics import QuasiStatic, light_target
from rodsim.equilibrium import EquilibriumProblem, solve_equilibrium
from rodsim.integrators import INTEGRATORS, Event, integrate
from rodsim.light import Light
from rodsim.rod import Rod
from rodsim.scenes.clamped import buckled_state, clamped_problem, mid_height


def cantilever_model(light, n=41):
    rod = Rod.cantilever(n)
    prob = EquilibriumProblem(rod)
    k0 = np.zeros(rod.n_joints)
    eq = solve_equilibrium(prob, k0, np.zeros(rod.n_free))
    return QuasiStatic(prob, light_target(rod, light), eq.theta, eq.multipliers, k0), k0


def run(method, dt, light, t_end=2.0, adaptive=True, **kw):
    model, k0 = cantilever_model(light)
    return integrate(model, k0, 0.0, t_end, method=method, dt=dt, adaptive=adaptive, **kw)


OBLIQUE = Light(theta_I=0.4, intensity=2.5, faces="top")


@pytest.fixture(scope="module")
def reference():
    return run("rk23", 1e-3, OBLIQUE, adaptive=False).kappa0


def err(res, ref):
    assert res.status == "completed", res.message
    return float(np.max(np.abs(res.kappa0 - ref)))


@pytest.mark.parametrize("method", ["euler", "exponential"])
def test_first_order_methods(method, reference):
    e = [err(run(method, dt, OBLIQUE), reference) for dt in (0.1, 0.05, 0.025)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all((orders > 0.9) & (orders < 1.15)), orders


def test_rk23_design_order_at_fixed_step(reference):
    e = [err(run("rk23", dt, OBLIQUE, adaptive=False), reference) for dt in (0.2, 0.1, 0.05)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all(orders >= INTEGRATORS["rk23"].order - 0.2), orders


@pytest.mark.parametrize("rtol", [1e-4, 1e-6])
def test_rk23_meets_its_tolerance(rtol, reference):
    res = run("rk23", 0.1, OBLIQUE, rtol=rtol, atol=rtol * 1e-2)
    # global error against the fine reference, relative to the size of kappa0
    assert err(res, reference) <= 10 * rtol * np.max(np.abs(reference))
    # FSAL: one solve at t0, then three per attempted step
    assert res.steps > 0 and res.solves == 1 + 3 * (res.steps + res.rejected)


def test_light_off_decays_exactly_as_exp():
    dark = Light(intensity=0.0)
    model, k0 = cantilever_model(dark)
    start = np.linspace(-2, 3, k0.size)
    for dt in (0.01, 0.3, 1.0):
        res = integrate(model, start, 0.0, 3.0, method="exponential", dt=dt)
        np.testing.assert_allclose(res.kappa0, start * np.exp(-3.0), rtol=1e-12, atol=1e-15)
    res = integrate(model, start, 0.0, 3.0, method="rk23", dt=0.1, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(res.kappa0, start * np.exp(-3.0), rtol=1e-5)


def test_exponential_stable_at_dt_1_euler_flagged_at_dt_2_5(reference):
    exp1 = run("exponential", 1.0, OBLIQUE)
    assert exp1.status == "completed" and np.all(np.isfinite(exp1.kappa0))
    assert err(exp1, reference) < 0.5 * np.max(np.abs(reference))
    bad = run("euler", 2.5, OBLIQUE, t_end=200.0, kappa_bound=1e3)
    assert bad.status == "unstable"
    assert "dt >= 2" in bad.message and np.all(np.isfinite(bad.kappa0))


def test_event_located_in_time():
    dark = Light(intensity=0.0)
    model, k0 = cantilever_model(dark)
    start = np.ones(k0.size)
    half = Event(lambda t, k, eq: k[0] - 0.5, terminal=True, name="half")
    res = integrate(model, start, 0.0, 5.0, method="exponential", dt=0.1, events=[half])
    assert res.status == "event" and res.events[0].name == "half"
    assert res.t == pytest.approx(np.log(2.0), abs=1e-8)


def test_breakpoints_are_stepped_onto():
    light = Light(theta_I=0.2, intensity=2.0, t_on=0.37)
    model, k0 = cantilever_model(light)
    times = []
    start = np.full(k0.size, 0.2)
    integrate(
        model,
        start,
        0.0,
        1.0,
        method="exponential",
        dt=0.1,
        breakpoints=light.breakpoints(),
        on_step=lambda t, k, eq: times.append((t, k[3])),
    )
    ts = np.array([t for t, _ in times])
    assert np.any(np.abs(ts - 0.37) < 1e-14)
    before = [(t, k) for t, k in times if t <= 0.37]
    np.testing.assert_allclose([k for _, k in before], [0.2 * np.exp(-t) for t, _ in before])
    assert times[-1][1] > 0.2 * np.exp(-1.0) + 0.1  # the light acted after t_on


def test_constrained_beam_with_predictor_matches_without():
    prob = clamped_problem(61, 0.95)
    base = buckled_state(prob)
    light = Light(theta_I=np.pi / 4, intensity=1.0, faces="top")
    rod = prob.rod
    k0 = np.zeros(rod.n_joints)
    out = []
    for predictor in (True, False):
        model = QuasiStatic(
            prob, light_target(rod, light), base.theta, base.multipliers, k0, predictor=predictor
        )
        res = integrate(model, k0, 0.0, 1.0, method="exponential", dt=0.05)
        assert res.status == "completed"
        out.append((res, mid_height(rod, res.eq.theta)))
    np.testing.assert_allclose(out[0][0].kappa0, out[1][0].kappa0, atol=1e-9)
    assert out[0][0].newton_iterations < out[1][0].newton_iterations
