"""Clamped buckled beam: snap-through under a prescribed patch and under light (issue 5)."""

import numpy as np
import pytest
from conftest import beam
from scipy.integrate import quad

from rodsim.mechanics.elastica import clamped_first_mode
from rodsim.mechanics.light import Light
from rodsim.mechanics.prescribed import Patch
from rodsim.scenes.clamped import clamped_problem

K2 = 2 * 4.493409457909064  # antisymmetric clamped mode: root of tan(k/2) = k/2


def shallow_arch_threshold(delta: float, width: float) -> float:
    """Linear shallow-arch theory: amplitude of a central top-hat natural-curvature patch at
    which the symmetric branch of a clamped arch (end shortening delta << L) loses stability.

    Shallow, inextensible: B w'''' + P w'' = B kappa0'', clamped ends, int w'^2/2 = delta.
    The antisymmetric mode is free to grow when P reaches B k^2 with tan(k/2) = k/2, so the
    threshold is the patch amplitude a with a^2 int u'^2 / 2 = delta, where u is the symmetric
    response to a unit patch at that P: u'' + k^2 u = chi + c0 (xi = x - 1/2), u = u' = 0 at
    xi = +-1/2, giving u = A cos(k xi) + u_p + c0/k^2 with u_p = 1/k^2 inside the patch and
    cos(k(|xi| - w/2))/k^2 outside, and A = -sin(k(1 - w)/2) / (k^2 sin(k/2)).
    """
    k, w = K2, width
    amp = -np.sin(k * (1 - w) / 2) / (k**2 * np.sin(k / 2))

    def du(x):
        outside = 0.0 if x < w / 2 else -np.sin(k * (x - w / 2)) / k
        return -amp * k * np.sin(k * x) + outside

    integral = 2 * quad(lambda x: du(x) ** 2, 0, 0.5, points=[w / 2], limit=200)[0]
    return float(np.sqrt(2 * delta / integral))


def patch_run(lf, n=101, width=0.3, rate=0.5, t_end=None, dt=0.05, center=0.5):
    theory = shallow_arch_threshold(1 - lf, width)
    t_end = t_end or 1.3 * theory / rate
    prog = Patch(center, width, 10 * theory, rate=rate)
    return (
        beam(clamped_problem(n, lf), program=prog, t_end=t_end, dt=dt),
        theory,
        rate,
    )


def test_initial_state_is_the_exact_elastica():
    run = beam(clamped_problem(101, 0.95), light=Light(intensity=0.0), t_end=0.1, dt=0.05)
    ex = clamped_first_mode(0.95)
    first = run.timeseries[0]
    assert first["mid_height"] == pytest.approx(ex.mid_height, rel=5e-4)
    assert -first["force_x"] == pytest.approx(ex.force, rel=5e-4)
    assert abs(first["force_y"]) < 1e-8 and first["lowest_eigenvalue"] > 0


def test_patch_snap_threshold_converges_to_shallow_arch_theory():
    ratios = []
    for lf in (0.99, 0.996, 0.999):
        run, theory, rate = patch_run(lf)
        assert len(run.events) >= 1
        ev = run.events[0]
        assert ev["mode"] == "antisymmetric" and ev["direction"] == "up-to-down"
        assert ev["lowest_eigenvalue_before"] < 1e-5 and ev["energy_released"] > 0
        ratios.append(rate * ev["t"] / theory)
    err = np.abs(np.array(ratios) - 1)
    assert err[-1] < 2e-3 and np.all(np.diff(err) < 0), ratios  # -> 1 as compression -> 0


def test_mirrored_patch_gives_mirrored_snap():
    a, _, _ = patch_run(0.99, n=61, center=0.38, t_end=8.0)
    b, _, _ = patch_run(0.99, n=61, center=0.62, t_end=8.0)
    assert len(a.events) == len(b.events) >= 1
    assert a.events[0]["t"] == pytest.approx(b.events[0]["t"], abs=1e-6)
    assert a.events[0]["mid_height_after"] == pytest.approx(
        b.events[0]["mid_height_after"], rel=1e-6
    )
    ta = {round(r["t"], 9): r for r in a.timeseries}
    tb = {round(r["t"], 9): r for r in b.timeseries}
    common = [t for t in ta if t in tb][5:40]
    assert len(common) == 35  # the two runs share their time grid
    for t in common:
        assert ta[t]["antisym_amplitude"] == pytest.approx(-tb[t]["antisym_amplitude"], abs=1e-9)
        assert ta[t]["force_y"] == pytest.approx(-tb[t]["force_y"], abs=1e-7)


def test_uniform_kappa0_never_snaps():
    prog = Patch(0.5, 4.0, 60.0, rate=10.0)  # covers the whole beam, ramps to 60 / L
    run = beam(clamped_problem(61, 0.95), program=prog, t_end=8.0, dt=0.1)
    assert run.events == [] and run.summary["regime"] == "static"
    h = [r["mid_height"] for r in run.timeseries]
    assert np.ptp(h) < 1e-9  # nothing moves at all


def test_snap_time_located_and_never_missed_at_coarse_dt():
    times = []
    for dt in (0.05, 0.025, 1.0):  # dt = 1 steps far over the threshold
        run, _, _ = patch_run(0.996, n=61, dt=dt)
        assert len(run.events) == 1
        times.append(run.events[0]["t"])
    assert abs(times[0] - times[1]) < 1e-3
    assert abs(times[2] - times[1]) < 1e-3


LIGHT_CASES = {  # l_f/L = 0.95, theta_I = pi/4, N = 41, exponential, dt = 0.01 (configs/)
    # Lambda > 0 goes from static (<= 6.2) to periodic (>= 6.6); no single snap was found
    # (scanned 5, 6, 6.2, 6.4, 6.6, 6.8, 7, 10, 20, 40).  Lambda < 0 has all three.
    5.0: ("static", None),
    -5.0: ("static", None),
    10.0: ("periodic", 3.0278),
    -6.0: ("single-snap", None),
    -10.0: ("periodic", None),
}


@pytest.mark.parametrize("lam", LIGHT_CASES)
def test_light_regimes_at_paper_compression(lam):
    regime, period = LIGHT_CASES[lam]
    run = beam(
        clamped_problem(41, 0.95),
        light=Light(theta_I=np.pi / 4, intensity=lam, faces="top"),
        t_end=12.0,
        dt=0.01,
    )
    s = run.summary
    assert s["regime"] == regime, s
    if period is not None:
        # dt-convergence (exponential, first order): 3.0352 / 3.0278 / 3.0242 at dt = 0.02 /
        # 0.01 / 0.005, extrapolated 3.0205 (rk23: 3.0205); N = 61, 81 move it by +0.007,
        # +0.010.  Tolerance 0.01 covers the regression at these settings.
        assert s["period"] == pytest.approx(period, abs=0.01)
        assert s["period_std"] < 0.01 * s["period"] and s["cycles"] >= 2
    if regime == "periodic":
        dirs = [e["direction"] for e in run.events]
        assert all(a != b for a, b in zip(dirs, dirs[1:], strict=False))


# ------------------------------------------------------------------ stop when converged


def _summary(cfg_path, *overrides):
    from rodsim.runs.config import load_config
    from rodsim.runs.runner import simulate

    return simulate(load_config(cfg_path, list(overrides)))["summary"]


def test_a_periodic_run_stops_once_its_period_has_converged():
    """The default config: the same period to 1e-4 with at least 2x fewer solves, and the
    estimated change of the period bounds the true one."""
    full = _summary("configs/default.yaml")
    short = _summary("configs/default.yaml", "clamped.stop_when_converged=true")
    assert full["regime"] == short["regime"] == "periodic"
    assert full["solves"] >= 2 * short["solves"]
    assert short["t_stop"] < 0.6 * full["t_final"] and np.isnan(full["t_stop"])
    assert "period has converged" in short["stop_reason"]
    change = abs(short["period"] - full["period"])
    assert change <= 1e-4 * full["period"]
    assert change <= 3 * short["period_std"] + 1e-6
    assert short["first_snap_time"] == pytest.approx(full["first_snap_time"], rel=1e-12)


def test_a_static_run_stops_once_relaxed_and_stable():
    full = _summary("configs/beam_static.yaml")
    short = _summary("configs/beam_static.yaml", "clamped.stop_when_converged=true")
    assert full["regime"] == short["regime"] == "static" and short["n_snaps"] == 0
    assert short["t_stop"] < full["t_final"] and "relaxed" in short["stop_reason"]
    assert short["steady"] and short["solves"] < full["solves"]


def test_sweeps_stop_beams_when_converged_unless_told_otherwise(tmp_path):
    import yaml
    from click.testing import CliRunner

    from rodsim.cli.main import main

    for extra, expected in (([], True), (["clamped.stop_when_converged=false"], False)):
        out = tmp_path / f"sw{expected}"
        args = ["sweep", "configs/beam_static.yaml", "rod.nodes=31", "time.t_end=10", *extra]
        r = CliRunner().invoke(main, [*args, "light.intensity=1", "-o", str(out)])
        assert r.exit_code == 0, r.output
        (cfg,) = [yaml.safe_load(p.read_text()) for p in out.glob("runs/*/config.yaml")]
        assert cfg["clamped"]["stop_when_converged"] is expected
