"""``rodsim onset``: the clamped beam's flapping onset in ``Lambda``
(:mod:`rodsim.runs.snap_onset`)."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import click

from rodsim.cli.common import (
    EXIT_CODES_HELP,
    OVERRIDES_HELP,
    accuracy_option,
    check_interrupt,
    computing,
    fail,
    force_option,
    load,
    note,
    output_option,
    run_target,
    with_accuracy,
)

CONTEXT = {"help_option_names": ["-h", "--help"]}


@click.command(context_settings=CONTEXT, epilog=f"{OVERRIDES_HELP}\n\n{EXIT_CODES_HELP}")
@click.argument("config", metavar="CONFIG")
@click.argument("overrides", nargs=-1, metavar="[KEY=VALUE]...")
@click.option(
    "--sign",
    type=click.Choice(["+", "-"]),
    default="+",
    show_default=True,
    help="Sign of Lambda: + a contracting lit face, - an expanding one.",
)
@click.option(
    "--max",
    "max_intensity",
    type=float,
    default=20.0,
    show_default=True,
    help="Largest |Lambda| searched (1/L).",
)
@click.option(
    "--tol",
    type=float,
    default=1e-3,
    show_default=True,
    help="Half-width of the final bracket (1/L): the onset's stated error.",
)
@click.option(
    "--scan",
    type=int,
    default=8,
    show_default=True,
    help="Probes of the first scan, uniform up to --max.",
)
@output_option("Output directory (default: outputs/<config stem>-onset), as for run.")
@force_option()
@accuracy_option("onset")
def onset(config, overrides, sign, max_intensity, tol, scan, outdir, force, accuracy) -> None:
    """Find the |Lambda| at which the static beam of CONFIG starts to snap.

    Each probe is a run of CONFIG at one Lambda (stopped once converged). A scan up to --max
    finds the lowest Lambda that snaps, and bisection narrows the bracket below it to --tol.
    Writes onset.csv (the probes), summary.csv (onset_intensity, onset_error, the bracket),
    config.yaml and meta.json, prints the directory on stdout and the onset on stderr.
    """
    from rodsim.api import onset as api_onset
    from rodsim.api.onsets import check_onset
    from rodsim.runs.config_rules import ConfigError

    cfg, stem = load(config, with_accuracy(list(overrides), accuracy))
    try:
        check_onset(cfg, 1 if sign == "+" else -1, max_intensity, tol, scan)
    except ConfigError as err:
        fail(err.problems)
    options = {"sign": sign, "max": max_intensity, "tol": tol, "scan": scan}
    out = run_target(outdir or Path("outputs") / f"{stem}-onset", cfg, force, options)
    t0 = time.perf_counter()
    with computing(out, "onset"):
        found = api_onset(
            cfg,
            sign=1 if sign == "+" else -1,
            max_intensity=max_intensity,
            tol=tol,
            scan=scan,
            output=out,
            force=force,
            progress=_said,
        )
    click.echo(str(out))
    note(_describe(found, time.perf_counter() - t0))
    sys.exit(0 if found.ok else 1)


def _said(row: dict) -> None:
    """One line per probe on stderr, as the search goes (and a stop, once a signal asked)."""
    check_interrupt()
    what = "snaps" if row["snaps"] is True else ("static" if row["snaps"] is False else "?")
    note(
        f"probe Lambda L = {row['intensity']:.6g}: {what} ({row['regime']}, "
        f"{_plural(int(row['n_snaps']), 'snap')})"
    )


def _describe(found, wall: float) -> str:
    """The stderr line of an onset (a :class:`rodsim.Run`)."""
    n = len(found.tables["onset"])
    lam, err = found.headline["onset_intensity"], found.errors["onset_intensity"]
    if not found.ok:
        return (
            f"onset: status {found.status}: {found.message} ({_plural(n, 'probe')}, {wall:.2f} s)"
        )
    if math.isnan(lam):
        return f"onset: {found.message} ({_plural(n, 'probe')}, {wall:.2f} s)"
    # below and above in |Lambda|: for a negative Lambda, static nearer zero
    side = (
        "static for smaller |Lambda|, snaps for larger" if lam < 0 else "static below, snaps above"
    )
    return f"onset: Lambda L = {lam:.6g} +- {err:.2g} ({side}; {_plural(n, 'probe')}, {wall:.2f} s)"


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"
