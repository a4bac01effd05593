"""The flapping onset (rodsim onset): the search on synthetic regimes, and on the beam against
the fold of its static state."""

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from rodsim.runs.config import load_config
from rodsim.runs.runner import simulate
from rodsim.runs.snap_onset import find_onset

BEAM = load_config("configs/default.yaml")


def fake(snaps_at):
    """A stand-in for simulate: snaps where ``snaps_at(Lambda)``, static elsewhere."""

    def simulate(cfg):
        lam = cfg["light"]["intensity"]
        assert cfg["clamped"]["stop_when_converged"]
        verdict = snaps_at(lam)
        if verdict is None:
            return {
                "summary": {
                    "status": "ok",
                    "regime": "other",
                    "n_snaps": 0,
                    "reason": "no snap and no steady state by t_end",
                }
            }
        n = 3 if verdict else 0
        return {
            "summary": {
                "status": "ok",
                "regime": "periodic" if n else "static",
                "n_snaps": n,
                "solves": 10,
            }
        }

    return simulate


def test_bisection_brackets_the_threshold_to_its_tolerance():
    found = find_onset(BEAM, +1, 20.0, 1e-4, simulate=fake(lambda lam: lam > np.pi))
    assert found.status == "ok"
    assert found.lo < np.pi <= found.hi and found.hi - found.lo <= 2e-4
    assert abs(found.intensity - np.pi) <= found.error <= 1e-4


def test_the_lowest_of_several_transitions_and_the_sign():
    found = find_onset(
        BEAM, -1, 20.0, 1e-3, simulate=fake(lambda lam: -3.0 < lam < -2.0 or lam < -9.0)
    )
    assert found.intensity == pytest.approx(-2.0, abs=1e-3)


def test_no_onset_and_undecided_probes_are_said():
    none = find_onset(BEAM, +1, 10.0, 1e-3, simulate=fake(lambda lam: False))
    assert none.status == "ok" and np.isnan(none.intensity) and "no onset" in none.reason
    undecided = find_onset(
        BEAM, +1, 10.0, 1e-3, simulate=fake(lambda lam: None if lam > 4 else False)
    )
    assert undecided.status == "failed" and "Lambda = 5" in undecided.reason


@pytest.fixture(scope="module")
def onset():
    return find_onset(BEAM, +1, 20.0, 2e-3)


def test_beam_onset_is_the_fold_of_its_static_state(onset):
    """Below the onset the lit beam settles on a static state whose lowest eigenvalue mu1
    falls to 0 like sqrt(Lambda_c - Lambda) (a fold): mu1^2 extrapolated to 0 from static runs
    below the onset gives the onset found by the snap dynamics, to 0.3%."""
    assert onset.status == "ok" and 5.0 < onset.intensity < 8.0
    lams = onset.intensity - np.array([0.1, 0.05, 0.02])
    mu2 = []
    for lam in lams:
        cfg = load_config("configs/default.yaml", [f"light.intensity={lam}", "time.t_end=40"])
        res = simulate(cfg)
        assert res["summary"]["regime"] == "static"
        mu2.append(float(res["timeseries"]["lowest_eigenvalue"].iloc[-1]) ** 2)
    a, b = np.polyfit(lams, mu2, 1)
    assert -b / a == pytest.approx(onset.intensity, rel=3e-3)
    probes = pd.DataFrame(onset.probes)
    assert (probes[probes["intensity"] <= onset.lo]["snaps"] == False).all()  # noqa: E712
    assert (probes[probes["intensity"] >= onset.hi]["snaps"] == True).all()  # noqa: E712


def test_mirrored_light_has_the_same_onset(onset):
    mirrored = load_config("configs/default.yaml", ["light.theta_I=-pi/4"])
    other = find_onset(mirrored, +1, 20.0, 2e-3)
    assert other.intensity == pytest.approx(onset.intensity, abs=2 * onset.error + 1e-9)


def test_cli(tmp_path):
    from rodsim.cli.main import main

    out = tmp_path / "on"
    args = ["onset", "configs/fig_beam.yaml", "light.theta_I=pi/4", "--tol", "0.05", "-o", str(out)]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    s = pd.read_csv(out / "summary.csv").iloc[0]
    assert s["status"] == "ok" and s["onset_search_error"] <= 0.05 and s["probes"] > 3
    assert s["mesh_companion"] == "rod.nodes=21" and s["onset_error"] > s["onset_search_error"]
    probes = pd.read_csv(out / "onset.csv")
    assert len(probes) == s["probes"] and "Lambda L = " in r.output
    other = ["onset", "configs/fig_beam.yaml", "-o", str(out)]
    refused = CliRunner().invoke(main, other)  # another config's onset is there
    assert refused.exit_code == 2 and "light.theta_I" in refused.output
    vertical = CliRunner().invoke(main, [*other, "--force"])
    assert vertical.exit_code == 0 and "no onset: static up to" in vertical.output
    for bad, key in [
        (["configs/ring_rolling.yaml"], "scene"),
        (["configs/fig_beam.yaml", "--tol", "0"], "--tol"),
        (["configs/fig_beam.yaml", "--max", "nan"], "--max"),
        (["configs/beam_static_elastica.yaml"], "time.t_end"),
    ]:
        r = CliRunner().invoke(main, ["onset", *bad, "-o", str(tmp_path / "x")])
        assert r.exit_code == 2 and key in r.output and not (tmp_path / "x").exists(), r.output
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    r = CliRunner().invoke(main, ["onset", "configs/fig_beam.yaml", "-o", str(tmp_path / "mine")])
    assert r.exit_code == 2 and (tmp_path / "mine" / "notes.txt").read_text() == "keep"
