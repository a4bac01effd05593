"""Hostile input: a named error (exit 2, no traceback, nothing written) instead of a crash or a
silent misreading."""

import time

import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from rodsim.cli.main import main
from rodsim.runs.config import load_config
from rodsim.runs.config_rules import ConfigError
from rodsim.runs.validation import validate


def invoke(*args, input=None):
    return CliRunner().invoke(main, list(args), input=input)


def bad(res, *needles):
    assert res.exit_code == 2, res.output
    assert (
        "Traceback" not in res.output
        and res.exception is None
        or isinstance(res.exception, SystemExit)
    )
    for n in needles:
        assert n in res.output, (n, res.output)


BOMB = "\n".join(
    [
        'a: &a ["x","x","x","x","x","x","x","x","x"]',
        "b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]",
        "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]",
        "d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]",
        "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]",
        "f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]",
        "g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]",
    ]
)

FILES = {
    "binary": (b"\xff\xfe\x00\x01\x02binary", ["binary file"]),
    "latin-1": ("rod:\n  clamp: caf\xe9\n".encode("latin-1"), ["not UTF-8"]),
    "empty": (b"", ["config is empty"]),
    "comments-only": (b"# nothing here\n", ["config is empty"]),
    "duplicate": (b"rod:\n  nodes: 41\nrod:\n  nodes: 61\n", ["duplicate key 'rod'", "line 3"]),
    "nested-duplicate": (b"light:\n  intensity: 1\n  intensity: 2\n", ["'intensity'"]),
    "alias-bomb": (BOMB.encode(), ["expands to more than"]),
    "recursive": (b"a: &a [*a]\n", ["recursive alias"]),
    "deep": (b"a: " + b"[" * 200 + b"]" * 200 + b"\n", ["nested more than"]),
    "null-section": (b"rod: null\n", ["rod: must be a mapping"]),
    "scalar-section": (b"light: 3\n", ["light: must be a mapping"]),
    "huge-steps": (
        b"time:\n  dt: 1.0e-12\n  t_end: 1.0e6\n",
        ["time.dt", "1e+06", "1e-12", "time.max_steps"],
    ),
    "ring-inner-face": (b"scene: ring\nlight:\n  faces: top\n", ["inner face"]),
    "intensity-huge": (b"light:\n  intensity: 1.0e9\n", ["light.intensity", "<= 1000"]),
}


@pytest.mark.parametrize("case", FILES)
def test_bad_config_files(case, tmp_path):
    data, needles = FILES[case]
    cfg = tmp_path / "c.yaml"
    cfg.write_bytes(data)
    t0 = time.process_time()
    bad(invoke("run", str(cfg), "-o", str(tmp_path / "out")), *needles)
    assert not (tmp_path / "out").exists()
    assert time.process_time() - t0 < 5  # an alias bomb is refused, not expanded


def test_a_directory_as_config(tmp_path):
    bad(invoke("show", str(tmp_path)), "is a directory")


OVERRIDES = {
    "into-a-value": (["light.intensity.x=3"], ["light.intensity.x", "is a value"]),
    "malformed-key": (["light..intensity=3"], ["malformed"]),
    "no-equals": (["light.intensity"], ["KEY=VALUE"]),
    "unknown": (["light.intensty=3"], ["did you mean 'light.intensity'"]),
    "section-to-scalar": (["light=5"], ["light: must be a mapping"]),
}


@pytest.mark.parametrize("case", OVERRIDES)
def test_bad_overrides(case, tmp_path):
    args, needles = OVERRIDES[case]
    bad(invoke("run", "configs/default.yaml", *args, "-o", str(tmp_path / "o")), *needles)
    assert not (tmp_path / "o").exists()


def test_a_mapping_override_is_merged_into_its_section():
    cfg = load_config("configs/default.yaml", ["light={intensity: 3}"])
    assert cfg["light"]["intensity"] == 3.0
    assert cfg["light"]["theta_I"] == pytest.approx(0.7853981634)  # kept from the file
    cfg = load_config("configs/default.yaml", ["light={intensity: 3, theta_I: pi/3}"])
    assert cfg["light"]["theta_I"] == pytest.approx(1.0471975512)


def test_defaults_are_per_scene():
    assert validate({"scene": "ring"})["light"]["faces"] == "outer"
    assert validate({"scene": "clamped"})["light"]["faces"] == "top"
    assert validate({"scene": "ring", "light": {"faces": "bottom"}})["light"]["faces"] == "bottom"
    with pytest.raises(ConfigError, match="lights the inside"):
        validate({"scene": "ring", "light": {"faces": "both"}})
    ring = validate({"scene": "ring", "light": {"faces": "both", "shadowing": "raycast"}})
    assert ring["light"]["faces"] == "both"


def test_a_ring_config_without_a_face_rolls_away_from_the_source(tmp_path):
    cfg = tmp_path / "ring.yaml"
    cfg.write_text(
        "scene: ring\nrod: {nodes: 41}\nlight: {theta_I: 0.3, intensity: 1}\n"
        "time: {t_end: 12, dt: 0.05, integrator: rk23, rtol: 1.0e-3, atol: 1.0e-5}\n"
        "ring: {window: 3}\n"
    )
    r = invoke("run", str(cfg), "-o", str(tmp_path / "o"))
    assert r.exit_code == 0, r.output
    s = pd.read_csv(tmp_path / "o" / "summary.csv").iloc[0]
    assert s["light.faces"] == "outer" and s["regime"] == "rolling"
    # light from the upper left (theta_I > 0 propagates toward +x): it rolls toward +x
    assert s["steady_velocity"] > 0 and s["contact_jumps"] == 0


def test_stdin_config(tmp_path):
    text = yaml.safe_dump({"rod": {"nodes": 31}, "clamped": {"end_distance": 0.9}})
    r = invoke("run", "-", "-o", str(tmp_path / "o"), input=text)
    assert r.exit_code == 0, r.output
    bad(invoke("run", "-", "-o", str(tmp_path / "p"), input=""), "<stdin>", "empty")


def test_every_failed_status_has_a_reason(tmp_path):
    cases = [
        ["configs/default.yaml", "rod.nodes=31", "time.dt=1", "time.t_end=6"],  # inaccurate
        [
            "configs/default.yaml",
            "rod.nodes=31",
            "time.integrator=euler",
            "time.dt=2.5",
            "time.t_end=10",
        ],  # unstable
        [
            "configs/beam_static_elastica.yaml",
            "rod.clamp=seed",
            "rod.nodes=11",
            "clamped.continuation_steps=1",
            "clamped.end_distance=0.01",
        ],  # no convergence
    ]
    for i, (cfg, *ov) in enumerate(cases):
        r = invoke("run", cfg, *ov, "-o", str(tmp_path / str(i)))
        s = pd.read_csv(tmp_path / str(i) / "summary.csv").iloc[0]
        assert r.exit_code == 1 and s["status"] != "ok", (ov, s["status"])
        assert isinstance(s["reason"], str) and len(s["reason"]) > 10, (ov, s["reason"])
        assert f"status {s['status']}: " + s["reason"][:20] in r.output


@pytest.mark.parametrize(
    ("override", "words"),
    [
        ("light.intensity=8:20:2", "range(8,21,2)"),  # YAML 1.1 read it as 30002
        ("light.theta_I=45", "45 degrees is pi/4 = 0.785398"),
        ("light.theta_I=-100", "-100 degrees is -5*pi/9"),
    ],
)
def test_a_habit_from_elsewhere_gets_the_value_it_meant(override, words):
    r = CliRunner().invoke(main, ["run", "configs/default.yaml", override, "-o", "never"])
    assert r.exit_code == 2 and words in r.output, r.output


def test_a_yaml_syntax_error_names_its_line_and_column(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scene: clamped\nlight: [1,\n  b: 2\n")
    r = CliRunner().invoke(main, ["run", str(bad), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "line 4, column 1" in r.output and "line 2, column 8" in r.output
    assert not (tmp_path / "o").exists()


def test_a_value_within_its_error_of_zero_says_so():
    from rodsim.stepping.accuracy import format_headline

    line = format_headline({"steady_velocity": 3e-6, "steady_velocity_error": 4.5e-6}, "ring")
    assert "zero within its error" in line and "relative" not in line
