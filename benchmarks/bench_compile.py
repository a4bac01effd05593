"""Benchmark: what the compiled kernels cost to get on a fresh clone, against what the rest of
its set-up costs; measured in one run:

* ``pip install -e '.[test]'`` into a new virtual environment (what ``make`` does first; the
  wheels come from pip's cache or index, as on the machine that runs this), then the kernels
  built ahead of time in it (numba's first use in that environment);
* the kernels built ahead of time into an empty directory (``python -m rodsim.kernels.build``,
  three modules, two at a time: what ``make kernels`` does today);
* numba's JIT compiling every kernel a run uses into an empty cache (the short runs of
  :func:`rodsim.sweeps.warmup.warm`: what ``make install`` did before);
* a new process running those short runs with the kernels built, and with numba's JIT
  loading its cache.

Writes ``docs/bench/compile.csv``.  Usage: python benchmarks/bench_compile.py [--no-pip]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

from common import ROOT, timed, write

WARM = (
    "import warnings; warnings.simplefilter('ignore'); "
    "from rodsim.sweeps.warmup import warm; warm()"
)


def run(env: dict) -> None:
    subprocess.run([sys.executable, "-c", WARM], cwd=ROOT, env=env, check=True, capture_output=True)


def pip_install(tmp: str) -> str:
    """A new virtual environment with rodsim installed as ``make`` does; its python."""
    venv = os.path.join(tmp, "venv")
    subprocess.run([sys.executable, "-m", "venv", venv], check=True, capture_output=True)
    python = os.path.join(venv, "bin", "python")
    pip = [python, "-m", "pip", "install", "--quiet"]
    subprocess.run([*pip, "-e", ".[test]"], cwd=ROOT, check=True, capture_output=True)
    return python


def build(python: str, env: dict) -> None:
    cmd = [python, "-m", "rodsim.kernels.build", "--quiet"]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True)


def main() -> None:
    rows = []

    def row(figure: str, seconds: float, repeats: int) -> None:
        rows.append({"figure": figure, "seconds": seconds, "repeats": repeats})

    if "--no-pip" not in sys.argv:
        with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory() as kdir:
            t, python = timed(lambda: pip_install(tmp), 1)
            row("pip install -e '.[test]' into a new virtual environment", t, 1)
            env = {**os.environ, "RODSIM_KERNEL_DIR": kdir}
            t, _ = timed(lambda: build(python, env), 1)
            row("build the kernels ahead of time in that new environment (numba's first use)", t, 1)
    with tempfile.TemporaryDirectory() as kdir:
        env = {**os.environ, "RODSIM_KERNEL_DIR": kdir, "RODSIM_KERNELS": "aot"}
        t, _ = timed(lambda: build(sys.executable, env), 1)
        row("build the kernels ahead of time (empty directory, 2 processes)", t, 1)
        t, _ = timed(lambda: run(env), 3)
        row("the short runs in a new process, kernels built ahead of time", t, 3)
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "RODSIM_KERNELS": "jit"}
        t, _ = timed(lambda: run(env), 1)
        row("numba's JIT: compile every kernel a run uses (new process, empty cache)", t, 1)
        t, _ = timed(lambda: run(env), 3)
        row("the short runs in a new process, numba's JIT loading its cache", t, 3)
    t, _ = timed(lambda: run({**os.environ, "RODSIM_BACKEND": "numpy"}), 3)
    row("the short runs in a new process on the numpy backend", t, 3)
    for r in rows:
        print(f"{r['figure']:72s} {r['seconds']:7.2f} s")
    write("compile", rows)


if __name__ == "__main__":
    main()
