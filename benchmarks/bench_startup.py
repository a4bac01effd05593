"""Benchmark: where a `rodsim run` process spends its time before and after the compute.

Each row is the median of fresh processes (``python -c``), measured in one run:

* ``import rodsim`` (the package face: no numpy), ``import rodsim.cli.main`` (``--help``),
  ``import rodsim.api`` (what a run imports), and the heavy libraries, each alone: numpy
  (which a run imports), pandas, scipy.linalg, scipy.optimize and numba (which it no longer
  does: :mod:`rodsim.core.table`, :mod:`rodsim.core.roots`, :mod:`rodsim.kernels.aot`);
* the first ``rodsim.run`` of ``configs/default.yaml`` in a process (imports done: the kernels
  load, then the run), and a second one (the compute alone);
* the whole command, ``rodsim run configs/default.yaml -o DIR --force``;
* the whole command again through ``python -c`` (:func:`rodsim.cli.entry.main`), as it is
  and with one saving switched off, in alternation: the quick exit
  (:func:`rodsim.cli.entry.exit_now`) and the CSV kernel (:mod:`rodsim.files.table_text`);

the last two for the kernels built ahead of time (:mod:`rodsim.kernels.aot`, the default) and for
numba's JIT loading its cache (``RODSIM_KERNELS=jit``, how every run started before), in
alternation; and ``rodsim --help`` and ``rodsim show`` (which load no kernel).

The difference between the whole command and the second call is what a Makefile pipeline of
single runs pays on every target (the issue of a run's cost).  Writes
``docs/bench/startup.csv``.  Usage: python benchmarks/bench_startup.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from common import ROOT, write

IMPORTS = {
    "import rodsim (the package face)": "import rodsim",
    "import rodsim.cli.main (rodsim --help)": "import rodsim.cli.main",
    "import rodsim.api (what a run imports)": "import rodsim.api",
    "  of which numpy alone": "import numpy",
    "  pandas alone (a run no longer imports it)": "import pandas",
    "  scipy.linalg alone (a run no longer imports it)": "import scipy.linalg",
    "  scipy.optimize alone (a run no longer imports it)": "import scipy.optimize",
    "  numba alone (a run on the built kernels never imports it)": "import numba",
}

FIRST_AND_SECOND = """
import time, rodsim.api as api
cfg = api.configure("configs/default.yaml")
t0 = time.perf_counter(); api.run(cfg); t1 = time.perf_counter(); api.run(cfg)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


# the whole command with one of this stop's savings switched off, in the same process as the
# command itself (rodsim.cli.entry.main), so that each saving is measured against the others
VARIANTS = {
    "the whole command": "",
    "  with the interpreter's teardown (no quick exit)": "e.exit_now = lambda code: None",
    "  with its tables written by Python's repr (no CSV kernel)": (
        "import types, rodsim.files.table_text as tt; "
        "tt.aot = types.SimpleNamespace(load=lambda: None)"
    ),
}
VARIANT = """
import sys
import rodsim.cli.entry as e
{patch}
sys.argv = ["rodsim", "run", "configs/default.yaml", "-o", {out!r}, "--force"]
e.main()
"""

COMMANDS = {
    "rodsim --help": ["--help"],
    "rodsim show configs/default.yaml (no kernel, no run)": ["show", "configs/default.yaml"],
}


def _command(args: list[str], cwd: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "rodsim", *args], cwd=ROOT, check=True,
                   capture_output=True)  # fmt: skip
    return time.perf_counter() - t0


def _python(code: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    reps = 1 if ap.parse_args().quick else 5
    rows = []
    base = statistics.median(_python("pass") for _ in range(reps))
    rows.append({"figure": "python -c pass", "value": base, "unit": "s", "repeats": reps})
    for name, code in IMPORTS.items():
        t = statistics.median(_python(code) for _ in range(reps)) - base
        rows.append({"figure": name + " (beyond python)", "value": t, "unit": "s", "repeats": reps})
    # the kernels built ahead of time (rodsim.kernels.aot, today's default) and numba's JIT loading
    # its cache (RODSIM_KERNELS=jit, how every run started before), interleaved
    kinds = {"ahead-of-time kernels": "aot", "numba's JIT kernels, cached": "jit"}
    pairs = {k: [] for k in kinds}
    whole = {k: [] for k in kinds}
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "rodsim", "run", "configs/default.yaml", "-o", tmp + "/r",
               "--force"]  # fmt: skip
        for _ in range(reps):
            for label, value in kinds.items():
                env = {**os.environ, "RODSIM_KERNELS": value}
                out = subprocess.run(
                    [sys.executable, "-c", FIRST_AND_SECOND], cwd=ROOT, check=True,
                    capture_output=True, text=True, env=env,
                ).stdout.split()  # fmt: skip
                pairs[label].append((float(out[0]), float(out[1])))
                t0 = time.perf_counter()
                subprocess.run(cmd, cwd=ROOT, check=False, capture_output=True, env=env)
                whole[label].append(time.perf_counter() - t0)
        for label in kinds:
            first = statistics.median(p[0] for p in pairs[label])
            second = statistics.median(p[1] for p in pairs[label])
            t_whole = statistics.median(whole[label])
            rows += [
                {"figure": f"{label}: first rodsim.run in a process (kernels load, then the run)",
                 "value": first, "unit": "s", "repeats": reps},
                {"figure": f"{label}: second rodsim.run (the compute)", "value": second,
                 "unit": "s", "repeats": reps},
                {"figure": f"{label}: rodsim run configs/default.yaml (the whole command)",
                 "value": t_whole, "unit": "s", "repeats": reps},
                {"figure": f"{label}: the whole command / the compute (target 2)",
                 "value": t_whole / second, "unit": "ratio", "repeats": reps},
            ]  # fmt: skip
        times = {k: [] for k in VARIANTS}
        for _ in range(reps):
            for label, patch in VARIANTS.items():
                times[label].append(_python(VARIANT.format(patch=patch, out=tmp + "/v")))
        second = statistics.median(p[1] for p in pairs["ahead-of-time kernels"])
        for label in VARIANTS:
            t = statistics.median(times[label])
            rows += [
                {"figure": f"ahead-of-time kernels, python -c: {label.strip()}", "value": t,
                 "unit": "s", "repeats": reps},
                {"figure": f"ahead-of-time kernels, python -c: {label.strip()} / the compute",
                 "value": t / second, "unit": "ratio", "repeats": reps},
            ]  # fmt: skip
        for name, args in COMMANDS.items():
            t = statistics.median(_command(args, tmp) for _ in range(reps))
            rows.append({"figure": name, "value": t, "unit": "s", "repeats": reps})
    for r in rows:
        print(f"{r['figure']:62s} {r['value']:8.3f} {r['unit']}")
    write("startup", rows)


if __name__ == "__main__":
    main()
