"""``rodsim`` command line: a thin click layer over the library (config, outputs, sweep)."""

from __future__ import annotations

import os

# one BLAS thread per process: the numerics are O(N) and call overhead bound, and a second
# thread only competes with the other worker (must be set before numpy is imported)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import click  # noqa: E402

import rodsim  # noqa: E402
from rodsim.cli.common import (  # noqa: E402
    EXIT_CODES_HELP,
    OVERRIDES_HELP,
    accuracy_option,
    check_interrupt,
    computing,
    exit_code_of,
    fail,
    force_option,
    load,
    note,
    output_option,
    progress_bar,
    run_target,
    with_accuracy,
)
from rodsim.cli.signals import interrupted, interruption_in  # noqa: E402

CONTEXT = {"help_option_names": ["-h", "--help"]}


class _Main(click.Group):
    """The command group; Ctrl-C or SIGTERM at any point (loading the config or the modules,
    before a command handles signals itself) exits 130 / 143 with a word, not click's
    "Aborted!" and exit 1."""

    def make_context(self, *args, **kwargs) -> click.Context:
        """Parsing the command line: Ctrl-C here too is an interruption."""
        try:
            return super().make_context(*args, **kwargs)
        except KeyboardInterrupt as exc:
            interrupted(exit_code_of(exc))

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            interrupted(exit_code_of(exc))
        except (ImportError, SystemError) as exc:  # Ctrl-C inside a C extension's import
            code = interruption_in(exc)
            if code is None:
                raise
            interrupted(code)


@click.group(cls=_Main, context_settings=CONTEXT)
@click.version_option(rodsim.__version__, "-V", "--version", prog_name="rodsim")
def main() -> None:
    """Discrete elastic rod simulations of light-driven strips.

    Start with `rodsim init beam` (or `ring`) to write an example config, then
    `rodsim run beam.yaml`.  `rodsim COMMAND -h` explains each command.
    """


def _describe(cfg: dict, summary: dict, wall: float) -> str:
    """A one-line human summary of a run (stderr): status, regime, and each headline with
    its error in its units (:func:`rodsim.stepping.accuracy.format_headline`)."""
    from rodsim.core.conventions import dimensionless
    from rodsim.stepping.accuracy import format_headline, length_unit

    scene = "ring" if cfg["scene"] == "ring" else "clamped beam"
    parts = [f"{scene}: status {summary.get('status')}"]
    regime = summary.get("regime")
    if regime not in (None, "-"):
        parts.append(f"regime {regime}")
    unit = length_unit(cfg["rod"]["length"])
    headline = format_headline(summary, cfg["scene"], unit)
    if headline:
        parts.append(headline)
    if unit != "L":  # lengths in rod.length's unit: the numbers the physics depends on
        parts.append(
            f"rod.length = {cfg['rod']['length']:g} len ("
            + ", ".join(f"{k} = {v:.6g}" for k, v in dimensionless(cfg).items())
            + ")"
        )
    parts.append(f"{wall:.2f} s")
    return ", ".join(parts)


def _progress_bar(cfg: dict):
    """A bar of the run's progress when stderr is a terminal (None otherwise), and the
    callback the run calls as it advances, which also stops it once a signal asked to
    (:func:`check_interrupt`)."""
    if float(cfg["time"]["t_end"]) <= 0:
        return None, check_interrupt
    fmt = "{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]"
    bar = progress_bar(1.0, cfg["scene"], fmt)
    if bar is None:
        return None, check_interrupt

    def progress(fraction: float) -> None:
        check_interrupt()
        bar.update(max(0.0, min(fraction, 1.0) - bar.n))

    return bar, progress


@main.command(context_settings=CONTEXT, epilog=f"{OVERRIDES_HELP}\n\n{EXIT_CODES_HELP}")
@click.argument("config", metavar="CONFIG")
@click.argument("overrides", nargs=-1, metavar="[KEY=VALUE]...")
@output_option(
    "Output directory (default: outputs/<config stem>). It must be new, empty or an earlier "
    "rodsim run: of the same config, it is already computed; of another config, it is "
    "replaced (atomically) only with --force."
)
@force_option()
@accuracy_option()
def run(
    config: str, overrides: tuple[str, ...], outdir: Path | None, force: bool, accuracy
) -> None:
    """Run one simulation from CONFIG (a YAML file, or - for stdin).

    Writes summary.csv, timeseries.csv, events.csv, shapes.csv, config.yaml and meta.json
    into the output directory, prints its path on stdout and a one-line summary on stderr.
    """
    from rodsim.api import run as api_run

    cfg, stem = load(config, with_accuracy(list(overrides), accuracy))
    out = run_target(outdir or Path("outputs") / stem, cfg, force)
    bar, progress = _progress_bar(cfg)
    t0 = time.perf_counter()
    close = bar.close if bar is not None else None
    with computing(out, "run", before_exit=close):
        result = api_run(cfg, output=out, force=force, progress=progress)
    if close is not None:
        close()
    click.echo(str(out))
    summary = result.summary_dict()
    note(_describe(cfg, summary, time.perf_counter() - t0))
    if summary.get("accuracy_plan"):
        rounds = int(summary.get("accuracy_rounds", 1))
        note(
            f"time.accuracy {cfg['time']['accuracy']:g}: chose {summary['accuracy_plan']} "
            f"({rounds} round{'' if rounds == 1 else 's'}; meta.json says more)"
        )
    why = _why(summary, result.ok)
    if why:
        note(why)
    sys.exit(0 if result.ok else 1)


NO_HEADLINE_REGIMES = ("other", "tumbling", "not-steady", "no-wave", "unstable-wave", "-")
"""Regimes of an ``ok`` run that carry no headline value: the reason is always shown."""


def _why(summary: dict, ok: bool) -> str | None:
    """The line that says why a run is not ok, or why an ok run has no headline value
    (:func:`rodsim.stepping.accuracy.status_note`, shared with the sweep's lines)."""
    from rodsim.stepping.accuracy import status_note

    return status_note(summary, ok)


def _width() -> int:
    """The terminal's width, within 80 to 120 columns (100 when it is not a terminal)."""
    import shutil

    return min(max(shutil.get_terminal_size((100, 24)).columns, 80), 120)


@main.command(context_settings=CONTEXT)
@click.argument("filter_", metavar="[FILTER]", required=False)
@click.option("--json", "as_json", is_flag=True, help="Print the JSON Schema (draft 2020-12).")
@click.option(
    "--markdown",
    is_flag=True,
    help="Print markdown tables; without FILTER, the whole of docs/config.md.",
)
def schema(filter_: str | None, as_json: bool, markdown: bool) -> None:
    """Print every config key: its type, default, unit, the values it accepts and its meaning.

    FILTER shows only some keys: a section (light), a dotted key (light.theta_I), or a word
    found in the keys' names (theta) or, failing that, in their descriptions (rk23).
    docs/config.md holds the same table (rodsim schema --markdown > docs/config.md).
    """
    from rodsim.runs.schema_table import config_reference, schema_json, schema_markdown, schema_text

    if as_json and markdown:
        fail("schema: give --json or --markdown, not both")
    try:
        if as_json:
            text = json.dumps(schema_json(filter_), indent=2) + "\n"
        elif markdown:
            text = schema_markdown(filter_) if filter_ is not None else config_reference()
        else:
            text = schema_text(filter_, width=_width())
    except ValueError as exc:
        fail(f"{exc}; rodsim schema lists every key")
    click.echo(text, nl=False)


@main.command(context_settings=CONTEXT, epilog=OVERRIDES_HELP)
@click.argument("config", metavar="CONFIG")
@click.argument("overrides", nargs=-1, metavar="[KEY=VALUE]...")
@click.option(
    "--all", "all_", is_flag=True, help="Print every key, those the run does not read included."
)
def show(config: str, overrides: tuple[str, ...], all_: bool) -> None:
    """Print the resolved config (defaults filled in, overrides applied) as YAML.

    Only the keys the run reads are printed: not the section of the other scene (a ring's
    config has no clamped section) nor that of the other drive (light or prescribed).  The
    output is a config: rodsim run of it runs the same.
    """
    from rodsim.runs.config import config_yaml

    cfg, _ = load(config, list(overrides))
    click.echo(config_yaml(cfg, all=all_), nl=False)


@main.command(context_settings=CONTEXT)
@click.argument("name", required=False)
@click.option(
    "-o",
    "--output",
    "out",
    default=None,
    metavar="FILE",
    help="File to write (default: NAME.yaml here; - for stdout). Never overwritten.",
)
@click.option("--list", "list_", is_flag=True, help="List the examples and what they run.")
def init(name: str | None, out: str | None, list_: bool) -> None:
    """Write an example config to start from: `rodsim init beam` or `rodsim init ring`.

    NAME is beam (the flapping beam), ring (the rolling ring) or any example listed by
    --list.  Then: rodsim run NAME.yaml.
    """
    from rodsim.runs.example_configs import example_text, examples_text, write_example

    if list_ or name is None:
        click.echo(examples_text(width=_width()), nl=False)
        return
    try:
        if out == "-":
            click.echo(example_text(name), nl=False)
            return
        target = write_example(name, out)
    except ValueError as exc:
        fail(f"init {exc}; rodsim init --list shows them")
    except FileExistsError as exc:
        fail(f"{exc} (give -o NEW.yaml)")
    except OSError as exc:
        fail(f"{out or name + '.yaml'}: cannot write ({exc.strerror or exc})")
    click.echo(str(target))


def _register() -> None:
    from rodsim.cli import boundary, cycle, onset, plotting, sweeping

    main.add_command(sweeping.sweep)
    main.add_command(onset.onset)
    main.add_command(boundary.boundary)
    main.add_command(cycle.cycle)
    main.add_command(plotting.plot)
    main.add_command(plotting.figure)


_register()

if __name__ == "__main__":  # pragma: no cover
    main()
