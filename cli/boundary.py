"""``rodsim boundary``: regime boundaries traced as curves (:func:`rodsim.boundary`)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from rodsim.cli.common import (
    EXIT_CODES_HELP,
    OVERRIDES_HELP,
    accuracy_option,
    computing,
    fail,
    force_option,
    load,
    note,
    output_option,
    run_target,
    with_accuracy,
)
from rodsim.core.status import BOUNDARY_RTOL

CONTEXT = {"help_option_names": ["-h", "--help"]}


@click.command(context_settings=CONTEXT, epilog=f"{OVERRIDES_HELP}\n\n{EXIT_CODES_HELP}")
@click.argument("config", metavar="CONFIG")
@click.argument("overrides", nargs=-1, metavar="[KEY=VALUE]...")
@click.option(
    "--along",
    required=True,
    metavar="KEY=EXPR",
    help="The varied key and its values, as a sweep's axis: "
    "light.theta_I=linspace(0.1,1.4,27) or clamped.end_distance=0.9,0.95.",
)
@click.option(
    "--sign",
    type=click.Choice(["+", "-"]),
    default="+",
    show_default=True,
    help="Sign of Lambda: + a contracting lit face, - an expanding one.",
)
@click.option(
    "--curves",
    default="onset,return",
    show_default=True,
    help="onset (the config's arch must snap), return (the arch it snaps into must too).",
)
@click.option(
    "--rtol",
    type=float,
    default=BOUNDARY_RTOL,
    show_default=True,
    help="A point is ok when its error (Newton and mesh) is below rtol |Lambda|.",
)
@click.option(
    "--max",
    "max_intensity",
    type=float,
    default=100.0,
    show_default=True,
    help="Largest |Lambda| the continuation goes to (1/L).",
)
@output_option("Output directory (default: outputs/<config stem>-boundary), as for run.")
@force_option()
@accuracy_option("points (replaces --rtol; the beam's points extrapolated in the mesh)")
def boundary(
    config, overrides, along, sign, curves, rtol, max_intensity, outdir, force, accuracy
) -> None:
    """Trace where the behaviour of CONFIG changes, as curves over --along.

    For a clamped beam: at each value, the Lambda where the lit static state of the arch
    stops being stable (onset: it must snap) and that of the opposite arch (return: beyond
    both, it flaps). Each point is one Newton solve of a minimally augmented system, with
    its error (Newton and mesh). Writes boundary.csv (one row per point), summary.csv,
    config.yaml and meta.json; prints the directory on stdout and how far each curve got,
    and why it stopped, on stderr.
    """
    from rodsim.api import boundary as api_boundary
    from rodsim.api.boundaries import boundary_options, parse_along
    from rodsim.runs.config_rules import ConfigError

    cfg, stem = load(config, with_accuracy(list(overrides), accuracy))
    rtol = float(cfg["time"]["accuracy"]) or rtol  # as rodsim.boundary takes it
    names = [c.strip() for c in curves.split(",") if c.strip()]
    options = dict(sign=1 if sign == "+" else -1, curves=names)
    out = outdir or Path("outputs") / f"{stem}-boundary"
    try:
        key, values = parse_along(along)
    except ConfigError as err:
        fail(err.problems)
    out = run_target(out, cfg, force, boundary_options(key, values, rtol=rtol, **options))
    t0 = time.perf_counter()
    with computing(out, "boundary"):
        found = api_boundary(
            cfg, along=along, rtol=rtol, max_intensity=max_intensity, output=out, force=force,
            progress=lambda text: note(f"boundary: {text} ({time.perf_counter() - t0:.1f} s)"),
            **options,
        )  # fmt: skip
    click.echo(str(out))
    s = found.summary
    note(f"boundary along {s['along']}: {s['curves']}; {time.perf_counter() - t0:.2f} s")
    note(f"status {found.status}" + (f": {found.message}" if found.message else ""))
    sys.exit(0 if found.ok else 1)
