"""The kernels compiled ahead of time (rodsim.kernels.aot): what a run loads, and that it is the
same
code as numba's JIT kernels.

``make test`` runs with the built modules; ``make test-portable`` runs this file with
``RODSIM_KERNELS=jit`` (numba's JIT for this machine's CPU), and only there the comparison of
the two builds (it needs the JIT kernels compiled, which that target does anyway).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rodsim.kernels import aot
from rodsim.kernels import signatures as kernel_signatures
from rodsim.kernels.build import _remove_stale, numba_type

ROOT = Path(__file__).resolve().parents[1]
BUILT = all(aot.module_path(g).is_file() for g in kernel_signatures.GROUPS)
needs_built = pytest.mark.skipif(not BUILT, reason="kernels not built (make kernels)")

# a short run of each scene on the compiled backend, its headline numbers printed as JSON
PROBE = """
import json, sys
from rodsim.runs.config import validate
from rodsim.runs.runner import simulate
from rodsim.kernels import backend
out = {}
for name, raw in [
    ("beam", {"rod": {"nodes": 31}, "light": {"theta_I": 0.8, "intensity": 10.0},
              "time": {"t_end": 2.0, "dt": 0.02}}),
    ("gaussian", {"rod": {"nodes": 31}, "light": {"theta_I": 0.8, "intensity": 10.0,
                  "profile": "gaussian", "width": 0.3}, "time": {"t_end": 1.0, "dt": 0.02}}),
    ("ring", {"scene": "ring", "rod": {"nodes": 31}, "light": {"theta_I": 0.3, "intensity": 1.0},
              "time": {"t_end": 1.0, "dt": 0.05}}),
]:
    raw["solver"] = {"backend": "compiled"}
    res = simulate(validate(raw))
    ts = res["timeseries"]
    out[name] = {"status": res["summary"]["status"], "last": ts.iloc[-1].astype(float).tolist(),
                 "summary": {k: v for k, v in res["summary"].items()
                             if isinstance(v, (int, float)) and not isinstance(v, bool)}}
out["numba"] = "numba" in sys.modules
out["ahead_of_time"] = bool(getattr(backend.kernels(), "ahead_of_time", False))
print(json.dumps(out))
"""


def probe(kernels: str) -> dict:
    env = {**os.environ, aot.ENV: kernels}
    env.pop("RODSIM_BACKEND", None)
    done = subprocess.run(
        [sys.executable, "-c", PROBE], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_every_entry_is_a_kernel_and_in_one_group():
    from rodsim.kernels import jit as kernels  # numba: the JIT kernels the signatures describe

    grouped = [n for names in kernel_signatures.GROUPS.values() for n in names]
    assert sorted(grouped) == sorted(kernel_signatures.ENTRIES)
    assert len(grouped) == len(set(grouped))
    for name in grouped:
        assert hasattr(kernels.__dict__[name], "py_func"), name


def test_the_notation_reads_into_numba_types():
    from numba import types

    assert numba_type("F1r") == types.Array(types.float64, 1, "C", readonly=True)
    assert numba_type("I1") == types.Array(types.int64, 1, "C")
    assert numba_type("F1a") == types.Array(types.float64, 1, "A")
    assert numba_type(("f8", "f8")) == types.UniTuple(types.float64, 2)
    assert numba_type(("i8", "b1")) == types.Tuple((types.int64, types.boolean))


def test_a_call_of_other_types_goes_to_the_jit_kernel():
    calls = []
    fast = aot.wrap(
        "positions", lambda *a: calls.append("aot"), lambda: lambda *a: calls.append("jit")
    )
    theta, ends, frozen = np.zeros(5), np.array([0.0, np.nan]), np.zeros(2, dtype=np.int64)
    fast(theta, ends, frozen, 0.1)
    fast(theta, ends, frozen, 1)  # an int where a float is declared converts exactly
    fast(np.zeros(10)[::2], ends, frozen, 0.1)  # not contiguous
    fast(theta.astype(np.float32), ends, frozen, 0.1)  # another dtype
    fast(theta, ends, frozen.astype(np.int32), 0.1)
    fast(theta, ends, frozen, True)  # a bool is not a float
    fast(theta, ends, frozen)  # too few arguments
    assert calls == ["aot", "aot"] + ["jit"] * 5


def test_a_read_only_array_only_where_declared():
    calls = []
    solve = aot.wrap(
        "newton", lambda *a: calls.append("aot"), lambda: lambda *a: calls.append("jit")
    )
    v = np.zeros(3)
    ro = v.copy()
    ro.setflags(write=False)
    rod = (ro, ro, ro, ro, v.copy())
    con = (1, 0.1, np.zeros(2))
    tol = (True, 1e-10, 1e-10, 50, 0.0, 1.0, 3)
    solve(v, v, v, rod, con, tol, 0.0, 0)
    solve(ro, v, v, rod, con, tol, 0.0, 0)  # theta read only: the kernel may write it
    assert calls == ["aot", "jit"]


def test_a_module_of_other_source_is_never_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv(aot.DIR_ENV, str(tmp_path))
    for group in kernel_signatures.GROUPS:  # modules named for another digest
        (tmp_path / f"_kernels_{group}_0123456789abcdef.so").write_bytes(b"")
    aot.load.cache_clear()
    try:
        assert aot.load() is None
    finally:
        aot.load.cache_clear()
    assert aot.digest() != "0123456789abcdef"
    assert str(aot.module_path("beam")).startswith(str(tmp_path))


def test_a_build_removes_only_its_own_stale_modules(tmp_path, monkeypatch):
    monkeypatch.setenv(aot.DIR_ENV, str(tmp_path))
    stale = tmp_path / "_kernels_beam_0123456789abcdef.so"
    mine = [stale, tmp_path / "_kernels_rod_fedcba9876543210.so"]
    theirs = [tmp_path / "notes.txt", tmp_path / "kernels_beam.so"]
    current = aot.module_path("rod")
    for path in [*mine, *theirs, current]:
        path.write_bytes(b"x")
    (tmp_path / ".building-abc").mkdir()  # what a killed build left
    (tmp_path / ".building-abc" / "part.o").write_bytes(b"x")
    _remove_stale(tmp_path)
    assert not any(p.exists() for p in mine) and not (tmp_path / ".building-abc").exists()
    assert all(p.exists() for p in theirs) and current.exists()


def test_a_bad_choice_or_a_missing_build_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setenv(aot.ENV, "fast")
    with pytest.raises(ValueError, match="RODSIM_KERNELS='fast'"):
        aot.choice()
    monkeypatch.setenv(aot.ENV, "aot")
    monkeypatch.setenv(aot.DIR_ENV, str(tmp_path))
    aot.load.cache_clear()
    try:
        with pytest.raises(RuntimeError, match="not built for this source"):
            aot.load()
    finally:
        aot.load.cache_clear()


def test_a_damaged_module_is_not_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv(aot.DIR_ENV, str(tmp_path))
    for group in kernel_signatures.GROUPS:  # the right names, truncated contents
        aot.module_path(group).write_bytes(b"\x7fELF truncated")
    aot.load.cache_clear()
    try:
        assert aot.load() is None and aot.load_module("beam") is None
    finally:
        aot.load.cache_clear()


def test_forcing_the_jit_is_honoured(monkeypatch):
    monkeypatch.setenv(aot.ENV, "jit")
    aot.load.cache_clear()
    try:
        assert aot.load() is None
    finally:
        aot.load.cache_clear()


@needs_built
def test_a_run_loads_no_numba():
    """Each scene's run (the Gaussian light's positions too) on the built kernels: numba is
    never imported, so no call fell back to the JIT."""
    got = probe("aot")
    assert got["ahead_of_time"] and not got["numba"]
    # too short to settle or to flap: the honest status of a 1-2 tau beam
    assert got["beam"]["status"] == got["gaussian"]["status"] == "incomplete"
    assert got["ring"]["status"] == "incomplete"  # too short to measure a steady velocity


@needs_built
@pytest.mark.skipif(
    os.environ.get(aot.ENV) != "jit",
    reason="make test-portable runs it (RODSIM_KERNELS=jit), where numba compiles the JIT "
    "kernels anyway",
)
def test_ahead_of_time_and_jit_kernels_agree():
    """The generic x86-64 build against numba's JIT for this CPU: the same algorithms, the
    same order of operations (no fast-math), so the runs agree to round-off; over a snap
    (the beam) an O(eps) difference may move event times by a few eps / rate."""
    a, j = probe("aot"), probe("jit")
    assert a["ahead_of_time"] and not j["ahead_of_time"] and j["numba"]
    for name in ("beam", "gaussian", "ring"):
        np.testing.assert_allclose(a[name]["last"], j[name]["last"], rtol=1e-9, atol=1e-11)
        for key, value in a[name]["summary"].items():
            np.testing.assert_allclose(value, j[name]["summary"][key], rtol=1e-9, atol=1e-11)


NO_PYCC = """
import importlib.abc, sys


class NoPycc(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "numba.pycc":
            raise ImportError("No module named 'numba.pycc' (a numba without it)")


sys.meta_path.insert(0, NoPycc())
"""


def test_a_numba_without_pycc_builds_nothing_and_says_so(tmp_path):
    """numba has deprecated pycc: where it is gone, the build fails in every group, says so
    and leaves no module; the runs then use the JIT kernels (the next test)."""
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sitecustomize.py").write_text(NO_PYCC)
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "site"), aot.DIR_ENV: str(tmp_path / "b")}
    res = subprocess.run(
        [sys.executable, "-m", "rodsim.kernels.build", "--quiet"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 1
    assert "building the kernels failed for: " in res.stderr and "numba.pycc" in res.stderr
    assert list((tmp_path / "b").glob("_kernels_*")) == []


@pytest.mark.skipif(
    os.environ.get(aot.ENV) != "jit",
    reason="make test-portable runs it (RODSIM_KERNELS=jit), where numba compiles the JIT "
    "kernels anyway",
)
def test_without_the_built_kernels_a_run_uses_the_jit_and_says_so(tmp_path):
    """No module built (a numba without pycc, no C compiler): the default choice falls back to
    the JIT kernels, with a note, and the run's answer is the built kernels' (the golden
    tables hold for both)."""
    env = {**os.environ, aot.ENV: "auto", aot.DIR_ENV: str(tmp_path / "none")}
    res = subprocess.run(
        [sys.executable, "-m", "rodsim", "run", "configs/default.yaml", "-o", str(tmp_path / "r")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "the compiled kernels are not built for this source" in res.stderr
    assert "status ok, regime periodic" in res.stderr
