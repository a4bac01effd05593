"""One run from Python: :func:`run` and its result, :class:`Run` (``rodsim run`` is :func:`run`
then :meth:`Run.save`), and a run read back from its directory.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from rodsim.api.configs import configure, with_accuracy
from rodsim.core.registry import SCENES
from rodsim.core.status import CYCLE_HEADLINES
from rodsim.core.table import as_frame, pd
from rodsim.files.jobs import run_and_write
from rodsim.files.markers import read_json
from rodsim.files.outputs import (
    EXTRA_TABLES,
    check_run_dir,
    missing_files,
    read_config_file,
    replaceable,
    run_files,
)
from rodsim.files.writing import write_atomically
from rodsim.plots.notebook import run_html
from rodsim.runs.arguments import (
    check_callable,
    check_flag,
    check_path,
)
from rodsim.runs.runner import TABLES
from rodsim.runs.runner import run as run_config
from rodsim.stepping.accuracy import HEADLINE_LABELS, length_unit, unit_text

__all__ = [
    "Run",
    "as_number",
    "finished_run",
    "headline_text",
    "load_run",
    "read_table",
    "run",
]


def headline_text(name: str, value: Any, error: Any, length: str = "L") -> str:
    """``period = 3.039 +- 0.013 tau``, the unit in the run's unit of length."""
    label = HEADLINE_LABELS.get(name)
    unit = f" {unit_text(label[1], length)}" if label else ""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or math.isnan(value):
        return f"{name} = -"
    err = f" +- {error:.2g}" if isinstance(error, float) and error == error else ""
    return f"{name} = {value:.6g}{err}{unit}"


class Run:
    """The result of one run, in the manner of scipy's ``OptimizeResult``.

    Attributes
    ----------
    config : dict
        The resolved config.
    summary : pandas.Series
        One value per column of ``summary.csv`` (status, regime, headline, errors, counters).
    timeseries, events, shapes : pandas.DataFrame
        The run's tables (``timeseries.csv``, ``events.csv``, ``shapes.csv``).
    tables : dict of DataFrame
        Tables some runs add (``branch`` for a steady ring, ``onset`` for an onset search).
    meta : dict
        ``meta.json`` (versions, work counters, wall time), once saved or loaded.
    wall_time : float
        Seconds the run took.
    path : Path or None
        Where it was saved or loaded from.
    """

    def __init__(
        self,
        config: dict[str, Any],
        summary: Any,
        timeseries: Any,
        events: Any,
        shapes: Any,
        tables: dict[str, Any] | None = None,
        meta: dict[str, Any] | None = None,
        wall_time: float = math.nan,
        path: Path | None = None,
        options: dict[str, Any] | None = None,
    ) -> None:
        self.config = config
        self._summary = dict(summary) if isinstance(summary, dict) else summary.to_dict()
        self._frames: dict[str, Any] = {"timeseries": timeseries, "events": events,
                                        "shapes": shapes}  # fmt: skip
        self._tables = dict(tables or {})
        self.meta = dict(meta or {})
        self.wall_time, self.path, self.options = wall_time, path, options

    # The tables are kept as the run made them (rodsim.core.table.Table: no pandas) and shown as
    # pandas objects on first use: a run from the command line never imports pandas.
    @property
    def summary(self) -> pd.Series:
        """One value per column of ``summary.csv``."""
        if "summary" not in self._frames:
            self._frames["summary"] = pd.Series(self._summary, dtype=object)
        return self._frames["summary"]

    def _frame(self, name: str) -> pd.DataFrame:
        self._frames[name] = as_frame(self._frames[name])
        return self._frames[name]

    @property
    def timeseries(self) -> pd.DataFrame:
        return self._frame("timeseries")

    @property
    def events(self) -> pd.DataFrame:
        return self._frame("events")

    @property
    def shapes(self) -> pd.DataFrame:
        return self._frame("shapes")

    @property
    def tables(self) -> dict[str, pd.DataFrame]:
        self._tables = {k: as_frame(v) for k, v in self._tables.items()}
        return self._tables

    def summary_dict(self) -> dict[str, Any]:
        """The summary as a dict (without pandas)."""
        return dict(self._summary)

    @classmethod
    def from_result(cls, cfg: dict, result: dict, wall: float, options: dict | None = None) -> Run:
        tables = {k: result[k] for k in EXTRA_TABLES if k in result}
        return cls(
            copy.deepcopy(cfg),
            result["summary"],
            result["timeseries"],
            result["events"],
            result["shapes"],
            tables,
            {},
            wall,
            None,
            options,
        )

    # ------------------------------------------------------------------ what it says
    @property
    def status(self) -> str:
        """``ok``, ``inaccurate``, ``incomplete``, ``failed``, ..."""
        return str(self._summary.get("status", ""))

    @property
    def ok(self) -> bool:
        """True when the run succeeded and its estimated error is within tolerance."""
        return self.status == "ok"

    @property
    def message(self) -> str:
        """Why the run ended as it did (empty when there is nothing to say)."""
        reason = self._summary.get("reason", "")
        return reason if isinstance(reason, str) else ""

    @property
    def regime(self) -> str:
        return str(self._summary.get("regime", ""))

    @property
    def headline(self) -> dict[str, float]:
        """The scene's headline quantities (the beam's first snap time and period, the ring's
        steady velocity); NaN where the run has none."""
        names = self._headline_names()
        return {k: as_number(self._summary.get(k)) for k in names}

    @property
    def errors(self) -> dict[str, float]:
        """The estimated error of each headline quantity (its units)."""
        err = {"onset_intensity": "onset_error"}
        return {
            k: as_number(self._summary.get(err.get(k, f"{k}_error")))
            for k in self._headline_names()
        }

    def _headline_names(self) -> tuple[str, ...]:
        if "boundary" in self._tables or "cycle_branch" in self._tables:
            return ()  # a curve: its points are in its table
        if "onset_intensity" in self._summary:
            return ("onset_intensity",)
        if "multipliers" in self._tables:  # a cycle (rodsim.api.cycles)
            return CYCLE_HEADLINES
        scene = self.config.get("scene", "clamped")
        return tuple(SCENES[scene].HEADLINES) if scene in SCENES else ()

    def result(self) -> dict[str, Any]:
        """The run as :func:`rodsim.runs.runner.run` returns it (for
        :mod:`rodsim.files.outputs`)."""
        return {
            "summary": dict(self._summary),
            **{k: self._frames[k] for k in TABLES},
            **self._tables,
            "ok": self.ok,
        }

    def save(self, directory: str | Path, force: bool = False) -> Path:
        """Write the run's directory (the files of ``rodsim run -o``), atomically.

        ``directory`` must be new, empty or an earlier rodsim run: a run of another config is
        replaced only with ``force``; anything else raises :class:`OutputError`.
        """
        target = check_run_dir(Path(directory), self.config, force, self.options)
        files = run_files(self.config, self.result(), self.wall_time, self.options)
        write_atomically(target.path, files, replaceable(self.config, force, self.options))
        self.path = target.path
        self.meta = read_json(target.path / "meta.json") or {}
        return target.path

    def _repr_html_(self) -> str:
        """A notebook's view: status, regime, the headlines with their errors and parts."""
        return run_html(
            self.config.get("scene", "?"), self._summary, self._headline_names(), self.path
        )

    def __repr__(self) -> str:
        scene = self.config.get("scene", "?")
        parts = [f"status {self.status}"]
        if self.regime not in ("", "-"):
            parts.append(f"regime {self.regime}")
        errs = self.errors
        unit = length_unit(self.config.get("rod", {}).get("length", 1.0))
        parts += [headline_text(k, v, errs.get(k), unit) for k, v in self.headline.items()]
        if self.message and not self.ok:
            parts.append(f"reason: {self.message}")
        where = f", {self.path}" if self.path is not None else ""
        return f"<rodsim.Run {scene}: {', '.join(parts)}{where}>"


def as_number(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def run(
    config: Any,
    overrides: Any = None,
    *,
    output: str | Path | None = None,
    force: bool = False,
    progress: Callable[[float], None] | None = None,
    accuracy: float | None = None,
) -> Run:
    """Run one simulation, with the error estimate of its headline quantities.

    Parameters
    ----------
    config, overrides
        As :func:`configure`.
    output : str or Path, optional
        Also write the run's directory there (as :meth:`Run.save`, checked before the run
        starts).
    force : bool
        With ``output``: replace a run of another config.
    progress : callable, optional
        ``progress(fraction)`` as the run advances (0 to 1).
    accuracy : float, optional
        The relative error of the headline asked for (``time.accuracy``): rodsim chooses
        the mesh, the scheme and its step (:mod:`rodsim.runs.accuracy_plan`), and the run is
        ``ok`` only within it; ``run.summary["accuracy_plan"]`` says what it chose.

    Returns
    -------
    Run
    """
    output, force = check_path("output", output), check_flag("force", force)
    progress = check_callable("progress", progress)
    cfg = configure(config, with_accuracy(overrides, accuracy))
    if output is not None:
        target = check_run_dir(Path(output), cfg, force)
        t0 = time.perf_counter()
        result = run_and_write(target.path, cfg, progress, replaceable(cfg, force))
        out = Run.from_result(cfg, result, time.perf_counter() - t0)
        out.path = target.path
        out.meta = read_json(target.path / "meta.json") or {}
        return out
    t0 = time.perf_counter()
    result = run_config(cfg, progress=progress, frames=False)
    return Run.from_result(cfg, result, time.perf_counter() - t0)


def read_table(path: Path) -> pd.DataFrame:
    """A table rodsim wrote; empty when the file is absent.  rodsim writes a table with its
    header, or a table without columns as one empty line, so any other file that does not
    parse (emptied to 0 bytes, truncated, not CSV) is a damaged directory: ``ValueError``
    naming the file, not an empty table that would read as "nothing happened"."""
    try:
        return pd.read_csv(path)
    except FileNotFoundError:
        return pd.DataFrame()
    except ValueError as exc:  # pandas' EmptyDataError, ParserError; UnicodeDecodeError
        # (no pd.errors here: naming them would import pandas again after a Ctrl-C inside
        # its first import, and a half-imported pandas fails with a traceback)
        if path.read_bytes() == b"\n":  # a table without columns, as pandas writes it
            return pd.DataFrame()
        raise ValueError(f"{path}: not a table rodsim wrote ({exc}): a damaged directory") from None


def load_run(path: Path) -> Run:
    """The run of a run directory; ``FileNotFoundError`` naming what a damaged one lacks."""
    meta = read_json(path / "meta.json") or {}
    missing = missing_files(path, meta)
    if missing is None or not (path / "config.yaml").is_file():
        missing = [n for n in ("config.yaml", "meta.json") if not (path / n).is_file()]
    if missing:
        raise FileNotFoundError(f"{path}: {', '.join(missing)} missing (a damaged run directory)")
    try:
        cfg = read_config_file(path / "config.yaml") or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path / 'config.yaml'}: not YAML ({exc})") from None
    if not isinstance(cfg, dict):
        raise ValueError(
            f"{path / 'config.yaml'}: holds a {type(cfg).__name__}, not a config (a mapping "
            "of keys); the run directory was changed after rodsim wrote it"
        )
    summary = read_table(path / "summary.csv")
    row = summary.iloc[0] if len(summary) else pd.Series(dtype=object)
    keep = [c for c in row.index if "." not in c]  # the config's columns are in .config
    tables = {
        k: read_table(path / f"{k}.csv") for k in EXTRA_TABLES if (path / f"{k}.csv").exists()
    }
    marker = read_json(path / ".rodsim-run") or {}
    return Run(
        cfg,
        row[keep].astype(object),
        read_table(path / "timeseries.csv"),
        read_table(path / "events.csv"),
        read_table(path / "shapes.csv"),
        tables,
        meta,
        as_number(meta.get("wall_time_s")),
        path,
        marker.get("options"),
    )


def finished_run(
    cfg: dict, result: dict, wall: float, options: dict, target, force: bool = False
) -> Run:
    """The :class:`Run` of a command's result, written into its checked ``target``
    (:func:`rodsim.files.outputs.check_run_dir`) when there is one, if it still may be."""
    out = Run.from_result(cfg, result, wall, options)
    if target is not None:
        files = run_files(cfg, result, out.wall_time, options)
        write_atomically(target.path, files, replaceable(cfg, force, options))
        out.path = target.path
        out.meta = read_json(target.path / "meta.json") or {}
    return out
