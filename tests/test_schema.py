"""`rodsim schema`, `rodsim show` and `rodsim init`: the tables, the views and the examples
that the command line prints, and the library functions behind them."""

import json
import math
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from rodsim.cli.main import main
from rodsim.core.registry import SCENES
from rodsim.runs.config import config_key, json_schema, load_config, resolve, scene_view, used_keys
from rodsim.runs.config_rules import DEFAULTS
from rodsim.runs.example_configs import description, example_name, examples, write_example
from rodsim.runs.schema_table import config_reference, schema, schema_json, schema_text
from rodsim.runs.validation import flatten, validate

ROOT = Path(__file__).resolve().parents[1]
RING = ROOT / "configs" / "ring_rolling.yaml"
BEAM = ROOT / "configs" / "default.yaml"


def cli(*args: str, input: str | None = None):
    return CliRunner().invoke(main, [str(a) for a in args], input=input)


def same(a, b) -> bool:
    """Equal values, nan and inf included."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


# ------------------------------------------------------------------------ rodsim schema


def test_the_table_has_one_row_per_key_with_its_default():
    rows = schema()
    defaults = flatten(DEFAULTS)
    assert list(rows.columns[:2]) == ["key", "section"]
    assert {"key", "type", "default", "unit", "description"} <= set(rows.columns)
    assert sorted(rows["key"]) == sorted(defaults) and rows["key"].is_unique
    for key, default in zip(rows["key"], rows["default"], strict=True):
        assert same(default, defaults[key]), key
    row = rows.set_index("key").loc["rod.nodes"]
    assert (row["type"], row["default"], row["allowed"]) == ("int", 101, "11 to 100001")
    assert rows.set_index("key").loc["light.t_off", "unit"] == "tau"
    assert (rows["description"].str.len() > 5).all()


def test_the_text_table_fits_the_terminal_and_is_grouped_by_section():
    for width in (80, 100, 120):
        text = schema_text(width=width)
        assert max(len(line) for line in text.splitlines()) <= width, width
        firsts = {line.split()[0] for line in text.splitlines() if line.strip()}
        assert set(flatten(DEFAULTS)) <= firsts  # every key starts a row
    text = schema_text(width=100)
    assert text.index("[rod]") < text.index("rod.nodes") < text.index("[light]")
    assert "[ring] read only when scene: ring" in text
    # a long description wraps: every word of it is printed
    words = " ".join(text.split())
    assert "so round-off hides the fold closer than that" in words
    res = cli("schema")
    assert res.exit_code == 0 and "light.theta_I" in res.stdout and "pi/2" in res.stdout


def test_a_filter_selects_a_section_a_key_or_a_word():
    light = [k for k in flatten(DEFAULTS) if k.startswith("light.")]
    assert list(schema("light")["key"]) == light
    assert list(schema("LIGHT.THETA_I")["key"]) == ["light.theta_I"]
    assert list(schema("scene")["key"]) == ["scene"]
    assert set(schema("theta")["key"]) == {"light.theta_I"}
    assert "time.integrator" in set(schema("rk23")["key"])  # found in descriptions
    res = cli("schema", "light")
    assert res.exit_code == 0
    assert "light.intensity" in res.stdout and "rod.nodes" not in res.stdout


@pytest.mark.parametrize(
    "text, hint",
    [("ligth", "'light'"), ("intensty", "'light.intensity'"), ("nodez", "'rod.nodes'")],
)
def test_a_filter_that_matches_nothing_exits_2_with_a_suggestion(text, hint):
    res = cli("schema", text)
    assert res.exit_code == 2 and res.stdout == ""
    assert f"did you mean {hint}?" in res.output
    assert "Traceback" not in res.output and text in res.output
    with pytest.raises(ValueError, match="did you mean"):
        schema(text)


def _check(value, node: dict, at: str = "config") -> list[str]:
    """The problems of ``value`` against a JSON schema of the kinds json_schema() writes."""
    kinds = {
        "object": dict,
        "string": str,
        "boolean": bool,
        "number": (int, float),
        "integer": int,
    }
    if "enum" in node:
        return [] if value in node["enum"] else [f"{at}: {value!r} not in {node['enum']}"]
    kind = node.get("type")
    if kind and (
        not isinstance(value, kinds[kind])
        or (kind in ("number", "integer") and isinstance(value, bool))
    ):
        return [f"{at}: {value!r} is not {kind}"]
    problems = []
    for bound, ok in (
        ("minimum", lambda v, b: v >= b),
        ("maximum", lambda v, b: v <= b),
        ("exclusiveMinimum", lambda v, b: v > b),
        ("exclusiveMaximum", lambda v, b: v < b),
    ):
        if bound in node and not ok(value, node[bound]):
            problems.append(f"{at}: {value!r} breaks {bound} {node[bound]}")
    if kind == "object":
        props = node.get("properties", {})
        for k, v in value.items():
            if k in props:
                problems += _check(v, props[k], f"{at}.{k}")
            elif node.get("additionalProperties") is False:
                problems.append(f"{at}.{k}: not allowed")
    return problems


def test_json_is_a_schema_that_validates_the_configs():
    res = cli("schema", "--json")
    assert res.exit_code == 0
    doc = json.loads(res.stdout)
    assert doc == json.loads(json.dumps(json_schema()))
    assert doc["$schema"].endswith("2020-12/schema") and doc["additionalProperties"] is False
    for cfg in (validate({}), load_config(BEAM), load_config(RING)):
        assert _check(cfg, doc) == []
    bad = validate({})
    bad["rod"]["nodes"], bad["light"]["colour"] = 5, "red"
    assert len(_check(bad, doc)) == 2  # the checker can fail
    leaves = flatten({k: v for k, v in doc["properties"].items()})
    assert any(k.endswith(".description") for k in leaves)
    try:
        import jsonschema
    except ImportError:
        return
    jsonschema.Draft202012Validator.check_schema(doc)
    jsonschema.validate(load_config(RING), doc)


def test_json_of_a_filter_keeps_only_the_matching_keys():
    doc = schema_json("theta")
    assert list(doc["properties"]) == ["light"]
    assert list(doc["properties"]["light"]["properties"]) == ["theta_I"]
    assert schema_json() == json_schema()


def test_docs_config_md_is_current():
    text = (ROOT / "docs" / "config.md").read_text()
    assert text == config_reference(), (
        "docs/config.md is stale: run `rodsim schema --markdown > docs/config.md`"
    )
    assert "rodsim schema --markdown > docs/config.md" in text.splitlines()[2]
    res = cli("schema", "--markdown")
    assert res.exit_code == 0 and res.stdout == text
    for key in flatten(DEFAULTS):
        assert f"| `{key}` |" in text, key
    for page in ("README.md", "docs/cli.md"):
        assert "config.md)" in (ROOT / page).read_text(), page


# -------------------------------------------------------------------------- rodsim show


def test_show_of_a_ring_has_no_clamped_section_and_reads_back_the_same():
    res = cli("show", RING)
    assert res.exit_code == 0
    shown = yaml.safe_load(res.stdout)
    assert "clamped" not in shown and "prescribed" not in shown and "clamp" not in shown["rod"]
    assert shown["ring"]["window"] == 5.0 and shown["light"]["faces"] == "outer"
    original = load_config(RING)
    again = resolve(shown, [], "shown")
    assert scene_view(again) == scene_view(original) == shown
    assert again == original and config_key(again) == config_key(original)
    # through the command line: rodsim show - of the shown YAML, every key
    back = cli("show", "-", "--all", input=res.stdout)
    assert back.exit_code == 0 and back.stdout == cli("show", RING, "--all").stdout
    assert "clamped:" in back.stdout


def test_show_of_a_beam_has_no_ring_section_and_all_shows_everything():
    res = cli("show", BEAM, "light.intensity=-6")
    shown = yaml.safe_load(res.stdout)
    assert res.exit_code == 0 and "ring" not in shown and shown["rod"]["clamp"] == "second-order"
    assert shown["light"]["intensity"] == -6.0
    everything = yaml.safe_load(cli("show", BEAM, "--all").stdout)
    assert set(flatten(everything)) == set(flatten(DEFAULTS))


def test_the_view_follows_the_scene_and_the_drive():
    ring = validate({"scene": "ring", "clamped": {"end_distance": 0.9}})
    keys = used_keys(ring)
    assert "ring.window" in keys and "rod.clamp" not in keys
    assert not any(k.startswith(("clamped.", "prescribed.")) for k in keys)
    assert "rod.clamp" in SCENES.entry("ring").section.unused  # declared by the scene
    again = resolve(scene_view(ring), None, "view")
    assert scene_view(again) == scene_view(ring)
    assert again["clamped"]["end_distance"] == 0.95  # the unread key took its default
    prescribed = validate({"drive": "prescribed", "time": {"t_end": 1.0}})
    assert "light" not in scene_view(prescribed) and "prescribed" in scene_view(prescribed)


# -------------------------------------------------------------------------- rodsim init


def test_init_list_shows_whole_descriptions_beside_the_short_names():
    res = cli("init", "--list")
    assert res.exit_code == 0
    whole = description(BEAM.read_text())
    assert len(whole) > 70 and whole.endswith("compares these settings with others.")
    assert whole in " ".join(res.stdout.split())
    lines = res.stdout.splitlines()
    assert lines[0].startswith("default (beam)") and lines[0].split()[2] == "The"
    assert any(line.startswith("ring_rolling (ring) ") for line in lines)
    assert max(len(line) for line in lines) <= 120
    table = examples()
    assert list(table.columns) == ["name", "short", "description", "text"]
    assert table.set_index("name").loc["ring_rolling", "short"] == "ring"
    assert (table["description"].str.len() > 20).all()


def test_init_of_a_typo_suggests_the_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = cli("init", "bem")
    assert res.exit_code == 2 and "did you mean 'beam'?" in res.output
    assert "Traceback" not in res.output and list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="did you mean 'ring'"):
        example_name("rign")
    assert example_name("ring") == "ring_rolling" and example_name("default.yaml") == "default"


def test_init_to_stdout_and_never_over_a_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = cli("init", "beam", "-o", "-")
    assert res.exit_code == 0 and res.stdout == BEAM.read_text()
    assert list(tmp_path.iterdir()) == []
    assert write_example("ring") == Path("ring.yaml")
    assert (tmp_path / "ring.yaml").read_text() == RING.read_text()
    (tmp_path / "ring.yaml").write_text("mine\n")
    with pytest.raises(FileExistsError, match="ring.yaml"):
        write_example("ring")
    res = cli("init", "ring")
    assert res.exit_code == 2 and "exists" in res.output
    assert (tmp_path / "ring.yaml").read_text() == "mine\n"
