"""The stated errors are honest and useful over a survey of realistic runs.

tests/references/honesty.py lists 30 configs over N = 21 to 401, every integrator (exponential
Euler, forward Euler, rk23), both scenes and both lit faces of the beam, and their references,
the same physics solved much finer in both the mesh and the time step (computed once, kept in
tests/references/honesty.csv).  Each run's stated error covers its time step and its mesh
(rodsim.stepping.accuracy, rodsim.stepping.mesh_error).  Whenever a run says ``ok``, its true error
is at most 3 times its stated one; and the stated errors are not more than 30 times the true ones in
the median (an estimate that always says "1%" would be honest and useless).  The static beam is
checked the same way against the exact elastica.
"""

from __future__ import annotations

import math
import statistics
import sys
from pathlib import Path

import pytest

from rodsim import configure
from rodsim.mechanics.elastica import clamped_first_mode
from rodsim.runs.runner import run

sys.path.insert(0, str(Path(__file__).resolve().parent / "references"))
import honesty  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REFS = honesty.read()
RATIOS: dict[str, float] = {}  # case -> stated / true, for the median


def _check(case: str, summary: dict, refs: dict[str, float]) -> None:
    """True error <= 3 x stated for an ok run; record stated / true."""
    heads = [k for k in ("first_snap_time", "period", "steady_velocity", "mid_height") if k in refs]
    for k in heads:
        x = summary.get(k)
        if not (isinstance(x, float) and math.isfinite(x)):
            continue
        true = abs(x - refs[k])
        stated = summary[f"{k}_error"]
        ref_err = refs.get(f"{k}_error", 0.0)
        if summary["status"] == "ok":
            assert true <= 3 * stated + ref_err, (case, k, x, refs[k], true, stated)
        if true > 3 * ref_err and math.isfinite(stated):
            RATIOS[f"{case}:{k}"] = stated / true


@pytest.mark.parametrize("case,physics,settings", honesty.CASES, ids=[c[0] for c in honesty.CASES])
def test_stated_error_bounds_the_true_error(case, physics, settings):
    path, over = honesty.PHYSICS[physics]
    s = run(configure(ROOT / path, [*over, *settings]), frames=False)["summary"]
    assert s["status"] in ("ok", "inaccurate"), (case, s["status"], s.get("reason"))
    for k in ("first_snap_time", "period", "steady_velocity"):
        if k in s and isinstance(s[k], float) and math.isfinite(s[k]):
            assert s[f"{k}_error"] == pytest.approx(s[f"{k}_time_error"] + s[f"{k}_mesh_error"])
    _check(case, s, REFS[physics])


@pytest.mark.parametrize("nodes", [21, 41, 101])
def test_the_static_beams_error_bounds_the_elastica(nodes):
    cfg = configure(ROOT / "configs/beam_static_elastica.yaml", [f"rod.nodes={nodes}"])
    s = run(cfg, frames=False)["summary"]
    exact = clamped_first_mode(cfg["clamped"]["end_distance"], 1.0, 1.0).mid_height
    assert s["status"] == "ok" and s["mid_height_time_error"] == 0.0
    _check(f"static/N{nodes}", s, {"mid_height": exact})


def test_the_stated_errors_are_useful_in_the_median():
    """Run after the survey (pytest keeps the file's order): stated / true, median <= 30."""
    if len(RATIOS) < 20:
        pytest.skip("the survey did not run in this session (run the whole file)")
    assert statistics.median(RATIOS.values()) <= 30, sorted(RATIOS.items(), key=lambda kv: kv[1])
