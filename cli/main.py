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
    result = run_config(cfg)
    wall = time.perf_counter() - t0
    summary = pd.DataFrame([{**_flat_params(cfg), **result["summary"]}])
    meta = {
        "rodsim_version": rodsim.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "wall_time_s": wall,
        "status": result["summary"]["status"],
    }
    _write_atomically(
        out,
        {
            "summary.csv": summary.to_csv(index=False),
            "shapes.csv": result["shapes"].to_csv(index=False),
            "config.yaml": yaml.safe_dump(cfg, sort_keys=True),
            "meta.json": json.dumps(meta, indent=2) + "\n",
        },
    )
    click.echo(str(out))
    sys.exit(0 if result["ok"] else 1)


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
