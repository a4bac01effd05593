"""Helpers shared by the commands: errors, config loading, signals, exit codes."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import NoReturn

import click

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
EXIT_CODES_HELP = (
    "Exit codes: 0 all ok; 1 finished, but a run's status is not ok or it failed (its outputs "
    "are kept); 2 bad config, override, option or output path (nothing is computed or "
    "written); 130 interrupted (Ctrl-C); 143 terminated (SIGTERM)."
)
OVERRIDES_HELP = (
    "KEY=VALUE overrides set dotted keys of the config (rodsim schema lists them), e.g. "
    "light.intensity=-6 or light.theta_I=pi/3; a mapping is merged into its section: "
    "'light={theta_I: 0.5, intensity: 8}'."
)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM, carrying the exit code (128 + signal number)."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.exit_code = 128 + int(signum)


def fail(lines: list[str] | str, code: int = EXIT_USAGE) -> NoReturn:
    """Print ``error: ...`` lines on stderr and exit (2 by default)."""
    for line in [lines] if isinstance(lines, str) else lines:
        click.echo(f"error: {line}", err=True)
    sys.exit(code)


def note(text: str) -> None:
    click.echo(text, err=True)


def load(config: str, overrides: list[str]) -> tuple[dict, str]:
    """Resolved config from a file or ``-`` (stdin), and a name for default outputs."""
    from rodsim.api import configure
    from rodsim.runs.config import parse_config_bytes, read_bounded, resolve
    from rodsim.runs.config_rules import ConfigError

    try:
        if config == "-":
            raw = parse_config_bytes(read_bounded(sys.stdin.buffer, "<stdin>"), "<stdin>")
            return resolve(raw, overrides, "<stdin>", Path.cwd()), "stdin"
        return configure(Path(config), overrides), Path(config).stem
    except ConfigError as err:
        fail(err.problems)


RECEIVED: list[int] = []
"""Signals received inside :func:`signals_as_interrupts` (compiled code turns the exception
its handler raises into an error of its own: this says what it really was)."""


def check_interrupt(*_args) -> None:
    """Raise the interruption a signal asked for, if its own exception was lost: a handler
    that runs inside a finalizer or a callback of compiled code has its exception ignored or
    turned into another one.  Cheap: the time loop calls it at every step."""
    if RECEIVED:
        raise Interrupted(RECEIVED[-1])


def interrupted_by() -> Interrupted | None:
    """The interruption behind an error raised inside compiled code, if there was one."""
    return Interrupted(RECEIVED[-1]) if RECEIVED else None


@contextlib.contextmanager
def signals_as_interrupts() -> Iterator[None]:
    """Turn SIGTERM (and SIGHUP) into :class:`Interrupted`, like Ctrl-C, inside the block."""

    def handler(signum, _frame):
        if RECEIVED:  # a second signal: the user insists, stop now (temporaries of a dead
            os.write(2, b"interrupted\n")  # process are removed by the next write)
            os._exit(128 + int(signum))
        RECEIVED.append(signum)
        raise Interrupted(signum)

    names = ("SIGINT", "SIGTERM", "SIGHUP")
    sigs = [getattr(signal, n) for n in names if hasattr(signal, n)]
    old = {s: signal.signal(s, handler) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def exit_code_of(exc: KeyboardInterrupt) -> int:
    return getattr(exc, "exit_code", 130)


def note_kernels() -> None:
    """A word on stderr when the compiled kernels are not built ahead of time for this source
    (:mod:`rodsim.kernels.aot`): a run on the compiled backend then waits for numba's JIT."""
    from rodsim.kernels import aot, backend

    try:
        backend.choose()  # a bad $RODSIM_BACKEND is bad input, as a bad $RODSIM_KERNELS
    except ValueError as exc:
        fail(str(exc))
    if os.environ.get(backend.ENV) == "numpy":
        return
    try:
        if aot.choice() == "jit":
            return
        built = aot.load()
    except (ValueError, RuntimeError) as exc:  # a bad $RODSIM_KERNELS, or aot not built
        fail(str(exc))
    if built is None:
        note(
            "the compiled kernels are not built for this source: numba compiles them on first "
            "use (once, about a minute); `python -m rodsim.kernels.build` builds them ahead of time"
        )


@contextlib.contextmanager
def computing(out: Path, what: str, before_exit=None) -> Iterator[None]:
    """A command's computation, which writes ``out`` only once it has succeeded: signals
    are interruptions (:func:`signals_as_interrupts`); an interruption, even one raised
    inside compiled code, says "nothing written" and exits with its code; invalid input
    exits 2 with its problems; a write error or any other failure exits 1 with the reason,
    never a traceback.  ``before_exit``: called first (to close a progress bar)."""
    from rodsim.files.markers import OutputError
    from rodsim.runs.config_rules import ConfigError

    def leave() -> None:
        if before_exit is not None:
            before_exit()

    note_kernels()
    try:
        with signals_as_interrupts():
            yield
    except KeyboardInterrupt as exc:
        leave()
        note(f"interrupted: nothing written to {out}")
        sys.exit(exit_code_of(exc))
    except ConfigError as err:
        leave()
        fail(err.problems)
    except OutputError as err:  # the target refused, as at the start (another run wrote
        leave()  # there meanwhile: refused as if it had come second)
        fail(str(err))
    except OSError as exc:
        leave()
        fail(f"cannot write {out}: {getattr(exc, 'strerror', None) or exc}", code=1)
    except Exception as exc:  # a failed computation writes nothing and says why
        leave()
        stop = interrupted_by()
        if stop is not None:  # a signal that arrived inside compiled code
            note(f"interrupted: nothing written to {out}")
            sys.exit(stop.exit_code)
        fail(f"{what} failed: {type(exc).__name__}: {exc}", code=1)


def progress_bar(total: float, desc: str, fmt: str | None = None):
    """A tqdm bar on stderr when it is a terminal, else None.

    A terminal may report a size of 0 x 0 (some pseudo-terminals), in which tqdm draws
    nothing: 80 x 24 is assumed then.
    """
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    try:
        cols, rows = os.get_terminal_size(sys.stderr.fileno())
    except OSError:
        cols, rows = 80, 24
    return tqdm(
        total=total,
        file=sys.stderr,
        desc=desc,
        bar_format=fmt,
        ncols=cols or 80,
        nrows=rows or 24,
    )


def output_option(help_text: str):
    """The ``-o/--output DIR`` option of the commands that write a directory."""
    return click.option(
        "-o",
        "--output",
        "outdir",
        type=click.Path(path_type=Path),
        default=None,
        help=help_text,
    )


def accuracy_option(what: str = "headline"):
    """The ``--accuracy REL`` option: the config key ``time.accuracy``
    (:mod:`rodsim.runs.accuracy_plan`)."""
    return click.option(
        "--accuracy",
        type=float,
        default=None,
        metavar="REL",
        help=f"The relative error of the {what} asked for (time.accuracy): rodsim chooses "
        "rod.nodes, the integrator and its step or tolerance to reach it, says what it chose, "
        "and is ok only within it.",
    )


def with_accuracy(overrides: list[str], accuracy: float | None) -> list[str]:
    """``overrides`` with ``time.accuracy`` set by ``--accuracy``, if given."""
    return [*overrides, f"time.accuracy={accuracy!r}"] if accuracy is not None else overrides


def force_option():
    """The ``--force`` option of the commands that write a run directory."""
    return click.option(
        "--force",
        is_flag=True,
        help="Recompute, and replace an earlier run in the output directory even if it was "
        "made from another config.",
    )


def run_target(path: Path, cfg: dict, force: bool, options: dict | None = None) -> Path:
    """The checked output directory of a run (exit 2 if it may not be written).  A run of the
    same config already there is not computed again: its path is printed, and the command
    exits with its status (0 ok, 1 otherwise), unless ``force``."""
    from rodsim.files.markers import OutputError
    from rodsim.files.outputs import check_run_dir

    try:
        target = check_run_dir(path, cfg, force, options)
    except OutputError as err:
        fail(str(err))
    if target.previous == "same" and not force:
        click.echo(str(target.path))
        note(
            f"{target.path}: already computed from this config (status {target.status}); "
            "--force computes it again"
        )
        sys.exit(EXIT_OK if target.status == "ok" else EXIT_FAILED)
    if target.previous == "stale":
        note(f"note: {target.path}: recomputed ({target.note})")
    elif target.previous == "other":
        note(f"note: {target.path}: replacing a run of another config ({target.note})")
    return target.path
