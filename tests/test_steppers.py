"""The steppers and the time loop: temporal orders, tolerance, exact decay, stability, events
on the dense output, breakpoints, dense outputs."""

import numpy as np
import pytest

from rodsim.core.status import RunStatus
from rodsim.mechanics.equilibrium import EquilibriumProblem, solve_equilibrium
from rodsim.mechanics.light import Light
from rodsim.mechanics.rod import Rod
from rodsim.scenes.clamped import buckled_state, clamped_problem
from rodsim.stepping.dynamics import QuasiStatic, light_target
from rodsim.stepping.steppers import STEPPERS, make_stepper
from rodsim.stepping.timeloop import Event, Hooks, integrate


def cantilever(light, n=41, predictor=True):
    rod = Rod.cantilever(n)
    prob = EquilibriumProblem(rod)
    k0 = np.zeros(rod.n_joints)
    eq = solve_equilibrium(prob, k0, np.zeros(rod.n_free))
    model = QuasiStatic(
        prob, light_target(rod, light), eq.theta, eq.multipliers, k0, predictor=predictor
    )
    return model, k0


def run(method, dt, light, t_end=2.0, start=None, hooks=None, **kw):
    model, k0 = cantilever(light)
    stepper = make_stepper(
        method,
        model,
        rtol=kw.pop("rtol", 1e-4),
        atol=kw.pop("atol", 1e-6),
        kappa_bound=kw.pop("kappa_bound", 1e6),
    )
    state = stepper.start(0.0, k0 if start is None else start)
    return integrate(stepper, state, t_end, hooks or Hooks(), dt=dt, **kw), model


OBLIQUE = Light(theta_I=0.4, intensity=2.5, faces="top")


@pytest.fixture(scope="module")
def reference():
    return run("rk23", 1e-3, OBLIQUE, adaptive=False)[0].state.y


def err(res, ref):
    assert res.status is RunStatus.OK, res.message
    return float(np.max(np.abs(res.state.y - ref)))


@pytest.mark.parametrize("method", ["euler", "exponential"])
def test_first_order_methods(method, reference):
    e = [err(run(method, dt, OBLIQUE)[0], reference) for dt in (0.1, 0.05, 0.025)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all((orders > 0.9) & (orders < 1.15)), orders


def test_rk23_design_order_at_fixed_step(reference):
    e = [err(run("rk23", dt, OBLIQUE, adaptive=False)[0], reference) for dt in (0.2, 0.1, 0.05)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all(orders >= STEPPERS["rk23"].order - 0.2), orders


@pytest.mark.parametrize("rtol", [1e-4, 1e-6])
def test_rk23_meets_its_tolerance(rtol, reference):
    res, model = run("rk23", 0.1, OBLIQUE, rtol=rtol, atol=rtol * 1e-2)
    # global error against the fine reference, relative to the size of kappa0
    assert err(res, reference) <= 10 * rtol * np.max(np.abs(reference))
    # FSAL: one solve at t0, then three per attempted step
    assert res.steps > 0 and model.stats.solves == 1 + 3 * (res.steps + res.rejected)


@pytest.mark.parametrize("method", ["euler", "exponential", "rk23"])
def test_dense_output_is_the_step_and_interpolates_it(method):
    model, k0 = cantilever(OBLIQUE)
    stepper = make_stepper(method, model)
    state = stepper.start(0.0, np.linspace(-1.0, 2.0, k0.size))
    step = stepper.attempt(state, 0.2)
    np.testing.assert_allclose(step.dense(0.0), state.y, atol=1e-14)
    np.testing.assert_allclose(step.dense(0.2), step.end.y, rtol=1e-12, atol=1e-14)
    # halfway, the dense output agrees with a step of half the length to the scheme's order
    half = stepper.attempt(state, 0.1).end.y
    gap = np.max(np.abs(step.dense(0.1) - half))
    assert gap < (1e-3 if method == "rk23" else 0.05) * np.max(np.abs(state.y)), gap


def test_light_off_decays_exactly_as_exp():
    dark = Light(intensity=0.0)
    model, k0 = cantilever(dark)
    start = np.linspace(-2, 3, k0.size)
    for dt in (0.01, 0.3, 1.0):
        res, _ = run("exponential", dt, dark, t_end=3.0, start=start)
        np.testing.assert_allclose(res.state.y, start * np.exp(-3.0), rtol=1e-12, atol=1e-15)
    res, _ = run("rk23", 0.1, dark, t_end=3.0, start=start, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(res.state.y, start * np.exp(-3.0), rtol=1e-5)


def test_exponential_stable_at_dt_1_euler_diverges_at_dt_2_5(reference):
    exp1, _ = run("exponential", 1.0, OBLIQUE)
    assert exp1.status is RunStatus.OK and np.all(np.isfinite(exp1.state.y))
    assert err(exp1, reference) < 0.5 * np.max(np.abs(reference))
    bad, _ = run("euler", 2.5, OBLIQUE, t_end=200.0, kappa_bound=1e3)
    assert bad.status is RunStatus.UNSTABLE and "exceeded" in bad.message
    assert np.all(np.isfinite(bad.state.y))  # the last state kept is the last good one


def test_event_located_on_the_dense_output():
    dark = Light(intensity=0.0)
    model, k0 = cantilever(dark)
    solves = []

    half = Event(lambda t, k: k[0] - 0.5, terminal=True, name="half")
    stepper = make_stepper("exponential", model)
    state = stepper.start(0.0, np.ones(k0.size))
    res = integrate(stepper, state, 5.0, Hooks(), dt=0.1, events=[half])
    solves.append(model.stats.solves)
    assert res.stopped and res.events[0].name == "half"
    assert res.state.t == pytest.approx(np.log(2.0), abs=1e-10)
    # the root finder took no solves: the start, one per step, and one at the event itself
    assert solves[0] == 1 + res.steps + 1


def test_breakpoints_are_stepped_onto():
    light = Light(theta_I=0.2, intensity=2.0, t_on=0.37)
    times = []

    class Record(Hooks):
        def accepted(self, state, check, log):
            times.append((state.t, state.y[3]))

    run(
        "exponential",
        0.1,
        light,
        t_end=1.0,
        start=np.full(40, 0.2),
        hooks=Record(),
        breakpoints=light.breakpoints(),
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
    k0 = np.zeros(prob.rod.n_joints)
    out = []
    for predictor in (True, False):
        model = QuasiStatic(
            prob,
            light_target(prob.rod, light),
            base.theta,
            base.multipliers,
            k0,
            predictor=predictor,
        )
        stepper = make_stepper("exponential", model)
        res = integrate(stepper, stepper.start(0.0, k0, base), 1.0, Hooks(), dt=0.05)
        assert res.status is RunStatus.OK
        out.append((res.state.y, model.stats.newton_iterations))
    np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-9)
    assert out[0][1] < out[1][1]
