"""Exits on a signal, shared by the entry point (:mod:`rodsim.cli.entry`) and the command
group (:mod:`rodsim.cli.main`); no click here, so that the entry point loads it at once."""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["Terminated", "interrupted", "interruption_in"]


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


def interruption_in(exc: BaseException) -> int | None:
    """The exit code of a signal that ``exc`` stands for, or None.  A Ctrl-C that lands while
    a C extension initialises (numpy, pandas, numba) comes out as the ``ImportError`` or
    ``SystemError`` it caused; the interruption is in its chain of causes."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, KeyboardInterrupt):
            return int(getattr(exc, "exit_code", 130))
        exc = exc.__cause__ or exc.__context__
    return None
