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
    check_interrupt,
    exit_code_of,
    fail,
    force_option,
    interrupted_by,
    load,
    note,
    output_option,
    progress_bar,
    run_target,
    signals_as_interrupts,
)
from rodsim.cli.signals import interrupted  # noqa: E402

CONTEXT = {"help_option_names": ["-h", "--help"]}


class _Main(click.Group):
    """The command group; Ctrl-C or SIGTERM at any point (loading the config or the modules,
    before a command handles signals itself) exits 130 / 143 with a word, not click's
    "Aborted!" and exit 1."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            interrupted(exit_code_of(exc))


@click.group(cls=_Main, context_settings=CONTEXT)
@click.version_option(rodsim.__version__, "-V", "--version", prog_name="rodsim")
def main() -> None:
    """Discrete elastic rod simulations of light-driven strips.

    Start with `rodsim init beam` (or `ring`) to write an example config, then
    `rodsim run beam.yaml`.  `rodsim COMMAND -h` explains each command.
    """


def _describe(cfg: dict, summary: dict, wall: float) -> str:
    """A one-line human summary of a run (stderr)."""
    scene = "ring" if cfg["scene"] == "ring" else "clamped beam"
    parts = [f"{scene}: status {summary.get('status')}"]
    regime = summary.get("regime")
    if regime not in (None, "-"):
        parts.append(f"regime {regime}")
    if cfg["scene"] == "clamped" and "n_snaps" in summary:
        parts.append(f"{summary['n_snaps']} snaps")
        for key, label in (("first_snap_time", "first snap"), ("period", "period")):
            v = summary.get(key)
            if isinstance(v, float) and v == v:
                parts.append(f"{label} {v:.5g} tau")
    elif cfg["scene"] == "ring":
        v = summary.get("steady_velocity")
        if isinstance(v, float) and v == v:
            parts.append(f"velocity {v:.5g} L/tau")
    elif "mid_height" in summary:
        parts.append(f"mid-height {summary['mid_height']:.6g} L")
    err = summary.get("headline_rel_error", summary.get("kappa_rel_error"))
    if isinstance(err, float) and err == err:
        parts.append(f"estimated error {err:.2g}")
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
def run(config: str, overrides: tuple[str, ...], outdir: Path | None, force: bool) -> None:
    """Run one simulation from CONFIG (a YAML file, or - for stdin).

    Writes summary.csv, timeseries.csv, events.csv, shapes.csv, config.yaml and meta.json
    into the output directory, prints its path on stdout and a one-line summary on stderr.
    """
    from rodsim.api import run as api_run
    from rodsim.outputs import OutputError

    cfg, stem = load(config, list(overrides))
    out = run_target(outdir or Path("outputs") / stem, cfg, force)
    bar, progress = _progress_bar(cfg)
    t0 = time.perf_counter()
    try:
        with signals_as_interrupts():
            result = api_run(cfg, output=out, force=True, progress=progress)
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.close()
        note(f"interrupted: nothing written to {out}")
        sys.exit(exit_code_of(exc))
    except (OutputError, OSError) as exc:
        fail(f"cannot write {out}: {getattr(exc, 'strerror', None) or exc}", code=1)
    except Exception as exc:  # a failed run writes nothing and says why, without a traceback
        stop = interrupted_by()
        if stop is not None:  # a signal that arrived inside compiled code
            note(f"interrupted: nothing written to {out}")
            sys.exit(stop.exit_code)
        fail(f"run failed: {type(exc).__name__}: {exc}", code=1)
    finally:
        if bar is not None:
            bar.close()
    click.echo(str(out))
    summary = result.summary.to_dict()
    note(_describe(cfg, summary, time.perf_counter() - t0))
    why = _why(summary, result.ok)
    if why:
        note(why)
    sys.exit(0 if result.ok else 1)


NO_HEADLINE_REGIMES = ("other", "tumbling", "not-steady", "no-wave", "unstable-wave", "-")
"""Regimes of an ``ok`` run that carry no headline value: the reason is always shown."""


def _why(summary: dict, ok: bool) -> str | None:
    """The line that says why a run is not ok, or why an ok run has no headline value."""
    reason = summary.get("reason")
    reason = reason if isinstance(reason, str) and reason else "(no reason given)"
    if not ok:
        return f"status {summary.get('status', '?')}: {reason}"
    regime = summary.get("regime")
    if regime in NO_HEADLINE_REGIMES:
        return f"regime {regime}: {reason}"
    return None


@main.command(context_settings=CONTEXT)
def schema() -> None:
    """Print the JSON schema of a config (every key, its type, range and default)."""
    from rodsim.config import json_schema

    click.echo(json.dumps(json_schema(), indent=2))


@main.command(context_settings=CONTEXT, epilog=OVERRIDES_HELP)
@click.argument("config", metavar="CONFIG")
@click.argument("overrides", nargs=-1, metavar="[KEY=VALUE]...")
def show(config: str, overrides: tuple[str, ...]) -> None:
    """Print the resolved config (defaults filled in, overrides applied) as YAML."""
    import yaml

    cfg, _ = load(config, list(overrides))
    click.echo(yaml.safe_dump(cfg, sort_keys=False), nl=False)


EXAMPLES = {"beam": "default", "ring": "ring_rolling"}
"""Short names of the example configs (``rodsim init beam``); any shipped stem works too."""


def _shipped_configs() -> dict[str, str]:
    from importlib.resources import files

    root = files("rodsim.configs")
    return {p.name[:-5]: p.read_text() for p in root.iterdir() if p.name.endswith(".yaml")}


@main.command(context_settings=CONTEXT)
@click.argument("name", required=False)
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="File to write (default: NAME.yaml here). Never overwritten.",
)
@click.option("--list", "list_", is_flag=True, help="List the example configs.")
def init(name: str | None, out: Path | None, list_: bool) -> None:
    """Write an example config to start from: `rodsim init beam` or `rodsim init ring`.

    NAME is beam (the flapping beam), ring (the rolling ring) or any example listed by
    --list.  Then: rodsim run NAME.yaml.
    """
    shipped = _shipped_configs()
    if list_ or name is None:
        for short, stem in EXAMPLES.items():
            click.echo(f"{short:18s} = {stem}")
        for stem in sorted(shipped):
            first = shipped[stem].splitlines()[0].lstrip("# ") if shipped[stem] else ""
            click.echo(f"{stem:18s}   {first[:70]}")
        return
    stem = EXAMPLES.get(name, name)
    if stem not in shipped:
        fail(f"init {name}: no such example (rodsim init --list shows them)")
    target = out or Path(f"{name}.yaml")
    if target.exists():
        fail(f"{target}: exists; rodsim does not overwrite it (give -o NEW.yaml)")
    try:
        with open(target, "x", encoding="utf-8") as fh:
            fh.write(shipped[stem])
    except OSError as exc:
        fail(f"{target}: cannot write ({exc.strerror})")
    click.echo(str(target))


def _register() -> None:
    from rodsim.cli import onset, plotting, sweeping

    main.add_command(sweeping.sweep)
    main.add_command(onset.onset)
    main.add_command(plotting.plot)
    main.add_command(plotting.figure)


_register()

if __name__ == "__main__":  # pragma: no cover
    main()
