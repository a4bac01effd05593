"""The ``rodsim`` console entry point: the command line (:mod:`rodsim.cli.main`), with Ctrl-C
at any moment, even while the modules load, an interruption (exit 130, no traceback)."""

from __future__ import annotations

import os
import signal
import sys


def interrupted(code: int = 130) -> None:
    """Say so and exit with ``code`` now.  ``os._exit``: by the time an interruption reaches
    here every ``finally`` has run, and Python's own exit would turn a ``KeyboardInterrupt``
    raised inside a C extension's code into death by SIGINT (exit -2) whatever we return."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    try:
        os.write(2, b"interrupted\n")
    except OSError:
        pass
    os._exit(code)


class Terminated(KeyboardInterrupt):
    """SIGTERM (or SIGHUP) before a command handles signals itself: exit 128 + signum."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.exit_code = 128 + int(signum)


def _terminate(signum, _frame):
    raise Terminated(signum)


def _done() -> None:
    """The command has ended: a signal from now on changes nothing (it would otherwise make
    Python die of it, with no exit code of ours, while it shuts down)."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)


def main() -> None:
    for name in ("SIGTERM", "SIGHUP"):  # from the first instruction on, as Ctrl-C is
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), _terminate)
    try:
        from rodsim.cli.main import main as command_line

        command_line(prog_name="rodsim")
    except KeyboardInterrupt as exc:
        interrupted(getattr(exc, "exit_code", 130))
    except SystemExit:
        _done()
        raise
    _done()
