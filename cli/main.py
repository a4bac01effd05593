"""``rodsim`` command line: thin click layer over :mod:`rodsim.config` and :mod:`rodsim.runner`."""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import click
import numpy as np
import pandas as pd
import scipy
import yaml

import rodsim
from rodsim.config import ConfigError, load_config
from rodsim.runner import run as run_config


def _fail_config(err: ConfigError) -> None:
    for line in err.problems:
        click.echo(f"error: {line}", err=True)
    sys.exit(2)


def _write_atomically(out: Path, files: dict[str, str]) -> None:
    """Write all files into a temp dir next to ``out``, then rename it into place."""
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


@click.group()
@click.version_option(rodsim.__version__, prog_name="rodsim")
def main() -> None:
    """Discrete elastic rod simulations of light-driven strips."""


@main.command()
@click.argument("config", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("overrides", nargs=-1)
@click.option(
    "-o",
    "--output",
    "outdir",
    type=click.Path(path_type=Path),
    default=None,
    help="Output directory (default: outputs/<config stem>).",
)
def run(config: Path, overrides: tuple[str, ...], outdir: Path | None) -> None:
    """Run one simulation from CONFIG with optional KEY=VALUE overrides."""
    try:
        cfg = load_config(config, list(overrides))
    except ConfigError as err:
        _fail_config(err)
    out = outdir or Path("outputs") / config.stem
    t0 = time.perf_counter()
    try:
        result = run_config(cfg)
    except Exception as exc:  # a failed run writes nothing and says why, without a traceback
        click.echo(f"error: run failed: {type(exc).__name__}: {exc}", err=True)
        sys.exit(1)
    wall = time.perf_counter() - t0
    summary = pd.DataFrame([{**_flat_params(cfg), **result["summary"]}])
    meta = {
        "rodsim_version": rodsim.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "wall_time_s": wall,
        "status": result["summary"]["status"],
        "solver": {
            k: result["summary"][k]
            for k in ("solves", "newton_iterations")
            if k in result["summary"]
        },
        "git_commit": _git_commit(),
    }
    _write_atomically(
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
    click.echo(str(out))
    sys.exit(0 if result["ok"] else 1)


def _git_commit() -> str | None:
    import subprocess

    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parent,
            timeout=5,
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _flat_params(cfg: dict) -> dict:
    out = {}
    for k, v in cfg.items():
        if isinstance(v, dict):
            for k2, v2 in v.items():
                out[f"{k}.{k2}"] = v2
        else:
            out[k] = v
    return out


if __name__ == "__main__":  # pragma: no cover
    main()
