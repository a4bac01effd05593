"""What a run and a sweep say on stderr: each headline with its error, in its units
(rodsim.stepping.accuracy.format_headline), one line per finished run and a tally at the end
(rodsim.sweeps.campaign.describe_row, tally_text), shared by the command line and Python."""

import math
import re

import pandas as pd
import pytest
from click.testing import CliRunner

import rodsim
from rodsim.cli import main as cli_main
from rodsim.cli.main import main
from rodsim.stepping.accuracy import (
    NO_HEADLINE_REGIMES,
    format_error,
    format_headline,
    format_value,
    status_note,
)
from rodsim.sweeps.campaign import Finished, Reporter, describe_row, run_status, tally_text

BEAM = "configs/beam_static.yaml"
FAST = ["rod.nodes=31", "time.t_end=12", "time.dt=0.05"]


# ----------------------------------------------------------------------------- numbers


def test_a_value_is_rounded_where_its_error_is():
    """GUM rounding: the error to two digits, the value to the same place; round-off is 0."""
    assert format_value(1.0214147186, 0.0026426) == "1.0214"
    assert format_value(3.0280467605, 0.0083367) == "3.0280"  # the trailing 0 is a digit
    assert format_value(0.0329136166, 4.1277e-6) == "0.0329136"
    assert format_value(-0.0784321, 8.7e-4) == "-0.07843"
    assert format_value(1.2e-5, 2.0e-5) == "1.2e-05"
    assert format_value(1.2e-7, 1e-9) == "1.200e-07"
    assert format_value(3.0e-13, 1.0e-5) == "0"  # far below its error
    assert format_value(2.95e-16) == "0"  # no error: below the round-off floor
    assert format_value(0.140134402536, math.nan) == "0.140134"  # no error: six digits
    # an error below round-off does not print 15 digits: at most seven
    assert format_value(0.03291401381270645, 1.3e-14) == "0.03291401"
    assert format_value(math.nan, 0.1) == "-"


def test_an_error_has_two_digits_and_round_off_is_zero():
    assert format_error(0.0026426, 1.02) == "0.0026"
    assert format_error(2.1591e-5, 0.033) == "2.2e-05"
    assert format_error(1.887e-15, 0.07) == "0"  # below 1e-12: round-off, not an error
    assert format_error(1e-11, 0.07) == "1e-11"
    assert format_error(math.inf, 1.0) == "-"


# ----------------------------------------------------------------------------- one run


def test_the_beam_headline_names_each_error_in_tau_and_relative():
    s = {
        "status": "ok",
        "regime": "periodic",
        "n_snaps": 5,
        "first_snap_time": 1.0214147186279303,
        "period": 3.0280467605590182,
        "first_snap_time_error": 0.002642612048742503,
        "period_error": 0.008336675874074667,
        "headline_rel_error": 0.002753152950826824,
        "kappa_rel_error": 0.0025871098198900033,
    }
    text = format_headline(s, "clamped")
    assert text == (
        "5 snaps, first snap 1.0214 tau (error 0.0026 tau, relative 0.26%), "
        "period 3.0280 tau (error 0.0083 tau, relative 0.28%)"
    )
    assert "kappa0" not in text  # the headline errors are said; kappa0's is another thing


def test_the_steady_ring_headline_names_its_mesh_error():
    s = {
        "status": "ok",
        "regime": "rolling",
        "steady_velocity": 0.03291401381270645,
        "steady_velocity_error": 2.1591513418844633e-05,
        "steady_velocity_mesh_error": 2.1591513405746743e-05,
    }
    assert format_headline(s, "ring") == (
        "velocity 0.032914 L/tau (error 2.2e-05 L/tau, relative 0.066%, of which mesh "
        "2.2e-05 L/tau)"
    )


def test_zeros_print_as_zero():
    resting = {"status": "ok", "regime": "resting", "steady_velocity": 4.4e-16}
    resting["steady_velocity_error"] = 3e-15
    assert format_headline(resting, "ring") == "velocity 0 L/tau (error 0 L/tau)"
    travelling = {"status": "ok", "regime": "rolling", "steady_velocity": 0.07000000000000073}
    travelling["steady_velocity_error"] = 1.887379141862766e-15  # a prescribed pattern
    assert format_headline(travelling, "ring") == (
        "velocity 0.07000000 L/tau (error 0 L/tau, relative 0%)"
    )


def test_a_run_without_a_headline_error_says_what_it_has():
    static = {"status": "ok", "regime": "static", "n_snaps": 0, "first_snap_time": math.nan}
    static.update(first_snap_time_error=math.nan, kappa_rel_error=0.0012)
    assert format_headline(static, "clamped") == (
        "0 snaps, kappa0 time-step error 0.12% of max |kappa0|"
    )
    elastica = {"status": "ok", "mid_height": 0.14013440253676956}
    elastica["exact_mid_height"] = 0.1401106060099683
    assert format_headline(elastica) == "mid-height 0.140134 L (continuum elastica 0.140111 L)"
    incomplete = {"status": "incomplete", "regime": "-", "steady_velocity": math.nan}
    incomplete.update(kappa_rel_error=1e-4, steady_velocity_error=math.nan)
    assert format_headline(incomplete, "ring") == ""  # no value, and nothing to vouch for


def test_status_note_is_the_command_lines():
    assert NO_HEADLINE_REGIMES == cli_main.NO_HEADLINE_REGIMES
    assert status_note({"status": "inaccurate", "reason": "dt"}) == "status inaccurate: dt"
    nowave = {"status": "ok", "regime": "no-wave", "reason": "the branch ended"}
    assert status_note(nowave) == "regime no-wave: the branch ended"
    assert status_note({"status": "ok", "regime": "periodic", "reason": ""}) is None
    assert status_note({"status": "ok", "regime": "tumbling"}) == (
        "regime tumbling: (no reason given)"
    )


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+\.?\d*(?:e[-+]\d+)?", text)]


def test_rodsim_run_states_its_headline_and_error(tmp_path):
    out = tmp_path / "r"
    r = CliRunner().invoke(
        main, ["run", "configs/default.yaml", "rod.nodes=41", "time.t_end=12"] + ["-o", str(out)]
    )
    assert r.exit_code == 0, r.output
    s = pd.read_csv(out / "summary.csv").iloc[0]
    line = r.stderr.splitlines()[0]
    m = re.search(
        r"first snap (\S+) tau \(error (\S+) tau, relative (\S+)%, of which mesh (\S+) tau\)",
        line,
    )
    assert m, line
    value, error, rel, mesh = (float(g) for g in m.groups())
    assert mesh == pytest.approx(s["first_snap_time_mesh_error"], rel=0.05)
    assert error == pytest.approx(s["first_snap_time_error"], rel=0.05)
    assert abs(value - s["first_snap_time"]) <= 0.05 * s["first_snap_time_error"]
    assert rel == pytest.approx(100 * s["first_snap_time_error"] / s["first_snap_time"], rel=0.05)
    assert "estimated error" not in line and r.stdout.strip() == str(out)


# ----------------------------------------------------------------------------- sweeps


def _row(**kw):
    base = {"run_id": 3, "key": "abc", "status": "ok", "error": ""}
    return {**base, **kw}


def test_describe_row_carries_parameters_status_regime_and_headline():
    row = _row(
        **{"light.theta_I": 0.7853981633974483, "light.intensity": -6},
        regime="single-snap",
        n_snaps=1,
        first_snap_time=2.48013,
        first_snap_time_error=0.0031,
        period=math.nan,
        period_error=math.nan,
    )
    text = describe_row(row, ["light.theta_I", "light.intensity"])
    assert text == (
        "run 3 light.theta_I=0.785398 light.intensity=-6: ok, regime single-snap, 1 snap, "
        "first snap 2.4801 tau (error 0.0031 tau, relative 0.12%) [runs/abc]"
    )
    bad = _row(status="failed", error="run status inaccurate", reason="reduce time.dt")
    bad.update(regime="periodic", n_snaps=4, first_snap_time=1.0, first_snap_time_error=0.2)
    text = describe_row(bad, [], cached=True)
    assert run_status(bad) == "inaccurate"
    assert text.startswith("run 3: inaccurate, regime periodic, 4 snaps, first snap 1.00 tau")
    assert text.endswith(": reduce time.dt [cached, runs/abc]")


def test_a_run_without_a_headline_is_never_a_bare_ok():
    for regime in NO_HEADLINE_REGIMES:
        row = _row(regime=regime, reason=f"why {regime}", steady_velocity=math.nan)
        text = describe_row(row, [])
        assert text.endswith(f": why {regime} [runs/abc]"), text
    killed = _row(status="killed", error="worker process killed by signal 9")
    assert describe_row(killed, []) == (
        "run 3: killed: worker process killed by signal 9 [runs/abc]"
    )


def test_tally_counts_statuses_and_regimes():
    rows = [
        _row(run_id=0, regime="rolling"),
        _row(run_id=1, regime="rolling"),
        _row(run_id=2, regime="no-wave"),
        _row(run_id=3, status="failed", error="run status inaccurate", regime="rolling"),
        _row(run_id=4, status="failed", error="run status unstable", regime="-"),
        _row(run_id=5, status="not-run", error="interrupted", regime=math.nan),
    ]
    assert tally_text(rows, cached={0, 2}) == (
        "tally: 6 runs: 3 ok, 1 inaccurate, 0 failed, 1 unstable, 1 not-run; "
        "regimes: 3 rolling, 1 no-wave; 2 cached"
    )
    assert tally_text(pd.DataFrame(rows)) == tally_text(rows)


def test_a_sweep_prints_a_line_per_run_and_a_tally_on_stderr(tmp_path):
    out = tmp_path / "sw"
    args = ["sweep", BEAM, "light.intensity=2,10", *FAST, "-o", str(out)]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    assert r.stdout == f"{out}\n"  # scripts read the directory, and only it
    lines = r.stderr.splitlines()
    res = pd.read_csv(out / "results.csv")
    assert (
        len(lines) == 3
        and lines[-1]
        == "tally: 2 runs: 2 ok, 0 inaccurate, 0 failed; regimes: 1 static, 1 periodic"
    )
    snapped = next(line for line in lines if line.startswith("run 1 "))
    row = res[res["run_id"] == 1].iloc[0]
    # only the swept key that varies names the run; the headline and its error in tau
    assert snapped.startswith("run 1 light.intensity=10: ok, regime periodic, 6 snaps, first snap ")
    value, error = _numbers(snapped.split("first snap ")[1])[:2]
    assert abs(value - row["first_snap_time"]) <= 0.05 * row["first_snap_time_error"]
    assert error == pytest.approx(row["first_snap_time_error"], rel=0.05)
    assert snapped.endswith(f" tau) [runs/{row['key']}]")  # an ok periodic run needs no why
    more = CliRunner().invoke(
        main, ["sweep", BEAM, "light.intensity=2,10,-10", *FAST, "-o", str(out)]
    )
    assert more.exit_code == 0, more.output
    said = more.stderr.splitlines()
    assert sum("[cached, runs/" in line for line in said) == 2
    assert said[-1].endswith("regimes: 2 periodic, 1 static; 2 cached") and said[-1].startswith(
        "tally: 3 runs: 3 ok"
    )


def test_a_steady_sweep_says_why_a_wave_has_no_velocity(tmp_path):
    cfg = tmp_path / "ring.yaml"
    cfg.write_text("scene: ring\nrod: {nodes: 31}\nlight: {intensity: 1}\nring: {method: steady}\n")
    out = tmp_path / "sw"
    r = CliRunner().invoke(main, ["sweep", str(cfg), "light.theta_I=0.2,0.9", "-o", str(out)])
    assert r.exit_code == 0, r.output
    lines = {line.split(":")[0]: line for line in r.stderr.splitlines()}
    res = pd.read_csv(out / "results.csv").set_index("run_id")
    rolling = lines["run 0 light.theta_I=0.2"]
    v, err, rel, mesh = _numbers(rolling.split("velocity ")[1])[:4]
    assert abs(v - res.loc[0, "steady_velocity"]) <= 0.05 * res.loc[0, "steady_velocity_error"]
    assert err == pytest.approx(res.loc[0, "steady_velocity_error"], rel=0.05)
    assert mesh == pytest.approx(res.loc[0, "steady_velocity_mesh_error"], rel=0.05)
    nowave = lines["run 1 light.theta_I=0.9"]
    assert "ok, regime no-wave, rolling ends at theta_I = " in nowave  # where, with its error
    assert ": no steady wave at theta_I = 0.9" in nowave
    end, end_err = _numbers(nowave.split("rolling ends at theta_I = ")[1])[:2]
    assert end == pytest.approx(res.loc[1, "end_theta_I"], abs=2 * end_err)
    assert end_err == pytest.approx(res.loc[1, "end_theta_I_error"], rel=0.05)
    assert r.stderr.splitlines()[-1].endswith("regimes: 1 rolling, 1 no-wave")


def test_python_sweeps_report_the_same_lines(tmp_path, monkeypatch):
    grid = {"light.intensity": [2, 10]}
    over = {"rod.nodes": 31, "time.t_end": 12, "time.dt": 0.05}
    heard: list[Finished] = []
    tallies: list[str] = []
    sw = rodsim.sweep(
        BEAM,
        grid,
        overrides=over,
        output=tmp_path / "sw",
        progress=Reporter(heard.append, tallies.append),
    )
    assert sorted(f.row["run_id"] for f in heard) == [0, 1] and not any(f.cached for f in heard)
    for f in heard:
        assert f.text == describe_row(f.row, ["light.intensity"])
        assert f.row["first_snap_time"] == sw.results.loc[f.row["run_id"], "first_snap_time"] or (
            math.isnan(f.row["first_snap_time"])
        )
    assert tallies == [tally_text(sw.results)]
    assert repr(sw).endswith(
        ": 2 runs: 2 ok, 0 inaccurate, 0 failed; regimes: 1 static, 1 periodic>"
    )

    postfix: list[str] = []

    class Bar:  # what rodsim.sweep(progress=True) is given of tqdm
        def __init__(self, total, desc):
            self.total = total

        def set_postfix_str(self, text, refresh=True):
            postfix.append(text)

        def update(self, n):
            pass

        def close(self):
            pass

    monkeypatch.setattr("tqdm.auto.tqdm", Bar)  # rodsim.api imports it on use
    grid3 = {"light.intensity": [2, 10, -10]}
    rodsim.sweep(BEAM, grid3, overrides=over, output=tmp_path / "sw", progress=True)
    assert len(postfix) == 2  # the run that ran, then the tally (the cached ones are not run)
    assert postfix[0].startswith("run 2 light.intensity=-10: ok, regime periodic, 7 snaps, first")
    assert postfix[1] == (
        "tally: 3 runs: 3 ok, 0 inaccurate, 0 failed; regimes: 2 periodic, 1 static; 2 cached"
    )
