"""The ring's steady rolling solved as a travelling wave (ring.method: steady), against the
time stepping, the linear theory, its own identities and symmetries."""

import numpy as np
import pytest

from rodsim.bifurcation.continuation import follow, start_wave
from rodsim.bifurcation.travelling import (
    DENSE_STABILITY_MAX,
    WaveModel,
    fourier_basis,
    linearisation,
    stability,
)
from rodsim.bifurcation.wave_solve import linear_guess, solve_wave
from rodsim.mechanics.theory import linear_theory_velocity
from rodsim.runs.config import resolve
from rodsim.runs.runner import run, simulate
from rodsim.scenes.ring_contact import ring_problem


def cfg_of(method, n, theta_I, intensity, **time):
    raw = {
        "scene": "ring",
        "rod": {"nodes": n},
        "light": {"theta_I": theta_I, "intensity": intensity},
        "ring": {"method": method, "window": 10.0, "steady_rtol": 1e-3},
        "time": {"t_end": 50.0, "dt": 0.02, "integrator": "rk23", "rtol": 1e-7, "atol": 1e-9}
        | time,
    }
    return resolve(raw, None, "test")


@pytest.fixture(scope="module")
def time_refs():
    """Tightly converged time stepping (rk23 at rtol 1e-7, window 10 tau) at N = 51, 201."""
    out = {}
    for n in (51, 201):
        res = simulate(cfg_of("time", n, 0.3, 1.0))
        s = res["summary"]
        assert s["regime"] == "rolling" and s["window_change"] < 1e-6 * s["steady_velocity"] * 100
        out[n] = (s["steady_velocity"], float(res["timeseries"]["mean_kappa0"].iloc[-1]))
    return out


def steady(n, theta_I, intensity):
    return run(cfg_of("steady", n, theta_I, intensity))["summary"]


def test_steady_matches_time_stepping_to_the_spatial_error(time_refs):
    """The two discretisations differ by O(h^2): 0.07% at N = 51, and 16x less at N = 201."""
    d = {}
    for n in (51, 201):
        s = steady(n, 0.3, 1.0)
        assert s["status"] == "ok" and s["regime"] == "rolling" and s["stable"]
        d[n] = s["steady_velocity"] - time_refs[n][0]
        assert abs(d[n]) / time_refs[n][0] < 2e-3
    assert abs(d[201]) <= 2.0 * abs(d[51]) * (50 / 200) ** 2


def test_mean_kappa0_identity(time_refs):
    """In steady rolling the mean natural curvature is the mean target: -Lambda/pi for a near
    circle (the lit half's mean cosine), to O(Lambda); and it is the time stepping's."""
    m = WaveModel(ring_problem(201), backend_name="compiled")
    for lam in (0.01, 0.02):
        w = solve_wave(m, 0.3, lam, *linear_guess(m, 0.3, lam))
        assert w.success
        p = m.evaluate(w.K, w.v, 0.3, lam, (w.eq.theta, w.eq.multipliers))
        target = m._target(p.phi, 0.3, lam)[0]
        assert np.mean(w.K) == pytest.approx(np.mean(target), rel=1e-9)
        assert np.mean(w.K) / (-lam / np.pi) - 1 == pytest.approx(0.0, abs=3e-2 * lam)
    w = solve_wave(m, 0.3, 1.0, *linear_guess(m, 0.3, 1.0))
    assert np.mean(w.K) == pytest.approx(time_refs[201][1], rel=1e-4)


def test_small_lambda_limit_is_the_linear_theory():
    """v(Lambda) - v_lin = O(Lambda), and the Lambda -> 0 extrapolation is the theory."""
    m = WaveModel(ring_problem(401), backend_name="compiled")
    vl = linear_theory_velocity(0.3)
    v = {}
    for lam in (0.01, 0.02):
        w = solve_wave(m, 0.3, lam, *linear_guess(m, 0.3, lam))
        assert w.success
        v[lam] = w.v
    assert (v[0.02] - vl) / (v[0.01] - vl) == pytest.approx(2.0, rel=0.1)
    assert (2 * v[0.01] - v[0.02]) / vl == pytest.approx(1.0, abs=2e-5)


def test_mirror_symmetry():
    """theta_I -> -theta_I reverses v and mirrors the pattern about the contact."""
    m = WaveModel(ring_problem(51), backend_name="compiled")
    start = start_wave(m, 0.0, 2.0)
    assert start.success and abs(start.v) < 1e-12
    plus = follow(m, "theta_I", start, [0.0, 0.4]).at[0.4]
    minus = follow(m, "theta_I", start, [0.0, -0.4]).at[-0.4]
    assert minus.wave.v == pytest.approx(-plus.wave.v, rel=1e-9)
    # joints sigma_j = (j + 1) h; the mirror maps sigma to -sigma (the contact joint stays)
    K = plus.wave.K
    mirrored = np.r_[K[-2::-1], K[-1]]
    np.testing.assert_allclose(minus.wave.K, mirrored, atol=1e-9 * np.abs(K).max())
    assert minus.rightmost.real == pytest.approx(plus.rightmost.real, abs=1e-9)


def test_newton_error_estimate_is_honest():
    """A loose solve's reported v_error bounds its true error (against a tight solve)."""
    m = WaveModel(ring_problem(101), backend_name="compiled")
    guess = linear_guess(m, 0.4, 2.0)
    tight = solve_wave(m, 0.4, 2.0, *guess, tol=1e-12)
    for tol in (1e-5, 1e-7):
        loose = solve_wave(m, 0.4, 2.0, *guess, tol=tol)
        err = abs(loose.v - tight.v)
        assert loose.success and err <= 3 * loose.v_error + 1e-14
    assert tight.v_error < 1e-11


def test_dense_linearisation_is_the_jacobian_products():
    m = WaveModel(ring_problem(31), backend_name="compiled")
    w = solve_wave(m, 0.5, 2.0, *linear_guess(m, 0.5, 2.0))
    L = linearisation(m, w)
    p = m.evaluate(w.K, w.v, 0.5, 2.0, (w.eq.theta, w.eq.multipliers))
    a = -p.DK
    cols = [m.jvp(p, w.v, 0.5, 2.0, e, 0.0) for e in np.eye(m.n)]
    JF = np.array([c[0] for c in cols]).T
    gG = np.array([c[1] for c in cols])
    g = gG / (gG @ a)
    np.testing.assert_allclose(L, -(JF - np.outer(a, g @ JF)) - np.outer(a, g), atol=1e-12)
    # the spurious eigenvalue -1 belongs to the direction a
    np.testing.assert_allclose(L @ a, -(JF @ a - a * (g @ JF @ a)) - a, atol=1e-12)


def test_dense_jacobian_is_the_products_and_both_solvers_agree(monkeypatch):
    """Small meshes solve Newton and continuation with the dense Jacobian, fine ones by GMRES
    on products: the Jacobian's columns are the products, and both give the same branch."""
    from rodsim.bifurcation import travelling

    m = WaveModel(ring_problem(41), backend_name="compiled")
    assert m.dense()
    guess = linear_guess(m, 0.5, 2.0)
    w = solve_wave(m, 0.5, 2.0, *guess, tol=1e-12)
    p = m.evaluate(w.K, w.v, 0.5, 2.0, (w.eq.theta, w.eq.multipliers))
    J = m.jacobian(p, w.v, 0.5, 2.0)
    rng = np.random.default_rng(5)
    dK, dv, dth, dlam = rng.standard_normal(m.n), 0.3, -0.2, 0.7
    dF, dG = m.jvp(p, w.v, 0.5, 2.0, dK, dv, dth, dlam)
    np.testing.assert_allclose(J @ np.r_[dK, dv, dth, dlam], np.r_[dF, dG], atol=1e-12)
    dense_branch = follow(m, "theta_I", start_wave(m, 0.0, 2.0), [0.0, 0.5], to_end=True)
    monkeypatch.setattr(travelling, "DENSE_JACOBIAN_MAX", 0)
    g = WaveModel(ring_problem(41), backend_name="compiled")
    assert not g.dense()
    w2 = solve_wave(g, 0.5, 2.0, *guess, tol=1e-12)
    assert w2.success and w2.v == pytest.approx(w.v, rel=1e-10)
    gmres_branch = follow(g, "theta_I", start_wave(g, 0.0, 2.0), [0.0, 0.5], to_end=True)
    assert gmres_branch.end.kind == dense_branch.end.kind == "hopf"
    assert gmres_branch.end.param == pytest.approx(dense_branch.end.param, abs=1e-7)
    v_d, v_g = dense_branch.at[0.5].wave.v, gmres_branch.at[0.5].wave.v
    assert v_g == pytest.approx(v_d, rel=1e-9)


def test_jacobian_products_match_finite_differences():
    m = WaveModel(ring_problem(51), backend_name="compiled")
    w = solve_wave(m, 0.6, 1.0, *linear_guess(m, 0.6, 1.0))
    guess = (w.eq.theta, w.eq.multipliers)
    p = m.evaluate(w.K, w.v, 0.6, 1.0, guess)
    rng = np.random.default_rng(3)
    dK, dv, dth, dlam = 0.1 * rng.standard_normal(m.n), 0.01, 0.02, 0.3
    dF, dG = m.jvp(p, w.v, 0.6, 1.0, dK, dv, dth, dlam)
    eps = 1e-5

    def at(s):
        q = m.evaluate(w.K + s * dK, w.v + s * dv, 0.6 + s * dth, 1.0 + s * dlam, guess)
        return q.F, q.G

    (fp, gp), (fm, gm) = at(eps), at(-eps)
    np.testing.assert_allclose(dF, (fp - fm) / (2 * eps), atol=1e-7 * np.abs(dF).max())
    assert dG == pytest.approx((gp - gm) / (2 * eps), rel=1e-6)


def test_stability_agrees_with_time_stepping_across_the_hopf_point():
    """At Lambda = 1 (N = 51) steady rolling ends at a Hopf point near theta_I = 0.775: the
    wave below it is stable and the time stepping rolls at its speed; above it the wave is
    unstable and the time stepping does not roll steadily."""
    below, above = steady(51, 0.76, 1.0), steady(51, 0.78, 1.0)
    assert below["end_reason"] == "hopf" and 0.765 < below["end_theta_I"] < 0.785
    assert below["regime"] == "rolling" and below["stable"]
    assert above["regime"] == "unstable-wave" and not above["stable"]
    assert above["growth_rate"] > 0 and above["frequency"] > 1.0
    assert above["end_theta_I"] == pytest.approx(below["end_theta_I"], abs=1e-6)
    t_below = simulate(cfg_of("time", 51, 0.76, 1.0, t_end=40.0, rtol=1e-6))["summary"]
    t_above = simulate(cfg_of("time", 51, 0.78, 1.0, t_end=40.0, rtol=1e-6))["summary"]
    assert t_below["regime"] == "rolling"
    assert t_below["steady_velocity"] == pytest.approx(below["steady_velocity"], rel=0.03)
    assert t_above["regime"] != "rolling"


def test_fourier_basis_is_orthonormal_and_ordered_by_frequency():
    for n in (10, 11):
        q = fourier_basis(n, n)
        np.testing.assert_allclose(q.T @ q, np.eye(n), atol=1e-12)
        # the columns are 1, cos psi, sin psi, cos 2 psi, ...
        np.testing.assert_allclose(q[:, 3], np.cos(2 * 2 * np.pi * np.arange(n) / n) * q[0, 3])


def test_projected_stability_above_the_dense_limit_is_the_full_spectrum():
    """Above DENSE_STABILITY_MAX joints the linearisation is projected on the lowest Fourier
    modes: at N = 501, across the branch (Lambda = 5, near the Hopf point too), its rightmost
    eigenvalue is the full spectrum's to within its own error estimate."""
    m = WaveModel(ring_problem(501), backend_name="compiled")
    assert m.n > DENSE_STABILITY_MAX
    branch = follow(m, "theta_I", start_wave(m, 0.0, 5.0), [0.0, 0.3, 0.77])
    for th in (0.3, 0.77):
        w = branch.at[th].wave
        stable, top, err = stability(m, w)
        vals = np.linalg.eigvals(linearisation(m, w))
        full = vals[np.argmax(vals.real)]
        assert stable and full.real < 0
        assert abs(top - full) <= err + 1e-9 and err < 1e-4


def test_beyond_the_hopf_point_at_a_fine_mesh_is_not_rolling():
    """N = 601 (above the dense limit): theta_I = 0.78 lies past the Hopf point, where the
    wave exists but is unstable, as at N = 51."""
    s = steady(601, 0.78, 1.0)
    assert s["status"] == "ok" and s["regime"] == "unstable-wave" and s["stable"] is False
    assert s["end_reason"] == "hopf" and 0.77 < s["end_theta_I"] < 0.78
    assert s["growth_rate"] > 10 * s["growth_rate_error"]


def test_rest_margin_of_a_round_ring_is_zero_and_weak_light_rolls():
    """The circle rests in neutral equilibrium (margin 0, not the polygon's -(pi/n)^2/6);
    under weak light the margin is O(Lambda) and the ring rolls at the linear theory's speed
    (it was called tumbling at Lambda L = 0.001 when the margin carried an O(h^2) offset)."""
    m = WaveModel(ring_problem(51), backend_name="compiled")
    p = m.evaluate(np.zeros(m.n), 0.0, 0.2, 0.0, m.start())
    assert abs(m.margin(p)) < 1e-12
    ratios = []
    for lam in (1e-3, 1e-2):
        w = solve_wave(m, 0.4, lam, *linear_guess(m, 0.4, lam))
        ratios.append(w.margin / lam)
    assert ratios[0] > 0 and ratios[1] == pytest.approx(ratios[0], rel=0.01)
    s = steady(51, 0.4, 0.001)
    assert s["status"] == "ok" and s["regime"] == "rolling" and s["end_reason"] == "hopf"
    assert s["steady_velocity"] == pytest.approx(linear_theory_velocity(0.4, 1.0), rel=0.01)


def test_strong_light_whose_resting_ring_is_unstable_never_rolls():
    """At Lambda L = 100 the lit resting ring itself is unstable (a real eigenvalue): steady
    rolling ends where it would start, and the time stepping does not roll either."""
    s = steady(51, 0.2, 100.0)
    assert s["regime"] == "unstable-wave" and s["stable"] is False
    assert s["end_theta_I"] == 0.0 and s["end_reason"] == "unstable"
    t = simulate(cfg_of("time", 51, 0.2, 100.0, t_end=10.0, rtol=1e-5))["summary"]
    assert t["regime"] != "rolling"


def test_no_wave_beyond_the_end_and_no_light_rests():
    beyond = steady(51, 0.9, 1.0)
    assert beyond["status"] == "ok" and beyond["regime"] == "no-wave"
    assert np.isnan(beyond["steady_velocity"]) and "infinite speed" in beyond["reason"]
    dark = steady(51, 0.3, 0.0)
    assert dark["regime"] == "resting" and dark["steady_velocity"] == 0.0
    level = steady(51, 0.0, 2.0)
    assert level["regime"] == "resting" and abs(level["steady_velocity"]) < 1e-9


def test_velocity_is_independent_of_stiffness_and_scales_with_length():
    """v L / tau depends on theta_I and Lambda L only: doubling L (and Lambda -> Lambda/2)
    doubles v; the bending stiffness drops out of a light-driven steady state."""
    base = steady(51, 0.3, 1.0)["steady_velocity"]
    raw = {
        "scene": "ring",
        "rod": {"nodes": 51, "length": 2.0, "stiffness": 7.0},
        "light": {"theta_I": 0.3, "intensity": 0.5},
        "ring": {"method": "steady"},
    }
    long = run(resolve(raw, None, "test"))["summary"]["steady_velocity"]
    assert long == pytest.approx(2 * base, rel=1e-8)


# ----------------------------------------------------------------------------- the mesh error


def wave_velocities(ns, theta_I=0.3, intensity=1.0):
    """The wave's ``v`` on meshes of ``ns`` nodes (the branch from theta_I = 0, stability not
    checked)."""
    out = {}
    for n in ns:
        m = WaveModel(ring_problem(n), backend_name="compiled")
        start = start_wave(m, 0.0, intensity)
        out[n] = follow(m, "theta_I", start, [0.0, theta_I], check=False).at[theta_I].wave.v
    return out


@pytest.fixture(scope="module")
def v_fine():
    """``v`` at theta_I = 0.3, Lambda = 1 on N = 801: within 6e-9 L/tau of N = 3201's, which
    is 2e-4 of the error at N = 51."""
    return wave_velocities([801])[801]


def test_the_mesh_error_is_second_order_with_a_swinging_coefficient(v_fine):
    """``v_N - v = C h^2``: at N = 51 and 101 the lit edges fall at the same places between
    the joints (at sigma = 0.3 L and 0.8 L), and the error falls 4-fold; between, ``C`` swings
    from one sign to the other, so that one coarser mesh can agree with a mesh by chance."""
    v = wave_velocities([*range(41, 61), 31, 62, 101])
    e = {n: v[n] - v_fine for n in v}
    assert np.log2(e[51] / e[101]) == pytest.approx(2.0, abs=0.25)
    C = [e[n] * (n - 1) ** 2 for n in range(41, 61)]
    assert max(np.abs(C)) < 0.34 and min(C) < -0.2 and max(C) > 0.2
    one_pair = abs(v[62] - v[31]) / ((61 / 30) ** 2 - 1)  # Richardson from N' = 31 alone
    assert one_pair < abs(e[62]) / 10


def test_the_stated_error_bounds_the_mesh_error_at_51(v_fine):
    """The stated ``steady_velocity_error`` includes the mesh's, bounds the true error and is
    within 10x of it (N = 51, against N = 801)."""
    s = steady(51, 0.3, 1.0)
    true = abs(s["steady_velocity"] - v_fine)
    assert s["status"] == "ok" and true == pytest.approx(2.67e-5, rel=0.02)
    assert true <= s["steady_velocity_error"] <= 10 * true
    mesh = s["steady_velocity_mesh_error"]
    assert 0 <= s["steady_velocity_error"] - mesh < 1e-10  # the rest is Newton's
    assert s["headline_rel_error"] == pytest.approx(
        s["steady_velocity_error"] / s["steady_velocity"]
    )
    assert s["error_companion"] == "newton, rod.nodes 22..30"


@pytest.mark.parametrize("n", [21, 38, 40, 50, 62, 92, 102])
def test_the_stated_error_bounds_it_where_one_coarser_mesh_would_not(n, v_fine):
    """The meshes where the error coefficient swings most against the coarser ones' (and N
    = 62, where Richardson from one coarser mesh reads a tenth of the error)."""
    s = steady(n, 0.3, 1.0)
    assert s["status"] == "ok"
    assert abs(s["steady_velocity"] - v_fine) <= s["steady_velocity_error"]


def test_a_mesh_too_coarse_for_the_tolerance_is_inaccurate_and_says_how_fine():
    """At N = 21 the mesh error is about 2e-2 of v: inaccurate at time.tolerance = 3e-3, with
    the rod.nodes to use, at which the run is ok."""
    cfg = cfg_of("steady", 21, 0.3, 1.0, tolerance=3e-3)
    s = run(cfg)["summary"]
    assert s["status"] == "inaccurate" and s["headline_rel_error"] > 3e-3
    assert "rod.nodes" in s["reason"] and "mesh" in s["reason"]
    nodes = int(s["reason"].split("rod.nodes to about ")[1].split()[0])
    assert 60 < nodes < 400
    finer = run(cfg_of("steady", nodes, 0.3, 1.0, tolerance=3e-3))["summary"]
    assert finer["status"] == "ok" and finer["headline_rel_error"] <= 3e-3


def test_a_coarser_mesh_without_the_wave_leaves_the_error_unknown(monkeypatch):
    """When a coarser mesh finds no wave from the run's own (near the end of a branch), its
    mesh error is not known: not ok, and it says which mesh."""
    from rodsim.bifurcation import wave_solve

    real = wave_solve.solve_wave

    def lost_on_24(model, *args, **kw):
        w = real(model, *args, **kw)
        if model.rod.n_nodes == 24:
            w.success = False
        return w

    monkeypatch.setattr(wave_solve, "solve_wave", lost_on_24)
    s = steady(51, 0.3, 1.0)
    assert s["status"] == "inaccurate" and s["steady_velocity_mesh_error"] == np.inf
    assert "mesh error of v is unknown" in s["reason"] and "rod.nodes 24" in s["reason"]
    assert np.isfinite(s["steady_velocity"])  # the wave itself was found


# ----------------------------------------------------------------------------- the CLI


def write_config(tmp_path):
    cfg = tmp_path / "ring.yaml"
    cfg.write_text("scene: ring\nrod: {nodes: 51}\nlight: {intensity: 1}\nring: {method: steady}\n")
    return cfg


def test_sweep_solves_each_branch_once_and_agrees_with_single_runs(tmp_path):
    import pandas as pd
    from click.testing import CliRunner

    from rodsim.cli.main import main

    cfg = write_config(tmp_path)
    out = tmp_path / "sweep"
    r = CliRunner().invoke(
        main,
        [
            "sweep",
            str(cfg),
            "light.theta_I=-0.4,0.2,0.5,0.9",
            "light.intensity=1,3",
            "-o",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    res = pd.read_csv(out / "results.csv")
    assert len(res) == 8 and set(res["status"]) == {"ok"}
    far = res[res["light.theta_I"] == 0.9]
    assert set(far["regime"]) == {"no-wave"} and far["steady_velocity"].isna().all()
    for _, row in res[res["light.theta_I"] != 0.9].iterrows():
        alone = steady(51, row["light.theta_I"], row["light.intensity"])
        assert row["steady_velocity"] == pytest.approx(alone["steady_velocity"], rel=1e-9)
        assert row["end_theta_I"] == pytest.approx(alone["end_theta_I"], abs=1e-6)
        assert np.sign(row["end_theta_I"]) == np.sign(row["light.theta_I"])
    # one branch per (Lambda, side): the runs of a branch share its work
    pos = res[(res["light.theta_I"] > 0) & (res["light.intensity"] == 1)]
    assert pos["continuation_steps"].nunique() == 1
    target = tmp_path / "b.png"
    r = CliRunner().invoke(main, ["plot", str(out), "--branches", "-o", str(target)])
    assert r.exit_code == 0, r.output
    assert target.stat().st_size > 10_000
    fig = tmp_path / "v.png"  # the paper's velocity figure, with its departure panel
    r = CliRunner().invoke(main, ["figure", "ring-velocity", str(out), "-o", str(fig)])
    assert r.exit_code == 0, r.output
    assert fig.stat().st_size > 10_000 and fig.with_suffix(".csv").exists()
    for key in res["key"]:
        branch = pd.read_csv(out / "runs" / key / "branch.csv")
        assert {"theta_I", "wave_velocity", "stable", "event"} <= set(branch.columns)


@pytest.mark.parametrize(
    "override, key",
    [
        ("light.profile=gaussian", "light.profile"),
        ("light.shadowing=raycast", "light.shadowing"),
        ("light.t_off=5", "light.t_off"),
        ("drive=prescribed", "drive"),
    ],
)
def test_steady_refuses_what_it_does_not_model(tmp_path, override, key):
    from click.testing import CliRunner

    from rodsim.cli.main import main

    cfg = write_config(tmp_path)
    r = CliRunner().invoke(main, ["run", str(cfg), override, "-o", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert key in r.output and "ring.method: steady" in r.output
    assert not (tmp_path / "o").exists()
