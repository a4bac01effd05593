"""The flapping cycle as the fixed point of its return map (rodsim.bifurcation.cycle):
against long time-stepping runs, the transient's decay, the mirror symmetries, and the
period's convergence in the step and the mesh."""

import math
from pathlib import Path

import numpy as np
import pytest

import rodsim
from rodsim.api.cycles import cycle
from rodsim.bifurcation.cycle import solve_cycle
from rodsim.bifurcation.cycle_map import start_state
from rodsim.runs.config_rules import ConfigError

ROOT = Path(__file__).resolve().parents[1]
BEAM = str(ROOT / "configs/default.yaml")
COARSE = {"rod.nodes": 41}
POINTS = [
    {"light.theta_I": math.pi / 4, "light.intensity": 10},
    {"light.theta_I": 0.6, "light.intensity": 15},
    {"light.theta_I": 1.0, "light.intensity": 20},
]


@pytest.mark.parametrize("point", POINTS)
def test_the_period_is_the_long_runs_within_both_errors(point):
    """The cycle solved at once and the period a 30 tau run measures agree within the sum of
    their stated errors, and the run's regime is periodic."""
    c = cycle(BEAM, {**COARSE, **point})
    r = rodsim.run(BEAM, {**COARSE, **point, "time.t_end": 30})
    assert c.ok and r.summary["regime"] == "periodic"
    period = c.headline["period"]
    err = c.errors["period"] + r.errors["period"]
    assert abs(period - r.headline["period"]) <= err
    # the same discretisation: they agree far better than the errors, to the run's own
    # measurement of its period (the spread of its last cycles and the snap's bracket)
    assert abs(period - r.headline["period"]) < 1e-3 * period
    assert 0 < c.headline["snap_interval"] < period and c.summary["stable"]


def test_the_error_covers_the_period_of_a_finer_cycle():
    """The stated error of the N = 41, dt = 0.01 cycle covers its distance to the cycle of four
    times the resolution in both (N = 161, dt = 0.0025), whose own error is 16 times smaller
    in the mesh and 4 times in the step; and is not ten times larger than that distance."""
    c = cycle(BEAM, COARSE)
    fine = cycle(BEAM, {"rod.nodes": 161, "time.dt": 0.0025}, errors=False)
    gap = abs(c.headline["period"] - fine.headline["period"])
    assert gap <= c.errors["period"] <= 10 * gap


def test_the_leading_multiplier_is_the_transient_decay_per_period():
    """Time stepping from the unlit arch: the natural curvature at successive snaps in the
    same direction approaches the cycle by the leading multiplier each period."""
    cfg = rodsim.configure(BEAM, {**COARSE, **POINTS[2]})
    c = solve_cycle(cfg, errors=False)
    run = start_state(cfg, 60.0, snaps=13)
    ys = [p.kappa0 for p in run.snaps]
    assert len(ys) == 13
    same = ys[0::2]  # the first snap's direction
    d = [np.linalg.norm(b - a) for a, b in zip(same[:-1], same[1:], strict=True)]
    rates = [b / a for a, b in zip(d[1:-1], d[2:], strict=True)]
    mu1 = abs(c.multipliers[0])
    assert 0.1 < mu1 < 0.9  # a multiplier apart from the cloud at e^-T
    assert abs(rates[-1] / mu1 - 1) < 0.05


def _solved(overrides: dict, errors: bool = False):
    return solve_cycle(rodsim.configure(BEAM, {**COARSE, **overrides}), errors=errors)


def test_mirrored_light_and_the_upside_down_beam_have_the_same_cycle():
    base = _solved(POINTS[1])
    mirrored = _solved({**POINTS[1], "light.theta_I": -0.6})
    flipped = _solved({**POINTS[1], "light.intensity": -15, "clamped.direction": "down"})
    for other in (mirrored, flipped):
        assert other.ok
        assert other.period == pytest.approx(base.period, rel=1e-8)
        assert other.half == pytest.approx(base.half, rel=1e-8)
        assert abs(other.multipliers[0]) == pytest.approx(abs(base.multipliers[0]), rel=1e-3)


def _periods(overrides: list[dict]) -> np.ndarray:
    return np.array([_solved(o).period for o in overrides])


def test_the_period_converges_at_the_schemes_order_in_the_step():
    """Exponential Euler is first order: halving the step halves the period's change."""
    t = _periods([{"time.dt": dt} for dt in (0.02, 0.01, 0.005)])
    assert (t[0] - t[1]) / (t[1] - t[2]) == pytest.approx(2.0, rel=0.15)


def test_the_period_converges_at_second_order_in_the_mesh():
    t = _periods([{"rod.nodes": n} for n in (21, 41, 81)])
    assert (t[0] - t[1]) / (t[1] - t[2]) == pytest.approx(4.0, rel=0.2)


def test_a_beam_that_does_not_flap_has_no_cycle_and_says_why():
    c = cycle(BEAM, {**COARSE, "light.intensity": 3})
    assert not c.ok and c.status == "other" and math.isnan(c.headline["period"])
    assert "no cycle" in c.message and "snap within" in c.message


def test_without_its_companions_a_cycle_has_no_error_and_is_not_ok():
    c = cycle(BEAM, COARSE, errors=False)
    assert c.status == "inaccurate" and math.isnan(c.errors["period"])
    assert c.summary["period_iteration_error"] <= 1e-8 * c.headline["period"]


def test_rodsim_cycle_writes_a_run_directory_that_loads_back(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "cyc"
    res = subprocess.run(
        [sys.executable, "-m", "rodsim", "cycle", BEAM, "rod.nodes=41", "-o", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == str(out) and "cycle: status ok, period" in res.stderr
    back = rodsim.load(out)
    assert back.headline["period"] == pytest.approx(3.02768, abs=1e-4)
    assert {"multipliers.csv", "events.csv", "shapes.csv"} <= {p.name for p in out.iterdir()}
    assert len(back.events) == 2 and len(back.tables["multipliers"]) >= 6
    # bad input: exit 2, nothing written
    bad = tmp_path / "bad"
    res = subprocess.run(
        [sys.executable, "-m", "rodsim", "cycle", BEAM, "--tol", "0", "-o", str(bad)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 2 and "--tol" in res.stderr and not bad.exists()
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "overrides, kwargs, key",
    [
        ({"time.integrator": "rk23"}, {}, "time.integrator"),
        ({}, {"tol": 0.0}, "tol"),
        ({}, {"tol": "1e-8"}, "tol"),
        ({}, {"errors": 1}, "errors"),
        ({"scene": "ring", "light.faces": "outer"}, {}, "scene"),
    ],
)
def test_what_the_cycle_cannot_take_is_a_config_error_naming_it(overrides, kwargs, key):
    with pytest.raises(ConfigError) as e:
        cycle(BEAM, overrides, **kwargs)
    assert key in str(e.value)


def test_the_cycle_followed_down_in_the_light_ends_at_the_onset_curve(tmp_path):
    """Followed down in Lambda at theta_I = pi/4 the period grows and the cycle ends where
    the boundary command's onset lies (N = 41: Lambda L = 6.383): below it the unlit arch's
    side is stable under the light, so that the snap back lands on a stable state (the map's
    second snap never comes); its end is said, and the points found are kept."""
    values = [7.0, 6.75, 6.5, 6.25, 6.0]
    r = cycle(BEAM, COARSE, along=("light.intensity", values), output=tmp_path / "b")
    table = r.tables["cycle_branch"]
    assert list(table["value"]) == [7.0, 6.75, 6.5]
    assert (np.diff(table["period"]) > 0).all() and (table["status"] == "ok").all()
    assert "no cycle at 6.25" in r.summary["end"] and "1 of 2 snaps" in r.summary["end"]
    onset = rodsim.boundary(BEAM, COARSE, along="light.theta_I=0.7853981633974483")
    lam = onset.tables["boundary"].query("curve == 'onset'")["threshold"].iloc[0]
    assert 6.25 < lam < 6.5
    back = rodsim.load(tmp_path / "b")
    assert back.tables["cycle_branch"]["period"].tolist() == pytest.approx(table["period"])
    with pytest.raises(ConfigError, match="along rod.nodes"):
        cycle(BEAM, COARSE, along="rod.nodes=21,41")


def test_the_cycle_is_the_same_on_both_backends():
    """The numpy reference backend and the compiled kernels give the same cycle (make
    test-numpy leaves this file out: it runs each backend by name here; make test-portable
    runs it under numba's JIT for this machine's CPU)."""
    cycles = {b: _solved({"rod.nodes": 21, "solver.backend": b}) for b in ("numpy", "compiled")}
    assert all(c.ok for c in cycles.values())
    assert cycles["numpy"].period == pytest.approx(cycles["compiled"].period, rel=1e-8)
    assert cycles["numpy"].half == pytest.approx(cycles["compiled"].half, rel=1e-8)
    mu = {b: abs(c.multipliers[0]) for b, c in cycles.items()}
    assert mu["numpy"] == pytest.approx(mu["compiled"], rel=1e-3)


@pytest.mark.parametrize("coarser", [{"rod.nodes": 11}, {"time.dt": 0.2}])
def test_a_coarser_mesh_or_step_states_a_larger_error_and_is_not_ok(coarser):
    """Lowering N or raising dt: the stated error grows (from 0.024 tau at N = 41, dt = 0.01)
    past time.tolerance, and the cycle says inaccurate and what to change, while still
    covering its distance to the fine cycle."""
    base = cycle(BEAM, COARSE)
    coarse = cycle(BEAM, {**COARSE, **coarser})
    assert base.ok and coarse.status == "inaccurate"
    assert coarse.errors["period"] > 3 * base.errors["period"]
    assert "time.dt or a larger rod.nodes" in coarse.message
    assert abs(coarse.headline["period"] - base.headline["period"]) <= coarse.errors["period"]
