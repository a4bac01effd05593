"""Every headline carries an honest error estimate (rodsim.stepping.accuracy).

Hard cases: fast rolling near the end of the steady branch (the ring at theta_I = 0.75, whose
exponential-Euler velocity at dt = 0.01 is 24% off), coarse steps with each integrator,
strong light, a single snap.  For each, the true error of each headline against a tight rk23
run on the same mesh must be at most 3x the error the run states, whatever its status; and a
run whose true error exceeds the tolerance is never ``ok``.
"""

import math

import numpy as np
import pytest

from rodsim.runs import runner
from rodsim.runs.config import load_config
from rodsim.runs.runner import HEADLINES, run, simulate


@pytest.fixture(autouse=True)
def _time_step_part_only(monkeypatch):
    """These cases check the time step's part of the error against a tight run on the same
    mesh, so the mesh's part is set aside here (tests/test_honesty.py checks the sum against
    references finer in both; tests/test_accuracy_request.py the mesh part itself)."""

    def no_mesh(cfg, summary, progress=None, extrapolate=False):
        heads = runner.SCENES[cfg["scene"]].headlines(summary)
        return runner.MeshPart({k: 0.0 for k in heads}, None, [])

    monkeypatch.setattr(runner, "mesh_part", no_mesh)


RING = ["configs/ring_map.yaml", "rod.nodes=41", "time.t_end=20", "ring.window=4"]
BEAM = ["configs/fig_beam.yaml", "rod.nodes=31", "time.t_end=10", "light.theta_I=pi/4"]
REFERENCE = ["time.integrator=rk23", "time.rtol=1e-5", "time.atol=1e-7"]
NODE_SHIFT_REFERENCE = ["ring.contact=continuous", "time.integrator=rk23", "time.rtol=1e-7"]
NODE_SHIFT_REFERENCE += ["time.atol=1e-9"]
"""Node-shift contact converges to the continuous contact's velocity as the step goes to 0;
its own tight run is not steady (its windows hold 10 or 11 node jumps)."""

CASES = {
    # the trust issue's case: reported ok at 0.551 L/tau with a 3.6% kappa0 estimate
    "ring-fast-exponential": (
        RING,
        ["light.theta_I=0.75", "light.intensity=1", "time.integrator=exponential", "time.dt=0.01"],
    ),
    "ring-coarse-euler": (
        RING,
        ["light.theta_I=0.3", "light.intensity=1", "time.integrator=euler", "time.dt=0.2"],
    ),
    "ring-coarse-exponential": (
        RING,
        ["light.theta_I=0.3", "light.intensity=1", "time.integrator=exponential", "time.dt=0.5"],
    ),
    "ring-rk23-loose": (
        RING,
        ["light.theta_I=0.6", "light.intensity=3", "time.rtol=1e-3", "time.atol=1e-5"],
    ),
    # the trust issue's case: ok at 0.0500 +- 0.0005 while the velocity is 0.0527
    "ring-node-shift-exponential": (
        RING,
        ["light.theta_I=0.3", "light.intensity=1", "ring.contact=node-shift"]
        + ["time.integrator=exponential", "time.dt=0.05"],
    ),
    # keys that change how a headline is measured: the velocity's window, the early stop
    "ring-short-window": (RING, ["light.theta_I=0.3", "light.intensity=1", "ring.window=2"]),
    "beam-stopped-early": (
        BEAM,
        ["light.intensity=10", "time.dt=0.05", "clamped.stop_when_converged=true"],
    ),
    "beam-coarse-exponential": (BEAM, ["light.intensity=10", "time.dt=0.2"]),
    "beam-coarse-euler": (BEAM, ["light.intensity=10", "time.dt=0.1", "time.integrator=euler"]),
    "beam-strong-light": (BEAM, ["light.intensity=20", "time.dt=0.05"]),
    "beam-rk23-loose": (
        BEAM,
        ["light.intensity=10", "time.integrator=rk23", "time.rtol=1e-2", "time.atol=1e-4"],
    ),
}


REFERENCE_OF = {case: NODE_SHIFT_REFERENCE for case in CASES if "node-shift" in case}
REFERENCE_OF["beam-stopped-early"] = [*REFERENCE, "clamped.stop_when_converged=false"]


@pytest.mark.parametrize("case", CASES)
def test_headline_error_estimate_is_honest(case):
    base, overrides = CASES[case]
    cfg = load_config(base[0], base[1:] + overrides)
    s = run(cfg)["summary"]
    ref = simulate(load_config(base[0], base[1:] + overrides + REFERENCE_OF.get(case, REFERENCE)))
    ref = ref["summary"]
    checked = 0
    for name in HEADLINES[cfg["scene"]]:
        value, stated, exact = s[name], s[f"{name}_error"], ref[name]
        if not (math.isfinite(value) and math.isfinite(exact)):
            continue
        true = abs(value - exact)
        assert true <= 3 * stated, (case, name, value, exact, stated)
        if true > cfg["time"]["tolerance"] * abs(exact):
            assert s["status"] != "ok", (case, name, s)
        checked += 1
    assert checked >= 1, (case, s, ref)
    if s["status"] == "ok":
        assert s["headline_rel_error"] <= cfg["time"]["tolerance"]


def test_the_fast_ring_at_dt_001_is_flagged_with_a_dt_hint():
    base, overrides = CASES["ring-fast-exponential"]
    s = run(load_config(base[0], base[1:] + overrides))["summary"]
    assert s["status"] == "inaccurate" and "time.dt" in s["reason"], s
    assert s["headline_rel_error"] > 0.1  # true error 24%: the estimate says 15%


def test_regime_that_depends_on_the_step_is_not_ok():
    # forward Euler at dt = 1.2: the companion at dt = 2.4 is unstable, so nothing vouches for
    # the run's headline
    base = BEAM + ["light.intensity=10", "time.integrator=euler", "time.dt=1.2"]
    s = run(load_config(base[0], base[1:] + ["time.tolerance=10"]))["summary"]
    assert s["status"] == "inaccurate" and "companion" in s["reason"], s


# -- the beam's embedded estimate (rodsim.stepping.global_error)
# -------------------------------------

FLAPPING = ["configs/fig_beam.yaml", "rod.nodes=31", "time.t_end=10", "light.theta_I=pi/4"]
TIGHT = ["time.integrator=rk23", "time.rtol=1e-7", "time.atol=1e-9"]


@pytest.mark.parametrize(
    "extra",
    [["light.intensity=10"], ["light.intensity=20"], ["light.intensity=10", "light.t_on=0.5"]],
)
def test_embedded_shift_is_the_first_order_error(extra):
    """At dt = 0.01 the headlines at the shifted snap times differ from the run's by its true
    error to a few per cent (the error is first order: 1.4e-3 tau on the first snap, 1.4e-2
    on the period at Lambda = 20), the period's drift over 13 snaps included; a light that
    switches on is a jump of the target, not an error of the step (it read 8 times the error
    when the step onto the switch took the target after it)."""
    base = FLAPPING + extra
    ref = simulate(load_config(base[0], base[1:] + TIGHT))["summary"]
    res = simulate(load_config(base[0], base[1:] + ["time.dt=0.01"]))
    s, est = res["summary"], res["estimate"]
    for name in ("first_snap_time", "period"):
        true, stated = s[name] - ref[name], s[name] - est[name]
        assert abs(true) > 1e-3, (name, true)  # a real error to estimate
        assert stated == pytest.approx(true, rel=0.05), (name, true, stated)


def test_the_compiled_block_carries_the_error_as_the_python_loop():
    base = FLAPPING + ["light.intensity=20", "time.dt=0.02"]
    est = {
        b: simulate(load_config(base[0], base[1:] + [f"solver.backend={b}"]))["estimate"]
        for b in ("numpy", "compiled")
    }
    for name in ("first_snap_time", "period"):
        assert est["compiled"][name] == pytest.approx(est["numpy"][name], rel=1e-10, abs=1e-12)


@pytest.mark.parametrize(
    "overrides, label",
    [
        ([], "embedded"),
        (["time.error_estimate=companion"], "dt=0.04"),
        (["time.integrator=euler"], "dt=0.04"),
        (["time.integrator=rk23"], "rtol=0.0001, atol=1e-06"),
        (["light.profile=gaussian", "light.width=0.3"], "dt=0.04"),
    ],
)
def test_a_companion_run_where_there_is_no_embedded_estimate(overrides, label):
    cfg = load_config(FLAPPING[0], FLAPPING[1:] + ["light.intensity=10"] + overrides)
    s = run(cfg)["summary"]
    assert s["error_companion"] == label, (overrides, s["error_companion"])
    assert 0 < s["first_snap_time_error"] < 0.05 * s["first_snap_time"]


@pytest.mark.parametrize("intensity, label", [(3.0, "embedded"), (6.3, "dt=0.02")])
def test_a_run_that_grazes_a_fold_gets_its_companion(intensity, label):
    """Lambda = 6.3 / L is 1.5% below the default beam's onset: its lowest eigenvalue falls
    to a tenth of its initial value and rises again, and whether the exact solution snaps
    there is what a run at another step tells; far below (3 / L) the estimate is the run's."""
    cfg = load_config(
        "configs/default.yaml", [f"light.intensity={intensity}", "time.t_end=8"]
    )  # relaxed to 0.1% by 6.9 tau: static, not incomplete
    s = run(cfg)["summary"]
    assert s["n_snaps"] == 0 and s["status"] == "ok"
    assert s["error_companion"] == label


def test_near_miss_tells_a_grazing_dip_from_an_approach_to_a_snap():
    from rodsim.scenes.snap import near_miss

    t = np.linspace(0.0, 3.0, 31)
    dip = 1.0 - 0.95 * np.exp(-(((t - 1.5) / 0.2) ** 2))  # down to 0.05 and up again
    assert near_miss(t, dip, [], 1.0)
    snap = np.where(t < 1.5, 1.0 - 0.6 * t, 1.0)  # down to 0.1, a snap, then stable
    assert not near_miss(t, snap, [1.45], 1.0)
    assert near_miss(t, snap, [], 1.0)  # the same fall without its snap
    assert near_miss(t, np.linspace(1.0, 0.1, 31), [], 1.0)  # the run ends in the dip
    assert not near_miss(t, np.full(31, 0.5), [], 1.0)
    assert not near_miss(t, np.linspace(1.0, 0.1, 31), [], 1.0, at_end=False)
