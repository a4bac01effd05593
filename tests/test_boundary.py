"""Regime boundaries found, not gridded: the lit static state as a steady problem, its
stability, and the onset and return curves, against independent references (finite
differences, the time-stepping dynamics, the one-parameter continuation, symmetries, the
mesh's convergence order and the time-stepping onset)."""

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import rodsim
from rodsim.bifurcation import lit_boundary as lb
from rodsim.bifurcation import lit_state as ls
from rodsim.bifurcation import lit_systems as lsys
from rodsim.cli.main import main
from rodsim.mechanics.equilibrium import solve_equilibrium
from rodsim.scenes.clamped import buckled_state, clamped_problem

PI4 = np.pi / 4


def lit_rod(nodes=21, theta_I=PI4, end=0.95):
    prob = clamped_problem(nodes, end)
    return ls.LitRod(prob, theta_I, "top")


def unlit(lit, arch=+1):
    eq = buckled_state(lit.problem, direction=arch)
    return np.concatenate((eq.theta, eq.multipliers))


def first_boundary(lit, arch=+1, sign=+1):
    path = lb.follow(lit, unlit(lit, arch), sign)
    a, b = path.bracket
    if path.kind in ("elastic", "fold"):
        return lsys.locate(lit, path.kind, b.x, b.intensity, lsys.null_guess(lit, path.kind, b))
    return lsys.locate_growth(lit, path.kind, a.x, a.intensity, b.intensity)


def test_the_jacobian_and_the_dynamics_matrix_match_finite_differences():
    lit = lit_rod(21)
    got = ls.solve(lit, unlit(lit), 4.0)
    assert got.converged
    x = got.x
    fx, fl = ls.jacobian(lit, x, 4.0)
    eps = 1e-6
    fd = np.column_stack(
        [
            (ls.residual(lit, x + eps * e, 4.0) - ls.residual(lit, x - eps * e, 4.0)) / (2 * eps)
            for e in np.eye(x.size)
        ]
    )
    assert np.abs(fd - fx).max() < 1e-7 * np.abs(fx).max()
    assert np.allclose(
        (ls.residual(lit, x, 4 + eps) - ls.residual(lit, x, 4 - eps)) / (2 * eps), fl
    )
    # D against the quasi-static rate -kappa0 + Lambda f(theta*(kappa0)), each theta* an
    # independent equilibrium solve (rodsim.mechanics.equilibrium), differenced in kappa0
    theta = lit.split(x)[0]
    k0 = ls.natural_curvature(lit, theta, 4.0)

    def rate(k):
        eq = solve_equilibrium(lit.problem, k, theta, lit.split(x)[1], gtol=1e-13, ctol=1e-14)
        return -k + ls.natural_curvature(lit, eq.theta, 4.0)

    d = ls.dynamics_matrix(lit, x, 4.0)
    h = 1e-5
    cols = [(rate(k0 + h * e) - rate(k0 - h * e)) / (2 * h) for e in np.eye(k0.size)[1:-1]]
    assert np.abs(np.column_stack(cols) - d[:, 1:-1]).max() < 1e-5


def test_the_dynamics_derivative_and_the_augmented_hopf_point():
    """d(D v)/dx (one KKT solve) against central differences of D itself; a Hopf point of
    the augmented system has a critical pair on the imaginary axis at its omega, and is the
    root of the rightmost eigenvalue's real part found by bracketing it."""
    lit = lit_rod(21, 1.3)
    x = ls.solve(lit, unlit(lit), 4.0).x
    v = np.random.default_rng(1).normal(size=(lit.problem.rod.n_joints, 2))
    got = ls.dynamics_derivative(lit, x, 4.0, v)
    for col in range(2):
        fd = np.zeros_like(got[col])
        for j in range(x.size):
            e = np.zeros(x.size)
            e[j] = 1e-6
            fd[:, j] = (
                (ls.dynamics_matrix(lit, x + e, 4.0) - ls.dynamics_matrix(lit, x - e, 4.0))
                @ v[:, col]
                / 2e-6
            )
        assert np.max(np.abs(got[col] - fd)) < 1e-4 * np.max(np.abs(fd))
    back = lit_rod(21, 1.0)  # the return curve (the down arch at Lambda > 0) is a Hopf one
    bracketed = first_boundary(back, arch=-1)
    assert bracketed.kind == "hopf" and bracketed.converged
    pt = lsys.with_mode(back, bracketed)  # the augmented system, from the bracketed point
    assert pt.converged and pt.mode is not None and pt.step < 1e-9
    assert pt.intensity == pytest.approx(bracketed.intensity, rel=1e-9)
    vals = np.linalg.eigvals(ls.dynamics_matrix(back, pt.x, pt.intensity))
    k = np.argmax(vals.real)
    assert abs(vals[k].real) < 1e-9 and abs(abs(vals[k].imag) - pt.omega) < 1e-8 * pt.omega
    near = lsys.locate_hopf(lit_rod(21, 1.05), pt.x, pt.intensity, pt.omega, pt.mode)
    assert near.converged and near.iterations <= 8  # the next curve point: one Newton solve
    alone = first_boundary(lit_rod(21, 1.05), arch=-1)
    assert near.intensity == pytest.approx(alone.intensity, rel=1e-9)


def test_the_steady_state_is_where_the_dynamics_settle(tmp_path):
    """Time stepping at Lambda = 4 settles on the Newton solution of the steady problem."""
    over = {"rod.nodes": 21, "light.intensity": 4.0, "time.t_end": 40, "time.dt": 0.02}
    run = rodsim.run("configs/default.yaml", over)
    assert run.ok and run.regime == "static"
    lit = lit_rod(21)
    got = ls.solve(lit, unlit(lit), 4.0)
    frame = run.shapes[run.shapes["t"] == run.shapes["t"].max()]
    k_steady = ls.natural_curvature(lit, lit.split(got.x)[0], 4.0)
    k_run = frame["kappa0"].to_numpy()[lit.problem.rod.joint_nodes]
    assert np.abs(k_run - k_steady).max() < 1e-6 * np.abs(k_steady).max() + 1e-9
    assert ls.stability(lit, got.x, 4.0).stable


def test_the_onset_is_an_elastic_loss_of_stability_before_the_fold():
    lit = lit_rod(41)
    path = lb.follow(lit, unlit(lit), +1)
    assert path.kind == "elastic"
    pt = first_boundary(lit)
    assert pt.converged and pt.step < 1e-9
    # not a fold: the steady states go on past it, elastically unstable
    fx, _ = ls.jacobian(lit, pt.x, pt.intensity)
    assert np.linalg.cond(fx) < 1e8
    beyond = ls.solve(lit, pt.x, pt.intensity * (1 + 1e-3))
    assert beyond.converged
    assert ls.stability(lit, beyond.x, pt.intensity * (1 + 1e-3)).elastic < 0


def test_the_onset_converges_at_second_order_in_the_mesh():
    lam = [first_boundary(lit_rod(n)).intensity for n in (21, 41, 81)]
    ratio = (lam[1] - lam[0]) / (lam[2] - lam[1])
    assert 3.6 < ratio < 4.4  # h^2: the second-order clamp


def test_mirror_symmetries():
    """theta_I -> -theta_I mirrors the beam onto itself; the down arch at -Lambda is the up
    arch at Lambda turned upside down (top and bottom swapped)."""
    up = first_boundary(lit_rod(21, 0.6)).intensity
    assert first_boundary(lit_rod(21, -0.6)).intensity == pytest.approx(up, rel=1e-9)
    down = first_boundary(lit_rod(21, 0.6), arch=-1, sign=-1).intensity
    assert down == pytest.approx(-up, rel=1e-9)


def test_each_curve_point_is_the_one_parameter_continuations():
    cfg = rodsim.configure("configs/default.yaml", {"rod.nodes": 21})
    values = list(np.linspace(0.5, 1.45, 6))
    r = rodsim.boundary(cfg, along={"light.theta_I": values})
    tb = r.tables["boundary"]
    assert len(tb) == 12 and set(tb["curve"]) == {"onset", "return"}
    for _, row in tb.iterrows():
        arch = +1 if row["curve"] == "onset" else -1
        alone = first_boundary(lit_rod(21, row["varied"]), arch=arch)
        assert row["threshold"] == pytest.approx(alone.intensity, rel=1e-8), row.to_dict()
        assert row["newton_error"] < 1e-9 and row["mesh_error"] > 0
    hopf = tb[tb["kind"] == "hopf"]
    assert len(hopf)  # the arch the beam snaps into loses stability by oscillation
    row = hopf.iloc[0]
    lit = lit_rod(21, row["varied"])
    pt = first_boundary(lit, arch=+1 if row["curve"] == "onset" else -1)
    st = ls.stability(lit, pt.x, pt.intensity)
    assert abs(st.rightmost.real) < 1e-6 and abs(st.rightmost.imag) > 0.5 and st.elastic > 0


def test_each_coarse_point_is_the_coarse_meshs_own_continuation():
    """The mesh error's coarse points, each solved from the fine point carried over to the
    coarse mesh, are the coarse mesh's own one-parameter continuations: through the onset's
    change from elastic to hopf (theta_I about 1.15 at N = 41) as elsewhere."""
    cfg = rodsim.configure("configs/default.yaml", {"rod.nodes": 41})
    values = [0.6, 1.05, 1.1, 1.15, 1.2, 1.3, 1.45]
    tb = rodsim.boundary(cfg, along={"light.theta_I": values}, curves=["onset"]).tables["boundary"]
    assert list(tb["varied"]) == values and {"elastic", "hopf"} <= set(tb["kind"])
    for _, row in tb.iterrows():
        coarse = first_boundary(lit_rod(21, row["varied"])).intensity
        mesh = 1.25 * abs(row["threshold"] - coarse) / 3
        assert row["mesh_error"] == pytest.approx(mesh, rel=1e-6, abs=1e-10), row.to_dict()


def test_the_mesh_error_bounds_the_error_of_the_onset():
    cfg = rodsim.configure("configs/default.yaml", {"rod.nodes": 41})
    row = (
        rodsim.boundary(cfg, along={"light.theta_I": [PI4]}, curves=["onset"])
        .tables["boundary"]
        .iloc[0]
    )
    fine = [first_boundary(lit_rod(n)).intensity for n in (161, 321)]
    exact = fine[1] + (fine[1] - fine[0]) / 3  # Richardson
    err = abs(row["threshold"] - exact)
    assert err <= row["error"] <= 3 * err


def test_the_time_stepping_onset_lies_at_or_below_the_static_boundary():
    """From kappa0 = 0 the relaxation can overshoot: time stepping snaps at or below the
    Lambda where the static state stops being stable, never above (both errors stated)."""
    base = {"rod.nodes": 21, "time.dt": 0.01, "time.t_end": 30}
    for theta in (0.5, PI4, 1.1):
        over = {**base, "light.theta_I": theta}
        steady = rodsim.boundary(
            "configs/default.yaml", over, along={"light.theta_I": [theta]}, curves=["onset"]
        ).tables["boundary"]
        lam_s = float(steady["threshold"].iloc[0])
        found = rodsim.onset(
            "configs/default.yaml", over, tol=1e-3, max_intensity=1.5 * lam_s, scan=3
        )
        lam_t, err_t = found.headline["onset_intensity"], found.errors["onset_intensity"]
        # the same mesh on both sides: only the time step's error and the overshoot differ
        assert lam_t <= lam_s + err_t + 0.01 * lam_s
        assert lam_t > 0.9 * lam_s


def test_grid_cells_lie_on_their_side_of_the_curves(tmp_path):
    over = {"rod.nodes": 21, "time.t_end": 25, "time.dt": 0.02}
    grid = {"light.theta_I": [0.6, 1.0], "light.intensity": [3.0, 6.5, 12.0]}
    sw = rodsim.sweep("configs/default.yaml", grid, overrides=over, output=tmp_path / "s",
                      progress=False)  # fmt: skip
    curve = rodsim.boundary("configs/default.yaml", over, along={"light.theta_I": [0.6, 1.0]})
    tb = curve.tables["boundary"]
    for _, r in sw.results.iterrows():
        pts = tb[np.isclose(tb["varied"], r["light.theta_I"])].set_index("curve")
        onset, back = pts.loc["onset", "threshold"], pts.loc["return", "threshold"]
        lam = r["light.intensity"]
        band = 2 * pts["error"].max() + 0.03 * onset  # the stated errors and the overshoot
        if lam < onset - band:
            assert r["regime"] == "static", r.to_dict()
        elif lam > max(onset, back) + band:
            assert r["regime"] == "periodic", r.to_dict()


def test_cli_boundary_writes_its_curve_and_refuses_nonsense(tmp_path):
    out = tmp_path / "b"
    args = ["boundary", "configs/default.yaml", "rod.nodes=21", "--along",
            "light.theta_I=0.7,0.9", "-o", str(out)]  # fmt: skip
    r = CliRunner().invoke(main, args)
    assert r.exit_code in (0, 1), r.output
    tb = pd.read_csv(out / "boundary.csv")
    assert list(tb["varied"]) == [0.7, 0.9, 0.7, 0.9]
    assert set(tb["threshold_key"]) == {"light.intensity"}
    assert "onset: 2 of 2 points" in r.output
    loaded = rodsim.load(out)
    assert np.allclose(loaded.tables["boundary"]["threshold"], tb["threshold"])
    again = CliRunner().invoke(main, args)
    assert "already computed" in again.output
    other = CliRunner().invoke(main, [*args[:4], "light.theta_I=0.8", "-o", str(out)])
    assert other.exit_code == 2
    for bad, words in (
        (["--along", "rod.nodes=1,2"], "traced along"),
        (["--along", "light.theta_I"], "along"),
        (["--along", "light.theta_I=0.5", "--curves", "nope"], "curves"),
        (["--along", "light.theta_I=0.5", "--max", "-3"], "max"),
        (["--along", "clamped.end_distance=1.5"], "(0, rod.length = 1)"),
    ):
        r = CliRunner().invoke(main, ["boundary", "configs/default.yaml", *bad, "-o",
                                      str(tmp_path / "x")])  # fmt: skip
        assert r.exit_code == 2 and words in r.output, (bad, r.output)
        assert not (tmp_path / "x").exists()
    cast = ["boundary", "configs/default.yaml", "light.shadowing=raycast", "--along",
            "light.theta_I=0.5", "-o", str(tmp_path / "y")]  # fmt: skip
    r = CliRunner().invoke(main, cast)
    assert r.exit_code == 2 and "shadowing" in r.output


def test_the_rings_end_of_rolling_curve_is_its_branches_hopf_points():
    """Each point, a wave and its critical eigenvalue solved together, is where the branch
    of steady waves at that Lambda stops rolling (rodsim.steady, branch by branch)."""
    over = {"rod.nodes": 31, "ring.method": "steady"}
    r = rodsim.boundary(
        "configs/ring_rolling.yaml", over, along="light.intensity=geomspace(0.2,8,4)"
    )
    tb = r.tables["boundary"]
    assert len(tb) == 4 and set(tb["kind"]) == {"hopf"} and set(tb["curve"]) == {"end-of-rolling"}
    assert set(tb["threshold_key"]) == {"light.theta_I"}
    for _, row in tb.iloc[1:].iterrows():
        alone = rodsim.steady(
            "configs/ring_rolling.yaml", {**over, "light.intensity": row["varied"]}
        )
        assert row["threshold"] == pytest.approx(alone.end_theta_I, abs=1e-7)
        assert alone.end_reason.startswith("hopf")
        assert row["solves"] <= 6  # a few wave solves, not a branch
    assert (tb["mesh_error"] > 0).all() and (tb["error"] < 0.01).all()
