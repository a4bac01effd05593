"""Figures from Python (rodsim.plot, figure, animate, savefig) and through the CLI on top of
them: what each draws, the formats and resolutions, and that no figure claims more than its
data (issue 22)."""

import importlib
import os
import pkgutil
import subprocess
import sys
import types

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import rodsim
from rodsim.cli.main import main

pytest.importorskip("matplotlib")

BEAM = "configs/beam_periodic.yaml"
DEFAULT_BEAM = "configs/default.yaml"
RING = "configs/ring_rolling.yaml"


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    out = tmp_path_factory.mktemp("beam") / "run"
    return rodsim.run(BEAM, {"rod.nodes": 21, "time.t_end": 4}, output=out)


@pytest.fixture(scope="module")
def wave(tmp_path_factory):
    out = tmp_path_factory.mktemp("wave") / "run"
    return rodsim.run(RING, {"rod.nodes": 31, "ring.method": "steady"}, output=out)


@pytest.fixture(scope="module")
def beam_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sw"
    grid = {"light.theta_I": [0.3, 1.0], "light.intensity": [-10, 10]}
    over = {"rod.nodes": 21, "time.t_end": 12}
    return rodsim.sweep(BEAM, grid, overrides=over, output=out, progress=False)


def test_every_name_of_the_package_is_its_function_not_a_module():
    """A submodule named like an API function would shadow it once imported."""
    for info in pkgutil.walk_packages(rodsim.__path__, "rodsim."):
        if not info.name.startswith(("rodsim.cli", "rodsim.__main__")):
            importlib.import_module(info.name)
    for name in rodsim.__all__:
        assert not isinstance(getattr(rodsim, name), types.ModuleType), name


def test_a_run_draws_its_time_series_on_a_given_axes_and_any_column(beam):
    plt = pytest.importorskip("matplotlib.pyplot")
    fig, ax = plt.subplots()
    assert rodsim.plot(beam, ax=ax) is fig
    line = ax.lines[0]
    assert np.allclose(line.get_ydata(), beam.timeseries["mid_height"])
    n_snaps = int(beam.summary["n_snaps"])
    assert n_snaps > 0 and f"{n_snaps} snaps" in ax.get_title()
    assert len(ax.lines) == 1 + n_snaps  # the curve and one line per snap
    energy = rodsim.plot(beam, y="energy").axes[0]
    assert np.allclose(energy.lines[0].get_ydata(), beam.timeseries["energy"])
    with pytest.raises(ValueError, match="mid_height"):  # the columns it has are listed
        rodsim.plot(beam, y="nope")
    with pytest.raises(ValueError, match="sweep"):
        rodsim.plot(beam, map=("light.theta_I", "light.intensity"))
    plt.close("all")


def test_a_steady_ring_draws_its_wave_and_its_branch(wave):
    fig = rodsim.plot(wave)
    shape, profile = fig.axes
    frame = wave.shapes
    lam = wave.config["light"]["intensity"]
    drawn = np.sort(profile.lines[0].get_ydata())
    assert np.allclose(drawn, np.sort(frame["kappa0"] / lam))  # kappa0 / Lambda, every node
    assert "v τ/L = " in shape.get_title()
    branch = rodsim.plot(wave, "branches").axes[0]  # --branches on a single steady run
    v = wave.tables["branch"]["wave_velocity"].to_numpy()
    drawn = np.concatenate([ln.get_ydata() for ln in branch.lines if len(ln.get_ydata()) > 1])
    assert np.nanmax(drawn) == pytest.approx(np.nanmax(v))


def test_formats_and_resolution(tmp_path, beam):
    from PIL import Image

    fig = rodsim.plot(beam)
    for suffix, magic in ((".pdf", b"%PDF"), (".svg", b"<?xml")):
        assert rodsim.savefig(fig, tmp_path / f"f{suffix}").read_bytes().startswith(magic)
    width_in = fig.get_size_inches()[0]
    for dpi in (50, 200):
        with Image.open(rodsim.savefig(fig, tmp_path / f"f{dpi}.png", dpi=dpi)) as im:
            assert abs(im.size[0] - width_in * dpi) <= 2
    with pytest.raises(ValueError, match="vector"):
        rodsim.savefig(fig, tmp_path / "g.pdf", dpi=300)
    mine = tmp_path / "mine.png"
    mine.write_bytes(b"\x89PNG a user's picture")
    with pytest.raises(rodsim.OutputError):
        rodsim.savefig(fig, mine)
    assert mine.read_bytes() == b"\x89PNG a user's picture"


def test_cli_plot_takes_dpi_y_and_refuses_nonsense(tmp_path, beam):
    from PIL import Image

    r = cli("plot", beam.path, "--y", "energy", "--dpi", "40", "-o", tmp_path / "e.png")
    assert r.exit_code == 0, r.output
    with Image.open(tmp_path / "e.png") as im:
        assert im.size[0] == pytest.approx(7 * 40, abs=2)
    bad = {
        ("--y", "nope"): "columns",
        ("--dpi", "300", "-o", tmp_path / "x.pdf"): "vector",
        ("--map", "light.theta_I", "light.theta_I"): "sweep",
        ("--y", "energy", "--gif"): "choose one",
    }
    for args, words in bad.items():
        r = cli("plot", beam.path, *args)
        assert r.exit_code == 2 and words in r.output, (args, r.output)
        assert r.exception is None or isinstance(r.exception, SystemExit)


def test_no_two_curves_share_a_style():
    from rodsim.plots.common import series_styles

    rows = pd.DataFrame(
        [(t, lam) for t in (0.1, 0.2, 0.3, 0.4) for lam in (-6, -3, 3, 6)],
        columns=["light.theta_I", "light.intensity"],
    )
    styles = series_styles(rows, ["light.theta_I", "light.intensity"])
    looks = {(tuple(np.round(s["color"], 6)), s["ls"], s["marker"]) for s in styles}
    assert len(looks) == len(rows) == 16


def test_zeros_print_as_zero():
    from rodsim.plots.common import tidy

    assert tidy(2e-16, 1e-9) == "0"
    assert tidy(-3e-17) == "0"
    assert tidy(0.012345, 1e-6) == "0.0123"
    assert tidy(3e-9, 1e-12) == "3e-09"  # small but above its error: kept
    assert tidy(float("nan")) == "-"


def test_a_two_key_beam_sweep_labels_every_panel_by_both_keys(beam_sweep, tmp_path):
    fig, table = rodsim.figure("beam-midheight", beam_sweep, output=tmp_path / "m.svg")
    assert (tmp_path / "m.svg").read_bytes().startswith(b"<?xml")
    assert len(fig.axes) == 4
    labels = [t.get_text() for ax in fig.axes for t in ax.texts if "=" in t.get_text()]
    assert len(labels) == 4 and all("theta_I" in s and "Lambda" in s for s in labels)
    assert len(set(labels)) == 4
    title = fig.axes[0].get_title()
    assert "theta_I" not in title and "Lambda" not in title  # neither is fixed
    assert {"theta_I", "intensity", "t", "mid_height"} <= set(table.columns)
    overlay = rodsim.plot(beam_sweep).axes[0]  # a sweep's runs overlaid, one legend entry each
    assert len(overlay.get_legend().get_texts()) == 4
    with pytest.raises(ValueError, match="sweep"):
        rodsim.figure("beam-regime", beam_sweep.run(0))


def test_show_schema_examples_and_init_from_python(tmp_path):
    text = rodsim.show(RING)
    assert "clamped:" not in text and "ring:" in text
    assert rodsim.configure(text) == rodsim.configure(RING)  # the shown YAML runs the same
    light = rodsim.schema("light")
    assert len(light) > 3 and light["key"].str.startswith("light.").all()
    assert rodsim.schema(json=True)["type"] == "object"
    ex = rodsim.examples()
    assert set(ex.loc[ex["short"] == "beam", "name"]) == {"default"}
    target = rodsim.init("beam", tmp_path / "b.yaml")
    assert rodsim.configure(target)["scene"] == "clamped"
    with pytest.raises(FileExistsError):
        rodsim.init("ring", target)
    with pytest.raises(ValueError, match="beam"):
        rodsim.init("bem", tmp_path / "c.yaml")


def test_many_runs_take_colour_by_one_key_and_style_by_the_other(tmp_path):
    """Past ten curves the legend explains colour (first key) and style (the others) instead
    of repeating the ten colours."""
    plt = pytest.importorskip("matplotlib.pyplot")
    grid = {"light.theta_I": [0.2, 0.6, 1.0], "light.intensity": [-10, -6, 6, 10]}
    sw = rodsim.sweep(
        BEAM, grid, overrides={"rod.nodes": 15, "time.t_end": 0.5}, output=tmp_path / "s",
        progress=False,
    )  # fmt: skip
    ax = rodsim.plot(sw).axes[0]
    curves = [ln for ln in ax.lines if len(ln.get_xdata())]
    looks = {(str(ln.get_color()), ln.get_linestyle(), str(ln.get_marker())) for ln in curves}
    assert len(curves) == len(looks) == 12
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(legend) == 3 + 4  # three theta_I colours, four Lambda styles
    plt.close("all")


def test_a_damaged_table_is_an_error_not_an_empty_run(tmp_path, beam):
    """An emptied timeseries.csv must not read as a run that recorded nothing (it would be
    drawn as a static state): load and plot name the file (exit 2)."""
    import shutil

    damaged = tmp_path / "run"
    shutil.copytree(beam.path, damaged)
    (damaged / "timeseries.csv").write_text("")
    with pytest.raises(ValueError, match="timeseries.csv"):
        rodsim.load(damaged)
    r = cli("plot", damaged, "-o", tmp_path / "p.png")
    assert r.exit_code == 2 and "timeseries.csv" in r.output
    assert not (tmp_path / "p.png").exists()


@pytest.mark.parametrize("what", [["--gif"], ["--y", "mid_height"]])
def test_a_figure_without_pyplot_is_the_figure_pyplot_draws(beam, tmp_path, what):
    """In a process that has not imported pyplot (the command line), a figure is a bare
    Figure on the Agg canvas: pyplot is never imported, and the file is the one pyplot draws
    (MPLBACKEND set, as a notebook sets it), byte for byte."""
    suffix = ".gif" if "--gif" in what else ".png"
    code = (
        "import sys\nfrom rodsim.cli.main import main\n"
        "sys.argv = ['rodsim', 'plot', sys.argv[1], *sys.argv[3:], '-o', sys.argv[2]]\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "print('matplotlib.pyplot' in sys.modules)\n"
    )
    outs = {}
    for way, extra in (("bare", {}), ("pyplot", {"MPLBACKEND": "Agg"})):
        env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"} | extra
        out = tmp_path / f"{way}{suffix}"
        res = subprocess.run(
            [sys.executable, "-c", code, str(beam.path), str(out), *what],
            capture_output=True,
            text=True,
            env=env,
        )
        assert res.stdout.strip().splitlines()[-1] == str(way == "pyplot"), res.stderr
        outs[way] = out.read_bytes()
    assert outs["bare"] == outs["pyplot"]


def test_a_result_against_one_swept_key_with_its_error_bars(beam_sweep, tmp_path):
    """rodsim plot DIR --vs KEY: the period (the headline) against Lambda, one series per
    value of the other swept key, each point with the run's own error bar."""
    fig = rodsim.plot(beam_sweep, vs="light.intensity")
    ax = fig.axes[0]
    res = beam_sweep.results
    ok = res[(res["status"] == "ok") & res["period"].notna()]
    series = ax.containers  # one ErrorbarContainer per theta_I with a period
    assert len(series) == ok["light.theta_I"].nunique() >= 1
    drawn = {}
    for c in series:
        line, _, (bars,) = c.lines
        pairs = zip(line.get_xdata(), line.get_ydata(), bars.get_segments(), strict=True)
        for xv, yv, seg in pairs:
            drawn[(float(xv), float(yv))] = 0.5 * (seg[1][1] - seg[0][1])
    assert len(drawn) == len(ok)
    for _, r in ok.iterrows():
        assert drawn[(float(r["light.intensity"]), float(r["period"]))] == pytest.approx(
            r["period_error"], rel=1e-9
        )
    assert "period" in ax.get_ylabel() and r"\Lambda" in ax.get_xlabel()
    r = cli("plot", beam_sweep.path, "--vs", "light.intensity", "--y", "first_snap_time")
    assert r.exit_code == 0, r.output
    assert r.stdout.strip().endswith("first_snap_time-vs-light.intensity.png")
    bad = {
        ("--vs", "period"): "not a swept key",
        ("--vs", "light.intensity", "--y", "light.theta_I"): "config key",
        ("--vs", "light.intensity", "--y", "nope"): "not a column",
        ("--map", "light.intensity", "period"): "is a result, not a swept key",
        ("--vs", "light.intensity", "--gif"): "choose one",
    }
    for args, words in bad.items():
        r = cli("plot", beam_sweep.path, *args)
        assert r.exit_code == 2 and words in r.output, (args, r.output)


def test_each_figure_has_a_name_of_its_own(beam, wave, beam_sweep):
    from rodsim.api.drawing import default_name

    assert default_name(beam) == "timeseries.png"
    assert default_name(beam, y="energy") == "timeseries-energy.png"
    assert default_name(wave) == "wave.png"
    assert default_name(beam_sweep, map=("a.b", "c.d")) == "map.png"
    assert default_name(beam_sweep, map=("a.b", "c.d"), boundary=True) == "map-boundary.png"
    assert default_name(beam_sweep, vs="light.intensity") == "period-vs-light.intensity.png"


def test_angles_print_as_multiples_of_pi_and_snaps_in_a_colour_blind_pair():
    from rodsim.plots.common import SNAP_STYLES, angle_text, value_text

    assert [angle_text(v) for v in (np.pi / 4, -np.pi / 3, 2 * np.pi / 3, np.pi / 2)] == [
        "π/4",
        "-π/3",
        "2π/3",
        "π/2",
    ]
    assert angle_text(0.2) == "0.2" and angle_text(0.0) == "0"
    assert value_text("light.theta_I", np.pi / 4) == "π/4"
    assert value_text("light.intensity", 0.7853981633974483) == "0.785"
    colours = {s["color"] for s in SNAP_STYLES.values()}
    assert colours == {"#0072B2", "#E69F00"}  # blue and orange, not red and green
    assert len({s["ls"] for s in SNAP_STYLES.values()}) == 2  # and told apart in grey


def test_a_notebook_shows_results_as_tables_and_a_figure_once(beam, beam_sweep, wave):
    import matplotlib.pyplot as plt

    page = beam._repr_html_()
    assert "<table" in page and "status <b>" in page
    assert "first snap" in page and "of which time step" in page
    sw = beam_sweep._repr_html_()
    assert sw.count("<tr>") == 1 + len(beam_sweep.results)
    assert "light.theta_I" in sw and "±" in sw
    branch = rodsim.steady(RING, {"rod.nodes": 31}, theta_I=[0.2])
    assert "velocity" in branch._repr_html_() and "<td" in branch._repr_html_()
    fig = rodsim.plot(beam)  # pyplot in use (imported here): the notebook shows it itself
    assert fig.number in plt.get_fignums()
    assert fig._ipython_display_() is None  # nothing drawn twice: pyplot holds it
    plt.close(fig)


def test_a_boundary_draws_its_curves_and_an_onset_its_probes(tmp_path):
    """The onset against theta_I (a boundary's curve), with each point's error bar, and an
    onset search's probes with the onset's band: what rodsim plot DIR draws for them."""
    curve = rodsim.boundary(
        DEFAULT_BEAM, {"rod.nodes": 31}, along="light.theta_I=0.6,0.8,1.0", curves=["onset"]
    )
    fig = rodsim.plot(curve)
    ax = fig.axes[0]
    (bars,) = ax.containers
    ys = bars.lines[0].get_ydata()
    table = curve.tables["boundary"].sort_values("varied")
    assert list(ys) == pytest.approx(list(table["threshold"]))
    assert r"\Lambda" in ax.get_ylabel() and r"\theta_I" in ax.get_xlabel()
    found = rodsim.onset(DEFAULT_BEAM, {"rod.nodes": 31, "time.dt": 0.05}, tol=0.2)
    fig = rodsim.plot(found)
    lines = [
        line.get_xdata()[0] for line in fig.axes[0].lines if line.get_label().startswith("onset")
    ]
    assert lines == [pytest.approx(found.headline["onset_intensity"])]
    from rodsim.api.drawing import default_name

    assert default_name(curve) == "curves.png" and default_name(found) == "onset.png"
