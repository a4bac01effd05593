"""The mesh part of the error (rodsim.stepping.mesh_error), and accuracy on request (time.accuracy,
rodsim.runs.accuracy_plan): Richardson's estimate and extrapolant on series of known order, the
hints a run gives, the settings a request chooses, and the errors it reaches against the
kept references (tests/references/honesty.csv)."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import rodsim
from rodsim.runs.config import load_config
from rodsim.runs.config_rules import ConfigError
from rodsim.runs.runner import run, simulate
from rodsim.stepping import mesh_error

sys.path.insert(0, str(Path(__file__).resolve().parent / "references"))
import honesty  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REFS = honesty.read()


def _series(nodes, a=0.3, b=-2.0, c=0.0):
    """``H = 1 + a h^2 + b h^4 + c h^3`` on meshes of ``nodes``."""
    return [1.0 + a * h**2 + b * h**4 + c * h**3 for h in (1.0 / (n - 1) for n in nodes)]


def test_richardson_reads_the_error_of_an_h2_series():
    n, c = 101, 51
    h_n, h_c = _series([n, c], b=0.0)
    err = mesh_error.mesh_errors({"x": h_n}, {c: {"x": h_c}}, n)["x"]
    assert err == pytest.approx(1.25 * abs(h_n - 1.0))  # exact for a pure h^2 series
    assert mesh_error.mesh_errors({"x": h_n}, {c: {}}, n)["x"] == math.inf  # no value there


def test_the_extrapolant_is_fourth_order_and_its_error_a_bound():
    nodes = [26, 51, 101]
    ex = mesh_error.extrapolate(_series(nodes), nodes)
    assert abs(ex.value - 1.0) < 1e-7 and abs(ex.value - 1.0) <= ex.error  # -4 b h^4
    finer = mesh_error.extrapolate(_series([51, 101, 201]), [51, 101, 201])
    assert abs(finer.value - 1.0) == pytest.approx(abs(ex.value - 1.0) / 16, rel=0.05)


def test_an_extrapolant_out_of_the_asymptotic_range_is_not_trusted():
    nodes = [6, 11, 21]  # an h^3 term as large as the h^2 one: the ratio is not 4
    ex = mesh_error.extrapolate(_series(nodes, a=0.3, c=5.0), nodes)
    assert ex.error == math.inf and "asymptotic" in ex.note


def test_nodes_for_scales_h_by_the_order():
    assert mesh_error.nodes_for(101, 4e-3, 1e-3) == 201  # h halved for a quarter of the error
    assert mesh_error.nodes_for(101, 16e-3, 1e-3, order=4) == 201
    assert mesh_error.nodes_for(101, 1e-4, 1e-3) % 2 == 1


def test_a_mesh_too_coarse_for_the_tolerance_names_the_nodes_that_are_not():
    cfg = rodsim.configure("configs/default.yaml", ["rod.nodes=41", "time.tolerance=4e-3"])
    s = run(cfg, frames=False)["summary"]
    assert s["status"] == "inaccurate" and "raise rod.nodes to about" in s["reason"], s["reason"]
    assert s["period_mesh_error"] > s["period_time_error"] or "time.dt" in s["reason"]
    nodes = int(re.search(r"rod.nodes to about (\d+)", s["reason"]).group(1))
    again = run(rodsim.configure("configs/default.yaml", [f"rod.nodes={nodes}"]), frames=False)
    rel = again["summary"]["period_mesh_error"] / again["summary"]["period"]
    assert rel <= 4e-3 / 2 * 1.5, (nodes, rel)  # aimed at half the tolerance


def test_a_request_reaches_its_accuracy_and_says_what_it_chose():
    s = rodsim.run("configs/default.yaml", {"rod.nodes": 41}, accuracy=1e-4).summary
    ref = REFS["beam-top-10"]
    assert s["status"] == "ok" and s["headline_rel_error"] <= 1e-4
    for k in ("first_snap_time", "period"):
        true = abs(s[k] - ref[k])
        assert true <= 3 * s[f"{k}_error"] and true <= 1e-4 * ref[k], (k, true)
    assert "extrapolated from" in s["accuracy_plan"] and "rk23" in s["accuracy_plan"]
    assert s["mesh_companion"].startswith("extrapolated from")


def test_a_ring_request_refines_its_mesh():
    s = rodsim.run("configs/ring_rolling.yaml", {"rod.nodes": 31}, accuracy=1e-3).summary
    assert s["status"] == "ok" and s["accuracy_rounds"] >= 2
    n = int(re.search(r"rod.nodes=(\d+)", s["accuracy_plan"]).group(1))
    assert n > 31
    true = abs(s["steady_velocity"] - REFS["ring-0.2-1"]["steady_velocity"])
    assert true <= 3 * s["steady_velocity_error"] and true <= 1e-3 * s["steady_velocity"]


def test_the_static_beam_to_1e_8_against_the_elastica():
    from rodsim.mechanics.elastica import clamped_first_mode

    s = rodsim.run("configs/beam_static_elastica.yaml", accuracy=1e-8).summary
    exact = clamped_first_mode(0.95).mid_height
    assert s["status"] == "ok" and abs(s["mid_height"] - exact) <= 1e-8 * exact


def test_the_command_line_says_what_it_chose_and_writes_it(tmp_path):
    from rodsim.cli.main import main

    out = tmp_path / "r"
    args = ["run", "configs/default.yaml", "rod.nodes=41", "--accuracy", "1e-3", "-o", str(out)]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    assert "time.accuracy 0.001: chose rod.nodes=" in r.stderr
    meta = json.loads((out / "meta.json").read_text())
    assert meta["accuracy"]["requested"] == 1e-3 and meta["accuracy"]["chosen"]


@pytest.mark.parametrize("value", ["1e-12", "-1", "nan", "inf", "1"])
def test_a_request_it_cannot_take_is_refused_before_any_work(tmp_path, value):
    from rodsim.cli.main import main

    out = tmp_path / "r"
    r = CliRunner().invoke(
        main, ["run", "configs/default.yaml", "--accuracy", value, "-o", str(out)]
    )
    assert r.exit_code == 2 and "time.accuracy" in r.output and not out.exists(), r.output
    with pytest.raises(ConfigError, match="time.accuracy"):
        rodsim.run("configs/default.yaml", accuracy=float(value))


def test_a_boundary_asked_for_its_accuracy_extrapolates_and_meets_it():
    found = rodsim.boundary(
        "configs/default.yaml",
        along="light.theta_I=0.5,0.7853981633974483",
        curves=["onset"],
        accuracy=1e-5,
    )
    table = found.tables["boundary"]
    assert found.ok and table["extrapolated"].all()
    assert (table["error"] <= 1e-5 * table["threshold"].abs()).all()
    fine = rodsim.boundary(
        "configs/default.yaml",
        {"rod.nodes": 401},
        along="light.theta_I=0.5,0.7853981633974483",
        curves=["onset"],
        accuracy=1e-7,
    ).tables["boundary"]
    true = (table["threshold"] - fine["threshold"]).abs()
    assert (true <= 3 * table["error"]).all(), (true, table["error"])


def test_prescribed_programs_state_their_bisection_and_mesh_errors():
    """A prescribed kappa0 has no time-step error: its snap time's time part is the
    bisection's width, and its mesh part bounds the true mesh error (against N = 321)."""
    s = run(load_config("configs/arch_patch_snap.yaml", ["rod.nodes=41"]))["summary"]
    assert s["status"] == "ok" and s["n_snaps"] >= 1
    assert s["first_snap_time_time_error"] == pytest.approx(1e-7)
    assert s["error_companion"] == "" and s["mesh_companion"] == "rod.nodes=21"
    fine = simulate(load_config("configs/arch_patch_snap.yaml", ["rod.nodes=321"]))["summary"]
    true = abs(s["first_snap_time"] - fine["first_snap_time"])
    stated = s["first_snap_time_mesh_error"]
    assert true <= stated <= 10 * true, (true, stated)
    assert s["first_snap_time_error"] == pytest.approx(stated + 1e-7)
