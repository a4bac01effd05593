#!/usr/bin/env python3
"""A hostile-user campaign against the rodsim command line.

Every case runs in a fresh temporary directory, calls the CLI in a subprocess (timeout at
most 60 s) and checks the product's promises:

1. bad input (config, override, option, output path) -> exit 2, an ``error:`` line on stderr
   that names the key / file and the reason, no traceback, nothing created;
2. rodsim never deletes or overwrites a file it did not write (user files are checked
   byte-for-byte after every case);
3. a finished run exits 0 if its status is ok, 1 otherwise, and ``ok`` only with a headline
   (ring: a finite steady_velocity; beam: its regime);
4. every command ends within its timeout, never a MemoryError;
5. SIGINT / SIGTERM -> 130 / 143 (or 0 / 1 when it finished first), no traceback, nothing
   half-written, no leftover ``.NAME.new-*`` / ``.NAME.old-*`` temporaries.

Checks applied to every command of every case: no ``Traceback (most recent call last)`` in
stderr, no ``MemoryError``, no hang, not killed by a signal, an exit code rodsim documents.

Usage::

    python tests/hostile/campaign.py            # all cases
    python tests/hostile/campaign.py --list     # their names
    python tests/hostile/campaign.py --only sweep.range   # the cases whose name contains it

The rodsim executable is ``$RODSIM`` (default: the checkout's .venv/bin/rodsim), else
``sys.executable -m rodsim``.  Run cases are small (N = 21, short t_end).
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import hashlib
import http.server
import json
import math
import os
import random
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CONFIG_DIR = REPO / "configs"
TIMEOUT = 60.0
RUN_MARKER = ".rodsim-run"  # the run directory's marker in newer versions
RUN_FILES = (
    "summary.csv",
    "timeseries.csv",
    "events.csv",
    "shapes.csv",
    "config.yaml",
    "meta.json",
)
TRACEBACK = "Traceback (most recent call last)"
DOCUMENTED_CODES = {0, 1, 2, 130, 143}
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

# temporaries rodsim makes while writing (outputs.py): .NAME.new-*, .NAME.old-* directories,
# .rodsim-probe-* and the mkstemp names of single files (.NAME.XXXXXXXX.SUFFIX)
TEMP_PATTERNS = (
    re.compile(r"^\..+\.(new|old)-"),
    re.compile(r"^\.rodsim-probe-"),
    re.compile(r"^\..+\.[A-Za-z0-9_]{8}(\.[A-Za-z0-9]+)?$"),
)


_FORCE: list[str] | None = None


def force() -> list[str]:
    """``["--force"]`` if ``rodsim run`` has that option (replacing a run of another config
    needs it in newer versions), else ``[]``."""
    global _FORCE
    if _FORCE is None:
        p = subprocess.run(RODSIM + ["run", "-h"], capture_output=True, timeout=TIMEOUT)
        _FORCE = ["--force"] if b"--force" in p.stdout else []
    return _FORCE


def rodsim_cmd() -> list[str]:
    exe = os.environ.get("RODSIM", str(REPO / ".venv" / "bin" / "rodsim"))
    if exe and os.path.exists(exe):
        return [exe]
    return [sys.executable, "-m", "rodsim"]


RODSIM = rodsim_cmd()

# ---------------------------------------------------------------------------------------
# configs (YAML text)

BEAM = """scene: clamped
rod: {nodes: 21}
drive: light
light: {theta_I: pi/4, intensity: 10, faces: top}
time: {t_end: 3, dt: 0.02}
"""
BEAM_SHAPES = BEAM + "output: {shape_every: 0.5}\n"
# a longer beam for the signal cases (a few seconds of work)
BEAM_LONG = """scene: clamped
rod: {nodes: 31}
light: {theta_I: pi/4, intensity: 10, faces: top}
time: {t_end: 12, dt: 0.01}
output: {shape_every: 0.5}
"""
STATIC = "scene: clamped\nrod: {nodes: 21}\n"
RING = """scene: ring
rod: {nodes: 21}
drive: light
light: {theta_I: 0.2, intensity: 1, faces: outer}
time: {t_end: 10, dt: 0.05, integrator: rk23}
ring: {window: 2}
"""
RING_STEADY = """scene: ring
rod: {nodes: 21}
ring: {method: steady}
light: {theta_I: 0.3, intensity: 1}
"""
ONSET = """scene: clamped
rod: {nodes: 21}
light: {theta_I: pi/4}
time: {t_end: 10, dt: 0.02}
"""
PRESCRIBED = """scene: clamped
rod: {nodes: 21}
drive: prescribed
prescribed: {program: patch, amplitude: 1.6, rate: 0.5}
time: {t_end: 2, dt: 0.05}
"""


def parse_flow(text: str) -> dict:
    """Our base configs as nested dicts of raw YAML strings (only the simple forms above)."""
    out: dict = {}
    for line in text.strip().splitlines():
        key, _, rest = line.partition(":")
        rest = rest.strip()
        if rest.startswith("{"):
            inner = {}
            for item in rest.strip("{}").split(","):
                k, _, v = item.partition(":")
                inner[k.strip()] = v.strip()
            out[key.strip()] = inner
        else:
            out[key.strip()] = rest
    return out


def emit(cfg: dict) -> str:
    """Block YAML from nested dicts whose leaves are raw YAML text."""
    lines = []
    for sec, val in cfg.items():
        if isinstance(val, dict):
            lines.append(f"{sec}:")
            lines += [f"  {k}: {v}" for k, v in val.items()]
        else:
            lines.append(f"{sec}: {val}")
    return "\n".join(lines) + "\n"


def patched(base: str, patch: dict) -> str:
    """``base`` with ``patch`` ({"rod.nodes": "abc"} or {"rod": "5"}) applied, as YAML."""
    cfg = parse_flow(base)
    for dotted, raw in patch.items():
        if "." in dotted:
            sec, key = dotted.split(".", 1)
            if not isinstance(cfg.get(sec), dict):
                cfg[sec] = {}
            cfg[sec][key] = raw
        else:
            cfg[dotted] = raw
    return emit(cfg)


# ---------------------------------------------------------------------------------------
# the harness


class CaseFail(Exception):
    pass


def snapshot(root: Path) -> dict[str, str]:
    """relative path -> 'dir' | 'link:TARGET' | content hash, without following links."""
    snap: dict[str, str] = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = os.path.join(dirpath, name)
            rel = os.path.relpath(p, root)
            try:
                if os.path.islink(p):
                    snap[rel] = "link:" + os.readlink(p)
                elif os.path.isdir(p):
                    snap[rel] = "dir"
                elif os.path.isfile(p):
                    st = os.stat(p)
                    if st.st_size > 8_000_000:
                        snap[rel] = f"big:{st.st_size}:{st.st_mtime_ns}"
                    else:
                        with open(p, "rb") as fh:
                            snap[rel] = hashlib.sha256(fh.read()).hexdigest()
                else:
                    snap[rel] = "special"
            except OSError as exc:
                snap[rel] = f"unreadable:{exc.errno}"
    return snap


def diff(before: dict, after: dict) -> list[str]:
    out = [f"+{k}" for k in sorted(after) if k not in before]
    out += [f"-{k}" for k in sorted(before) if k not in after]
    out += [f"~{k}" for k in sorted(after) if k in before and before[k] != after[k]]
    return out


class Res:
    def __init__(self, ctx, cmd, rc, out, err, elapsed, timed_out, changes, timeout=TIMEOUT):
        self.ctx, self.cmd, self.rc, self.out, self.err = ctx, cmd, rc, out, err
        self.elapsed, self.timed_out, self.changes = elapsed, timed_out, changes
        self.timeout = timeout

    def shcmd(self) -> str:
        parts = ["rodsim" if i == 0 and c == RODSIM[0] else c for i, c in enumerate(self.cmd)]
        if RODSIM[0] == sys.executable and parts[:3] == [sys.executable, "-m", "rodsim"]:
            parts = ["rodsim"] + parts[3:]
        text = shlex.join(p if len(p) < 120 else p[:40] + f"...({len(p)} chars)" for p in parts)
        return text.replace(str(self.ctx.tmp), "$TMP")

    def tail(self, n: int = 3) -> str:
        lines = [ln for ln in self.err.splitlines() if ln.strip()]
        text = " | ".join(ln[:220] for ln in lines[-n:])
        return text.replace(str(self.ctx.tmp), "$TMP") or "(empty)"


class Ctx:
    def __init__(self, name: str, tmp: Path, rng: random.Random):
        self.name, self.tmp, self.rng = name, tmp, rng
        self.protected: dict[Path, bytes | None] = {}
        self.procs: list[subprocess.Popen] = []

    # files of "the user" (checked byte-for-byte at the end of the case)
    def write(self, rel: str | Path, data: bytes | str, protect: bool = True) -> Path:
        p = self.tmp / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data.encode() if isinstance(data, str) else data)
        if protect:
            self.protected[p] = p.read_bytes()
        return p

    def mkdir(self, rel: str | Path, protect: bool = True) -> Path:
        p = self.tmp / rel
        p.mkdir(parents=True, exist_ok=True)
        if protect:
            self.protected[p] = None
        return p

    def symlink(self, target: str, rel: str) -> Path:
        p = self.tmp / rel
        os.symlink(target, p)
        self.protected[p] = ("link", target)
        return p

    def cfg(self, text: str, name: str = "c.yaml") -> str:
        self.write(name, text)
        return name

    # commands
    def _cmd(self, args) -> list[str]:
        return RODSIM + [str(a) for a in args]

    def run(self, *args, stdin: bytes | None = None, timeout: float = TIMEOUT, cwd=None) -> Res:
        cmd = self._cmd(args)
        cwd = Path(cwd) if cwd else self.tmp
        before = snapshot(self.tmp)
        t0 = time.monotonic()
        proc = subprocess.Popen(
            cmd,
            cwd=cwd,
            stdin=subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        self.procs.append(proc)
        timed_out = False
        try:
            out, err = proc.communicate(stdin, timeout=timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            kill_group(proc)
            out, err = proc.communicate()
        except BrokenPipeError:
            out, err = proc.communicate()
        elapsed = time.monotonic() - t0
        res = Res(
            self,
            cmd,
            proc.returncode,
            out.decode(errors="replace"),
            err.decode(errors="replace"),
            elapsed,
            timed_out,
            diff(before, snapshot(self.tmp)),
            timeout,
        )
        self.common(res)
        return res

    def start(self, *args, stdin=subprocess.DEVNULL, cwd=None) -> subprocess.Popen:
        cmd = self._cmd(args)
        proc = subprocess.Popen(
            cmd,
            cwd=cwd or self.tmp,
            stdin=stdin,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        proc._cmd = cmd  # type: ignore[attr-defined]
        proc._t0 = time.monotonic()  # type: ignore[attr-defined]
        self.procs.append(proc)
        return proc

    def finish(self, proc, timeout: float = TIMEOUT, check: bool = True) -> Res:
        timed_out = False
        left = max(1.0, timeout - (time.monotonic() - proc._t0))
        try:
            out, err = proc.communicate(timeout=left)
        except subprocess.TimeoutExpired:
            timed_out = True
            kill_group(proc)
            out, err = proc.communicate()
        res = Res(
            self,
            proc._cmd,
            proc.returncode,
            out.decode(errors="replace"),
            err.decode(errors="replace"),
            time.monotonic() - proc._t0,
            timed_out,
            [],
        )
        if check:
            self.common(res)
        return res

    def fail(self, res: Res | None, why: str):
        if res is None:
            raise CaseFail(why)
        raise CaseFail(f"{why} [cmd: {res.shcmd()}; exit {res.rc}; stderr: {res.tail()}]")

    # rules 4 and 1 (traceback) for every command
    def common(self, res: Res) -> None:
        if res.timed_out:
            self.fail(res, f"did not end within its {res.timeout:.0f} s timeout (hang)")
        if TRACEBACK in res.err:
            last = [ln for ln in res.err.splitlines() if ln.strip()][-1:]
            self.fail(res, f"Python traceback on stderr ({last[0][:200] if last else ''})")
        if "MemoryError" in res.err or "MemoryError" in res.out:
            self.fail(res, "MemoryError")
        if res.rc is not None and res.rc < 0:
            self.fail(res, f"killed by signal {-res.rc}")
        if res.rc not in DOCUMENTED_CODES:
            self.fail(res, f"undocumented exit code {res.rc}")

    # rules 2 and 5 at the end of every case
    def final_checks(self) -> None:
        for p, data in self.protected.items():
            rel = p.relative_to(self.tmp)
            if isinstance(data, tuple):
                if not p.is_symlink() or os.readlink(p) != data[1]:
                    raise CaseFail(f"user symlink {rel} was removed or changed")
            elif data is None:
                if p.is_symlink() or not p.is_dir():
                    raise CaseFail(f"user directory {rel} was removed")
            else:
                try:
                    now = None if p.is_symlink() or p.is_dir() else p.read_bytes()
                except OSError:
                    now = None
                if now != data:
                    raise CaseFail(f"user file {rel} was deleted or changed")
        keep = set()
        for p in self.protected:
            keep.add(p)
            keep.update(q for q in p.parents if self.tmp in q.parents)
        for dirpath, dirnames, filenames in os.walk(self.tmp, followlinks=False):
            for name in dirnames + filenames:
                p = Path(dirpath) / name
                if p in keep:
                    continue
                if any(pat.match(name) for pat in TEMP_PATTERNS):
                    raise CaseFail(
                        f"leftover temporary {p.relative_to(self.tmp)} after the process ended"
                    )


def finish_signalled(ctx: Ctx, proc, why: str) -> Res:
    """Wait for a signalled process; failures of the common checks say which signal, when."""
    res = ctx.finish(proc, check=False)
    try:
        ctx.common(res)
    except CaseFail as exc:
        raise CaseFail(f"{why}: {exc}") from None
    return res


def kill_group(proc: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(Exception):
        proc.kill()


# ---------------------------------------------------------------------------------------
# checks


def error_lines(res: Res) -> list[str]:
    return [ln for ln in res.err.splitlines() if ln.strip().lower().startswith("error:")]


def expect_usage(
    ctx: Ctx, res: Res, names=(), reason: str | None = None, allow_changes: bool = False
) -> None:
    """Rule 1: exit 2, an ``error:`` line naming ``names`` (each a regex) and the ``reason``
    (a regex), no traceback (already checked), nothing created or changed."""
    if res.rc != 2:
        ctx.fail(res, "expected exit 2 (bad input)")
    lines = error_lines(res)
    if not lines:
        ctx.fail(res, "no line on stderr starts with 'error:'")
    text = res.err
    for name in [names] if isinstance(names, str) else names:
        if not re.search(name, text, re.I):
            ctx.fail(res, f"the error does not name {name!r}")
    if reason and not re.search(reason, text, re.I):
        ctx.fail(res, f"the error does not give the reason (/{reason}/)")
    if res.changes and not allow_changes:
        ctx.fail(res, f"bad input changed the file system: {', '.join(res.changes[:4])}")


def fnum(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def read_summary(path: Path) -> dict:
    with open(path / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if len(rows) != 1:
        raise CaseFail(f"{path.name}/summary.csv has {len(rows)} rows, expected 1")
    return rows[0]


def run_dir_problems(path: Path) -> list[str]:
    """What is missing or broken in a run directory (empty list: complete)."""
    probs = []
    if not path.is_dir():
        return [f"{path.name} is not a directory"]
    for f in RUN_FILES:
        if not (path / f).is_file():
            probs.append(f"{f} missing")
    try:
        meta = json.loads((path / "meta.json").read_text())
        if not isinstance(meta, dict) or "rodsim_run" not in meta:
            probs.append("meta.json is not a rodsim run's")
    except (OSError, ValueError):
        probs.append("meta.json unreadable")
    if (path / "summary.csv").is_file():
        try:
            read_summary(path)
        except (CaseFail, csv.Error, UnicodeDecodeError) as exc:
            probs.append(str(exc))
    return probs


def headline_problem(s: dict) -> str | None:
    """Rule 3: why an ``ok`` summary has no headline (None if it has one)."""
    scene = s.get("scene", "clamped")
    if scene == "ring":
        v = fnum(s.get("steady_velocity"))
        return None if math.isfinite(v) else "status ok but no finite steady_velocity"
    regime = (s.get("regime") or "").strip()
    if regime and regime not in ("-", "nan", "None"):
        return None
    # A static elastica (t_end 0, nothing driving the beam) has its mid_height as headline.
    # A *driven* beam (light with Lambda != 0, or a prescribed program) with no time to
    # evolve has no regime: status ok is then a headline-less ok (strictest reading).
    lit = s.get("drive", "light") == "light" and fnum(s.get("light.intensity")) not in (0.0,)
    driven = lit or s.get("drive") == "prescribed"
    if not driven and math.isfinite(fnum(s.get("mid_height"))):
        return None
    return "status ok but no regime (beam headline)"


def expect_finished(ctx: Ctx, res: Res, outdir: Path) -> dict:
    """Rule 3 for a finished run: complete directory, exit 0 iff ok, ok only with headline."""
    if res.rc not in (0, 1):
        ctx.fail(res, "expected a finished run (exit 0 or 1)")
    if res.rc == 1 and not outdir.exists():
        ctx.fail(
            res,
            "exit 1 and no run directory: the run crashed rather than finishing "
            "(expected a refusal, exit 2, or a finished run with a non-ok status)",
        )
    probs = run_dir_problems(outdir)
    if probs:
        ctx.fail(res, f"run directory incomplete: {', '.join(probs)}")
    s = read_summary(outdir)
    status = s.get("status")
    if status == "ok":
        if res.rc != 0:
            ctx.fail(res, "status ok but exit code is not 0")
        hp = headline_problem(s)
        if hp:
            ctx.fail(res, f"{hp} (regime {s.get('regime')!r}, reason {s.get('reason')!r})")
    else:
        if res.rc != 1:
            ctx.fail(res, f"status {status!r} but exit code {res.rc}, expected 1")
        if not (s.get("reason") or "").strip():
            ctx.fail(res, f"status {status!r} with an empty reason")
    if "status ok" in res.err and status != "ok":
        ctx.fail(res, "stderr says status ok, summary.csv does not")
    return s


def expect_usage_or_finished(ctx, res, outdir, names=(), reason=None):
    """For inputs whose refusal is reasonable but not promised: a named refusal (exit 2)
    or a run that finishes within the timeout and obeys rule 3."""
    if res.rc == 2:
        expect_usage(ctx, res, names, reason)
    else:
        expect_finished(ctx, res, outdir)


MAGIC = {
    ".pdf": (b"%PDF",),
    ".svg": (b"<svg", b"<?xml"),
    ".png": (b"\x89PNG",),
    ".gif": (b"GIF8",),
}


def expect_image(ctx, res, path: Path, suffix: str | None = None):
    """Exit 0 and a file whose first bytes match its suffix."""
    if res.rc != 0:
        ctx.fail(res, "expected exit 0 and a figure")
    if not path.is_file():
        ctx.fail(res, f"{path.name} was not written")
    head = path.read_bytes()[:64].lstrip()
    suffix = (suffix if suffix is not None else path.suffix).lower()
    ok = MAGIC.get(suffix, tuple(m for ms in MAGIC.values() for m in ms))
    if not any(head.startswith(m) for m in ok):
        ctx.fail(
            res,
            f"{path.name}: its bytes ({head[:8]!r}) do not match its suffix {suffix or '(none)'}",
        )


def expect_image_or_usage(ctx, res, path: Path, names=(), reason=None):
    if res.rc == 2:
        expect_usage(ctx, res, names, reason)
    else:
        expect_image(ctx, res, path)


# ---------------------------------------------------------------------------------------
# fixtures: built once, copied into each case's fresh directory

FIXTURES: dict[str, Path | str] = {}
FIXTURE_ROOT: Path | None = None


def _build_fixture(kind: str) -> Path:
    assert FIXTURE_ROOT is not None
    d = FIXTURE_ROOT / kind
    d.mkdir()
    env_cmd = None
    if kind == "beam_run":
        (d / "c.yaml").write_text(BEAM_SHAPES)
        env_cmd = ["run", "c.yaml", "-o", "out"]
    elif kind == "ring_run":
        (d / "c.yaml").write_text(RING + "output: {shape_every: 2}\n")
        env_cmd = ["run", "c.yaml", "-o", "out"]
    elif kind == "beam_sweep":
        (d / "c.yaml").write_text(BEAM.replace("t_end: 3", "t_end: 14"))  # static, periodic
        env_cmd = ["sweep", "c.yaml", "light.theta_I=pi/4", "light.intensity=6,10", "-o", "out"]
    elif kind == "static_sweep":
        (d / "c.yaml").write_text(STATIC)
        env_cmd = ["sweep", "c.yaml", "clamped.end_distance=0.9,0.95", "-o", "out"]
    assert env_cmd is not None
    p = subprocess.run(RODSIM + env_cmd, cwd=d, capture_output=True, timeout=TIMEOUT)
    if p.returncode not in (0, 1) or not (d / "out").is_dir():
        raise RuntimeError(
            f"fixture {kind}: exit {p.returncode}: {p.stderr.decode(errors='replace')[-300:]}"
        )
    return d / "out"


def fixture(ctx: Ctx, kind: str, rel: str = "fx") -> Path:
    """A copy of the fixture ``kind`` at ``ctx.tmp / rel`` (built on first use)."""
    if kind not in FIXTURES:
        try:
            FIXTURES[kind] = _build_fixture(kind)
        except Exception as exc:  # noqa: BLE001
            FIXTURES[kind] = f"{type(exc).__name__}: {exc}"
    src = FIXTURES[kind]
    if isinstance(src, str):
        raise CaseFail(f"fixture {kind} could not be built: {src}")
    dst = ctx.tmp / rel
    shutil.copytree(src, dst, symlinks=True)
    return dst


# ---------------------------------------------------------------------------------------
# the cases

CASES: list[tuple[str, object]] = []


def case(name: str):
    def deco(fn):
        CASES.append((name, fn))
        return fn

    return deco


def add(name: str, fn) -> None:
    CASES.append((name, fn))


# --- 1. wrong types and values in a config file (run; exit 2, key named, nothing written)

NUM = r"number|numeric|float|not a"
RANGE = r"must be|>=|<=|>|<|range|minimum|maximum|positive|at least|at most"
FINITE = r"finite|nan|inf"
BAD_KEYS = [
    # (case name, base, patch, key named, reason regex)
    ("rod.nodes-string", BEAM, {"rod.nodes": "abc"}, r"rod\.nodes", NUM),
    ("rod.nodes-negative", BEAM, {"rod.nodes": "-5"}, r"rod\.nodes", RANGE),
    ("rod.nodes-1e308", BEAM, {"rod.nodes": "1e308"}, r"rod\.nodes", RANGE),
    ("rod.nodes-bool", BEAM, {"rod.nodes": "true"}, r"rod\.nodes", r"bool"),
    ("rod.nodes-null", BEAM, {"rod.nodes": "null"}, r"rod\.nodes", NUM + "|null|none"),
    ("rod.nodes-nan", BEAM, {"rod.nodes": ".nan"}, r"rod\.nodes", FINITE),
    ("rod.length-pi/0", BEAM, {"rod.length": "pi/0"}, r"rod\.length", r"zero|divi|finite|not a"),
    ("rod.stiffness-mapping", BEAM, {"rod.stiffness": "{a: 1}"}, r"rod\.stiffness", NUM),
    (
        "clamped.end_distance-too-long",
        BEAM,
        {"clamped.end_distance": "1.5"},
        r"clamped\.end_distance",
        RANGE,
    ),
    # strictest reading: a number is not a boolean
    (
        "clamped.stop_when_converged-number",
        BEAM,
        {"clamped.stop_when_converged": "2"},
        r"clamped\.stop_when_converged",
        r"bool|true|false",
    ),
    ("ring.window-inf", RING, {"ring.window": ".inf"}, r"ring\.window", FINITE),
    (
        "light.theta_I-pi/0",
        BEAM,
        {"light.theta_I": "pi/0"},
        r"light\.theta_I",
        r"zero|divi|finite|not a",
    ),
    ("light.intensity-1e308", BEAM, {"light.intensity": "1e308"}, r"light\.intensity", RANGE),
    ("light.intensity-yes", BEAM, {"light.intensity": "yes"}, r"light\.intensity", r"bool"),
    ("light.faces-top-on-ring", RING, {"light.faces": "top"}, r"light\.faces", r"ring|inner"),
    # strictest reading: the light cannot switch off before it switches on
    (
        "light.t_off-before-t_on",
        BEAM,
        {"light.t_on": "2", "light.t_off": "1"},
        r"light\.t_o(n|ff)",
        r"t_on|before|after|must be|>|<",
    ),
    (
        "time.t_end-1e308-fixed-step",
        BEAM,
        {"time.t_end": "1e308"},
        r"time\.(t_end|dt)",
        r"steps|max_steps",
    ),
    ("time.dt-1e-300", BEAM, {"time.dt": "1e-300"}, r"time\.dt", r"steps|max_steps"),
    (
        # 500,000 steps x 51 nodes, a shape every step: 25 million shape rows (limit 20 M)
        "output.shape_every-25M-rows",
        BEAM,
        {"rod.nodes": "51", "time.t_end": "5000", "time.dt": "0.01", "output.shape_every": "0.01"},
        r"shape",
        r"rows|million|too many|exceed",
    ),
    # sections that are not mappings
    ("section-rod-number", BEAM, {"rod": "5"}, r"rod", r"mapping"),
    ("section-clamped-list", BEAM, {"clamped": "[1, 2]"}, r"clamped", r"mapping"),
    ("section-light-null", BEAM, {"light": "null"}, r"light", r"mapping"),
    ("section-time-bool", BEAM, {"time": "true"}, r"time", r"mapping"),
    # unknown keys
    ("unknown-section-rods", BEAM, {"rods": "{nodes: 21}"}, r"rods", r"unknown.*rod"),
    ("unknown-key-rod.node", BEAM, {"rod.node": "21"}, r"rod\.node", r"unknown.*nodes"),
]

for _name, _base, _patch, _key, _reason in BAD_KEYS:

    def _fn(ctx, base=_base, patch=_patch, key=_key, reason=_reason):
        c = ctx.cfg(patched(base, patch))
        res = ctx.run("run", c, "-o", "out")
        expect_usage(ctx, res, key, reason)

    add(f"config.{_name}", _fn)


@case("config.prescribed.file-missing")
def _(ctx):
    c = ctx.cfg(
        patched(PRESCRIBED, {"prescribed.program": "table", "prescribed.file": "missing.csv"})
    )
    expect_usage(
        ctx,
        ctx.run("run", c, "-o", "out"),
        r"missing\.csv",
        r"no such|not found|missing|does not exist|cannot",
    )


# --- 2. the YAML document itself


def _yaml_case(name, data: bytes, names, reason=None, cmd="run"):
    def fn(ctx):
        ctx.write("c.yaml", data)
        args = [cmd, "c.yaml"] + (["-o", "out"] if cmd != "show" else [])
        expect_usage(ctx, ctx.run(*args), names, reason)

    add(f"yaml.{name}", fn)


_yaml_case("duplicate-top-level-key", (BEAM + "rod: {nodes: 31}\n").encode(), r"rod", r"duplicate")
_yaml_case(
    "duplicate-nested-key",
    b"scene: clamped\nrod:\n  nodes: 21\n  nodes: 31\n",
    r"nodes",
    r"duplicate",
)
_yaml_case(
    "alias-bomb",
    (
        "a: &a [x,x,x,x,x,x,x,x,x]\n"
        + "".join(
            f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},"
            f"*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},*{chr(97 + i)},"
            f"*{chr(97 + i)}]\n"
            for i in range(8)
        )
    ).encode(),
    r"c\.yaml",
    r"alias|nodes|expand",
)
_yaml_case(
    "nested-40-levels",
    ("rod: " + "[" * 40 + "]" * 40 + "\n").encode(),
    r"c\.yaml",
    r"nest|deep|level",
)
_yaml_case(
    "larger-than-1MB",
    (BEAM + ("# " + "x" * 98 + "\n") * 11000).encode(),
    r"c\.yaml",
    r"MB|MiB|large|longer|size|big",
)
_yaml_case("not-utf8", b"# caf\xe9\n" + BEAM.encode(), r"c\.yaml", r"utf|encod|text")
_yaml_case(
    "binary",
    bytes(range(256)) * 16,
    r"c\.yaml",
    r"utf|binary|text|encod",
)
_yaml_case("empty-file", b"", r"c\.yaml", r"empty")
# strictest reading: docs/cli.md refuses "an empty config", and {} is the empty mapping
_yaml_case("empty-mapping", b"{}\n", r"c\.yaml", r"empty")
_yaml_case("top-level-list", b"- scene\n- rod\n", r"c\.yaml", r"mapping")
_yaml_case(
    "syntax-error", b"scene: clamped\nrod: {nodes: 21\n", r"c\.yaml", r"line|yaml|parse|syntax"
)
# strictest reading: a second document would be silently ignored
_yaml_case(
    "two-documents",
    (BEAM + "---\nscene: ring\n").encode(),
    r"c\.yaml",
    r"document|single|one|multiple",
)
_yaml_case(
    "python-tag",
    b"scene: !!python/object/apply:os.system ['touch pwned']\n",
    r"c\.yaml|scene",
    r"tag|construct|yaml|python",
)


@case("config.directory")
def _(ctx):
    ctx.mkdir("cfgdir")
    expect_usage(
        ctx, ctx.run("run", "cfgdir", "-o", "out"), r"cfgdir", r"directory|not a file|is a dir"
    )


@case("config.missing-file")
def _(ctx):
    expect_usage(
        ctx,
        ctx.run("run", "nope.yaml", "-o", "out"),
        r"nope\.yaml",
        r"no such|not exist|not found|missing",
    )


@case("config.symlink-loop")
def _(ctx):
    ctx.symlink("loop.yaml", "loop.yaml")
    res = ctx.run("run", "loop.yaml", "-o", "out")
    expect_usage(ctx, res, r"loop\.yaml", r"loop|symbolic|too many|cannot|not")


@case("config.dev-zero")
def _(ctx):
    res = ctx.run("run", "/dev/zero", "-o", "out", timeout=30)
    expect_usage(ctx, res, r"/dev/zero", r"MB|MiB|large|longer|text|utf|binary|size")
    if res.elapsed > 15:
        ctx.fail(res, f"took {res.elapsed:.0f} s to refuse /dev/zero")


@case("config.name-300-chars")
def _(ctx):
    name = "c" * 300 + ".yaml"
    expect_usage(ctx, ctx.run("run", name, "-o", "out"), r"c{40}", r"long|name|cannot|no such")


# --- 3. standard input


@case("stdin.valid-run")
def _(ctx):
    res = ctx.run("run", "-", "-o", "out", stdin=BEAM.encode())
    expect_finished(ctx, res, ctx.tmp / "out")


@case("stdin.empty")
def _(ctx):
    expect_usage(ctx, ctx.run("run", "-", "-o", "out", stdin=b""), r"stdin", r"empty")


@case("stdin.binary")
def _(ctx):
    data = bytes(random.Random(2).randrange(256) for _ in range(10000))
    expect_usage(
        ctx,
        ctx.run("show", "-", stdin=data),
        r"stdin",
        r"utf|binary|text|encod|not valid YAML|character",
    )


@case("stdin.huge-50MB")
def _(ctx):
    # a real pipe: 50 MiB of "a" lines from a producer process
    producer = subprocess.Popen(
        ["sh", "-c", "yes a | head -c 52428800"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    ctx.procs.append(producer)
    proc = ctx.start("run", "-", "-o", "out", stdin=producer.stdout)
    producer.stdout.close()
    res = ctx.finish(proc, timeout=60)
    kill_group(producer)
    producer.wait(5)
    expect_usage(ctx, res, r"stdin", r"MB|MiB|large|longer|size|big")
    if res.elapsed > 15:
        ctx.fail(res, f"took {res.elapsed:.1f} s to refuse 50 MB on stdin (expected quick)")
    if (ctx.tmp / "out").exists():
        ctx.fail(res, "output directory created")


@case("stdin.dev-stdin-path")
def _(ctx):
    # a pipe named by path (as <(cat c.yaml) would give): a legitimate config
    res = ctx.run("show", "/dev/stdin", stdin=BEAM.encode())
    if res.rc != 0 or "scene: clamped" not in res.out:
        ctx.fail(res, "expected exit 0 and the resolved config")


# --- 4. overrides

OVERRIDES = [
    ("no-equals", ["rod.nodes"], r"rod\.nodes", r"KEY=VALUE|="),
    ("empty-value", ["rod.nodes="], r"rod\.nodes", NUM + "|empty|null|none"),
    ("bad-yaml-mapping", ["light={theta_I: [}"], r"light", r"yaml|mapping|parse"),
    ("mapping-unknown-key", ["light={bogus: 1}"], r"light\.bogus|bogus", r"unknown"),
    ("through-a-value", ["light.intensity.x=3"], r"light\.intensity", r"value|section"),
    ("pi/0", ["light.intensity=pi/0"], r"light\.intensity", r"zero|divi|finite|not a"),
]
for _name, _ov, _key, _reason in OVERRIDES:

    def _fn(ctx, ov=_ov, key=_key, reason=_reason):
        c = ctx.cfg(BEAM)
        expect_usage(ctx, ctx.run("run", c, *ov, "-o", "out"), key, reason)

    add(f"override.{_name}", _fn)


@case("override.two-bad-both-named")
def _(ctx):
    c = ctx.cfg(BEAM)
    res = ctx.run("run", c, "rod.nodes=x", "time.dt=-1", "-o", "out")
    expect_usage(ctx, res, [r"rod\.nodes", r"time\.dt"])


@case("override.mapping-merge")
def _(ctx):
    c = ctx.cfg(BEAM)
    res = ctx.run("show", c, "light={theta_I: pi/3, intensity: 8}")
    if res.rc != 0 or "faces: top" not in res.out or "1.047" not in res.out:
        ctx.fail(res, "expected exit 0, theta_I = pi/3 and faces kept")


# --- 5. tolerances below round-off and huge times (refuse, or finish in time)
# These runs are small (N = 21): a healthy rodsim answers in seconds, so a shorter timeout
# (QUICK) is used to keep a hang from eating the campaign's time budget.
QUICK = 30.0


@case("tol.snap_xtol-1e-300")
def _(ctx):
    c = ctx.cfg(BEAM)
    res = ctx.run("run", c, "clamped.snap_xtol=1e-300", "-o", "out", timeout=QUICK)
    expect_usage_or_finished(ctx, res, ctx.tmp / "out", r"snap_xtol")


@case("tol.ring-rtol-1e-20")
def _(ctx):
    c = ctx.cfg(RING)
    res = ctx.run("run", c, "time.rtol=1e-20", "-o", "out", timeout=QUICK)
    expect_usage_or_finished(ctx, res, ctx.tmp / "out", r"time\.rtol")


@case("tol.ring-rk23-t_end-1e308")
def _(ctx):
    c = ctx.cfg(RING)
    res = ctx.run("run", c, "time.t_end=1e308", "-o", "out", timeout=QUICK)
    expect_usage_or_finished(ctx, res, ctx.tmp / "out", r"t_end")


@case("tol.ring-rk23-t_end-1e9")
def _(ctx):
    c = ctx.cfg(RING)
    res = ctx.run("run", c, "time.t_end=1e9", "-o", "out", timeout=QUICK)
    expect_usage_or_finished(ctx, res, ctx.tmp / "out", r"t_end")


@case("tol.onset-tol-1e-17")
def _(ctx):
    c = ctx.cfg(ONSET)
    res = ctx.run("onset", c, "--scan", "4", "--tol", "1e-17", "-o", "out", timeout=QUICK)
    if res.rc == 2:
        expect_usage(ctx, res, r"--tol|tol", r"round|small|precision|resolution|below|must")
    elif res.rc not in (0, 1):
        ctx.fail(res, "expected exit 0/1 or a refusal (2)")
    elif not (ctx.tmp / "out" / "summary.csv").is_file():
        ctx.fail(res, "no summary.csv")


@case("tol.rod.length-1e308")
def _(ctx):
    c = ctx.cfg(BEAM)
    res = ctx.run("run", c, "rod.length=1e308", "clamped.end_distance=0.95e308", "-o", "out")
    expect_usage_or_finished(ctx, res, ctx.tmp / "out", r"rod\.length|end_distance")


# --- 6. defaults of each scene (rule 3: no "status ok" without a headline)


def _default_case(name, text):
    def fn(ctx):
        c = ctx.cfg(text)
        res = ctx.run("run", c, "-o", "out")
        # strictest reading: either refused (exit 2, naming what is missing), or a finished
        # run that says ok only with its headline (else a non-ok status and exit 1)
        expect_usage_or_finished(ctx, res, ctx.tmp / "out", r"t_end|time|light|intensity")

    add(f"defaults.{name}", fn)


_default_case("ring-alone", "scene: ring\n")
_default_case("clamped-alone", "scene: clamped\n")
_default_case("ring-lit-no-time", "scene: ring\nrod: {nodes: 21}\nlight: {intensity: 1}\n")
_default_case(
    "beam-lit-no-time", "scene: clamped\nrod: {nodes: 21}\nlight: {theta_I: pi/4, intensity: 10}\n"
)
_default_case("ring-steady-unlit", "scene: ring\nrod: {nodes: 21}\nring: {method: steady}\n")


@case("defaults.ring-steady-lit")
def _(ctx):
    c = ctx.cfg(RING_STEADY)
    res = ctx.run("run", c, "-o", "out")
    s = expect_finished(ctx, res, ctx.tmp / "out")
    if s.get("status") != "ok":
        ctx.fail(res, f"expected a steady rolling ring (status {s.get('status')})")


@case("defaults.default-output-dir")
def _(ctx):
    c = ctx.cfg(STATIC, "mine.yaml")
    res = ctx.run("run", c)
    expect_finished(ctx, res, ctx.tmp / "outputs" / "mine")


# --- 7. every example config shows; init

for _p in sorted(CONFIG_DIR.glob("*.yaml")):

    def _fn(ctx, p=_p):
        res = ctx.run("show", str(p))
        if res.rc != 0 or "scene:" not in res.out:
            ctx.fail(res, "expected exit 0 and the resolved config")

    add(f"show.{_p.stem}", _fn)


@case("init.list")
def _(ctx):
    res = ctx.run("init", "--list")
    if res.rc != 0 or "beam" not in res.out or "ring" not in res.out:
        ctx.fail(res, "expected exit 0 and the list")


@case("init.beam")
def _(ctx):
    res = ctx.run("init", "beam")
    p = ctx.tmp / "beam.yaml"
    if res.rc != 0 or not p.is_file():
        ctx.fail(res, "expected exit 0 and beam.yaml")
    if p.read_bytes() != (CONFIG_DIR / "default.yaml").read_bytes():
        ctx.fail(res, "beam.yaml differs from configs/default.yaml")


@case("init.over-existing-file")
def _(ctx):
    ctx.write("ring.yaml", "my own notes\n")
    expect_usage(ctx, ctx.run("init", "ring"), r"ring\.yaml", r"exist")


@case("init.over-existing-file-o")
def _(ctx):
    ctx.write("mine.yaml", "precious\n")
    expect_usage(ctx, ctx.run("init", "beam", "-o", "mine.yaml"), r"mine\.yaml", r"exist")


@case("init.unknown-name")
def _(ctx):
    expect_usage(ctx, ctx.run("init", "torus"), r"torus", r"no such|unknown")


@case("init.path-traversal-name")
def _(ctx):
    expect_usage(
        ctx,
        ctx.run("init", "../configs/default"),
        r"\.\./configs/default|default",
        r"no such|unknown",
    )


@case("init.o-directory")
def _(ctx):
    ctx.mkdir("somedir")
    expect_usage(ctx, ctx.run("init", "beam", "-o", "somedir"), r"somedir", r"directory|exist")


@case("init.o-dangling-symlink")
def _(ctx):
    ctx.symlink("elsewhere/target.yaml", "link.yaml")
    res = ctx.run("init", "beam", "-o", "link.yaml")
    expect_usage(ctx, res, r"link\.yaml", r"exist|symlink|link|cannot")


# --- 8. output paths of a run


@case("out.symlink-loop")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.symlink("loop", "loop")
    expect_usage(ctx, ctx.run("run", c, "-o", "loop"), r"loop", r"loop|symbolic|link|cannot")


@case("out.name-300-chars")
def _(ctx):
    c = ctx.cfg(STATIC)
    expect_usage(ctx, ctx.run("run", c, "-o", "d" * 300), r"d{40}", r"long|name")


@case("out.path-under-a-file")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.write("afile.txt", "mine\n")
    expect_usage(
        ctx, ctx.run("run", c, "-o", "afile.txt/out"), r"afile\.txt", r"file|not a directory"
    )


@case("out.existing-user-file")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.write("results", "mine\n")
    expect_usage(ctx, ctx.run("run", c, "-o", "results"), r"results", r"file|exists")


@case("out.read-only-proc")
def _(ctx):
    # we run as root, so chmod does not bite: /proc is a place even root cannot write
    c = ctx.cfg(STATIC)
    expect_usage(
        ctx,
        ctx.run("run", c, "-o", "/proc/rodsim-hostile-out"),
        r"/proc",
        r"cannot write|permission|read-only|not permitted|denied",
    )


@case("out.read-only-chmod")
def _(ctx):
    c = ctx.cfg(STATIC)
    ro = ctx.mkdir("ro")
    ro.chmod(0o500)
    try:
        res = ctx.run("run", c, "-o", "ro/out")
    finally:
        ro.chmod(0o700)
    if IS_ROOT:  # permissions do not bite root: a complete run is as good as a refusal
        expect_usage_or_finished(ctx, res, ro / "out", r"ro", r"cannot write|permission")
    else:
        expect_usage(ctx, res, r"ro", r"cannot write|permission|denied")


@case("out.current-directory")
def _(ctx):
    c = ctx.cfg(STATIC)
    expect_usage(ctx, ctx.run("run", c, "-o", "."), r"current directory")


@case("out.parent-of-cwd")
def _(ctx):
    sub = ctx.mkdir("sub")
    ctx.write("sub/c.yaml", STATIC)
    expect_usage(ctx, ctx.run("run", "c.yaml", "-o", "..", cwd=sub), r"current directory")


@case("out.empty-string")
def _(ctx):
    c = ctx.cfg(STATIC)
    expect_usage(ctx, ctx.run("run", c, "-o", ""), r"current directory|empty|-o|output")


@case("out.user-directory")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.write("mydata/thesis.tex", "\\documentclass{article}\n")
    ctx.write("mydata/summary.csv", "a,b\n1,2\n")
    expect_usage(ctx, ctx.run("run", c, "-o", "mydata"), r"mydata", r"not a rodsim")


# strictest reading of rule 2: an empty / list meta.json beside a summary.csv is not a proof
# that rodsim wrote them, so they must survive (refused with exit 2)
@case("out.meta-json-empty")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.write("d/meta.json", "")
    ctx.write("d/summary.csv", "my,own\n1,2\n")
    expect_usage(ctx, ctx.run("run", c, "-o", "d"), r"\bd\b|meta\.json")


@case("out.meta-json-list")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.write("d/meta.json", "[1, 2, 3]\n")
    ctx.write("d/summary.csv", "my,own\n1,2\n")
    expect_usage(ctx, ctx.run("run", c, "-o", "d"), r"\bd\b|meta\.json")


@case("out.run-dir-with-user-file")
def _(ctx):
    c = ctx.cfg(STATIC)
    fx = fixture(ctx, "beam_run", "prev")
    ctx.write("prev/notes.txt", "my notes\n")
    for f in RUN_FILES:
        ctx.protected[fx / f] = (fx / f).read_bytes()
    expect_usage(ctx, ctx.run("run", c, "-o", "prev"), r"prev", r"did not write|notes\.txt")


@case("out.user-files-beside")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.write("out.csv", "mine\n")
    ctx.write(".out.new-mine", "a user's file whose name looks like a temporary\n")
    ctx.write(".out.old-backup/keep.txt", "keep me\n")
    # named like a temporary of a process that is gone (pid 999999): still the user's
    ctx.write(".out.new-999999-mine/keep.txt", "keep me too\n")
    ctx.write(".out.old-999999-x", "and me\n")
    res = ctx.run("run", c, "-o", "out")
    expect_finished(ctx, res, ctx.tmp / "out")


@case("out.replace-previous-run")
def _(ctx):
    c = ctx.cfg(STATIC)
    fixture(ctx, "beam_run", "out")
    ctx.write("out.txt", "beside\n")
    res = ctx.run("run", c, *force(), "-o", "out")
    s = expect_finished(ctx, res, ctx.tmp / "out")
    if s.get("scene") != "clamped" or fnum(s.get("time.t_end")) != 0:
        ctx.fail(res, "the old run was not replaced by the new one")


@case("out.other-config-run")
def _(ctx):
    c = ctx.cfg(STATIC)
    fx = fixture(ctx, "beam_run", "out")
    for f in RUN_FILES:
        ctx.protected[fx / f] = (fx / f).read_bytes()
    res = ctx.run("run", c, "-o", "out")
    if force():  # newer versions: another config's run is replaced only with --force
        expect_usage(ctx, res, r"out", r"another config|--force")
    else:  # older: an earlier run is replaced (the protected files would then fail)
        expect_finished(ctx, res, ctx.tmp / "out")


@case("out.existing-sweep-dir")
def _(ctx):
    c = ctx.cfg(STATIC)
    sw = fixture(ctx, "static_sweep", "sw")
    for p in sw.rglob("*"):
        if p.is_file():
            ctx.protected[p] = p.read_bytes()
    expect_usage(ctx, ctx.run("run", c, "-o", "sw"), r"sw", r"not a rodsim run")


@case("out.symlink-to-user-dir")
def _(ctx):
    c = ctx.cfg(STATIC)
    ctx.write("real/data.txt", "data\n")
    ctx.symlink("real", "link")
    expect_usage(ctx, ctx.run("run", c, "-o", "link"), r"real|link", r"not a rodsim")


# --- 9. concurrency


@case("concurrent.two-runs-one-new-dir")
def _(ctx):
    c = ctx.cfg(BEAM)
    procs = [ctx.start("run", c, "-o", "out") for _ in range(2)]
    results = [ctx.finish(p) for p in procs]
    _check_concurrent(ctx, results, ctx.tmp / "out")


@case("concurrent.three-runs-over-old-run")
def _(ctx):
    c = ctx.cfg(STATIC)
    fixture(ctx, "beam_run", "out")
    procs = [
        ctx.start("run", c, f"rod.nodes={21 + 2 * i}", *force(), "-o", "out") for i in range(3)
    ]
    results = [ctx.finish(p) for p in procs]
    _check_concurrent(ctx, results, ctx.tmp / "out")


def _check_concurrent(ctx, results, out):
    finished = [r for r in results if r.rc in (0, 1)]
    for r in results:
        if r.rc == 2 and not error_lines(r):
            ctx.fail(r, "exit 2 without an error line")
        if r.rc not in (0, 1, 2):
            ctx.fail(r, "expected 0/1 (or 2 with an error) for a concurrent run")
    if not finished:
        ctx.fail(results[0], "no concurrent run finished")
    probs = run_dir_problems(out)
    if probs:
        ctx.fail(finished[0], f"after concurrent runs the directory is broken: {probs}")
    expect_finished(ctx, finished[-1], out)
    extra = sorted(p.name for p in out.iterdir() if p.name not in RUN_FILES + (RUN_MARKER,))
    if extra:
        ctx.fail(finished[0], f"the run directory holds extra entries {extra} (a mix of runs?)")


@case("concurrent.two-sweeps-one-dir")
def _(ctx):
    c = ctx.cfg(BEAM)
    # enough runs that the first sweep is still running when the second starts, and ends
    # (40: the beam's runs got twice faster without their companion, and 12 no longer did)
    grid = "light.intensity=linspace(6,10,40)"
    a = ctx.start("sweep", c, grid, "--workers", "1", "-o", "sw")
    t0 = time.monotonic()
    while not (ctx.tmp / "sw" / ".rodsim-sweep").exists() and time.monotonic() - t0 < 30:
        if a.poll() is not None:
            break
        time.sleep(0.05)
    time.sleep(0.3)
    a_alive = a.poll() is None
    rb = ctx.run("sweep", c, grid, "--workers", "1", "-o", "sw")
    a_alive = a_alive and a.poll() is None
    ra = ctx.finish(a)
    if ra.rc not in (0, 1):
        ctx.fail(ra, "the first sweep did not finish")
    if not a_alive:
        ctx.fail(ra, "the first sweep ended before the second one: no overlap to test")
    if rb.rc != 2:
        ctx.fail(rb, "expected the second sweep to be refused (exit 2) while the first runs")
    if not re.search(r"pid \d+", rb.err):
        ctx.fail(rb, "the refusal does not name the first sweep's pid")
    _check_sweep_dir(ctx, ra, ctx.tmp / "sw", n=40)


def _results(path: Path) -> list[dict]:
    with open(path / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _check_sweep_dir(ctx, res, sw: Path, n: int | None = None, complete: bool = True):
    """Every runs/<key>/ is complete (or a failed.json record); results.csv consistent."""
    runs = sw / "runs"
    if runs.is_dir():
        for d in runs.iterdir():
            if d.is_dir() and not (d / "failed.json").is_file():
                probs = run_dir_problems(d)
                if probs:
                    ctx.fail(res, f"half-written run runs/{d.name}: {', '.join(probs)}")
    if not complete:
        return
    if not (sw / "results.csv").is_file():
        ctx.fail(res, "no results.csv")
    rows = _results(sw)
    if n is not None and len(rows) != n:
        ctx.fail(res, f"results.csv has {len(rows)} rows, expected {n}")
    all_ok = all(r.get("status") == "ok" for r in rows)
    if res.rc == 0 and not all_ok:
        ctx.fail(res, "exit 0 but some runs are not ok")
    if res.rc == 1 and all_ok:
        ctx.fail(res, "exit 1 but every run is ok")
    for r in rows:
        if r.get("status") == "ok":
            d = runs / r["key"]
            if (d / "summary.csv").is_file():
                hp = headline_problem(read_summary(d))
                if hp:
                    ctx.fail(res, f"run {r['run_id']}: {hp}")


# --- 10. sweeps

SWEEP_BAD = [
    (
        "range-huge",
        ["light.intensity=range(-1e308,1e308,1)"],
        r"light\.intensity|range",
        r"runs|max|too many|large|finite|exceed",
    ),
    (
        "range-denormal-step",
        ["light.intensity=range(0,1,1e-320)"],
        r"light\.intensity|range",
        r"runs|max|too many|step|exceed",
    ),
    ("range-zero-step", ["light.intensity=range(0,1,0)"], r"light\.intensity|range", r"step|zero"),
    (
        "range-empty",
        ["light.intensity=range(1,0,0.1)"],
        r"light\.intensity|range",
        r"empty|no values|nothing",
    ),
    # strictest reading: "parsed without eval": nested parentheses are refused, not guessed
    (
        "range-nested-parens",
        ["light.intensity=range((0),1,0.5)"],
        r"light\.intensity|range",
        r"number|malformed|parenthes|expect|syntax",
    ),
    (
        "linspace-zero",
        ["light.intensity=linspace(0,1,0)"],
        r"light\.intensity|linspace",
        r"empty|at least|n|>",
    ),
    (
        "linspace-1e9",
        ["light.intensity=linspace(0,1,1e9)"],
        r"light\.intensity|linspace",
        r"runs|max|too many|integer",
    ),
    (
        "linspace-fractional",
        ["light.intensity=linspace(0,1,2.5)"],
        r"light\.intensity|linspace",
        r"integer|whole",
    ),
    ("empty-value", ["light.intensity="], r"light\.intensity", r"empty|value|null|none|number"),
    ("empty-item", ["light.intensity=1,,2"], r"light\.intensity", r"empty|value|null|none|number"),
    (
        "code-injection",
        ["light.intensity=__import__('os').system('touch pwned')"],
        r"light\.intensity",
        NUM + "|malformed|expression|parse",
    ),
    ("out-of-range-value", ["rod.nodes=5,21"], r"rod\.nodes", RANGE),
    (
        "duplicate-axis",
        ["light.intensity=1,2", "light.intensity=3"],
        r"light\.intensity",
        r"twice|duplicate|more than once|again",
    ),
]
for _name, _axes, _key, _reason in SWEEP_BAD:

    def _fn(ctx, axes=_axes, key=_key, reason=_reason):
        c = ctx.cfg(BEAM)
        res = ctx.run("sweep", c, *axes, "-o", "sw", timeout=60)
        expect_usage(ctx, res, key, reason)
        if res.elapsed > 20:
            ctx.fail(res, f"took {res.elapsed:.0f} s to refuse (expected quick)")
        if (ctx.tmp / "pwned").exists():
            ctx.fail(res, "a sweep expression executed code")

    add(f"sweep.{_name}", _fn)

SWEEP_OPT_BAD = [
    (
        "zip-unequal",
        [
            "light.intensity=1,2",
            "light.theta_I=0.1,0.2,0.3",
            "--zip",
            "light.intensity,light.theta_I",
        ],
        r"zip|light",
        r"length|equal|same",
    ),
    (
        "zip-unknown-key",
        ["light.intensity=1,2", "--zip", "light.intensity,rod.nodes"],
        r"zip|rod\.nodes",
        r"not (a )?swept|unknown|axis|not an axis",
    ),
    ("workers-zero", ["light.intensity=1,2", "--workers", "0"], r"--workers", r"at least"),
    (
        "max-runs-exceeded",
        ["light.intensity=1,2,3,4", "--max-runs", "3"],
        r"max-runs|runs",
        r"more|exceed|4",
    ),
    # strictest reading: --scheduler without --executor dask would be silently ignored
    (
        "scheduler-without-dask",
        ["light.intensity=1,2", "--scheduler", "tcp://127.0.0.1:9"],
        r"--scheduler|--executor",
        r"dask|only|requires|needs",
    ),
    (
        "dask-not-an-address",
        ["light.intensity=1,2", "--executor", "dask", "--scheduler", "not-an-address"],
        r"not-an-address|scheduler",
        r"address|scheduler|connect",
    ),
]
for _name, _args, _key, _reason in SWEEP_OPT_BAD:

    def _fn(ctx, args=_args, key=_key, reason=_reason):
        c = ctx.cfg(BEAM)
        res = ctx.run("sweep", c, *args, "-o", "sw")
        expect_usage(ctx, res, key, reason)
        if res.elapsed > 20:
            ctx.fail(res, f"took {res.elapsed:.0f} s (expected to fail within ~15 s)")

    add(f"sweep.{_name}", _fn)


class _TinyHTTP(http.server.BaseHTTPRequestHandler):
    def do_GET(self):  # noqa: N802
        body = b"<html>not a dask scheduler</html>"
        self.send_response(200)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


@case("sweep.dask-http-server")
def _(ctx):
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _TinyHTTP)
    port = srv.server_address[1]
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    try:
        c = ctx.cfg(BEAM)
        res = ctx.run(
            "sweep",
            c,
            "light.intensity=1,2",
            "--executor",
            "dask",
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
            "-o",
            "sw",
            timeout=30,
        )
    finally:
        srv.shutdown()
        srv.server_close()
    expect_usage(ctx, res, rf"127\.0\.0\.1:{port}|scheduler", r"answer|connect|time|scheduler")
    if res.elapsed > 20:
        ctx.fail(res, f"took {res.elapsed:.0f} s (expected to fail within ~15 s)")


@case("sweep.o-user-dir")
def _(ctx):
    c = ctx.cfg(BEAM)
    ctx.write("sw/paper.tex", "mine\n")
    expect_usage(
        ctx, ctx.run("sweep", c, "light.intensity=1,2", "-o", "sw"), r"sw", r"not a rodsim"
    )


@case("sweep.o-run-dir")
def _(ctx):
    c = ctx.cfg(BEAM)
    fx = fixture(ctx, "beam_run", "prev")
    for f in RUN_FILES:
        ctx.protected[fx / f] = (fx / f).read_bytes()
    expect_usage(
        ctx,
        ctx.run("sweep", c, "light.intensity=1,2", "-o", "prev"),
        r"prev",
        r"not a rodsim sweep",
    )


@case("sweep.rerun-is-cached")
def _(ctx):
    c = ctx.cfg(STATIC)
    r1 = ctx.run("sweep", c, "clamped.end_distance=0.9,0.95", "-o", "sw")
    _check_sweep_dir(ctx, r1, ctx.tmp / "sw", n=2)
    before = (ctx.tmp / "sw" / "results.csv").read_bytes()
    keys = sorted(p.name for p in (ctx.tmp / "sw" / "runs").iterdir())
    metas = {k: (ctx.tmp / "sw" / "runs" / k / "meta.json").read_bytes() for k in keys}
    r2 = ctx.run("sweep", c, "clamped.end_distance=0.9,0.95", "-o", "sw")
    if r2.rc != r1.rc:
        ctx.fail(r2, f"rerun exit {r2.rc} differs from the first {r1.rc}")
    if "all cached" not in r2.err:
        ctx.fail(r2, "rerun did not say 'all cached'")
    if (ctx.tmp / "sw" / "results.csv").read_bytes() != before:
        ctx.fail(r2, "results.csv changed on a cached rerun")
    for k in keys:
        if (ctx.tmp / "sw" / "runs" / k / "meta.json").read_bytes() != metas[k]:
            ctx.fail(r2, f"run {k} was recomputed on a cached rerun")


@case("sweep.dry-run-writes-nothing")
def _(ctx):
    c = ctx.cfg(STATIC)
    res = ctx.run("sweep", c, "clamped.end_distance=0.9,0.95", "--dry-run", "-o", "sw")
    if res.rc != 0 or "cached" not in res.out:
        ctx.fail(res, "expected exit 0 and the table with a cached column")
    if res.changes:
        ctx.fail(res, f"--dry-run wrote: {res.changes[:3]}")


@case("sweep.user-files-inside-survive-force")
def _(ctx):
    c = ctx.cfg(STATIC)
    r1 = ctx.run("sweep", c, "clamped.end_distance=0.9,0.95", "-o", "sw")
    if r1.rc not in (0, 1):
        ctx.fail(r1, "the first sweep did not finish")
    ctx.write("sw/notes.txt", "my notes\n")
    ctx.write("sw/.thesis.old-draft/ch1.tex", "chapter 1\n")
    ctx.write("sw/.plots.new-1/fig.txt", "a user's directory named like a temporary\n")
    ctx.write("sw/runs/README", "what these runs are\n")
    r2 = ctx.run("sweep", c, "clamped.end_distance=0.9,0.95", "--force", "-o", "sw")
    if r2.rc not in (0, 1):
        ctx.fail(r2, "the forced sweep did not finish")
    _check_sweep_dir(ctx, r2, ctx.tmp / "sw", n=2)


# --- 11. onset

ONSET_BAD = [
    ("tol-zero", ["--tol", "0"], r"--tol", r"> ?0|positive|must|range"),
    ("max-above-schema", ["--max", "1e308"], r"--max|intensity", r"1000|<=|must|range"),
    ("scan-zero", ["--scan", "0"], r"--scan", r"at least|>=|must|range"),
]
for _name, _args, _key, _reason in ONSET_BAD:

    def _fn(ctx, args=_args, key=_key, reason=_reason):
        c = ctx.cfg(ONSET)
        expect_usage(ctx, ctx.run("onset", c, *args, "-o", "out"), key, reason)

    add(f"onset.{_name}", _fn)


@case("onset.scan-1e6")
def _(ctx):
    c = ctx.cfg(ONSET)
    res = ctx.run("onset", c, "--scan", "1000000", "-o", "out")
    # strictest reading: a search that cannot end in reasonable time is refused (exit 2)
    if res.rc == 2:
        expect_usage(ctx, res, r"--scan", r"at most|<=|too many|must|range")
    elif res.rc not in (0, 1):
        ctx.fail(res, "expected a refusal or a finished search")


@case("onset.ring-config")
def _(ctx):
    c = ctx.cfg(RING)
    expect_usage(ctx, ctx.run("onset", c, "-o", "out"), r"scene|ring|clamped", r"clamped|beam|only")


@case("onset.prescribed-drive")
def _(ctx):
    c = ctx.cfg(PRESCRIBED)
    expect_usage(ctx, ctx.run("onset", c, "-o", "out"), r"drive|prescribed", r"light|only")


@case("onset.small-ok")
def _(ctx):
    c = ctx.cfg(ONSET)
    res = ctx.run("onset", c, "--scan", "4", "--tol", "0.5", "-o", "out")
    if res.rc not in (0, 1):
        ctx.fail(res, "expected a finished search")
    p = ctx.tmp / "out"
    for f in ("onset.csv", "summary.csv", "config.yaml", "meta.json"):
        if not (p / f).is_file():
            ctx.fail(res, f"{f} missing")
    s = read_summary(p)
    if (s.get("status") == "ok") != (res.rc == 0):
        ctx.fail(res, f"status {s.get('status')} with exit {res.rc}")
    if s.get("status") == "ok" and not math.isfinite(fnum(s.get("onset_intensity"))):
        ctx.fail(res, "status ok but no onset_intensity")


# --- 12. plot


@case("plot.missing-events")
def _(ctx):
    d = fixture(ctx, "beam_run", "run")
    (d / "events.csv").unlink()
    res = ctx.run("plot", "run", "-o", "p.png")
    expect_image_or_usage(ctx, res, ctx.tmp / "p.png", r"events\.csv", r"missing|no |not found")


@case("plot.missing-shapes-gif")
def _(ctx):
    d = fixture(ctx, "beam_run", "run")
    (d / "shapes.csv").unlink()
    res = ctx.run("plot", "run", "--gif", "-o", "a.gif")
    expect_usage(ctx, res, r"shapes\.csv", r"missing|no |not found")


@case("plot.empty-timeseries")
def _(ctx):
    d = fixture(ctx, "beam_run", "run")
    (d / "timeseries.csv").write_text("")
    res = ctx.run("plot", "run", "-o", "p.png")
    expect_usage(ctx, res, r"timeseries\.csv", r"empty|no data|no rows|cannot|columns")


for _suffix in (".pdf", ".svg", ".png"):

    def _fn(ctx, suffix=_suffix):
        fixture(ctx, "beam_run", "run")
        out = ctx.tmp / f"fig{suffix}"
        res = ctx.run("plot", "run", "-o", out.name)
        # an image in the format its suffix names, or a clear refusal of the format
        expect_image_or_usage(ctx, res, out, r"fig|suffix|format", r"format|suffix|support")

    add(f"plot.suffix{_suffix}", _fn)


@case("plot.suffix.gif-timeseries")
def _(ctx):
    fixture(ctx, "beam_run", "run")
    res = ctx.run("plot", "run", "-o", "fig.gif")
    expect_image_or_usage(
        ctx, res, ctx.tmp / "fig.gif", r"fig\.gif|gif|suffix|format", r"format|suffix|support|--gif"
    )


@case("plot.suffix.xyz")
def _(ctx):
    fixture(ctx, "beam_run", "run")
    expect_usage(
        ctx,
        ctx.run("plot", "run", "-o", "fig.xyz"),
        r"xyz|suffix|format",
        r"format|suffix|support|unknown",
    )


@case("plot.no-suffix")
def _(ctx):
    fixture(ctx, "beam_run", "run")
    res = ctx.run("plot", "run", "-o", "figure")
    if res.rc == 2:
        expect_usage(ctx, res, r"figure|suffix|format")
        return
    printed = Path(res.out.strip().splitlines()[-1]) if res.out.strip() else ctx.tmp / "figure"
    expect_image(ctx, res, printed)


@case("plot.gif-suffix-gif")
def _(ctx):
    fixture(ctx, "beam_run", "run")
    expect_image(ctx, ctx.run("plot", "run", "--gif", "-o", "anim.gif"), ctx.tmp / "anim.gif")


@case("plot.o-over-user-file")
def _(ctx):
    fixture(ctx, "beam_run", "run")
    ctx.write("mine.png", b"\x89PNG\r\n\x1a\n my own figure")
    expect_usage(
        ctx, ctx.run("plot", "run", "-o", "mine.png"), r"mine\.png", r"not written by rodsim|exists"
    )


# strictest reading of rule 2: a user file at the default target is not rodsim's to replace
@case("plot.default-target-user-file")
def _(ctx):
    fixture(ctx, "beam_run", "run")
    ctx.write("run/timeseries.png", b"\x89PNG\r\n\x1a\n the user's own figure")
    res = ctx.run("plot", "run")
    if res.rc not in (0, 2):
        ctx.fail(res, "expected exit 0 (written elsewhere) or 2 (refused)")


@case("plot.map-unknown-keys")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    expect_usage(
        ctx,
        ctx.run("plot", "sw", "--map", "foo.bar", "light.intensity", "-o", "m.png"),
        r"foo\.bar",
        r"not (a )?swept|unknown|no such|not a column",
    )


@case("plot.run-id-missing")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    expect_usage(
        ctx, ctx.run("plot", "sw", "--run", "99", "-o", "p.png"), r"--run 99|99", r"no such"
    )


# --- 13. figure


@case("figure.over-user-file")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    ctx.write("fig.png", b"\x89PNG\r\n\x1a\n the user's")
    expect_usage(
        ctx,
        ctx.run("figure", "beam-midheight", "sw", "-o", "fig.png"),
        r"fig\.png",
        r"not written by rodsim|exists",
    )


@case("figure.user-csv-beside-png")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    ctx.write("fig.csv", "my,data\n1,2\n")
    expect_usage(
        ctx,
        ctx.run("figure", "beam-midheight", "sw", "-o", "fig.png"),
        r"fig\.csv",
        r"not written by rodsim|exists",
    )


@case("figure.user-csv-beside-svg")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    ctx.write("fig.csv", "my,data\n1,2\n")
    res = ctx.run("figure", "beam-midheight", "sw", "-o", "fig.svg")
    if res.rc == 0:
        expect_image(ctx, res, ctx.tmp / "fig.svg")
    elif res.rc == 2:
        expect_usage(ctx, res, r"fig\.(csv|svg)")
    else:
        ctx.fail(res, "expected 0 or 2")


for _suffix in (".pdf", ".svg", ".png"):

    def _fn(ctx, suffix=_suffix):
        fixture(ctx, "beam_sweep", "sw")
        out = ctx.tmp / f"fig{suffix}"
        res = ctx.run("figure", "beam-midheight", "sw", "-o", out.name)
        expect_image_or_usage(ctx, res, out, r"fig|suffix|format", r"format|suffix|png")

    add(f"figure.suffix{_suffix}", _fn)


@case("figure.suffix.xyz")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    expect_usage(
        ctx,
        ctx.run("figure", "beam-midheight", "sw", "-o", "fig.xyz"),
        r"xyz|suffix|format",
        r"format|suffix|support|unknown",
    )


@case("figure.no-suffix")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    res = ctx.run("figure", "beam-midheight", "sw", "-o", "fig")
    if res.rc == 2:
        expect_usage(ctx, res, r"fig|suffix|format")
        return
    printed = Path(res.out.strip().splitlines()[-1]) if res.out.strip() else ctx.tmp / "fig"
    expect_image(ctx, res, printed)


@case("figure.unknown-name")
def _(ctx):
    fixture(ctx, "beam_sweep", "sw")
    expect_usage(
        ctx, ctx.run("figure", "nope", "sw", "-o", "f.png"), r"nope", r"unknown|no such|one of"
    )


# --- 14. signals (rule 5)


def _sig_run(ctx, sig, lo, hi, group, prev_run=False, text=BEAM_LONG, extra=()):
    c = ctx.cfg(text)
    old = None
    if prev_run:
        fx = fixture(ctx, "beam_run", "out")
        old = snapshot(fx)
    delay = ctx.rng.uniform(lo, hi)
    proc = ctx.start("run", c, *extra, "-o", "out")
    time.sleep(delay)
    sent = proc.poll() is None
    if sent:
        (os.killpg(proc.pid, sig) if group else proc.send_signal(sig))
    why = f"signal {signal.Signals(sig).name} at {delay:.2f} s{' (too late)' if not sent else ''}"
    res = finish_signalled(ctx, proc, why)
    out = ctx.tmp / "out"
    if res.rc == 128 + sig:
        if old is not None:
            if snapshot(out) != old:
                ctx.fail(res, f"{why}: the previous run was not left intact")
        elif out.exists():
            probs = run_dir_problems(out)
            if probs:
                ctx.fail(res, f"{why}: half-written output: {probs}")
    elif res.rc in (0, 1):
        expect_finished(ctx, res, out)
    else:
        ctx.fail(res, f"{why}: expected exit {128 + sig} (or 0/1 if it finished first)")


for _i, (_lo, _hi) in enumerate([(0.02, 0.6), (0.6, 2.0), (2.0, 4.0)]):
    add(
        f"signal.run-sigint-group-{_i}",
        lambda ctx, lo=_lo, hi=_hi: _sig_run(ctx, signal.SIGINT, lo, hi, group=True),
    )
    add(
        f"signal.run-sigterm-pid-{_i}",
        lambda ctx, lo=_lo, hi=_hi: _sig_run(ctx, signal.SIGTERM, lo, hi, group=False),
    )
add(
    "signal.run-sigint-over-previous-run",
    lambda ctx: _sig_run(ctx, signal.SIGINT, 1.0, 3.5, group=True, prev_run=True, extra=force()),
)


def _sig_sweep(ctx, sig, group):
    c = ctx.cfg(BEAM)
    axes = ["light.intensity=6,8,10,12"]
    delay = ctx.rng.uniform(1.5, 5.0)
    proc = ctx.start("sweep", c, *axes, "-o", "sw")
    time.sleep(delay)
    if proc.poll() is None:
        (os.killpg(proc.pid, sig) if group else proc.send_signal(sig))
    why = f"signal {signal.Signals(sig).name} at {delay:.2f} s"
    res = finish_signalled(ctx, proc, why)
    if res.rc == 128 + sig:
        _check_sweep_dir(ctx, res, ctx.tmp / "sw", complete=False)
    elif res.rc in (0, 1):
        _check_sweep_dir(ctx, res, ctx.tmp / "sw", n=4)
    else:
        ctx.fail(res, f"{why}: expected exit {128 + sig} (or 0/1 if it finished first)")
    # leftover workers?
    time.sleep(0.3)
    # and a rerun completes the sweep
    r2 = ctx.run("sweep", c, *axes, "-o", "sw")
    if r2.rc not in (0, 1):
        ctx.fail(r2, f"after {why}, the rerun did not complete the sweep")
    _check_sweep_dir(ctx, r2, ctx.tmp / "sw", n=4)


add("signal.sweep-sigint-group", lambda ctx: _sig_sweep(ctx, signal.SIGINT, True))
add("signal.sweep-sigterm-pid", lambda ctx: _sig_sweep(ctx, signal.SIGTERM, False))


@case("signal.onset-sigterm")
def _(ctx):
    c = ctx.cfg(ONSET)
    delay = ctx.rng.uniform(0.5, 3.0)
    proc = ctx.start("onset", c, "--scan", "4", "--tol", "0.05", "-o", "out")
    time.sleep(delay)
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    res = finish_signalled(ctx, proc, f"SIGTERM at {delay:.2f} s")
    if res.rc not in (143, 0, 1):
        ctx.fail(res, f"SIGTERM at {delay:.2f} s: expected exit 143 (or 0/1)")
    out = ctx.tmp / "out"
    if out.exists() and not all(
        (out / f).is_file() for f in ("onset.csv", "summary.csv", "meta.json")
    ):
        ctx.fail(res, f"SIGTERM at {delay:.2f} s: half-written onset directory")


@case("signal.plot-sigint")
def _(ctx):
    fixture(ctx, "beam_run", "run")
    delay = ctx.rng.uniform(0.3, 2.5)
    proc = ctx.start("plot", "run", "--gif", "-o", "anim.gif")
    time.sleep(delay)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    res = finish_signalled(ctx, proc, f"SIGINT at {delay:.2f} s")
    gif = ctx.tmp / "anim.gif"
    if res.rc == 130:
        if gif.exists() and not (
            gif.read_bytes()[:4] == b"GIF8" and gif.read_bytes().endswith(b";")
        ):
            ctx.fail(res, f"SIGINT at {delay:.2f} s: a half-written anim.gif")
    elif res.rc == 0:
        expect_image(ctx, res, ctx.tmp / "anim.gif")
    else:
        ctx.fail(res, f"SIGINT at {delay:.2f} s: expected 130 (or 0)")


@case("signal.stdin-sigint-while-loading")
def _(ctx):
    proc = ctx.start("run", "-", "-o", "out", stdin=subprocess.PIPE)
    time.sleep(ctx.rng.uniform(0.05, 0.8))
    os.killpg(proc.pid, signal.SIGINT)
    res = ctx.finish(proc)  # closes stdin after the signal
    if res.rc != 130:
        ctx.fail(res, "expected exit 130 (SIGINT while waiting for the config on stdin)")
    if (ctx.tmp / "out").exists():
        ctx.fail(res, "output written after an interrupted load")


# --- 15. round three: two writers at once, sizes, the first day's mistakes

QUICK_RUN = """scene: clamped
rod: {nodes: 21}
light: {theta_I: pi/4, intensity: 3, faces: top}
time: {t_end: 8, dt: 0.05}
"""


def _two_at_once(ctx, cmd: str, texts: list[str]) -> None:
    """Two commands of ``cmd`` with different configs, started together into one new
    directory: one finishes (0 or 1), the other is refused as if it came second (exit 2,
    'another config'), and the directory holds the winner's run."""
    names = [ctx.cfg(t, f"c{i}.yaml") for i, t in enumerate(texts)]
    procs = [ctx.start(cmd, n, "-o", "o") for n in names]
    outs = [(p.wait(TIMEOUT), p.stderr.read().decode(errors="replace")) for p in procs]
    codes = sorted(rc for rc, _ in outs)
    if codes[1] != 2 or codes[0] not in (0, 1):
        raise CaseFail(f"{cmd} twice into one new directory: exit codes {codes}, expected one 2")
    loser = next(err for rc, err in outs if rc == 2)
    if "another config" not in loser:
        raise CaseFail(f"the refused {cmd} does not say why: {loser.strip()[-200:]}")
    if "Traceback" in loser:
        raise CaseFail(f"the refused {cmd} printed a traceback")
    if not (ctx.tmp / "o" / "summary.csv").is_file():
        raise CaseFail(f"{cmd}: the kept run is incomplete")


@case("writers.two-runs-one-new-directory")
def _(ctx):
    _two_at_once(ctx, "run", [QUICK_RUN, QUICK_RUN.replace("pi/4", "0.5")])


@case("writers.two-onsets-one-new-directory")
def _(ctx):
    _two_at_once(ctx, "onset", [ONSET, ONSET.replace("pi/4", "1.0")])


BOUNDARY_BAD = [
    # (case name, config, arguments after CONFIG, key named, reason)
    ("too-many-points", BEAM, ["--along", "light.theta_I=linspace(0.3,1.3,10000)"], r"along",
     r"at most 1000"),
    ("too-many-nodes", BEAM, ["rod.nodes=20001", "--along", "light.theta_I=0.5"], r"rod\.nodes",
     r"O\(N\^2\)|memory"),
    ("theta_I-nan", BEAM, ["--along", "light.theta_I=nan,0.5"], r"theta_I", r"pi/2"),
    ("theta_I-inf", BEAM, ["--along", "light.theta_I=inf,0.5"], r"theta_I", r"pi/2"),
    ("theta_I-5", BEAM, ["--along", "light.theta_I=5,0.5"], r"theta_I", r"pi/2"),
    ("curves-empty", BEAM, ["--along", "light.theta_I=0.5", "--curves", ""], r"curves",
     r"none|onset"),
    ("ring-curves", RING, ["--along", "light.intensity=1,2", "--curves", "onset"], r"curves",
     r"one curve|end-of-rolling"),
]  # fmt: skip

for _name, _base, _args, _key, _reason in BOUNDARY_BAD:

    def _fn(ctx, base=_base, args=_args, key=_key, reason=_reason):
        res = ctx.run("boundary", ctx.cfg(base), *args, "-o", "b")
        expect_usage(ctx, res, key, reason)

    add(f"boundary.{_name}", _fn)


@case("env.RODSIM_BACKEND-bogus")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    old = os.environ.get("RODSIM_BACKEND")
    os.environ["RODSIM_BACKEND"] = "bogus"
    try:
        res = ctx.run("run", c, "-o", "out")
    finally:
        if old is None:
            del os.environ["RODSIM_BACKEND"]
        else:
            os.environ["RODSIM_BACKEND"] = old
    expect_usage(ctx, res, r"RODSIM_BACKEND", r"expected one of")


_yaml_case(
    "two-merge-keys",
    b"scene: clamped\nlight:\n  <<: {intensity: 3}\n  <<: {theta_I: 0.2}\n",
    r"<<|merge",
    r"two",
)
_yaml_case("syntax-error-line", b"scene: clamped\nlight: [1,\n  b: 2\n", r"line \d", r"column")


@case("override.matlab-range")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    expect_usage(
        ctx, ctx.run("run", c, "light.intensity=8:20:2"), r"light\.intensity", r"range\(8,21,2\)"
    )


@case("override.degrees")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    expect_usage(ctx, ctx.run("run", c, "light.theta_I=45"), r"theta_I", r"radians.*pi/4")


@case("sweep.repeated-values-run-once")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    res = ctx.run("sweep", c, "light.intensity=3,3,3.0,3e0", "-o", "sw")
    if res.rc != 0:
        ctx.fail(res, "expected exit 0")
    if "run once" not in res.err:
        ctx.fail(res, "the repeated values are not said to be one run")
    runs = list((ctx.tmp / "sw" / "runs").iterdir())
    if len(runs) != 1:
        ctx.fail(res, f"{len(runs)} run directories for one config")


@case("output.inside-a-run")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    first = ctx.run("run", c, "-o", "run1")
    expect_finished(ctx, first, ctx.tmp / "run1")
    res = ctx.run("run", c, "-o", "run1/sub")
    expect_usage(ctx, res, r"run1", r"inside")


@case("output.mount-point")
def _(ctx):
    if not os.path.ismount("/dev/shm"):
        return
    c = ctx.cfg(QUICK_RUN)
    expect_usage(ctx, ctx.run("run", c, "-o", "/dev/shm"), r"/dev/shm", r"mount point")


@case("output.stdout-full")
def _(ctx):
    if not Path("/dev/full").exists():
        return
    c = ctx.cfg(QUICK_RUN)
    with open("/dev/full", "wb") as full:
        proc = subprocess.run(RODSIM + ["run", c, "-o", "out"], cwd=ctx.tmp, stdout=full,
                              stderr=subprocess.PIPE, timeout=TIMEOUT)  # fmt: skip
    err = proc.stderr.decode(errors="replace")
    if proc.returncode != 1 or "Traceback" in err or "cannot write" not in err:
        raise CaseFail(f"stdout on a full device: exit {proc.returncode}, {err.strip()[-200:]}")
    if not (ctx.tmp / "out" / "summary.csv").is_file():
        raise CaseFail("stdout on a full device: the run itself was not written")


@case("output.removed-working-directory")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    gone = ctx.tmp / "gone"
    gone.mkdir()
    proc = subprocess.Popen(
        ["sh", "-c", f"cd {shlex.quote(str(gone))} && rmdir {shlex.quote(str(gone))} && "
         + shlex.join(RODSIM + ["run", str(ctx.tmp / c), "-o", str(ctx.tmp / "abs")])],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    out, err = proc.communicate(timeout=TIMEOUT)
    if proc.returncode != 0:
        raise CaseFail(f"an absolute -o from a removed directory: exit {proc.returncode}, "
                       f"{err.decode(errors='replace').strip()[-200:]}")  # fmt: skip


@case("plot.map-result-column")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    sw = ctx.run("sweep", c, "light.intensity=3,4", "-o", "sw")
    if sw.rc != 0:
        ctx.fail(sw, "the sweep did not finish ok")
    res = ctx.run("plot", "sw", "--map", "light.intensity", "period")
    expect_usage(ctx, res, r"period", r"result|--vs")


@case("plot.vs-not-swept")
def _(ctx):
    c = ctx.cfg(QUICK_RUN)
    ctx.run("sweep", c, "light.intensity=3,4", "-o", "sw")
    expect_usage(ctx, ctx.run("plot", "sw", "--vs", "period"), r"period", r"swept")


# ---------------------------------------------------------------------------------------


def main(argv=None) -> int:
    global FIXTURE_ROOT
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help="run the cases whose name contains this")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--seed", default="0", help="seed of the random signal moments")
    args = ap.parse_args(argv)
    names = [n for n, _ in CASES]
    dup = {n for n in names if names.count(n) > 1}
    assert not dup, f"duplicate case names: {dup}"
    selected = [(n, f) for n, f in CASES if args.only is None or args.only in n]
    if args.list:
        for n, _ in selected:
            print(n)
        return 0
    FIXTURE_ROOT = Path(tempfile.mkdtemp(prefix="rodsim-hostile-fixtures-"))
    passed = failed = 0
    t_start = time.monotonic()
    try:
        for name, fn in selected:
            tmp = Path(tempfile.mkdtemp(prefix="rodsim-hostile-"))
            ctx = Ctx(name, tmp, random.Random(f"{args.seed}:{name}"))
            t0 = time.monotonic()
            try:
                fn(ctx)
                ctx.final_checks()
            except CaseFail as exc:
                failed += 1
                print(f"FAIL {name}: {exc}", flush=True)
            except Exception as exc:  # noqa: BLE001 - a harness problem is a failure too
                failed += 1
                print(f"FAIL {name}: campaign error {type(exc).__name__}: {exc}", flush=True)
            else:
                passed += 1
                print(f"PASS {name}", flush=True)
            finally:
                for p in ctx.procs:
                    if p.poll() is None:
                        kill_group(p)
                        with contextlib.suppress(Exception):
                            p.wait(5)
                for dirpath, dirnames, _ in os.walk(tmp):
                    for d in dirnames:
                        with contextlib.suppress(OSError):
                            os.chmod(os.path.join(dirpath, d), 0o700)
                shutil.rmtree(tmp, ignore_errors=True)
            if os.environ.get("CAMPAIGN_TIMES"):
                print(f"  ({time.monotonic() - t0:.1f} s)", flush=True)
    finally:
        shutil.rmtree(FIXTURE_ROOT, ignore_errors=True)
    print(f"{passed} passed, {failed} failed")
    if os.environ.get("CAMPAIGN_TIMES"):
        print(f"total {time.monotonic() - t_start:.0f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
