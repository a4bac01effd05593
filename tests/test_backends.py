"""One logic, two backends: the compiled kernels agree with the numpy reference.

Kernel by kernel on the same inputs (to about 1e-12), then whole runs: quantities that are
well conditioned agree to round-off; those measured at a fold (the lowest eigenvalue just
before a snap, which goes like sqrt(t* - t)) or counted (Newton iterations) to what round-off
can move them.
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.linalg import lapack

from rodsim.kernels import backend
from rodsim.kernels import jit as kernels
from rodsim.mechanics.equilibrium import EquilibriumProblem, solve_equilibrium
from rodsim.mechanics.light import Light
from rodsim.mechanics.linalg import solve_kkt, sturm_count
from rodsim.mechanics.rod import Rod
from rodsim.mechanics.stability import lowest_modes
from rodsim.runs.config import load_config
from rodsim.runs.runner import simulate
from rodsim.scenes.clamped import buckled_state, clamped_problem
from rodsim.scenes.ring_contact import (
    circle_angles,
    circle_reference,
    find_contact,
    lab_pose,
    ring_problem,
)
from rodsim.stepping.dynamics import light_target

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
from cases import cases  # noqa: E402


def indefinite(rng, n):
    d = rng.normal(size=n) * 3
    off = rng.normal(size=n - 1)
    return d, off


def test_tridiagonal_solve_pivots_as_lapack(rng):
    for n in (2, 3, 17, 400):
        d, off = indefinite(rng, n)
        b = rng.normal(size=(n, 3))
        *_, ref, info = lapack.dgtsv(off, d, off, b)
        got, kinfo = kernels.gtsv(off, d, off, b)
        assert info == kinfo == 0
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_kkt_solve_and_counts(rng):
    for n in (11, 200):
        d, off = indefinite(rng, n)
        a = rng.normal(size=(2, n))
        r, c = rng.normal(size=n), rng.normal(size=2)
        ref = solve_kkt(d, off, a, r, c)
        x, y, s, ok = kernels.kkt_solve(d, off, a, r, c, 0.0)
        assert ok
        np.testing.assert_allclose(x, ref.x, rtol=1e-10, atol=1e-12 * np.abs(ref.x).max())
        np.testing.assert_allclose(y, ref.y, rtol=1e-10)
        np.testing.assert_allclose(s, ref.schur, rtol=1e-10)
        for mu in (-5.0, 0.0, 0.3, 7.0):
            assert kernels.sturm_count(d, off, mu) == sturm_count(d, off, mu)
        lam = np.linalg.eigvalsh(np.diag(d) + np.diag(off, 1) + np.diag(off, -1))
        assert kernels.lowest_eigenvalue(d, off) == pytest.approx(lam[0], rel=1e-12, abs=1e-12)


def _beam_blocks(n=61):
    prob = clamped_problem(n, 0.95)
    eq = buckled_state(prob)
    return prob, eq, prob.lagrangian_hessian(eq.theta, eq.multipliers, eq)


def test_stability_monitor_agrees():
    prob, eq, (wd, off, a) = _beam_blocks()
    ref = lowest_modes(wd, off, a, n=1)
    mu, v, below = backend.lowest_mode(wd, off, a, None, "compiled")
    assert mu == pytest.approx(ref.values[0], rel=1e-10) and below == ref.count_below_zero == 0
    assert abs(abs(v @ ref.vectors[:, 0]) - 1) < 1e-10
    shifted = wd - 1.5 * ref.values[0]  # now unstable: one negative reduced eigenvalue
    mu2, _, below2 = backend.lowest_mode(shifted, off, a, v, "compiled")
    ref2 = lowest_modes(shifted, off, a, n=1, v0=v)
    assert below2 == ref2.count_below_zero == 1
    assert mu2 == pytest.approx(ref2.values[0], rel=1e-9)


@pytest.mark.parametrize("mode", ["newton", "minimize"])
@pytest.mark.parametrize("scene", ["beam", "ring", "cantilever"])
def test_newton_agrees(mode, scene, rng):
    if scene == "beam":
        prob, eq, _ = _beam_blocks()
        theta0, lam0 = eq.theta, eq.multipliers
    elif scene == "ring":
        prob = ring_problem(81)
        theta0, lam0 = circle_angles(prob.rod), np.zeros(2)
    else:
        rod = Rod.cantilever(41)
        prob, theta0, lam0 = EquilibriumProblem(rod), np.zeros(rod.n_free), np.zeros(0)
    kappa0 = 0.5 * rng.normal(size=prob.rod.n_joints)
    ref = solve_equilibrium(prob, kappa0, theta0, lam0, mode=mode, check_stability=True)
    got = backend.solve(
        prob, kappa0, theta0, lam0, backend="compiled", mode=mode, check_stability=True
    )
    assert ref.success and got.success and got.status == ref.status and got.stable == ref.stable
    np.testing.assert_allclose(got.theta, ref.theta, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(got.multipliers, ref.multipliers, rtol=1e-9, atol=1e-10)
    assert got.energy == pytest.approx(ref.energy, rel=1e-11)
    assert abs(got.nit - ref.nit) <= 1


def test_predictor_agrees(rng):
    prob, eq, (wd, off, a) = _beam_blocks()
    dk = 1e-3 * rng.normal(size=prob.rod.n_joints)
    x0, y0 = backend.predict(prob, wd, off, a, dk, "numpy")
    x1, y1 = backend.predict(prob, wd, off, a, dk, "compiled")
    np.testing.assert_allclose(x1, x0, rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(y1, y0, rtol=1e-9)


@pytest.mark.parametrize("faces", ["top", "bottom", "both"])
@pytest.mark.parametrize("profile", ["uniform", "gaussian"])
def test_light_target_agrees(faces, profile):
    prob, eq, _ = _beam_blocks()
    light = Light(theta_I=0.6, intensity=-7.0, faces=faces, profile=profile, center=0.4)
    k0 = np.zeros(prob.rod.n_joints)
    ref = light_target(prob.rod, light, backend="numpy")(0.5, k0, eq)
    got = light_target(prob.rod, light, backend="compiled")(0.5, k0, eq)
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("method", ["continuous", "node-shift"])
def test_ring_contact_and_pose_agree(method, rng):
    prob = ring_problem(101)
    kappa0 = 2 * np.pi + 0.8 * np.cos(2 * np.linspace(0, 2 * np.pi, prob.rod.n_joints) + 0.4)
    eq = solve_equilibrium(prob, kappa0, circle_angles(prob.rod))
    rod = prob.rod
    ref = find_contact(rod, eq.theta, 0.3, method)
    lab_ref, tang_ref, _ = lab_pose(rod, eq.theta, ref.s, ref.point, ref.com, 0.7)
    ra = backend.rod_arrays(rod)
    y, m2, c0 = circle_reference(rod.n_nodes, rod.length)
    lab, tang, s, ok, jumped, _ = kernels.ring_frame(
        eq.theta,
        ra["ends"],
        ra["frozen"],
        rod.h,
        rod.length,
        0.3,
        method == "node-shift",
        y,
        m2,
        c0,
        0.7,
        3,
    )
    assert ok == ref.ok and jumped == ref.jumped
    assert s == pytest.approx(ref.s, abs=1e-12)
    np.testing.assert_allclose(lab, lab_ref, atol=1e-12)
    np.testing.assert_allclose(tang, tang_ref, atol=1e-12)


def test_periodic_spline_is_scipys():
    s = np.linspace(0.0, 1.0, 41)
    y = np.column_stack(
        [np.cos(2 * np.pi * s) + 0.1 * np.sin(6 * np.pi * s), np.sin(2 * np.pi * s)]
    )
    y[-1] = y[0]
    spl = CubicSpline(s, y, bc_type="periodic")
    m2 = kernels.periodic_spline(y, s[1])
    for q in (0.0, 0.013, 0.5, 0.9999):
        p, dp, ddp = kernels.spline_at(y, m2, s[1], q)
        np.testing.assert_allclose(p, spl(q), atol=1e-13)
        np.testing.assert_allclose(dp, spl(q, 1), atol=1e-11)
        np.testing.assert_allclose(ddp, spl(q, 2), atol=1e-9)


SMOOTH = ["t", "mid_height", "force_x", "energy", "mean_kappa0", "contact_s", "distance"]


@pytest.mark.parametrize(
    "case", ["default", "beam-euler", "ring-exponential", "ring-node-shift", "arch_patch_snap"]
)
def test_whole_runs_agree(case):
    stem, overrides = cases()[case]
    root = Path(__file__).resolve().parents[1] / "configs"
    out = {
        b: simulate(load_config(root / f"{stem}.yaml", [*overrides, f"solver.backend={b}"]))
        for b in ("numpy", "compiled")
    }
    a, b = out["numpy"], out["compiled"]
    sa, sb = a["summary"], b["summary"]
    for k, v in sa.items():
        if isinstance(v, str) or isinstance(v, bool) or k in ("solves", "n_snaps", "cycles"):
            assert sb[k] == v, (k, v, sb[k])
        elif k == "newton_iterations":
            assert abs(sb[k] - v) <= 0.002 * v + 2, (k, v, sb[k])
        elif np.isfinite(v) and abs(v) > 1e-12:
            assert sb[k] == pytest.approx(v, rel=1e-8), k
    assert len(a["timeseries"]) == len(b["timeseries"])
    for col in [c for c in SMOOTH if c in a["timeseries"]]:
        x, y = a["timeseries"][col].to_numpy(float), b["timeseries"][col].to_numpy(float)
        assert np.max(np.abs(x - y)) <= 1e-10 * max(1.0, np.max(np.abs(x))), col
    if len(a["events"]):
        np.testing.assert_allclose(b["events"]["t"], a["events"]["t"], rtol=1e-10)
        np.testing.assert_allclose(
            b["events"]["lowest_eigenvalue_before"],
            a["events"]["lowest_eigenvalue_before"],
            rtol=1e-5,
        )
