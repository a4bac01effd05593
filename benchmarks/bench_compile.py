"""Benchmark: what the compiled kernels cost to get (numba's JIT), and to get again.

* the first call: a new process compiles every kernel a run uses into an empty cache
  (``NUMBA_CACHE_DIR`` set to a fresh directory), the short runs of
  :func:`rodsim.warmup.warm` included;
* a cached call: the same, in another new process, now loading the cache;
* for comparison, the same short runs on the numpy backend in a new process.

``make install`` pays the first call once.  Writes ``docs/bench/compile.csv``.
Usage: python benchmarks/bench_compile.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

from common import ROOT, timed, write

WARM = "import warnings; warnings.simplefilter('ignore'); from rodsim.warmup import warm; warm()"


def run(env: dict) -> None:
    subprocess.run([sys.executable, "-c", WARM], cwd=ROOT, env=env, check=True, capture_output=True)


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        first, _ = timed(lambda: run(env), 1)
        rows.append(
            {
                "figure": "first call: compile every kernel (new process, empty cache)",
                "seconds": first,
                "repeats": 1,
            }
        )
        cached, _ = timed(lambda: run(env), 3)
        rows.append(
            {
                "figure": "cached call (new process, kernels loaded from the cache)",
                "seconds": cached,
                "repeats": 3,
            }
        )
    numpy_env = {**os.environ, "RODSIM_BACKEND": "numpy"}
    t_np, _ = timed(lambda: run(numpy_env), 3)
    rows.append(
        {
            "figure": "the same runs on the numpy backend (new process)",
            "seconds": t_np,
            "repeats": 3,
        }
    )
    for r in rows:
        print(f"{r['figure']:64s} {r['seconds']:7.2f} s")
    write("compile", rows)


if __name__ == "__main__":
    main()
