"""The ``rodsim`` console entry point: the command line (:mod:`rodsim.cli.main`), with Ctrl-C
at any moment, even while the modules load, an interruption (exit 130, no traceback)."""

from __future__ import annotations

import signal

from rodsim.cli.signals import Terminated, interrupted, interruption_in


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
    except (ImportError, SystemError) as exc:  # Ctrl-C inside a C extension's import
        code = interruption_in(exc)
        if code is None:
            raise
        interrupted(code)
    except SystemExit:
        _done()
        raise
    _done()
