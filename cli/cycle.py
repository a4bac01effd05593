"""``rodsim cycle``: the clamped beam's flapping cycle solved as a periodic orbit
(:mod:`rodsim.bifurcation.cycle`)."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import click

from rodsim.cli.common import (
    EXIT_CODES_HELP,
    OVERRIDES_HELP,
    computing,
    fail,
    force_option,
    load,
    note,
    output_option,
    run_target,
)

CONTEXT = {"help_option_names": ["-h", "--help"]}


@click.command(context_settings=CONTEXT, epilog=f"{OVERRIDES_HELP}\n\n{EXIT_CODES_HELP}")
@click.argument("config", metavar="CONFIG")
@click.argument("overrides", nargs=-1, metavar="[KEY=VALUE]...")
@click.option(
    "--tol",
    type=float,
    default=1e-8,
    show_default=True,
    help="The period's relative convergence (1e-12 to 0.1).",
)
@click.option(
    "--no-errors",
    is_flag=True,
    help="Skip the companions at twice the step and on the coarser mesh (a third of the "
    "work; the headlines then have no error, and the result is not ok).",
)
@click.option(
    "--along",
    metavar="KEY=EXPR",
    help="Follow the cycle along light.intensity, light.theta_I or clamped.end_distance "
    "(EXPR as a sweep's axis: 'linspace(10,6,17)', '8,7,6'), until the last value or where "
    "the cycle ends; writes cycle_branch.csv.",
)
@output_option("Output directory (default: outputs/<config stem>-cycle), as for run.")
@force_option()
def cycle(config, overrides, tol, no_errors, along, outdir, force) -> None:
    """Solve the flapping cycle of the lit beam of CONFIG, without waiting for it.

    The cycle is the fixed point of the return map from a snap to the next snap in the same
    direction (Picard while the map contracts fast, Newton-Krylov where it does not), from
    the state just after the first snap of a run from the unlit arch. Its Floquet
    multipliers come from Arnoldi on the map's Jacobian, its errors from the same cycle at
    twice the step and on the coarser mesh.

    Writes summary.csv (period, snap_interval and their errors, the leading multiplier,
    stable), timeseries.csv (one period), events.csv (the two snaps), shapes.csv (before and
    after each snap), multipliers.csv, config.yaml and meta.json; prints the directory on
    stdout and the cycle on stderr. `rodsim plot DIR` draws it as a run. With --along, one
    row a value in cycle_branch.csv (period, snap interval, their errors, the leading
    multiplier), each point from the previous two, and why the branch ended if it did.
    """
    from rodsim.api.cycles import CYCLE_RESOLUTION, check_cycle
    from rodsim.api.cycles import cycle as api_cycle
    from rodsim.runs.arguments import check_number
    from rodsim.runs.config_rules import ConfigError

    cfg, stem = load(config, list(overrides))
    problems = []
    for check in (
        lambda: check_number("--tol", tol, CYCLE_RESOLUTION, 0.1),
        lambda: check_cycle(cfg),
    ):
        try:
            check()
        except ConfigError as err:
            problems.extend(err.problems)
    if problems:
        fail(problems)
    options = {"tol": tol, "errors": not no_errors}
    if along is not None:
        from rodsim.api.boundaries import parse_along
        from rodsim.api.cycles import configs_along

        try:
            key, values = parse_along(along)
            configs_along(cfg, key, values)
        except ConfigError as err:
            fail(err.problems)
        options["along"] = f"{key}={list(values)}"
    out = run_target(outdir or Path("outputs") / f"{stem}-cycle", cfg, force, options)
    t0 = time.perf_counter()
    with computing(out, "cycle"):
        found = api_cycle(
            cfg,
            tol=tol,
            errors=not no_errors,
            output=out,
            force=force,
            along=along,
            progress=_said if along is not None else None,
        )
    click.echo(str(out))
    wall = time.perf_counter() - t0
    note(describe_branch(found, wall) if along is not None else describe(found, wall))
    sys.exit(0 if found.ok else 1)


def _said(point) -> None:
    """One line per point of a followed cycle on stderr, as it goes."""
    from rodsim.cli.common import check_interrupt

    check_interrupt()
    mu = abs(point.multipliers[0]) if point.multipliers.size else math.nan
    note(f"point {point.value:.6g}: period {point.period:.6g} tau, |mu1| = {mu:.3g}")


def describe_branch(found, wall: float) -> str:
    """The stderr line of a followed cycle."""
    s, table = found.summary, found.tables["cycle_branch"]
    if not len(table):
        return f"cycle: status {found.status}: {found.message} ({wall:.2f} s)"
    end = f"; it ends: {s['end']}" if s.get("end") else ""
    return (
        f"cycle: status {found.status}, {len(table)} points along {s['along']} from "
        f"{table['value'].iloc[0]:.6g} to {table['value'].iloc[-1]:.6g}, period "
        f"{table['period'].iloc[0]:.6g} to {table['period'].iloc[-1]:.6g} tau{end} ({wall:.2f} s)"
    )


def describe(found, wall: float) -> str:
    """The stderr line of a cycle (a :class:`rodsim.Run`)."""
    s = found.summary
    if s.get("regime") != "periodic":
        return f"cycle: status {found.status}: {found.message} ({wall:.2f} s)"
    parts = []
    for name, label in (("period", "period"), ("snap_interval", "snap interval")):
        value, err = found.headline[name], found.errors[name]
        text = f"{label} {value:.6g} tau"
        if math.isfinite(err):
            text += f" (error {err:.2g} tau, relative {err / value:.2g})"
        parts.append(text)
    stable = "stable" if s.get("stable") else "unstable"
    mu = float(s.get("leading_multiplier", math.nan))
    head = f"cycle: status {found.status}, {', '.join(parts)}; {stable}, |mu1| = {mu:.3g}"
    tail = f" ({int(s.get('maps', 0))} maps, {wall:.2f} s)"
    reason = f": {found.message}" if found.message else ""
    return head + reason + tail
