"""rodsim from Python (rodsim.api): the same answers as the command line, one code path."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import rodsim

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "configs" / "default.yaml"
SMALL = {"rod.nodes": 31, "time.t_end": 12.0, "time.dt": 0.05, "output.shape_every": 0.0}
"""A short flapping beam: it snaps within 4 tau at N = 31."""


def test_the_package_offers_the_api_without_loading_the_library():
    code = (
        "import sys, rodsim; print(sorted(n for n in dir(rodsim) if not n.startswith('_')));"
        "print('numpy' in sys.modules, 'rodsim.runs.config' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    names, loaded = out.stdout.splitlines()
    for name in ("run", "sweep", "steady", "onset", "load", "Run", "Sweep", "ConfigError"):
        assert f"'{name}'" in names
    assert loaded == "False False"  # import rodsim costs nothing until the API is used
    assert callable(rodsim.sweep) and callable(rodsim.onset) and callable(rodsim.steady)
    from rodsim import api
    from rodsim.api import drawing

    assert sorted(rodsim.API) == sorted(api.__all__)
    assert sorted(rodsim.DRAWING) == sorted(drawing.__all__)


@pytest.mark.parametrize(
    "config",
    [
        DEFAULT,
        str(DEFAULT),
        DEFAULT.read_text(),
        {"light": {"theta_I": "pi/4", "intensity": 10}, "output": {"shape_every": 0.5}},
    ],
    ids=["path", "str-path", "yaml-string", "dict"],
)
def test_a_config_as_a_path_a_yaml_string_or_a_dict(config):
    cfg = rodsim.configure(config, SMALL)
    assert cfg["rod"]["nodes"] == 31 and cfg["time"]["t_end"] == 12.0
    assert cfg["light"]["theta_I"] == pytest.approx(math.pi / 4, rel=1e-15)


def test_overrides_as_dotted_keys_sections_or_strings():
    a = rodsim.configure(DEFAULT, {"light.intensity": -6, "rod.nodes": 41})
    b = rodsim.configure(DEFAULT, {"light": {"intensity": -6}, "rod": {"nodes": 41}})
    c = rodsim.configure(DEFAULT, ["light.intensity=-6", "rod.nodes=41"])
    assert a == b == c
    assert a["light"]["intensity"] == -6 and a["light"]["theta_I"] == pytest.approx(math.pi / 4)


@pytest.mark.parametrize(
    "config, overrides, words",
    [
        ({"time": 3}, None, ["time: must be a mapping"]),
        ({"light": {"intensity": "strong"}}, None, ["light.intensity", "not a number"]),
        ({"ligth": {"intensity": 1}}, None, ["ligth.intensity: unknown key", "light.intensity"]),
        (DEFAULT, {"rod.nodez": 3}, ["rod.nodez: unknown key", "rod.nodes"]),
        (DEFAULT, 42, ["overrides: int given"]),
        (42, None, ["config: int given"]),
        ({}, None, ["config is empty"]),
        ("no/such/file.yaml", None, ["no/such/file.yaml: file not found"]),
        ("scene: [", None, ["<string>: not valid YAML"]),
        ("y" * 400, None, ["cannot read file"]),  # no file can have this name
    ],
)
def test_bad_input_raises_one_config_error_with_the_cli_messages(config, overrides, words):
    with pytest.raises(rodsim.ConfigError) as err:
        rodsim.run(config, overrides)
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value)


def test_a_raw_dict_given_to_the_runner_is_refused_with_a_config_error():
    from rodsim.runs.runner import run

    with pytest.raises(rodsim.ConfigError, match="not a resolved config"):
        run({"scene": "clamped"})


@pytest.fixture(scope="module")
def beam():
    return rodsim.run(DEFAULT, SMALL)


def test_a_run_says_what_it_found(beam):
    assert beam.ok and beam.status == "ok" and beam.summary["n_snaps"] >= 1
    assert isinstance(beam.summary, pd.Series)
    t1 = beam.headline["first_snap_time"]
    assert t1 == beam.summary["first_snap_time"] and 0 < t1 < 4
    assert 0 < beam.errors["first_snap_time"] < 0.05 * t1  # the companion run's estimate
    assert list(beam.events["t"])[0] == pytest.approx(t1, abs=1e-6)
    assert {"t", "mid_height"} <= set(beam.timeseries.columns)
    assert beam.config["rod"]["nodes"] == 31
    text = repr(beam)
    assert text.startswith("<rodsim.Run clamped: status ok") and "first_snap_time = " in text


def test_save_writes_what_rodsim_run_writes_and_load_reads_it_back(beam, tmp_path):
    path = beam.save(tmp_path / "api")
    cli = subprocess.run(
        [
            str(Path(sys.executable).parent / "rodsim"),
            "run",
            str(DEFAULT),
            *(f"{k}={v}" for k, v in SMALL.items()),
            "-o",
            str(tmp_path / "cli"),
        ],
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 0, cli.stderr
    names = {p.name for p in path.iterdir()}
    assert names == {p.name for p in (tmp_path / "cli").iterdir()}
    for table in ("summary.csv", "events.csv", "timeseries.csv"):
        a, b = pd.read_csv(path / table), pd.read_csv(tmp_path / "cli" / table)
        numeric = [c for c in a.columns if a[c].dtype.kind == "f" and "time_s" not in c]
        pd.testing.assert_frame_equal(a[numeric], b[numeric], rtol=1e-12)
    back = rodsim.load(path)
    assert isinstance(back, rodsim.Run) and back.path == path
    assert back.config == beam.config and back.status == "ok"
    assert back.headline["first_snap_time"] == pytest.approx(beam.headline["first_snap_time"])
    assert back.meta["config_key"] and back.meta["status"] == "ok"
    # the run directory is the user's: another config there is refused, unless forced
    other = rodsim.run(DEFAULT, {**SMALL, "time.t_end": 3.0})
    with pytest.raises(rodsim.OutputError, match="another config"):
        other.save(path)
    other.save(path, force=True)
    assert rodsim.load(path).config["time"]["t_end"] == 3.0


def test_load_refuses_what_is_not_ours(tmp_path):
    (tmp_path / "x").mkdir()
    with pytest.raises(FileNotFoundError, match="not a rodsim run or sweep"):
        rodsim.load(tmp_path / "x")


def test_a_sweep_from_python_is_cached_and_reads_back(tmp_path):
    grid = {"light.intensity": [6, 10], "light.theta_I": "pi/4"}
    sw = rodsim.sweep(DEFAULT, grid, overrides=SMALL, output=tmp_path / "sw", progress=False)
    assert isinstance(sw, rodsim.Sweep) and len(sw) == 2 and sw.ok
    assert list(sw.results["light.intensity"]) == [6, 10]
    assert sw.tally == {"ok": 2}
    run10 = sw.run(1)
    assert run10.config["light"]["intensity"] == 10 and run10.status == "ok"
    alone = rodsim.run(
        DEFAULT, {**SMALL, "light.intensity": 10, "clamped.stop_when_converged": True}
    )
    assert run10.headline["first_snap_time"] == pytest.approx(
        alone.headline["first_snap_time"], rel=1e-9
    )
    done = []
    again = rodsim.sweep(
        DEFAULT, grid, overrides=SMALL, output=tmp_path / "sw", progress=lambda *a: done.append(a)
    )
    assert done == [] and again.ok  # every run was cached
    assert isinstance(rodsim.load(tmp_path / "sw"), rodsim.Sweep)
    with pytest.raises(rodsim.SweepError, match="expands to no values"):
        rodsim.sweep(DEFAULT, {"light.intensity": "range(1, 1)"}, output=tmp_path / "x")


def test_the_steady_branch_from_python():
    br = rodsim.steady(
        ROOT / "configs" / "ring_rolling.yaml", {"rod.nodes": 41}, theta_I=[0.1, 0.2]
    )
    assert [r.config["light"]["theta_I"] for r in br.runs] == [0.1, 0.2]
    assert all(r.ok and r.regime == "rolling" for r in br.runs)
    v = [r.headline["steady_velocity"] for r in br.runs]
    assert 0 < v[0] < v[1]
    one = rodsim.steady(ROOT / "configs" / "ring_rolling.yaml", {"rod.nodes": 41}, theta_I=0.2)
    assert one.runs[0].headline["steady_velocity"] == pytest.approx(v[1], rel=1e-8)
    assert len(br.branch) > 2 and br.end_theta_I > 0.2


def test_the_onset_from_python():
    found = rodsim.onset(DEFAULT, {"rod.nodes": 31, "time.dt": 0.05}, tol=0.05, scan=4)
    assert found.ok
    lam, err = found.headline["onset_intensity"], found.errors["onset_intensity"]
    s = found.summary
    assert 0 < s["onset_search_error"] <= 0.05 and 4 < lam < 10
    parts = s["onset_search_error"] + s["onset_time_error"] + s["onset_mesh_error"]
    assert err == pytest.approx(parts) and s["onset_mesh_error"] > 0 and s["onset_time_error"] > 0
    probes = found.tables["onset"]
    assert probes["snaps"].astype(str).isin(["True", "False"]).all()
    with pytest.raises(rodsim.ConfigError, match="tol: 0.0 must be a finite number > 0"):
        rodsim.onset(DEFAULT, tol=0.0)
