"""Status vocabularies: of an equilibrium solve, of a time step, of a run; and the regimes.

Statuses say whether a computation succeeded and, if not, why; each member carries its
message.  Regimes are a separate vocabulary: they are physical outcomes of an ``ok`` run
(a static beam is not a failure).  Values are the strings written to the tables.
"""

from __future__ import annotations

from enum import Enum, IntEnum

__all__ = [
    "BEAM_CURVES",
    "BOUNDARY_RTOL",
    "CYCLE_HEADLINES",
    "BeamRegime",
    "RingRegime",
    "RunStatus",
    "SolveStatus",
    "StepStatus",
]


class SolveStatus(IntEnum):
    """Outcome of :func:`rodsim.mechanics.equilibrium.solve_equilibrium` (``status`` of its
    result)."""

    STABLE = 0
    CONVERGED = 1
    SADDLE_NEWTON = 2
    SADDLE = 3
    MAX_ITERATIONS = 4
    LINE_SEARCH = 5
    SINGULAR = 6
    NON_FINITE = 7
    LEFT_BRANCH = 8
    STAGNATED = 9

    @property
    def message(self) -> str:
        return _SOLVE_MESSAGES[self]

    @property
    def success(self) -> bool:
        """A KKT point was found (in ``minimize`` mode, a minimum)."""
        return self in (SolveStatus.STABLE, SolveStatus.CONVERGED, SolveStatus.SADDLE_NEWTON)


_SOLVE_MESSAGES = {
    SolveStatus.STABLE: "converged to a stable equilibrium",
    SolveStatus.CONVERGED: "converged to an equilibrium (stability not checked)",
    SolveStatus.SADDLE_NEWTON: "converged to an unstable equilibrium (saddle) in newton mode",
    SolveStatus.SADDLE: "converged to a saddle point and could not escape it",
    SolveStatus.MAX_ITERATIONS: "maximum number of iterations reached",
    SolveStatus.LINE_SEARCH: "line search failed: no decrease of the merit function",
    SolveStatus.SINGULAR: "KKT system singular even after regularisation",
    SolveStatus.NON_FINITE: "non-finite values encountered",
    SolveStatus.LEFT_BRANCH: "left the equilibrium branch it was following",
    SolveStatus.STAGNATED: "newton mode stagnated: no equilibrium near the starting point",
}


class StepStatus(Enum):
    """Outcome of one attempted time step (:mod:`rodsim.stepping.steppers`)."""

    OK = "ok"
    SOLVE_FAILED = "an equilibrium solve failed"
    DIVERGED = "the natural curvature diverged"
    REJECTED = "the error control rejected the step"

    @property
    def message(self) -> str:
        return self.value


class RunStatus(str, Enum):
    """Status of a run (``status`` in ``summary.csv``); only ``ok`` is a success."""

    OK = "ok"
    INACCURATE = "inaccurate"  # an error estimate exceeds time.tolerance
    INCOMPLETE = "incomplete"  # it ended before its headline could be measured (too short)
    UNSTABLE = "unstable"  # the state diverged, or the scheme is unstable at this step
    FAILED = "failed"  # no equilibrium, no stable state after a snap
    MAX_STEPS = "max-steps"  # time.max_steps reached
    OTHER = "other"  # stopped for a reason of its own (chattering)


class BeamRegime(str, Enum):
    """What the clamped beam did."""

    STATIC = "static"
    SINGLE_SNAP = "single-snap"
    PERIODIC = "periodic"
    OTHER = "other"


CYCLE_HEADLINES = ("period", "snap_interval")
"""A flapping cycle's headlines (:mod:`rodsim.bifurcation.cycle`): its period and the time from
its section's snap to the opposite one (tau)."""

BOUNDARY_RTOL = 1e-2
"""A boundary point's default tolerance (``rodsim boundary --rtol``): 1% of its threshold,
a regime diagram's resolution, which the shipped configs' meshes reach (N = 41 to 101, mesh
error included); ``--accuracy`` asks for more, and pays for it."""

BEAM_CURVES = ("onset", "return")
"""The curves a beam's regime boundary traces (:mod:`rodsim.bifurcation.regime_boundary`): where
its arch
must snap (``onset``), and where the arch it snaps into must snap back, so that it flaps
(``return``)."""


class RingRegime(str, Enum):
    """What the ring did."""

    ROLLING = "rolling"
    RESTING = "resting"
    TUMBLING = "tumbling"
    NOT_STEADY = "not-steady"
    UNSTABLE_WAVE = "unstable-wave"  # ring.method steady: the wave exists, but is unstable
    NO_WAVE = "no-wave"  # ring.method steady: the branch of steady waves ended before
    NONE = "-"  # the run did not complete
