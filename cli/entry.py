"""The ``rodsim`` console entry point: the command line (:mod:`rodsim.cli.main`), with Ctrl-C
at any moment, even while the modules load, an interruption (exit 130, no traceback).

A command that has ended exits without Python's teardown of every module and object it
loaded (15 to 20 ms once numpy is loaded: a tenth of what ``rodsim run`` costs beyond its
compute, ``docs/bench/startup.csv``), see :func:`exit_now`.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import os
import signal
import sys
import threading

from rodsim.cli.signals import Terminated, interrupted, interruption_in


def _terminate(signum, _frame):
    raise Terminated(signum)


def _done() -> None:
    """The command has ended: a signal from now on changes nothing (it would otherwise make
    Python die of it, with no exit code of ours, while it shuts down)."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)


def _watched() -> bool:
    """Whether a profiler, a tracer or a :mod:`sys.monitoring` tool watches this process."""
    if sys.getprofile() is not None or sys.gettrace() is not None:
        return True
    monitoring = getattr(sys, "monitoring", None)  # Python 3.12 on
    return monitoring is not None and any(monitoring.get_tool(i) for i in range(6))


def exit_now(code: object) -> None:
    """Exit with ``code`` at once: the ``atexit`` functions run, stdout and stderr are
    flushed, then :func:`os._exit` skips the interpreter's teardown (the files of a run are
    written, fsynced and closed by then, :func:`rodsim.files.writing.write_atomically`).

    Returns without exiting, for the ordinary exit, where a teardown could matter: a thread
    other than this one runs, :mod:`multiprocessing` is loaded (a sweep: its workers and
    their finalizers), a profiler or a tracer watches (cProfile, coverage: they write when
    the interpreter ends), ``code`` is not an exit status, or a flush fails (stdout closed
    by ``| head``: Python's own exit reports that).
    """
    if code is None:
        code = 0
    run_exitfuncs = getattr(atexit, "_run_exitfuncs", None)
    if (
        not isinstance(code, int)
        or isinstance(code, bool)
        or not 0 <= code <= 255
        or run_exitfuncs is None
        or threading.active_count() > 1
        or "multiprocessing" in sys.modules
        or _watched()
    ):
        return
    run_exitfuncs()
    try:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
    except (OSError, ValueError):
        return
    os._exit(code)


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
    except OSError as exc:  # stdout or stderr full, or gone: say so, not a traceback
        _done()
        if exc.errno not in (errno.ENOSPC, errno.EIO, errno.EDQUOT):  # a closed pipe: as before
            raise
        with contextlib.suppress(OSError, ValueError):
            sys.stderr.write(
                f"error: cannot write the command's output ({exc.strerror}); the files it "
                "wrote are complete\n"
            )
        os._exit(1)
    except SystemExit as exc:
        _done()
        exit_now(exc.code)
        raise
    _done()
    exit_now(0)
