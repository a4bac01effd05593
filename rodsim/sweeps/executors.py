"""Parameter sweeps: run keys and execution (the expressions: :mod:`rodsim.sweeps.grid`).

Each run has a *key*: the first 16 hex digits of the SHA-256 of its canonical resolved config
(sorted JSON) and :data:`MODEL_VERSION`.  A run's outputs live in ``<out>/runs/<key>/``; a
finished run is recognised by its ``meta.json`` and skipped by a later sweep.

Local execution runs each simulation in its own process (at most ``workers`` at a time, BLAS
threads pinned to 1; the steady rings of one branch share one, :func:`jobs`), so a run that
raises, diverges, or whose process is killed outright costs only that run: it is recorded
with a status and the others finish.  The processes are forked
from a worker server that has rodsim imported and its kernels loaded (:mod:`rodsim.sweeps.worker`),
so each starts in milliseconds.  A worker dies with the sweep (``PR_SET_PDEATHSIG`` on Linux,
and a watchdog elsewhere), ignores the terminal's Ctrl-C (the sweep stops it), and leaves no
half-written run when it is stopped.

State files (``failed.json``) are written atomically; one that cannot be read (a full disk
left it empty) counts as "not run", with a warning.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import multiprocessing as mp
import multiprocessing.connection
import multiprocessing.forkserver
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rodsim.bifurcation.steady_ring import branch_key
from rodsim.files.jobs import run_and_write, steady_runs_and_write
from rodsim.files.markers import read_json, run_marker
from rodsim.files.outputs import missing_files
from rodsim.files.writing import pid_alive, write_file_atomically
from rodsim.runs.config import config_key
from rodsim.runs.config_rules import MODEL_VERSION
from rodsim.sweeps.grid import SweepError

__all__ = [
    "MODEL_VERSION",
    "Task",
    "jobs",
    "run_key",
    "execute",
]


def run_key(cfg: dict) -> str:
    """Stable key of a resolved config, the model version and a table program's content
    (:func:`rodsim.runs.config.config_key`)."""
    return config_key(cfg)


@dataclass
class Task:
    run_id: int
    key: str
    cfg: dict
    params: dict


def _record_failure(outdir: str, exc: BaseException) -> None:
    """Write ``failed.json`` for a run that raised (atomically: a full disk leaves none)."""
    text = json.dumps(
        {
            "status": "error",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
        }
    )
    Path(outdir).mkdir(parents=True, exist_ok=True)
    write_file_atomically(Path(outdir) / "failed.json", lambda p: p.write_text(text))


_STOPPED = []
"""Set in a worker when the sweep stops it (SIGTERM): what it raises then is no failure."""


def _stop(signum, _frame):  # pragma: no cover - runs in a child process
    _STOPPED.append(signum)
    sys.exit(128 + signum)  # unwind: temporary files are removed, nothing is recorded


def _attempt(cfg: dict, outdir: str) -> bool:
    """Run ``cfg`` into ``outdir``; on an exception record it and return False."""
    try:
        run_and_write(Path(outdir), cfg)
    except Exception as exc:  # the run's own failure, recorded for the parent
        _failed(exc, [outdir])
        return False
    return True


def _failed(exc: BaseException, outdirs: list[str]) -> None:
    """Record a failure in each of ``outdirs`` (or exit, if the sweep is stopping us)."""
    if _STOPPED:  # stopped inside compiled code, which turns the exit into an error
        raise SystemExit(128 + _STOPPED[0]) from None
    for outdir in outdirs:
        try:
            _record_failure(outdir, exc)
        except OSError:
            pass  # cannot even write the record (full disk): the parent reports "no output"


def _attempt_branch(cfgs: list[dict], outdirs: list[str]) -> bool:
    """Solve steady rings of one branch together (:func:`rodsim.steady.solve_branch`) and
    write each run; on an exception record it in every run and return False."""
    try:
        steady_runs_and_write([Path(o) for o in outdirs], cfgs)
    except Exception as exc:
        _failed(exc, outdirs)
        return False
    return True


def _attempt_job(job: list[tuple[dict, str]]) -> bool:
    if len(job) == 1:
        return _attempt(*job[0])
    return _attempt_branch([c for c, _ in job], [o for _, o in job])


def jobs(tasks: list[Task]) -> list[list[Task]]:
    """Tasks grouped into jobs, each run by one process: the steady rings of one branch
    together (:func:`rodsim.steady.branch_key`), every other run alone."""
    out: list[list[Task]] = []
    groups: dict[str, list[Task]] = {}
    for t in tasks:
        key = branch_key(t.cfg)
        if key is None:
            out.append([t])
            continue
        if key not in groups:
            groups[key] = []
            out.append(groups[key])
        groups[key].append(t)
    return out


def _die_with_parent(sweep: int) -> None:  # pragma: no cover - runs in a child process
    """Make this worker die when the sweep process does (even by SIGKILL).

    The worker's parent is the worker server, which exits when the sweep does: the kernel
    kills the worker then (``PR_SET_PDEATHSIG``).  A watchdog thread also checks the sweep
    itself, wherever the death signal is not available.
    """
    parent = os.getppid()
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        while pid_alive(sweep) and os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()
    if not pid_alive(sweep) or os.getppid() != parent:  # gone before the watch was armed
        os._exit(1)


def _child(job: list[tuple[dict, str]], parent: int) -> None:  # pragma: no cover - child
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the sweep handles Ctrl-C and stops us
    signal.signal(signal.SIGTERM, _stop)
    if not _attempt_job(job):
        raise SystemExit(1)


def preloads(tasks: list[Task]) -> list[str]:
    """What the worker server loads for ``tasks`` beyond :mod:`rodsim.sweeps.worker`, so that each
    run's process does not import it again: a steady ring's branch table and the wave's
    LAPACK calls (pandas, scipy.linalg: 0.7 s together); a static beam's exact elastica
    (scipy.special: 0.3 s)."""
    out = []
    if any(branch_key(t.cfg) is not None for t in tasks):
        out += ["pandas", "scipy.linalg"]
    if any(t.cfg.get("scene") == "clamped" and t.cfg["time"]["t_end"] == 0 for t in tasks):
        out.append("scipy.special")
    return out


def _context(extra: list[str] | None = None):
    """A worker server with rodsim preloaded (forkserver; with ``extra``, :func:`preloads`),
    or plain spawned processes where the platform has none.  The server is the process's: a
    later sweep in it reuses it as it is."""
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        # the CLI too: a child re-imports the main script (the rodsim command), which imports it
        ctx.set_forkserver_preload(["rodsim.sweeps.worker", "rodsim.cli.main", *(extra or [])])
        return ctx
    return mp.get_context("spawn")


def execute(
    tasks: list[Task],
    out: Path,
    workers: int = 2,
    on_done: Callable[[Task, str, str], None] | None = None,
    poll: float = 0.5,
) -> dict[int, tuple[str, str]]:
    """Run tasks in separate processes, at most ``workers`` at a time.

    Returns ``{run_id: (status, error)}`` with status ``ok``, ``failed`` (the run ended with a
    non-ok status), ``error`` (it raised) or ``killed`` (its process died, e.g. SIGKILL).
    ``KeyboardInterrupt`` terminates the running children and propagates.
    """
    pending = jobs(tasks)
    ctx = _context(preloads(tasks))
    running: dict[int, tuple[list[Task], Any]] = {}
    results: dict[int, tuple[str, str]] = {}

    def report(task: Task, status: str, error: str) -> None:
        results[task.run_id] = (status, error)
        if on_done is not None:
            on_done(task, status, error)

    def fill() -> None:
        """Start jobs until ``workers`` run (before any bookkeeping: a worker never waits
        for the sweep's own work, such as its first table, which imports pandas)."""
        while pending and len(running) < max(1, workers):
            job = pending.pop(0)
            dirs = [out / "runs" / t.key for t in job]
            for rundir in dirs:
                (rundir / "failed.json").unlink(missing_ok=True)
            work = [(t.cfg, str(d)) for t, d in zip(job, dirs, strict=True)]
            p, why = _start_worker(ctx, work)
            if p is None:
                for task in job:
                    report(task, "error", why)
                continue
            running[job[0].run_id] = (job, p)

    try:
        _start_server(ctx)
        while pending or running:
            fill()
            if not running:
                continue
            # wake as soon as a worker exits (its sentinel), or every ``poll`` seconds
            mp.connection.wait([p.sentinel for _, p in running.values()], timeout=poll)
            done = [running.pop(rid) for rid, (_, p) in list(running.items()) if not p.is_alive()]
            for _, p in done:
                p.join()
            fill()
            for job, p in done:
                for task in job:
                    report(task, *_status_of(out / "runs" / task.key, p.exitcode))
    except BaseException:
        for _, p in running.values():
            p.terminate()
        for _, p in running.values():
            p.join(timeout=5)
        raise
    return results


START_TRIES = 5
"""Attempts to start a worker; between them a worker server that died is started anew."""


def _start_server(ctx) -> None:
    """Start the worker server (forkserver) with Ctrl-C ignored, so that the server, which
    inherits the ignored disposition (Python installs its KeyboardInterrupt handler only over
    the default one) and ignores SIGINT anyway once its modules are loaded, never dies of a
    Ctrl-C while it loads them; the sweep handles Ctrl-C again once the server is spawned
    (a few milliseconds: the spawn does not wait for the modules)."""
    if ctx.get_start_method() != "forkserver":
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        mp.forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def _main_left_out() -> Iterator[None]:
    """Start a worker without the caller's script: multiprocessing runs the ``__main__``
    module again in each child it starts by spawn or forkserver (which is why scripts need an
    ``if __name__ == "__main__":`` guard), but a worker needs nothing of it (its tasks are
    plain configs).  While a worker starts, ``__main__`` shows no ``__file__`` or
    ``__spec__``, as an interactive session's does, so the child runs no script: a
    script that calls :func:`rodsim.sweep` needs no guard."""
    main = sys.modules.get("__main__")
    saved = {a: getattr(main, a) for a in ("__file__", "__spec__") if hasattr(main, a)}
    try:
        for a in saved:
            if a == "__file__":
                delattr(main, a)
            else:
                setattr(main, a, None)
        yield
    finally:
        for a, v in saved.items():
            setattr(main, a, v)


def _start_worker(ctx, work: list[tuple[dict, str]]):
    """``(process, "")``, or ``(None, why)`` when no worker could be started: the worker
    server died (killed, say, by an out-of-memory killer) and could not be started again."""
    why = ""
    for attempt in range(START_TRIES):
        p = ctx.Process(target=_child, args=(work, os.getpid()), daemon=True)
        try:
            with _main_left_out():
                p.start()
            return p, ""
        except (EOFError, OSError) as exc:  # the server died: it is started anew on retry
            why = f"no worker could be started ({type(exc).__name__}: {exc})"
            time.sleep(0.1 * (attempt + 1))
            _start_server(ctx)
    return None, why


def _status_of(rundir: Path, exitcode: int | None) -> tuple[str, str]:

    meta = read_json(rundir / "meta.json")
    if meta is not None:
        st = meta.get("status", "ok")
        return ("ok", "") if st == "ok" else ("failed", f"run status {st}")
    failed = read_json(rundir / "failed.json")
    if failed is not None:
        return "error", str(failed.get("error", ""))
    if exitcode is not None and exitcode < 0:
        return "killed", f"worker process killed by signal {-exitcode}"
    if exitcode == 255:  # what a process started by a worker server that died reports
        return "killed", "worker lost: its worker server died (killed?); a rerun redoes it"
    return "error", f"worker exited with code {exitcode} and no output"


def cached_status(rundir: Path, key: str | None = None) -> tuple[str, str] | None:
    """Status of a previous attempt of this run.

    None if it was never attempted (or killed mid-run); ``("unreadable", why)`` if its state
    file exists but cannot be read, ``("stale", why)`` if what is there is not this run's
    complete result (another config's run, or one with files missing): treat both as not run,
    and say so.  ``key``: the run's key (:func:`run_key`), checked against the run's marker.
    """

    present = [n for n in ("meta.json", "failed.json") if (rundir / n).exists()]
    if not present:
        return None
    if all(read_json(rundir / n) is None for n in present):
        return "unreadable", f"{rundir / present[0]} is empty or corrupt; the run is redone"
    meta = read_json(rundir / "meta.json")
    if meta is not None:
        why = _not_this_run(rundir, meta, run_marker(rundir) or {}, key)
        if why:
            return "stale", f"{rundir}: {why}; the run is redone"
    return _status_of(rundir, 0)


def _not_this_run(rundir: Path, meta: dict, marker: dict, key: str | None) -> str | None:
    """Why a finished run directory is not the result of the run ``key`` (None if it is)."""
    stored = marker.get("config_key", meta.get("config_key"))
    if key is not None and stored is not None and stored != key:
        return f"holds the run of another config (key {stored})"

    missing = missing_files(rundir, meta)
    return f"{', '.join(missing[:3])} missing" if missing else None


def _dask_task(job: list[tuple[dict, str]]) -> int:  # pragma: no cover - on a Dask worker
    _attempt_job(job)
    return len(job)


DASK_CONNECT_TIMEOUT = 10.0
"""Seconds to wait for a Dask scheduler before giving up with a clear error."""


def connect_dask(scheduler: str | None, workers: int = 2):
    """A Dask client (and the ``LocalCluster`` it started, or None) for
    :func:`execute_dask`; :class:`SweepError` if ``dask.distributed`` is missing, or
    ``scheduler`` is not an address or answers not as a Dask scheduler within
    :data:`DASK_CONNECT_TIMEOUT` seconds (whatever listens there, even an HTTP server)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - optional extra
        raise SweepError(
            "--executor dask needs dask.distributed: pip install 'rodsim[dask]'"
        ) from exc
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=max(1, workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        )
        return Client(cluster), cluster
    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT)
        except BaseException as exc:  # reported below, in the sweep's own thread
            box["error"] = exc

    thread = threading.Thread(target=connect, daemon=True)
    thread.start()
    thread.join(DASK_CONNECT_TIMEOUT + 2.0)  # Client's own timeout does not cover a handshake
    if "client" in box:
        return box["client"], None
    exc = box.get("error")
    if isinstance(exc, ValueError):
        raise SweepError(f"--scheduler {scheduler}: not a scheduler address ({exc})")
    why = f"{type(exc).__name__}: {exc}" if exc is not None else "no answer"
    raise SweepError(
        f"--scheduler {scheduler}: cannot reach a Dask scheduler there within "
        f"{DASK_CONNECT_TIMEOUT:g} s ({why})"
    )


def execute_dask(
    tasks: list[Task],
    out: Path,
    client: Any,
    cluster: Any = None,
    on_done: Callable[[Task, str, str], None] | None = None,
) -> dict[int, tuple[str, str]]:
    """Run tasks on a Dask distributed cluster (``dask[distributed]``, optional extra),
    through ``client`` (:func:`connect_dask`), which is closed at the end, with ``cluster``.

    Workers write into ``out/runs/<key>`` (the sweep directory must be on a file system they
    share).  A worker lost mid-run is reported as ``killed``.
    """
    from dask.distributed import as_completed

    results: dict[int, tuple[str, str]] = {}
    try:
        futs = {
            client.submit(
                _dask_task,
                [(t.cfg, str(out / "runs" / t.key)) for t in job],
                key=f"rodsim-{job[0].key}",
                pure=False,
                retries=0,
            ): job
            for job in jobs(tasks)
        }
        for fut in as_completed(futs):
            job = futs[fut]
            try:
                fut.result()
                lost = None
            except Exception as exc:  # KilledWorker and friends
                lost = ("killed", f"{type(exc).__name__}: {exc}")
            for t in job:
                status = lost or _status_of(out / "runs" / t.key, 0)
                results[t.run_id] = status
                if on_done is not None:
                    on_done(t, *status)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results
