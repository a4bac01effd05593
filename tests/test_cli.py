"""CLI: `rodsim run` on the default config, and bad input (exit 2, no output)."""

import subprocess
import sys

import pandas as pd
import pytest
from click.testing import CliRunner

from rodsim.cli.main import main
from rodsim.mechanics.elastica import clamped_first_mode

EXPECTED_FILES = {
    "summary.csv",
    "timeseries.csv",
    "events.csv",
    "shapes.csv",
    "config.yaml",
    "meta.json",
    ".rodsim-run",
}


def test_run_static_config_matches_elastica(tmp_path):
    out = tmp_path / "run"
    args = ["run", "configs/beam_static_elastica.yaml", "rod.nodes=61", "-o", str(out)]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    summary = pd.read_csv(out / "summary.csv")
    assert summary.loc[0, "status"] == "ok" and bool(summary.loc[0, "stable"])
    ex = clamped_first_mode(0.95)
    assert summary.loc[0, "mid_height"] == pytest.approx(ex.mid_height, rel=2e-3)
    shapes = pd.read_csv(out / "shapes.csv")
    assert list(shapes.columns) == ["t", "node", "s", "x", "y", "theta", "kappa0"]
    assert len(shapes) == 61 and shapes["theta"].iloc[0] == 0.0
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES
    assert list(pd.read_csv(out / "events.csv").columns)[0] == "t"  # header even when empty


def test_run_default_flapping_beam(tmp_path):
    out = tmp_path / "run"
    args = ["run", "configs/default.yaml", "rod.nodes=41", "time.t_end=6", "-o", str(out)]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    events = pd.read_csv(out / "events.csv")
    assert len(events) >= 3 and set(events["direction"]) == {"up-to-down", "down-to-up"}
    ts = pd.read_csv(out / "timeseries.csv")
    assert ts["t"].iloc[-1] == pytest.approx(6.0) and ts["mid_height"].notna().all()
    summary = pd.read_csv(out / "summary.csv")
    assert summary.loc[0, "regime"] == "periodic"


BAD = {
    "unknown-key": ("rod:\n  nodse: 51\n", "rod.nodse", "did you mean 'rod.nodes'"),
    "nan": ("rod:\n  nodes: .nan\n", "rod.nodes", "finite"),
    "negative-nodes": ("rod:\n  nodes: -5\n", "rod.nodes", ">="),
    "lf-too-long": ("clamped:\n  end_distance: 1.2\n", "clamped.end_distance", "< rod.length"),
    "wrong-type": ("rod:\n  length: [1, 2]\n", "rod.length", "not a number"),
    "bool-as-number": ("rod:\n  length: on\n", "rod.length", "boolean"),
    "bad-choice": ("rod:\n  clamp: third\n", "rod.clamp", "one of"),
    "not-mapping": ("- 1\n- 2\n", "top level", "mapping"),
    "bad-yaml": ("rod: [unclosed\n", "not valid YAML", "YAML"),
    "dt-zero": ("time:\n  dt: 0\n", "time.dt", "> 0"),
    "bad-integrator": ("time:\n  integrator: rk4\n", "time.integrator", "one of"),
    "theta-out-of-range": ("light:\n  theta_I: 2.0\n", "light.theta_I", "<="),
    "t-off-before-on": ("light:\n  t_on: 3\n  t_off: 1\n", "light.t_off", "> light.t_on"),
    "table-missing": (
        "drive: prescribed\nprescribed:\n  program: table\n  file: no.csv\n",
        "prescribed.file",
        "not found",
    ),
    "unknown-section": ("lite:\n  intensity: 3\n", "lite.intensity", "did you mean"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_config_exit_2_names_key_no_output(case, tmp_path):
    text, key, rule = BAD[case]
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["run", str(cfg), "-o", str(out)])
    assert res.exit_code == 2
    assert key in res.output and rule in res.output
    assert "Traceback" not in res.output
    assert not out.exists()


def test_string_numbers_are_coerced(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("rod:\n  nodes: 41\nclamped:\n  end_distance: 9.5e-1\n")  # PyYAML: a string
    res = CliRunner().invoke(main, ["run", str(cfg), "-o", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output


def test_missing_file_subprocess(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rodsim.cli.main", "run", str(tmp_path / "nope.yaml")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "nope.yaml: file not found" in proc.stderr and "Traceback" not in proc.stderr


def test_run_ring_config(tmp_path):
    out = tmp_path / "ring"
    args = [
        "run",
        "configs/ring_rolling.yaml",
        "rod.nodes=51",
        "time.t_end=12",
        "time.integrator=exponential",
        "ring.window=3",
        "-o",
        str(out),
    ]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    s = pd.read_csv(out / "summary.csv")
    assert bool(s.loc[0, "steady"]) and s.loc[0, "direction"] == 1
    assert 0.02 < s.loc[0, "steady_velocity"] < 0.04
    ts = pd.read_csv(out / "timeseries.csv")
    assert list(ts.columns) == [
        "t",
        "contact_s",
        "distance",
        "velocity",
        "com_x",
        "com_y",
        "energy",
        "mean_kappa0",
    ]
    assert ts["distance"].is_monotonic_increasing


def test_schema_and_show(tmp_path):
    import json

    r = CliRunner().invoke(main, ["schema", "--json"])
    assert r.exit_code == 0
    doc = json.loads(r.output)
    assert doc["additionalProperties"] is False
    assert doc["properties"]["rod"]["properties"]["nodes"]["minimum"] == 11
    assert set(doc["properties"]["time"]["properties"]["integrator"]["enum"]) == {
        "euler",
        "exponential",
        "rk23",
    }
    s = CliRunner().invoke(main, ["show", "configs/default.yaml", "light.intensity=-6"])
    assert s.exit_code == 0 and "intensity: -6.0" in s.output and "theta_I: 0.785" in s.output
    bad = CliRunner().invoke(main, ["show", "configs/default.yaml", "rod.nodes=x"])
    assert bad.exit_code == 2 and "rod.nodes" in bad.output


def test_inaccurate_run_keeps_its_output_and_says_why(tmp_path):
    out = tmp_path / "coarse"
    args = ["run", "configs/default.yaml", "rod.nodes=31", "time.dt=1", "time.t_end=6"]
    res = CliRunner().invoke(main, [*args, "-o", str(out)])
    assert res.exit_code == 1
    assert "status inaccurate" in res.output and "time.dt" in res.output
    summary = pd.read_csv(out / "summary.csv")
    assert summary["status"][0] == "inaccurate" and summary["kappa_rel_error"][0] > 0.05
