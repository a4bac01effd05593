"""The embedded estimate of a beam run's time-step error: the global error of ``kappa0``
carried along the run by the linearised scheme, and the shift it gives each snap.

For exponential Euler on the reduced ODE ``y' = -y + T(y)`` (``y = kappa0`` at the joints,
``T`` the light's target at the equilibrium ``theta*(y)``; :mod:`rodsim.stepping.steppers`), the
global error ``e_n = y_n - y(t_n)`` of the numerical solution obeys, to first order (Hairer, Norsett
& Wanner, *Solving ODEs I*, section II.8, the global error's variational equation; Hochbruck &
Ostermann, Acta Numerica 19, 2010, for the local error of exponential Euler):

``e_{n+1} = e^{-h} e_n + (1 - e^{-h}) J_n e_n - d_n``,

* ``J_n e = dT/dy e`` at the accepted state ``n``: the equilibrium's sensitivity to ``kappa0``
  (one solve of the KKT system the step's tangent predictor solves,
  ``[W A^T; A 0] [d theta; d lam] = [div(B e); 0]``), turned into the change of the node
  tangents and of the Lambert factor (:func:`target_derivative`);
* ``d_n = phi(h) (T_{n+1} - T_n)``, ``phi(h) = (h - 1 + e^{-h}) / h``, the local error
  (the first neglected term for a target varying linearly over the step,
  :func:`rodsim.stepping.steppers.exponential_local_error`, whose norm
  :mod:`rodsim.stepping.timeloop` logs).

A snap happens where the followed branch folds.  Near the fold, with ``v`` the critical mode,
the fold condition moves with ``kappa0`` as ``<v, div(B dy)>`` (the KKT system's right-hand
side along its null vector), so that the exact solution ``y - e`` reaches it later by

``dt = <v, div(B e)> / <v, div(B y')>`` (:func:`snap_shift`),

and after the snap the error jumps by the change of the rate across it (the saltation of a
discontinuous right-hand side: ``e+ = e- + (y'_after - y'_before) dt``, :class:`ErrorCarrier`).
The headlines recomputed from the shifted snap times differ from the run's by the estimate of
their error (:mod:`rodsim.stepping.accuracy`): the estimate of ``H_h - H`` to first order in ``h``,
which Richardson extrapolation against a companion run at ``2 h`` also estimates, for about
a tenth of a step's cost instead of half a run.

Pure functions on arrays, and :class:`ErrorCarrier`, which a scene holds to carry the error
from accepted state to accepted state and through its snaps (:mod:`rodsim.scenes.clamped`;
the compiled block of steps, :func:`rodsim.kernels.jit.beam_block`, carries it the same way).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from rodsim.kernels import backend
from rodsim.mechanics import rod as rodmod
from rodsim.mechanics.light import lit_cosine_slope
from rodsim.stepping.steppers import exponential_local_error

__all__ = [
    "ErrorCarrier",
    "propagate",
    "snap_shift",
    "target_derivative",
]


def propagate(error: np.ndarray, h: float, jacobian_error: np.ndarray, local: np.ndarray):
    """The global error after a step of length ``h`` (tau): ``e^{-h} e + (1 - e^{-h}) J e - d``
    (see the module), from ``e``, ``J e`` at the step's start and the step's local error."""
    decay = math.exp(-h)
    return decay * error + (1.0 - decay) * jacobian_error - local


def target_derivative(rod, light, theta: np.ndarray, d_theta: np.ndarray):
    """``dT`` at the joints for a change ``d_theta`` of the free angles: the Lambert target
    ``Lambda cos(phi - theta_I) [lit, active]`` (:func:`rodsim.mechanics.light.target`, uniform
    light, local shadowing) differentiated along the node tangents ``phi``, which are linear in the
    angles (:func:`rodsim.mechanics.rod.node_tangents`).  1/L per unit of ``d_theta``."""
    nodes = rod.joint_nodes
    phi = rodmod.node_tangents(rod, theta)
    d_phi = rodmod.node_tangents(rod, theta + d_theta) - phi
    slope = lit_cosine_slope(phi[nodes], light.theta_I, light.faces)
    return light.intensity * slope * d_phi[nodes]


def snap_shift(rod, mode: np.ndarray, error: np.ndarray, rate: np.ndarray) -> float:
    """How much later the exact solution snaps than the numerical one (tau):
    ``<v, div(B e)> / <v, div(B y')>`` with ``v`` the critical mode at the fold, ``e`` the
    global error of ``kappa0`` there and ``y'`` its rate (see the module).  NaN when the
    trajectory meets the fold tangentially (``<v, div(B y')> = 0``: a symmetric bifurcation),
    where the shift is not first order in the error."""
    pushed = rodmod.joint_divergence(rod, rod.stiffness * np.asarray(rate))
    along = float(mode @ pushed)
    moved = float(mode @ rodmod.joint_divergence(rod, rod.stiffness * np.asarray(error)))
    scale = float(np.linalg.norm(mode) * np.linalg.norm(pushed))
    if not (scale > 0 and abs(along) > 1e-6 * scale):
        return math.nan
    return moved / along


class ErrorCarrier:
    """The global error of ``kappa0`` along one beam run, and the shift of each snap.

    The error is kept as ``e = s y'(t) + w``: a shift ``s`` of the trajectory in time, which
    solves the linearised equation exactly (a periodic orbit's neutral direction, along which
    a first-order discretisation of it near a fold, where ``y'`` turns fast, would lose a few
    per cent at each snap), and the rest ``w``, carried by :func:`propagate`.  Each step's
    local error goes into ``w``; at a snap, the shift becomes ``s + <v, div(B w)> /
    <v, div(B y')>`` and ``w`` gives up its part along ``y'`` (the saltation
    ``e+ = e- + (y'_after - y'_before) dt``, written for the two parts).

    Parameters
    ----------
    problem : EquilibriumProblem
        The beam's (its rod, its constraints' KKT blocks).
    light : rodsim.mechanics.light.Light
        Uniform, locally shadowed light.
    backend_name : {"numpy", "compiled"}
        Where the sensitivity solves run (:func:`rodsim.kernels.backend.predict`).
    target : callable ``target(t, kappa0, eq)``
        The light's target (:func:`rodsim.stepping.dynamics.light_target`): at a step that ends
        where the light switches, the local error takes the target the step saw, not the one after
        the switch (a jump of the right-hand side is no error of the scheme's).
    """

    def __init__(self, problem, light, backend_name: str, target: Callable) -> None:
        self.problem, self.light, self.backend = problem, light, backend_name
        self.target = target
        self.phase = 0.0  # s: the error's part s y'(t), a shift of the trajectory in time
        self.error = np.zeros(problem.rod.n_joints)  # w: the rest of it (1/L)
        self.state = None  # the accepted state the error is at
        self.shifts: list[float] = []  # per snap: exact time minus the run's (tau)
        self.ok = True  # False once a sensitivity could not be solved

    def step(self, state) -> None:
        """Carry the error to the accepted ``state`` (on the branch of the last one)."""
        prev = self.state
        self.state = state
        if prev is None or not state.t > prev.t:
            return
        h = state.t - prev.t
        mid = prev.t + 0.5 * h  # the light the step saw
        jac = np.zeros_like(self.error)
        if self.light.is_on(mid) and np.any(self.error):
            eq = prev.eq
            wd, off, a = self.problem.lagrangian_hessian(eq.theta, eq.multipliers, eq)
            pred = backend.predict(self.problem, wd, off, a, self.error, self.backend)
            if pred is None or not np.all(np.isfinite(pred[0])):
                self.ok = False
            else:
                jac = target_derivative(self.problem.rod, self.light, eq.theta, pred[0])
        end = state.rate + state.y  # the rate after a breakpoint at state.t ...
        if self.light.is_on(mid) != self.light.is_on(state.t):  # ... a switch: the one before
            end = self.target(mid, state.y, state.eq)
        local = exponential_local_error(h, prev.rate + prev.y, end)
        self.error = propagate(self.error, h, jac, local)

    def carried(self, state, error: np.ndarray) -> None:
        """Take the error a compiled block of steps carried to ``state``
        (:func:`rodsim.kernels.jit.beam_block`, the same steps as :meth:`step`)."""
        self.state = state
        self.error = np.array(error, dtype=float)
        if not np.all(np.isfinite(self.error)):
            self.ok = False

    def snap(self, before, mode: np.ndarray, after) -> None:
        """A snap from ``before`` (the last state on the old branch, with its critical
        ``mode``) to ``after`` (on the new one): its shift, and the error carried over."""
        self.step(before)
        shift = self.phase + snap_shift(self.problem.rod, mode, self.error, before.rate)
        self.shifts.append(shift)
        if math.isfinite(shift):
            self.error = self.error - before.rate * (shift - self.phase)
            self.phase = shift
        else:
            self.ok = False
        self.state = after

    def shifted(self, events: list[dict]) -> list[dict] | None:
        """``events`` at the exact solution's snap times, or None when the estimate is not
        available (a snap without a first-order shift, a singular sensitivity)."""
        if not self.ok or len(self.shifts) != len(events):
            return None
        return [{**e, "t": e["t"] + dt} for e, dt in zip(events, self.shifts, strict=True)]
