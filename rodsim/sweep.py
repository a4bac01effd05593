"""Parameter sweeps: expression parsing (no ``eval``), expansion, run keys, execution.

* ``KEY=a,b,c`` -- a list of YAML scalars;
* ``KEY=range(start,stop,step)`` -- like Python's range, floats allowed, ``stop`` excluded;
* ``KEY=linspace(a,b,n)`` -- ``n`` evenly spaced values, both ends included.

The Cartesian product of all axes is expanded in a stable order (first axis slowest); keys
named with ``zip`` are zipped together (equal lengths) and count as one axis.

Each run has a *key*: the first 16 hex digits of the SHA-256 of its canonical resolved config
(sorted JSON) and :data:`MODEL_VERSION`.  A run's outputs live in ``<out>/runs/<key>/``; a
finished run is recognised by its ``meta.json`` and skipped by a later sweep.

Local execution runs each simulation in its own process (at most ``workers`` at a time, BLAS
threads pinned to 1), so a run that raises, diverges, or whose process is killed outright costs
only that run: it is recorded with a status and the others finish.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import multiprocessing as mp
import os
import re
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "MODEL_VERSION",
    "SweepError",
    "Task",
    "expand",
    "parse_axis",
    "run_key",
    "execute",
]

MODEL_VERSION = "rodsim-model-2"  # bumped: ring contact, error estimates, statuses
"""Bumped whenever a change alters results; part of every run key."""

_RANGE = re.compile(r"^\s*(range|linspace)\s*\((.*)\)\s*$")


class SweepError(ValueError):
    """A malformed sweep expression or option (message names the key)."""


def _number(key: str, text: str) -> float:
    try:
        v = float(text.strip())
    except ValueError:
        raise SweepError(f"{key}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise SweepError(f"{key}: {text.strip()!r} must be finite")
    return v


def parse_axis(item: str) -> tuple[str, list[Any]]:
    """Parse ``KEY=EXPR`` into ``(key, values)``; raises :class:`SweepError`."""
    if "=" not in item:
        raise SweepError(f"{item}: a sweep axis must look like KEY=a,b,c or KEY=range(...)")
    key, expr = (s.strip() for s in item.split("=", 1))
    if not key:
        raise SweepError(f"{item}: missing key")
    m = _RANGE.match(expr)
    if m:
        kind, args = m.group(1), [a for a in m.group(2).split(",")]
        if kind == "range":
            if len(args) not in (2, 3):
                raise SweepError(f"{key}: range takes (start, stop[, step]), got {expr!r}")
            start, stop = _number(key, args[0]), _number(key, args[1])
            step = _number(key, args[2]) if len(args) == 3 else 1.0
            if step == 0:
                raise SweepError(f"{key}: range step must not be 0")
            n = max(0, math.ceil((stop - start) / step - 1e-12))
            vals = [start + i * step for i in range(n)]
            if all(float(v).is_integer() for v in [start, step]):
                vals = [int(round(v)) for v in vals]
        else:
            if len(args) != 3:
                raise SweepError(f"{key}: linspace takes (start, stop, n), got {expr!r}")
            a, b, n = _number(key, args[0]), _number(key, args[1]), _number(key, args[2])
            if n < 1 or not float(n).is_integer():
                raise SweepError(f"{key}: linspace n must be a positive integer, got {args[2]!r}")
            n = int(n)
            vals = [a + (b - a) * i / (n - 1) for i in range(n)] if n > 1 else [a]
        if not vals:
            raise SweepError(f"{key}: {expr!r} expands to no values")
        return key, vals
    if "(" in expr or ")" in expr:
        raise SweepError(f"{key}: cannot parse {expr!r} (use a,b,c, range(...) or linspace(...))")
    parts = [p.strip() for p in expr.split(",")]
    if any(p == "" for p in parts):
        raise SweepError(f"{key}: empty value in {expr!r}")
    vals = []
    for p in parts:
        try:
            vals.append(yaml.safe_load(p))
        except yaml.YAMLError:
            vals.append(p)
    return key, vals


def expand(axes: list[str], zip_keys: list[str] | None = None) -> tuple[list[str], list[dict]]:
    """Expand axes into a stable list of override dicts; returns ``(keys, points)``."""
    parsed = [parse_axis(a) for a in axes]
    keys = [k for k, _ in parsed]
    if len(set(keys)) != len(keys):
        raise SweepError(
            "a key is swept twice: " + ", ".join(sorted(k for k in keys if keys.count(k) > 1))
        )
    values = dict(parsed)
    zip_keys = zip_keys or []
    for k in zip_keys:
        if k not in values:
            raise SweepError(f"--zip {k}: not a swept key")
    groups: list[list[str]] = []
    if zip_keys:
        lens = {len(values[k]) for k in zip_keys}
        if len(lens) != 1:
            raise SweepError(
                "--zip keys must have equal lengths: "
                + ", ".join(f"{k}={len(values[k])}" for k in zip_keys)
            )
    placed_zip = False
    for k in keys:
        if k in zip_keys:
            if not placed_zip:
                groups.append(list(zip_keys))
                placed_zip = True
        else:
            groups.append([k])
    choices = []
    for g in groups:
        choices.append(
            [dict(zip(g, row, strict=True)) for row in zip(*(values[k] for k in g), strict=True)]
        )
    points = []
    for combo in itertools.product(*choices):
        d: dict = {}
        for part in combo:
            d.update(part)
        points.append(d)
    return keys, points


def run_key(cfg: dict) -> str:
    """Stable key of a resolved config and the model version."""
    text = json.dumps({"model": MODEL_VERSION, "config": cfg}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class Task:
    run_id: int
    key: str
    cfg: dict
    params: dict


def _child(cfg: dict, outdir: str) -> None:  # pragma: no cover - runs in a child process
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    from rodsim.outputs import write_run

    try:
        write_run(Path(outdir), cfg)
    except BaseException as exc:  # record the failure for the parent
        Path(outdir).mkdir(parents=True, exist_ok=True)
        (Path(outdir) / "failed.json").write_text(
            json.dumps(
                {
                    "status": "error",
                    "error": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc(),
                }
            )
        )
        raise SystemExit(1) from None


def execute(
    tasks: list[Task],
    out: Path,
    workers: int = 2,
    on_done: Callable[[Task, str, str], None] | None = None,
    poll: float = 0.05,
) -> dict[int, tuple[str, str]]:
    """Run tasks in separate processes, at most ``workers`` at a time.

    Returns ``{run_id: (status, error)}`` with status ``ok``, ``failed`` (the run ended with a
    non-ok status), ``error`` (it raised) or ``killed`` (its process died, e.g. SIGKILL).
    ``KeyboardInterrupt`` terminates the running children and propagates.
    """
    ctx = mp.get_context("spawn")
    pending = list(tasks)
    running: dict[int, tuple[Task, Any]] = {}
    results: dict[int, tuple[str, str]] = {}
    try:
        while pending or running:
            while pending and len(running) < max(1, workers):
                task = pending.pop(0)
                rundir = out / "runs" / task.key
                (rundir / "failed.json").unlink(missing_ok=True)
                p = ctx.Process(target=_child, args=(task.cfg, str(rundir)), daemon=True)
                p.start()
                running[task.run_id] = (task, p)
            done = [rid for rid, (_, p) in running.items() if not p.is_alive()]
            if not done:
                time.sleep(poll)
                continue
            for rid in done:
                task, p = running.pop(rid)
                p.join()
                status, error = _status_of(out / "runs" / task.key, p.exitcode)
                results[rid] = (status, error)
                if on_done is not None:
                    on_done(task, status, error)
    except BaseException:
        for _, p in running.values():
            p.terminate()
        for _, p in running.values():
            p.join(timeout=5)
        raise
    return results


def _status_of(rundir: Path, exitcode: int | None) -> tuple[str, str]:
    meta = rundir / "meta.json"
    failed = rundir / "failed.json"
    if meta.exists():
        st = json.loads(meta.read_text()).get("status", "ok")
        return ("ok", "") if st == "ok" else ("failed", f"run status {st}")
    if failed.exists():
        return "error", json.loads(failed.read_text()).get("error", "")
    if exitcode is not None and exitcode < 0:
        return "killed", f"worker process killed by signal {-exitcode}"
    return "error", f"worker exited with code {exitcode} and no output"


def cached_status(rundir: Path) -> tuple[str, str] | None:
    """Status of a previous attempt of this run (None if never attempted)."""
    if (rundir / "meta.json").exists() or (rundir / "failed.json").exists():
        return _status_of(rundir, 0)
    return None  # never attempted, or killed / interrupted mid-run: run it


def _dask_task(cfg: dict, outdir: str) -> str:  # pragma: no cover - runs on a Dask worker
    try:
        from rodsim.outputs import write_run

        write_run(Path(outdir), cfg)
    except Exception as exc:
        Path(outdir).mkdir(parents=True, exist_ok=True)
        (Path(outdir) / "failed.json").write_text(
            json.dumps({"status": "error", "error": f"{type(exc).__name__}: {exc}"})
        )
    return outdir


def execute_dask(
    tasks: list[Task],
    out: Path,
    scheduler: str | None = None,
    workers: int = 2,
    on_done: Callable[[Task, str, str], None] | None = None,
) -> dict[int, tuple[str, str]]:
    """Run tasks on a Dask distributed cluster (``dask[distributed]``, optional extra).

    ``scheduler`` is the address of a running scheduler; None starts a ``LocalCluster`` of
    ``workers`` single-threaded worker processes.  Workers write into ``out/runs/<key>`` (the
    sweep directory must be on a file system they share).  A worker lost mid-run is reported
    as ``killed``.
    """
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # pragma: no cover - optional extra
        raise SweepError(
            "--executor dask needs dask.distributed: pip install 'rodsim[dask]'"
        ) from exc
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=max(1, workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        )
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout=30)
    results: dict[int, tuple[str, str]] = {}
    try:
        futs = {
            client.submit(
                _dask_task,
                t.cfg,
                str(out / "runs" / t.key),
                key=f"rodsim-{t.key}",
                pure=False,
                retries=0,
            ): t
            for t in tasks
        }
        for fut in as_completed(futs):
            t = futs[fut]
            try:
                fut.result()
                status = _status_of(out / "runs" / t.key, 0)
            except Exception as exc:  # KilledWorker and friends
                status = ("killed", f"{type(exc).__name__}: {exc}")
            results[t.run_id] = status
            if on_done is not None:
                on_done(t, *status)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results
