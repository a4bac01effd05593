"""A new scene costs one file: a cantilever under a uniform natural curvature, through the
Scene protocol and the one time loop, bends into the exact circular arc."""

import numpy as np
import pytest

from rodsim.mechanics.equilibrium import EquilibriumProblem, solve_equilibrium
from rodsim.mechanics.rod import Rod, positions
from rodsim.scenes.base import Scene, TimeSettings, run_scene


class CantileverScene(Scene):
    """Clamped at s = 0 (angle 0), free at s = L; kappa0 ramps to ``amplitude`` in 1 tau."""

    name = "cantilever"
    TIMESERIES_COLUMNS = ["t", "tip_x", "tip_y", "tip_angle"]

    def __init__(self, n_nodes: int, amplitude: float) -> None:
        rod = Rod.cantilever(n_nodes)
        ramp = lambda t: np.full(rod.n_joints, amplitude * min(1.0, t))  # noqa: E731
        super().__init__(EquilibriumProblem(rod), program=ramp)

    def initial(self):
        k0 = self.program(0.0)
        eq = solve_equilibrium(self.problem, k0, np.zeros(self.problem.rod.n_free))
        return (k0, eq) if eq.success else f"initial state: {eq.message}"

    def record(self, state, check, log):
        tip = positions(self.problem.rod, state.eq.theta)[-1]
        row = {"t": state.t, "tip_x": tip[0], "tip_y": tip[1], "tip_angle": state.eq.theta[-1]}
        self.records.timeseries.append(row)

    def summarise(self, loop):
        return {**super().summarise(loop), **self.records.timeseries[-1]}


@pytest.mark.parametrize("amplitude", [1.0, 4.0])
def test_a_cantilever_scene_bends_into_the_exact_arc(amplitude):
    errors = []
    for n in (41, 81):
        res = run_scene(CantileverScene(n, amplitude), TimeSettings(t_end=2.0, dt=0.25))
        s = res.summary
        assert s["status"] == "ok" and len(res.timeseries) == 9, s
        h = 1.0 / (n - 1)
        # the last segment's angle is exactly that of the arc at its midpoint, A (L - h/2)
        assert s["tip_angle"] == pytest.approx(amplitude * (1 - h / 2), rel=1e-9)
        exact = np.array([np.sin(amplitude), 1 - np.cos(amplitude)]) / amplitude
        errors.append(np.hypot(s["tip_x"] - exact[0], s["tip_y"] - exact[1]))
        assert s["kappa_rel_error"] == 0.0  # a prescribed program has no time-step error
    assert errors[0] < 1e-3 and errors[1] < errors[0] / 3.5  # second order in h
