"""Every headline carries an honest error estimate (rodsim.accuracy).

Hard cases: fast rolling near the end of the steady branch (the ring at theta_I = 0.75, whose
exponential-Euler velocity at dt = 0.01 is 24% off), coarse steps with each integrator,
strong light, a single snap.  For each, the true error of each headline against a tight rk23
run on the same mesh must be at most 3x the error the run states, whatever its status; and a
run whose true error exceeds the tolerance is never ``ok``.
"""

import math

import pytest

from rodsim.config import load_config
from rodsim.runner import HEADLINES, run, simulate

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


def test_prescribed_programs_state_only_their_bisection_error():
    s = run(load_config("configs/arch_patch_snap.yaml", ["rod.nodes=41"]))["summary"]
    assert s["status"] == "ok" and s["n_snaps"] >= 1
    assert s["first_snap_time_error"] == pytest.approx(1e-7)
    assert s["error_companion"] == ""
