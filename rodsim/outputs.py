"""Writing a run's tables atomically (records -> tables -> files).  No numerics here.

``write_run(outdir, cfg)`` runs a resolved config and writes, all at once (a temporary
directory renamed into place, so a crash leaves no half-written output):
``summary.csv``, ``timeseries.csv``, ``events.csv`` (header even when empty), ``shapes.csv``,
``config.yaml`` (resolved) and ``meta.json`` (versions, git commit, wall time, solver
statistics, status).  Tables hold no timestamps, so two runs give byte-identical CSVs.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy
import yaml

import rodsim
from rodsim.runner import run as run_config

__all__ = ["flat_params", "write_atomically", "write_run"]


def flat_params(cfg: dict, prefix: str = "") -> dict:
    """Dotted-key view of a nested config."""
    out = {}
    for k, v in cfg.items():
        if isinstance(v, dict):
            out.update(flat_params(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def write_atomically(out: Path, files: dict[str, str]) -> None:
    """Write ``files`` into a temporary sibling of ``out``, then rename it into place."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for name, text in files.items():
            (tmp / name).write_text(text)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _git_commit() -> str | None:
    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parent,
            timeout=5,
        )
        return res.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def write_run(out: Path, cfg: dict[str, Any]) -> dict[str, Any]:
    """Run ``cfg`` and write its outputs into ``out``; returns the runner's result."""
    t0 = time.perf_counter()
    result = run_config(cfg)
    wall = time.perf_counter() - t0
    summary = pd.DataFrame([{**flat_params(cfg), **result["summary"]}])
    meta = {
        "rodsim_version": rodsim.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pandas": pd.__version__,
        "git_commit": _git_commit(),
        "wall_time_s": wall,
        "status": result["summary"]["status"],
        "solver": {
            k: result["summary"][k]
            for k in ("solves", "newton_iterations")
            if k in result["summary"]
        },
    }
    write_atomically(
        out,
        {
            "summary.csv": summary.to_csv(index=False),
            "timeseries.csv": result["timeseries"].to_csv(index=False),
            "events.csv": result["events"].to_csv(index=False),
            "shapes.csv": result["shapes"].to_csv(index=False),
            "config.yaml": yaml.safe_dump(cfg, sort_keys=True),
            "meta.json": json.dumps(meta, indent=2) + "\n",
        },
    )
    return result
