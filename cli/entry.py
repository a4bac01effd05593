"""The ``rodsim`` console entry point: the command line (:mod:`rodsim.cli.main`), with Ctrl-C
at any moment, even while the modules load, an interruption (exit 130, no traceback)."""

from __future__ import annotations

import os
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


def main() -> None:
    try:
        from rodsim.cli.main import main as command_line

        command_line(prog_name="rodsim")
    except KeyboardInterrupt as exc:
        interrupted(getattr(exc, "exit_code", 130))
