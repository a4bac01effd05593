"""Behaviour kept: every golden case (tests/golden/cases.py) gives the tables it gave when it
was captured, each quantity to the precision with which it is determined
(tests/golden/tolerance.py says how, and why), on any x86-64 CPU, BLAS kernel and numba target.

A value that legitimately moved is listed in MOVED with the reason and the test that shows
the new value is at least as close to a fine reference.  ``make test-portable`` runs these
cases under another code-generation target and BLAS kernel.
"""

import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
from cases import HERE, ROOT, cases, run_case  # noqa: E402
from tolerance import Run, compare_tables  # noqa: E402

from rodsim.runs.config import load_config  # noqa: E402

_DENSE = "rk23 steps are checked one by one and snaps bracketed on their dense output"
_EXTRAPOLATE = "kappa0 past a snap is the scheme's own update (was exponential Euler's)"
_GRID = "a breakpoint inside a step is a step's end (the old loop split the step)"
_EMBEDDED = (
    "a beam's headline errors under exponential Euler are its own embedded estimate "
    "(rodsim.stepping.global_error, 1.5 times the first-order shift of its snaps), not a companion "
    "run's difference (test_accuracy.py: honest in every hard case, and the shift within a few "
    "per cent of the true error)"
)
EMBEDDED_CASES = (
    "beam_map",
    "beam_periodic",
    "beam_periodic-neg",
    "beam_single-snap",
    "beam_static",
    "beam_static-neg",
    "default",
    "fig_beam",
    "beam-seed-clamps",
    "beam-down-negative",
)
MOVED: dict[tuple[str, str], str] = {
    ("beam-rk23", "summary"): _DENSE,
    ("beam-rk23", "events"): _DENSE,
    ("beam-rk23", "timeseries"): _DENSE,
    ("beam-euler", "lowest_eigenvalue_before"): _EXTRAPOLATE,
    ("beam-raycast-schedule", "summary"): _GRID,
    ("beam-raycast-schedule", "timeseries"): _GRID,
    **{
        (case, col): _EMBEDDED
        for case in EMBEDDED_CASES
        for col in ("error_companion", "first_snap_time_error", "period_error")
    },
    **{(case, "headline_rel_error"): _EMBEDDED for case in EMBEDDED_CASES},
    **{
        ("ring-node-shift", col): "a ring whose velocity still changes at t_end has no "
        "headline: incomplete, not ok, and no companion run estimates the error of a headline "
        "it lacks (test_ring.py::test_a_ring_without_its_velocity_is_not_ok)"
        for col in ("status", "headline_rel_error", "error_companion")
    },
    **{
        (case, col): "the velocity's error covers the scatter of the windows ending within the "
        "last one (test_edges.py::test_node_shift_contact_at_a_coarse_step_is_not_ok, "
        "test_accuracy.py)"
        for case in ("ring_rolling",)
        for col in ("steady_velocity_error", "headline_rel_error")
    },
    **{
        (case, "reason"): "an ok ring no longer carries the loop's 'reached t_end' message"
        for case in (
            "ring_rolling",
            "fig_ring",
            "ring_map",
            "ring-euler",
            "ring-exponential",
            "ring-node-shift",
        )
    },
}
"""(case, column or table) -> why the value moved; test_moved_values_are_not_worse shows,
against a fine reference, that the new values are at least as close as the old."""
FINE = {  # the reference of each moved case
    "beam-rk23": ["time.rtol=1e-8", "time.atol=1e-10", "time.dt=0.01"],
    "beam-euler": ["time.dt=0.001"],
    "beam-raycast-schedule": ["time.dt=0.001"],
}
_MESH = (
    "the headline errors have their mesh part (rodsim.stepping.mesh_error: the same run on coarser "
    "meshes, Richardson) added to their time-step part; tests/test_honesty.py shows the sums "
    "honest over 30 configs against references finer in both N and time"
)
_HEADS = ("first_snap_time", "period", "steady_velocity")
MOVED.update(
    {
        (case, col): _MESH
        for case in cases()
        for col in (*(f"{k}_error" for k in _HEADS), "headline_rel_error")
    }
)
ADDED = {"t_final", "t_stop", "stop_reason", "window_scatter", "node_shift_error"}
ADDED |= {f"{k}_{p}_error" for k in (*_HEADS, "mid_height") for p in ("time", "mesh")}
ADDED |= {"mesh_companion", "mid_height_error", "headline_rel_error", "error_companion"}
ADDED |= {"n_snaps_error", "end_theta_I_error", "end_theta_I_mesh_error"}
"""Columns added since capture: t_final (the ring ends with it, as the beam); the beam's t_stop
and stop_reason (clamped.stop_when_converged); the ring's window_scatter and node_shift_error
(the measurement errors of its velocity); each headline's time-step and mesh parts, the
meshes they came from, and the static beam's mid-height error."""


BACKENDS = ["numpy"] if os.environ.get("RODSIM_BACKEND") else ["numpy", "compiled"]
"""The golden tables are the numpy reference's; the compiled kernels must give them too (a
forced $RODSIM_BACKEND makes both the same)."""


def _config(case: str, extra: list[str] = ()) -> dict:
    stem, overrides = cases()[case]
    return load_config(ROOT / "configs" / f"{stem}.yaml", [*overrides, *extra])


def differences(case: str, res: dict, tmp_path: Path) -> list[str]:
    """Every difference of a result from the golden tables beyond its tolerance."""
    gold = HERE / case
    # write and read back, so that both sides have gone through CSV
    pd.DataFrame([res["summary"]]).to_csv(tmp_path / "s.csv", index=False)
    res["events"].to_csv(tmp_path / "e.csv", index=False)
    res["timeseries"].to_csv(tmp_path / "t.csv", index=False)
    old_summary = pd.read_csv(gold / "summary.csv")
    run = Run.of(_config(case), old_summary.iloc[0].to_dict())
    bad = []
    for table, mine, theirs in (
        ("summary", "s.csv", "summary.csv"),
        ("events", "e.csv", "events.csv"),
        ("timeseries", "t.csv", "timeseries.csv.gz"),
    ):
        if (case, table) in MOVED:
            continue
        skip = {c for (k, c) in MOVED if k == case}
        new, old = pd.read_csv(tmp_path / mine), pd.read_csv(gold / theirs)
        bad += compare_tables(run, table, new, old, skip, ADDED)
    return bad


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", list(cases()))
def test_golden(case, backend, tmp_path):
    bad = differences(case, run_case(case, backend), tmp_path)
    assert not bad, (case, backend, bad)


SMALL_CHANGES = {
    "beam-euler": "light.intensity=10.0001",
    "ring-exponential": "light.intensity=1.00001",
    "beam_static_elastica": "clamped.end_distance=0.9500001",
}
"""A change of the model's input at the 1e-5 to 1e-7 level, per case."""


@pytest.mark.parametrize("case", list(SMALL_CHANGES))
def test_a_small_change_of_the_model_fails(case, tmp_path):
    """The tolerances are not so loose that a changed model passes."""
    from rodsim.runs.runner import run

    stem, overrides = cases()[case]
    cfg = _config(case, ["solver.backend=numpy", SMALL_CHANGES[case]])
    assert differences(case, run(cfg), tmp_path), (case, SMALL_CHANGES[case])


@pytest.mark.parametrize("case", list(FINE))
def test_moved_values_are_not_worse(case):
    from rodsim.runs.runner import simulate

    stem, overrides = cases()[case]
    ref = simulate(
        load_config(HERE.parents[1] / "configs" / f"{stem}.yaml", overrides + FINE[case])
    )
    new = run_case(case)
    old = pd.read_csv(HERE / case / "summary.csv").iloc[0]
    old_ts = pd.read_csv(HERE / case / "timeseries.csv.gz")

    def errors(summary, final_mid):
        out = [abs(summary[k] - ref["summary"][k]) for k in ("first_snap_time", "period")]
        out.append(abs(final_mid - ref["timeseries"]["mid_height"].iloc[-1]))
        return np.nansum(out)

    e_new = errors(new["summary"], new["timeseries"]["mid_height"].iloc[-1])
    e_old = errors(old, old_ts["mid_height"].iloc[-1])
    assert e_new <= e_old * (1 + 1e-6), (case, e_new, e_old)
