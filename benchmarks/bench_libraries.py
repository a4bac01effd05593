"""Benchmark: what rodsim writes itself where a library exists, against that library.

One row a piece, ours and the library's measured in one run (medians of repeats; a fresh
process for an import):

* the shortest float-to-text kernel (:mod:`rodsim.kernels.float_text`, by
  :mod:`rodsim.files.table_text`) against Python's ``repr`` (:meth:`rodsim.core.table.Table.to_csv`)
  on a table of the default run's size, 50,000 doubles;
* the CSV writer without pandas (:mod:`rodsim.core.table`) against pandas: its import;
* Brent's method (:mod:`rodsim.core.roots`) against ``scipy.optimize``: its import;
* the commit reader (:func:`rodsim.core.provenance.git_commit`) against ``git rev-parse HEAD``;
* the version reader (:func:`rodsim.core.provenance.version_of`) against
  :mod:`importlib.metadata` in a fresh process, for numpy, scipy and pandas;
* the quick exit (:func:`rodsim.cli.entry.exit_now`) against the interpreter's teardown once a
  run's modules are loaded;
* the process pool (:mod:`rodsim.sweeps.executors`) against
  :class:`concurrent.futures.ProcessPoolExecutor`: the runs lost when one worker is killed;
* the strict YAML loader (:mod:`rodsim.core.safeyaml`) against ``yaml.safe_load``: of five
  mistakes a config can hold, how many each refuses.

``saved_ms`` is what ours saves a command (for the pool and the loader, what ``value`` counts
instead).  The rule (docs/architecture.md): where the library costs a command less than
:data:`FELT_MS`, rodsim uses the library.  Writes ``docs/bench/libraries.csv``.
Usage: python benchmarks/bench_libraries.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import yaml
from common import ROOT, timed, write

FELT_MS = 10.0
"""Below this a command's cost is noise a user never feels (the default run's command is
about 650 ms, its start-up beyond the compute about 250 ms: docs/bench/startup.csv)."""

MISTAKES = {
    "a key twice": "time:\n  dt: 0.1\n  dt: 0.2\n",
    "a sexagesimal number (YAML 1.1: 1:30 is 90)": "time:\n  t_end: 1:30\n",
    "two merge keys": "a: &a {x: 1}\nb: &b {y: 2}\nc:\n  <<: *a\n  <<: *b\n",
    "a tab in the indentation": "time:\n\tdt: 0.1\n",
    "a document twice": "time: {dt: 0.1}\n---\ntime: {dt: 0.2}\n",
}


def _python(code: str, env: dict | None = None) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True,
                   env=env)  # fmt: skip
    return time.perf_counter() - t0


def _fresh(code: str, base: str, reps: int) -> float:
    """Median extra seconds of ``code`` over ``base`` in fresh processes, in alternation."""
    a, b = [], []
    for _ in range(reps):
        a.append(_python(code))
        b.append(_python(base))
    return statistics.median(a) - statistics.median(b)


def float_text(reps: int) -> dict:
    from rodsim.core.table import Table
    from rodsim.files import table_text

    rng = np.random.default_rng(1)
    cols = [f"c{i}" for i in range(5)]
    table = Table(cols, {c: rng.standard_normal(10_000) for c in cols})
    ours, text = timed(lambda: table_text.to_csv(table), reps)
    lib, ref = timed(table.to_csv, reps)
    assert text == ref
    return _row("the shortest float-to-text kernel", "Python's repr, by Table.to_csv",
                ours, lib, "a run's tables: 50,000 doubles")  # fmt: skip


def imports(reps: int) -> list[dict]:
    rows = []
    for piece, library, module in (
        ("the CSV writer without pandas (core/table.py)", "pandas", "pandas"),
        ("Brent's method (core/roots.py)", "scipy.optimize", "scipy.optimize"),
    ):
        extra = _fresh(f"import numpy, {module}", "import numpy", reps)
        rows.append(_row(piece, f"import {library}", 0.0, extra, "its import, in a fresh process"))
    return rows


def commit(reps: int) -> dict:
    from rodsim.core import provenance

    ours, sha = timed(lambda: (provenance.git_commit.cache_clear(), provenance.git_commit())[1],
                      reps)  # fmt: skip
    lib, out = timed(
        lambda: subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                               text=True).stdout.strip(), reps)  # fmt: skip
    assert sha == out, (sha, out)
    return _row("the commit reader (core/provenance.py)", "git rev-parse HEAD", ours, lib,
                "once per process")  # fmt: skip


def versions(reps: int) -> dict:
    names = "('numpy', 'scipy', 'pandas')"
    ours = _fresh(f"from rodsim.core import provenance as p; [p.version_of(n) for n in {names}]",
                  "import os, re, importlib.util", reps)  # fmt: skip
    lib = _fresh(f"import importlib.metadata as m; [m.version(n) for n in {names}]",
                 "import os, re, importlib.util", reps)  # fmt: skip
    return _row("the version reader (core/provenance.py)", "importlib.metadata", ours, lib,
                "numpy, scipy, pandas, in a fresh process")  # fmt: skip


def quick_exit(reps: int) -> dict:
    load = (
        "import rodsim.api, rodsim.cli.main, numpy, yaml; "
        "rodsim.api.configure('configs/default.yaml')"
    )
    ours = _fresh(load + "; import os; os._exit(0)", "import os; os._exit(0)", reps)
    lib = _fresh(load, "import os; os._exit(0)", reps)
    return _row("the quick exit (cli/entry.py)", "the interpreter's teardown", ours, lib,
                "after a run's modules are loaded")  # fmt: skip


def _sleep(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def pool_loss() -> list[dict]:
    """Runs lost of 8 when one worker of 2 is killed: ours loses that run (its own process);
    concurrent.futures breaks the pool and every pending run with it."""
    with ProcessPoolExecutor(2) as ex:
        futures = [ex.submit(_sleep, 0.3) for _ in range(8)]
        time.sleep(0.1)
        os.kill(next(iter(ex._processes)), signal.SIGKILL)
        lost = 0
        for f in futures:
            try:
                f.result()
            except BrokenProcessPool:
                lost += 1
    return [{"piece": "the process pool (sweeps/executors.py)",
             "library": "concurrent.futures.ProcessPoolExecutor",
             "measure": "runs lost of 8 when one worker is killed", "ours": 1.0,
             "library_value": float(lost), "saved_ms": float("nan")}]  # fmt: skip


def yaml_mistakes() -> dict:
    from rodsim.core import safeyaml

    ours = lib = 0
    for text in MISTAKES.values():
        try:
            safeyaml.load(text)
        except Exception:  # noqa: BLE001 - any refusal counts
            ours += 1
        try:
            yaml.safe_load(text)
        except yaml.YAMLError:
            lib += 1
    return {"piece": "the strict YAML loader (core/safeyaml.py)", "library": "yaml.safe_load",
            "measure": f"of {len(MISTAKES)} config mistakes, those refused", "ours": float(ours),
            "library_value": float(lib), "saved_ms": float("nan")}  # fmt: skip


def _row(piece: str, library: str, ours: float, lib: float, measure: str) -> dict:
    return {"piece": piece, "library": library, "measure": f"ms, {measure}",
            "ours": 1e3 * ours, "library_value": 1e3 * lib,
            "saved_ms": 1e3 * (lib - ours)}  # fmt: skip


def verdict(row: dict) -> str:
    """``keep ours`` where ours saves a command :data:`FELT_MS` or more, loses fewer runs or
    refuses more mistakes; else ``use the library``."""
    if row["measure"].startswith("ms"):
        return "keep ours" if row["saved_ms"] >= FELT_MS else "use the library"
    better = row["ours"] < row["library_value"] if "lost" in row["measure"] else (
        row["ours"] > row["library_value"])  # fmt: skip
    return "keep ours" if better else "use the library"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    reps = 3 if ap.parse_args().quick else 9
    rows = [float_text(reps), *imports(reps), commit(reps), versions(reps), quick_exit(reps)]
    rows += [*pool_loss(), yaml_mistakes()]
    for r in rows:
        r["verdict"] = verdict(r)
    write("libraries", rows)


if __name__ == "__main__":
    main()
