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
