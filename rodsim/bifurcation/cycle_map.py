"""The flapping beam's return map: from one snap to the next snap in the same direction.

The lit clamped beam is a hybrid system (:mod:`rodsim.scenes.snap`).  On a branch of
equilibria its natural curvature ``y = kappa0`` (at the joints, 1/L) relaxes as
``y' = -y + T(y)`` (time in tau; ``T`` the light's target at the equilibrium ``theta*(y)``,
:mod:`rodsim.stepping.dynamics`); where the branch folds (its lowest reduced eigenvalue
``mu1 -> 0``) the beam snaps to the other branch, ``y`` continuous across the snap.  A
flapping cycle meets the snaps in turn, one in each direction.

The return map ``P`` takes the natural curvature ``y`` just after a snap of one direction
(the *section*), with the equilibrium on the branch the snap landed on, through the next
snap (the other direction) to the following snap of the section's direction, and returns
``y`` there, with the times of the two snaps (the cycle's half and whole period when ``y``
is on the cycle).  The flow is the one time loop's (:func:`rodsim.scenes.base.run_scene`):
the same scheme, step and snap resolution as a run, so that the cycle is the periodic orbit
of the run's discrete dynamics, and the run's errors (time step, mesh) are the cycle's.

Starting points along one orbit map to the same image, so that ``dP`` has the eigenvalue
0 along the flow at the section (``y'`` just after the snap); its other eigenvalues are the
cycle's Floquet multipliers (:mod:`rodsim.bifurcation.cycle`).

References: the return map of a hybrid (impact, switching) system and its fixed point,
di Bernardo, Budd, Champneys & Kowalczyk, *Piecewise-smooth dynamical systems*, Springer
2008, sections 2.4-2.5; Dankowicz & Schilder, *Recipes for continuation*, SIAM 2013,
chapter 8 (COCO's hybrid periodic orbits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from rodsim.core.status import RunStatus
from rodsim.scenes import snap
from rodsim.scenes.base import TimeSettings, run_scene
from rodsim.scenes.clamped import ClampedScene
from rodsim.stepping.timeloop import BranchEnd, Resolution

__all__ = ["MAP_XTOL", "MapImage", "ReturnMapScene", "return_map", "start_state"]

MAP_XTOL = 1e-9
"""The snap's bracket in time (tau) inside the return map: the map's image moves with the
bracket's width (``y' dt``), and its finite differences (the map's Jacobian, 1e-4 of ``y``)
see that as noise ``1e-5`` relative.  Finer brackets cost more than they give: at 1e-10 the
time loop's resolution of a fold crawls (13 times the map's work at 1e-10 in the default
beam, against 2.4 times at 1e-9), and the period moves by 1.4e-10 tau from 1e-9 to 1e-11."""


@dataclass
class SnapPoint:
    """A snap of the map: its time (tau from the map's start), direction, the natural
    curvature there (1/L) and the angles before and after it (rad)."""

    t: float
    direction: str
    kappa0: np.ndarray
    theta_before: np.ndarray
    theta_after: np.ndarray
    mode: np.ndarray  # the critical mode at the fold (the eigenvector of mu1 -> 0)
    rate_before: np.ndarray  # y' just before the snap (1/(L tau))
    rate_after: np.ndarray  # y' just after it


@dataclass
class MapImage:
    """``P(y)``: the natural curvature at the return (``y``, 1/L), the state just after the
    return snap (``eq``, the start of the next map), the snaps (``snaps``, two when the map
    completed), why it did not complete (``why``, empty when it did), the equilibrium the
    map started from (``start_eq``) and the map's records (``tables``: the timeseries of
    its steps, its events and the shapes just before and after each snap, as a run's)."""

    y: np.ndarray | None
    eq: Any
    snaps: list[SnapPoint] = field(default_factory=list)
    why: str = ""
    start_eq: Any = None  # the equilibrium the map started from (solved at its y)
    tables: dict[str, Any] = field(default_factory=dict)  # timeseries, events, shapes

    @property
    def ok(self) -> bool:
        return not self.why

    @property
    def period(self) -> float:
        """The time from the start to the return (tau)."""
        return self.snaps[-1].t if self.ok else math.nan

    @property
    def half(self) -> float:
        """The time from the start to the opposite snap (tau)."""
        return self.snaps[0].t if self.ok else math.nan


class ReturnMapScene(ClampedScene):
    """The clamped beam run from a given state until its ``snaps``-th snap.

    The scene of the run's config, started from ``(y, eq)`` instead of the unlit arch, with
    the snap bracketed to :data:`MAP_XTOL`, and stopped right after the snap that completes
    the map (:meth:`branch_end`)."""

    def prepare(
        self, y: np.ndarray, eq, snaps: int, eq_at=None, xtol: float = MAP_XTOL
    ) -> ReturnMapScene:
        self.start, self.snaps_wanted = (np.asarray(y, dtype=float), eq), snaps
        self.eq_at = eq_at  # the natural curvature eq is the equilibrium of (None: another)
        self.snap_xtol = min(self.snap_xtol, xtol)
        self.snapped: list[SnapPoint] = []
        return self

    def initial(self):
        y, eq = self.start
        if eq is None:  # from the unlit arch: the run's own start
            return super().initial()
        self.jump_tol = self.max_jump if self.max_jump is not None else _jump(eq.theta)
        self.carrier = None  # no embedded estimate: the map's errors come from companions
        if self.eq_at is None or not np.array_equal(self.eq_at, y):
            eq = snap.branch_continues(self.problem, y, eq, self.jump_tol, self.backend)
            if eq is None:
                return "no stable equilibrium on the section's branch at this natural curvature"
        self.start_eq = eq
        return y.copy(), eq

    def restart(self, ctx, state, error, next_step, check=None, v0=None, snapped=None):
        res = super().restart(ctx, state, error, next_step, check, v0, snapped)
        if snapped is not None:
            before, event = snapped.state, self.records.events[-1]
            self.snapped.append(
                SnapPoint(
                    event["t"],
                    event["direction"],
                    res.state.y.copy(),
                    before.eq.theta.copy(),
                    res.state.eq.theta.copy(),
                    snapped.check.v.copy(),
                    np.asarray(before.rate, dtype=float).copy(),
                    np.asarray(res.state.rate, dtype=float).copy(),
                )
            )
        return res

    def branch_end(self, ctx: BranchEnd) -> Resolution:
        res = snap.resolve(self, ctx)
        if res.action == "restart" and len(self.snapped) >= self.snaps_wanted:
            self.end_state = res.state
            return Resolution("stop", status=RunStatus.OK, message="the map's last snap")
        return res


def _jump(theta: np.ndarray) -> float:
    """The branch guard of a state (rad), as :meth:`ClampedScene.initial` sets it."""
    return 0.25 * float(np.max(np.abs(theta))) + 0.02


def _settings(cfg: dict[str, Any], t_max: float) -> TimeSettings:
    """The run's time settings, for a map of at most ``t_max`` tau, no shapes recorded."""
    return replace(TimeSettings.from_config(cfg), t_end=float(t_max), shape_every=0.0)


def _scene(cfg: dict[str, Any]) -> ReturnMapScene:
    scene = ReturnMapScene.from_config(cfg)
    scene.stop_when_converged, scene.max_snaps = False, math.inf
    return scene


def return_map(
    cfg: dict[str, Any],
    y: np.ndarray,
    eq,
    t_max: float,
    snaps: int = 2,
    eq_at=None,
    xtol: float = MAP_XTOL,
) -> MapImage:
    """``P(y)`` for the beam of ``cfg`` (a validated clamped, light-driven config).

    Parameters
    ----------
    cfg : dict
        The run's config: its rod, light, time step and integrator.
    y : ndarray
        The natural curvature at the joints (1/L) at the start.
    eq : EquilibriumResult
        An equilibrium on the branch to start on (just after a snap): at ``y`` when
        ``eq_at`` is ``y``, else the start of Newton's solve for the equilibrium at ``y``.
    t_max : float
        The longest map (tau): a map that has not snapped ``snaps`` times by then ends
        without an image (the cycle's period diverges, or the beam came to rest).
    snaps : int
        The snaps the map takes (2: a whole cycle).
    eq_at : ndarray, optional
        The natural curvature ``eq`` is the equilibrium of.
    xtol : float
        The snaps' bracket (tau), at most the config's ``clamped.snap_xtol``.

    Returns
    -------
    MapImage
    """
    scene = _scene(cfg).prepare(y, eq, snaps, eq_at, xtol)
    out = run_scene(scene, _settings(cfg, t_max))
    return _image(scene, out, snaps, t_max)


def start_state(
    cfg: dict[str, Any], t_max: float, snaps: int = 1, xtol: float = MAP_XTOL
) -> MapImage:
    """The state just after the ``snaps``-th snap of the run of ``cfg`` from its unlit arch:
    the start of the cycle's solution (the section then has the first snap's direction for
    an odd ``snaps``)."""
    scene = _scene(cfg).prepare(np.zeros(0), None, snaps, None, xtol)
    out = run_scene(scene, _settings(cfg, t_max))
    return _image(scene, out, snaps, t_max)


def _image(scene: ReturnMapScene, out, snaps: int, t_max: float) -> MapImage:
    summary, points = out.summary, scene.snapped
    start = getattr(scene, "start_eq", None)
    if len(points) >= snaps and hasattr(scene, "end_state"):
        end = scene.end_state
        tables = {"timeseries": out.timeseries, "events": out.events, "shapes": out.shapes}
        return MapImage(end.y.copy(), end.eq, list(points), "", start, tables)
    if summary.get("status") not in (RunStatus.OK.value, None):
        why = f"the run stopped: {summary.get('reason') or summary.get('status')}"
    else:
        why = f"{len(points)} of {snaps} snap{'s' if snaps > 1 else ''} within {t_max:g} tau"
    return MapImage(None, None, points, why, start)
