"""A reduced version of the figure pipeline (issue 8): schema and qualitative facts."""

import pandas as pd
import pytest
from click.testing import CliRunner

from rodsim.cli.main import main


def sweep(*args):
    r = CliRunner().invoke(main, ["sweep", *args])
    assert r.exit_code == 0, r.output  # every run of a figure is ok
    return r


def test_reduced_figure_pipeline(tmp_path):
    pytest.importorskip("matplotlib")
    ring = tmp_path / "ring"
    sweep(
        "configs/fig_ring.yaml",
        "light.theta_I=0,0.15,0.3",
        "light.intensity=0.2,2",
        "time.t_end=16",
        "ring.window=3",
        "time.integrator=exponential",
        "output.shape_every=14",
        "-o",
        str(ring),
    )
    beam = tmp_path / "beam"
    sweep(
        "configs/fig_beam.yaml",
        "light.theta_I=pi/4",
        "light.intensity=4,10",
        "rod.nodes=31",
        "time.t_end=10",
        "-o",
        str(beam),
    )
    runner = CliRunner()
    for name, src in [
        ("ring-distance", ring),
        ("ring-velocity", ring),
        ("beam-regime", beam),
        ("beam-midheight", beam),
    ]:
        out = tmp_path / "fig" / f"{name}.png"
        r = runner.invoke(main, ["figure", name, str(src), "-o", str(out)])
        assert r.exit_code == 0, r.output
        assert out.read_bytes()[:4] == b"\x89PNG" and out.with_suffix(".csv").exists()
    vel = pd.read_csv(tmp_path / "fig" / "ring-velocity.csv")
    assert list(vel.columns) == [
        "theta_I",
        "Lambda",
        "steady",
        "steady_velocity",
        "steady_velocity_error",
        "theory_velocity",
    ]
    assert vel["steady"].all()
    v = vel.pivot(index="theta_I", columns="Lambda", values="steady_velocity")
    assert (v.loc[0.0].abs() < 1e-9).all()  # no rolling under vertical light
    assert (v.loc[0.15] > 0).all() and (v.loc[0.3] > v.loc[0.15]).all()  # grows with theta_I
    assert (abs(v[2.0] / v[0.2] - 1).loc[[0.15, 0.3]] < 0.25).all()  # ten-fold Lambda: < 25%
    reg = pd.read_csv(tmp_path / "fig" / "beam-regime.csv")
    assert list(reg.columns) == ["theta_I", "Lambda", "regime", "n_snaps", "period", "period_std"]
    assert reg["regime"].nunique() > 1  # static at Lambda = 4, periodic at Lambda = 10


def _sweep_dir(tmp_path, config, *axes):
    out = tmp_path / "sw"
    sweep(config, *axes, "-o", str(out))
    return out


def test_regime_map_is_on_numeric_axes_and_claims_only_sampled_cells(tmp_path):
    pytest.importorskip("matplotlib")
    import rodsim

    out = _sweep_dir(
        tmp_path,
        "configs/beam_map.yaml",
        "light.theta_I=0.2,1.0",
        "light.intensity=-10,6,10",
        "rod.nodes=31",
        "time.t_end=12",
    )
    fig = rodsim.plot(out, map=("light.theta_I", "light.intensity"))
    fig.canvas.draw()
    ax = fig.axes[0]
    assert "theta_I" in ax.get_xlabel() and "(rad)" in ax.get_xlabel()
    assert r"\Lambda L" in ax.get_ylabel()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    res = pd.read_csv(out / "results.csv")
    assert sorted(legend) == sorted(set(res["regime"]))  # only the regimes present
    # six sampled points, six equal cells on numeric axes, each centred on its sample and
    # as wide as the finest spacing (Lambda L: 4), the samples as minor ticks
    assert len(ax.patches) == 6
    heights = sorted({round(p.get_height(), 9) for p in ax.patches})
    assert heights == [4.0]
    lows = sorted({round(p.get_y(), 9) for p in ax.patches})
    assert lows == [-12.0, 4.0, 8.0]  # nothing drawn between -8 and 4: not sampled
    assert ax.get_ylim() == (-12.0, 12.0)
    assert "N = 31" in ax.get_title() and "l_f/L" in ax.get_title()
    assert not fig.axes[1:]  # a legend, not a continuous colour bar
    with pytest.raises(ValueError, match="two different keys"):
        rodsim.plot(out, map=("light.theta_I", "light.theta_I"))


def test_ring_map_shows_velocities_not_a_blank_regime_map(tmp_path):
    pytest.importorskip("matplotlib")
    import rodsim

    out = _sweep_dir(
        tmp_path,
        "configs/ring_map.yaml",
        "light.theta_I=0,0.3",
        "light.intensity=0.5,2",
        "rod.nodes=31",
        "time.t_end=12",
        "ring.window=3",
    )
    fig = rodsim.plot(rodsim.load(out), map=("light.theta_I", "light.intensity"))
    ax = fig.axes[0]
    assert len(ax.patches) == 4
    by_x = {}
    for t in ax.texts:
        by_x.setdefault(round(t.get_position()[0], 9), []).append(t.get_text())
    assert all(float(v) > 0 for v in by_x[0.3])  # theta_I = 0.3: positive velocities
    assert by_x[0.0] == ["0", "0"]  # theta_I = 0: no rolling, printed as 0
    cells = {t.get_text() for t in fig.axes[0].texts}
    assert "0" in cells and not any("e-" in c for c in cells)  # not 1e-16
    assert "velocity" in fig.axes[1].get_ylabel()  # the colour bar says what it shows


def test_static_run_says_so_and_gif_has_axes_and_light(tmp_path):
    pytest.importorskip("matplotlib")
    import rodsim

    run_dir = tmp_path / "run"
    args = ["configs/beam_static.yaml", "rod.nodes=31", "time.t_end=8", "output.shape_every=2"]
    r = CliRunner().invoke(main, ["run", *args, "-o", str(run_dir)])
    assert r.exit_code == 0, r.output
    fig = rodsim.plot(run_dir)
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert "static: no snaps" in texts
    rodsim.animate(run_dir, tmp_path / "a.gif")
    from PIL import Image

    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 5  # t = 0, 0.5, ..., 2: uniform, no extra frames
        assert im.info.get("comment") == b"rodsim"
