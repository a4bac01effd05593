"""A ring's branch of steady rolling waves from Python: :func:`steady` and its result,
:class:`SteadyBranch`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rodsim.api.configs import configure, split_overrides
from rodsim.api.onsets import as_list
from rodsim.api.runs import Run, as_number
from rodsim.core.table import pd
from rodsim.plots.notebook import branch_html
from rodsim.runs.config import parse_overrides
from rodsim.runs.config_rules import ConfigError

__all__ = [
    "SteadyBranch",
    "steady",
]


@dataclass(repr=False)
class SteadyBranch:
    """A ring's branch of steady rolling waves in ``theta_I``: ``runs`` (one :class:`Run`
    per ``theta_I`` asked for), ``branch`` (every point the continuation took: theta_I, v,
    stability) and where steady rolling ends (``end_theta_I``, ``end_reason``)."""

    runs: list[Run]
    branch: pd.DataFrame
    wall_time: float

    @property
    def end_theta_I(self) -> float:
        return as_number(self.runs[0].summary.get("end_theta_I")) if self.runs else math.nan

    @property
    def end_reason(self) -> str:
        return str(self.runs[0].summary.get("end_reason", "")) if self.runs else ""

    def _repr_html_(self) -> str:
        """A notebook's view: per theta_I asked for, the velocity and its error."""
        summaries = [
            {**r.summary_dict(), "theta_I": r.config["light"]["theta_I"]} for r in self.runs
        ]
        text = repr(self).removeprefix("<rodsim.SteadyBranch ").removesuffix(">")
        return branch_html(text, summaries)

    def __repr__(self) -> str:
        lam = self.runs[0].config["light"]["intensity"] if self.runs else math.nan
        return (
            f"<rodsim.SteadyBranch Lambda L = {lam:g}: {len(self.branch)} branch points, "
            f"{len(self.runs)} runs, ends at theta_I = {self.end_theta_I:.6g} "
            f"({self.end_reason or '-'})>"
        )


def steady(
    config: Any, overrides: Any = None, theta_I: float | Sequence[float] | None = None
) -> SteadyBranch:
    """The steady rolling of a ring, solved directly (``ring.method: steady``): one
    continuation in ``theta_I`` from 0 through every ``theta_I`` asked for (default: the
    config's) and on to where steady rolling ends.

    Returns
    -------
    SteadyBranch
    """
    strings, values = split_overrides(overrides)
    values = {**parse_overrides(strings), **values, "ring.method": "steady"}
    thetas = [None] if theta_I is None else as_list(theta_I)
    cfgs = []
    for th in thetas:
        point = values if th is None else {**values, "light.theta_I": th}
        cfgs.append(configure(config, point))
    if any(c["scene"] != "ring" for c in cfgs):
        raise ConfigError(["scene: steady needs a ring (scene: ring)"])
    from rodsim.bifurcation.steady_ring import solve_branch  # deferred: see the imports

    t0 = time.perf_counter()
    results = solve_branch(cfgs)
    wall = (time.perf_counter() - t0) / len(cfgs)
    runs = [Run.from_result(c, r, wall) for c, r in zip(cfgs, results, strict=True)]
    return SteadyBranch(runs, results[0]["branch"], wall * len(cfgs))
