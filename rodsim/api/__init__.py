"""rodsim from Python: :func:`run`, :func:`load`, :func:`sweep`, :func:`steady`,
:func:`onset`, and their result objects.

The command line is a thin layer over these functions: ``rodsim run`` is :func:`run` then
:meth:`Run.save`, ``rodsim sweep`` is :func:`sweep`.  A config is given as a path, a YAML
string or a dict; overrides as a dict of dotted keys (``{"light.intensity": -6}``) or of
sections (``{"light": {"intensity": -6}}``), or as the command line's ``KEY=VALUE`` strings.
Invalid input raises one :class:`ConfigError` (a ``ValueError``) listing every problem, with
the command line's messages.

>>> import rodsim
>>> r = rodsim.run("configs/default.yaml", {"time.t_end": 5})     # doctest: +SKIP
>>> r.ok, r.headline                                                 # doctest: +SKIP

Layer 10 (the top, with the package's face and the command line): imports from every folder
below.
"""

from __future__ import annotations

import copy
import math
import numbers
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from rodsim.core.registry import SCENES
from rodsim.core.status import BEAM_CURVES, BOUNDARY_RTOL
from rodsim.core.table import as_frame, pd, swept_keys
from rodsim.files.jobs import run_and_write
from rodsim.files.outputs import (
    EXTRA_TABLES,
    OutputError,
    check_run_dir,
    check_sweep_dir,
    is_run_dir,
    is_sweep_dir,
    missing_files,
    read_config_file,
    read_json,
    replaceable,
    run_files,
    write_atomically,
)
from rodsim.plots.notebook import branch_html, run_html, sweep_html
from rodsim.runs import schema_table
from rodsim.runs.arguments import (
    check_callable,
    check_count,
    check_flag,
    check_keys,
    check_mapping,
    check_number,
    check_path,
    check_plain,
    check_progress,
)
from rodsim.runs.config import (
    ConfigError,
    config_yaml,
    parse_config_bytes,
    parse_overrides,
    read_raw,
    resolve,
)
from rodsim.runs.runner import TABLES
from rodsim.runs.runner import run as run_config
from rodsim.stepping.accuracy import HEADLINE_LABELS, judged_by, length_unit, unit_text
from rodsim.sweeps.grid import MAX_RUNS, SweepError

if TYPE_CHECKING:
    from rodsim.sweeps.campaign import Reporter

# A single run loads none of what only the other front doors need: the sweep's machinery
# (rodsim.sweeps.campaign, rodsim.sweeps.executors: multiprocessing, 25 ms), the steady ring's
# branch,
# the onset's search, the regime boundaries, the shipped examples.  Those functions import
# them when called (tests/test_layers.py, DEFERRABLE).

__all__ = [
    "ConfigError",
    "boundary",
    "OutputError",
    "Run",
    "SteadyBranch",
    "Sweep",
    "SweepError",
    "configure",
    "examples",
    "init",
    "load",
    "onset",
    "run",
    "schema",
    "show",
    "steady",
    "sweep",
]

LOCAL_WORKER_LIMIT = 2
"""The local pool runs at most this many workers (and at most one per core)."""


# ----------------------------------------------------------------------------- configs


def _split_overrides(overrides: Any) -> tuple[list[str], dict[str, Any]]:
    """``(KEY=VALUE strings, {dotted key or section: value})`` of the overrides given."""
    if overrides is None:
        return [], {}
    if isinstance(overrides, Mapping):
        bad = [k for k in overrides if not isinstance(k, str) or not k]
        if bad:
            raise ConfigError([f"{k!r}: an override key must be a dotted config key" for k in bad])
        return [], dict(overrides)
    if isinstance(overrides, str):
        return [overrides], {}
    if isinstance(overrides, Sequence) and all(isinstance(o, str) for o in overrides):
        return list(overrides), {}
    raise ConfigError(
        [
            f"overrides: {type(overrides).__name__} given; expected a dict of config keys "
            "or a list of KEY=VALUE strings"
        ]
    )


def with_accuracy(overrides: Any, accuracy: Any) -> Any:
    """``overrides`` with ``time.accuracy`` set to ``accuracy`` (the ``accuracy=`` of
    :func:`run`, :func:`sweep`, :func:`onset` and :func:`boundary`), if it is given; the
    config's rule checks the value as any other's."""
    if accuracy is None:
        return overrides
    if overrides is None:
        return {"time.accuracy": accuracy}
    if isinstance(overrides, Mapping):
        return {**overrides, "time.accuracy": accuracy}
    if isinstance(overrides, str):
        return [overrides, f"time.accuracy={accuracy!r}"]
    if isinstance(overrides, Sequence):
        return [*overrides, f"time.accuracy={accuracy!r}"]
    return overrides  # refused by configure, with its type


def _source(config: Any) -> tuple[dict, str, Path | None]:
    """``(raw mapping, source name, folder a table file is relative to)`` of a config."""
    if isinstance(config, Mapping):
        if not config:
            raise ConfigError(["config: config is empty (start from `rodsim init`)"])
        return copy.deepcopy(dict(config)), "config", _working_dir()
    if isinstance(config, Path) or (
        isinstance(config, str) and "\n" not in config and not _looks_like_yaml(config)
    ):
        p = Path(config)
        return read_raw(p), str(p), p.parent
    if isinstance(config, str):
        return parse_config_bytes(config.encode(), "<string>"), "<string>", _working_dir()
    raise ConfigError(
        [f"config: {type(config).__name__} given; expected a path, a YAML string or a dict"]
    )


def _working_dir() -> Path | None:
    """The folder a relative table file is read from: the working directory, or None where it
    was removed (an absolute path still works; a relative one is then refused as missing)."""
    try:
        return Path.cwd()
    except OSError:
        return None


def _looks_like_yaml(text: str) -> bool:
    """A one-line string is YAML (``"scene: ring"``) rather than a path if it holds ``: ``
    or a flow mapping and names no file."""
    if not (": " in text or text.strip().startswith("{")):
        return False
    try:
        return not Path(text).exists()
    except OSError:  # not a possible file name (too long): text
        return True


def configure(config: Any, overrides: Any = None) -> dict[str, Any]:
    """The resolved config: defaults filled in, overrides applied, everything validated.

    Parameters
    ----------
    config : str, Path or dict
        A YAML file, a YAML document (``"scene: ring\\nlight: {intensity: 1}"``) or a
        mapping.
    overrides : dict or list of str, optional
        Dotted keys (``{"light.intensity": -6}``), sections (``{"light": {...}}``, merged)
        or ``KEY=VALUE`` strings.

    Raises
    ------
    ConfigError
        Listing every problem (dotted key, value, rule).
    """
    if isinstance(config, Mapping):
        check_plain("config", config)
    if isinstance(overrides, (Mapping, list, tuple)):
        check_plain("overrides", overrides)
    strings, values = _split_overrides(overrides)
    raw, source, base = _source(config)
    return resolve(raw, strings, source, base, values=values)


# ----------------------------------------------------------------------------- one run


def _headline_text(name: str, value: Any, error: Any, length: str = "L") -> str:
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
        return {k: _number(self._summary.get(k)) for k in names}

    @property
    def errors(self) -> dict[str, float]:
        """The estimated error of each headline quantity (its units)."""
        err = {"onset_intensity": "onset_error"}
        return {
            k: _number(self._summary.get(err.get(k, f"{k}_error"))) for k in self._headline_names()
        }

    def _headline_names(self) -> tuple[str, ...]:
        if "boundary" in self._tables:  # a curve: its points are in tables["boundary"]
            return ()
        if "onset_intensity" in self._summary:
            return ("onset_intensity",)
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
        parts += [_headline_text(k, v, errs.get(k), unit) for k, v in self.headline.items()]
        if self.message and not self.ok:
            parts.append(f"reason: {self.message}")
        where = f", {self.path}" if self.path is not None else ""
        return f"<rodsim.Run {scene}: {', '.join(parts)}{where}>"


def _number(v: Any) -> float:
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


# ----------------------------------------------------------------------------- reading back


def _read_table(path: Path) -> pd.DataFrame:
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


def _load_run(path: Path) -> Run:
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
    summary = _read_table(path / "summary.csv")
    row = summary.iloc[0] if len(summary) else pd.Series(dtype=object)
    keep = [c for c in row.index if "." not in c]  # the config's columns are in .config
    tables = {
        k: _read_table(path / f"{k}.csv") for k in EXTRA_TABLES if (path / f"{k}.csv").exists()
    }
    marker = read_json(path / ".rodsim-run") or {}
    return Run(
        cfg,
        row[keep].astype(object),
        _read_table(path / "timeseries.csv"),
        _read_table(path / "events.csv"),
        _read_table(path / "shapes.csv"),
        tables,
        meta,
        _number(meta.get("wall_time_s")),
        path,
        marker.get("options"),
    )


def load(directory: str | Path) -> Run | Sweep:
    """Read a run directory (-> :class:`Run`) or a sweep directory (-> :class:`Sweep`) back.

    Raises
    ------
    FileNotFoundError
        If ``directory`` is neither, or a run directory lacks a file its meta.json lists.
    ValueError
        If one of its tables is not a table rodsim wrote (emptied, truncated).
    """
    path = check_path("directory", directory, optional=False)
    if is_sweep_dir(path):
        return Sweep(path)
    if is_run_dir(path):
        return _load_run(path)
    raise FileNotFoundError(f"{path}: not a rodsim run or sweep directory")


def show(config: Any, overrides: Any = None, all: bool = False) -> str:
    """The resolved config as YAML (``rodsim show``): only the keys its run reads (not the
    other scene's section, nor the other drive's), or every key with ``all``.  The text is a
    config: :func:`run` of it runs the same."""
    return config_yaml(configure(config, overrides), all=all)


def schema(filter: str | None = None, json: bool = False) -> pd.DataFrame | dict:
    """Every config key (``rodsim schema``): a table of key, section, type, default, unit,
    allowed values and description, or with ``json`` the JSON Schema.  ``filter``: a
    section, a dotted key or a word of the keys' names or descriptions; ``ValueError`` with
    a suggestion when nothing matches."""
    return schema_table.schema_json(filter) if json else schema_table.schema(filter)


def examples() -> pd.DataFrame:
    """The example configs shipped with rodsim (``rodsim init --list``): name, short name,
    description and text."""
    from rodsim.runs import example_configs  # deferred: see the imports

    return example_configs.examples()


def init(name: str, output: str | Path | None = None) -> Path:
    """Write the example config ``name`` (``beam``, ``ring`` or a name of :func:`examples`) to
    ``output`` (default ``NAME.yaml`` here), never over an existing file (``FileExistsError``);
    ``ValueError`` with a suggestion for an unknown name."""
    from rodsim.runs import example_configs  # deferred: see the imports

    if not isinstance(name, str):
        raise ConfigError([f"name: {type(name).__name__} given; expected an example's name"])
    return example_configs.write_example(name, check_path("output", output))


# ----------------------------------------------------------------------------- sweeps


class Sweep:
    """A sweep directory: ``results`` (one row per run), ``events`` (every snap, with its
    ``run_id``), and each run by :meth:`run`."""

    def __init__(self, path: Path, interrupted: bool = False) -> None:
        self.path = Path(path)
        self.interrupted = interrupted
        self.results = _read_table(self.path / "results.csv")
        self.events = _read_table(self.path / "events.csv")
        self.recovered = 0  # runs read from runs/ that results.csv does not list
        from rodsim.sweeps.campaign import finished_runs  # deferred: see the imports

        found = finished_runs(self.path, self.results)
        if len(found):
            self.recovered = len(found)
            self.results = pd.concat([self.results, found], ignore_index=True)

    @property
    def ok(self) -> bool:
        """True when every run is ``ok``."""
        return bool(len(self.results)) and bool((self.results["status"] == "ok").all())

    @property
    def tally(self) -> dict[str, int]:
        """How many runs have each status."""
        if not len(self.results):
            return {}
        return {str(k): int(v) for k, v in self.results["status"].value_counts().items()}

    def run(self, which: int | str) -> Run:
        """A run of the sweep, by ``run_id`` or ``key``."""
        res = self.results
        rows = res[res["run_id"] == which] if isinstance(which, int) else res[res["key"] == which]
        if not len(rows):
            raise KeyError(f"{self.path}: no run {which!r}")
        return _load_run(self.path / "runs" / str(rows.iloc[0]["key"]))

    def __len__(self) -> int:
        return len(self.results)

    def _repr_html_(self) -> str:
        """A notebook's view: the tally, and each run's swept values, status, regime and
        headlines with their errors (the first :data:`rodsim.plots.notebook.MAX_ROWS`)."""
        from rodsim.sweeps.campaign import run_status, tally_text  # deferred: see the imports

        rows = [{**r, "run_status": run_status(r)} for r in self.results.to_dict("records")]
        title = tally_text(self.results).removeprefix("tally: ") if rows else "no runs"
        return sweep_html(title, rows, swept_keys(self.results), self.path)

    def __repr__(self) -> str:
        """``<rodsim.Sweep DIR: 8 runs: 6 ok, 1 inaccurate, 0 failed, 1 unstable; regimes:
        ...>`` (:func:`rodsim.sweeps.campaign.tally_text`)."""
        from rodsim.sweeps.campaign import tally_text  # deferred: see the imports

        tally = tally_text(self.results).removeprefix("tally: ")
        tally = tally if len(self.results) else "no runs"
        note = ", interrupted" if self.interrupted else ""
        if self.recovered:
            note += f"; {self.recovered} finished runs read from runs/ (not in results.csv)"
        return f"<rodsim.Sweep {self.path}: {tally}{note}>"


def local_workers(requested: int | None) -> int:
    """The workers of the local pool: ``requested`` capped at ``min(2, cores)``."""
    cap = max(1, min(LOCAL_WORKER_LIMIT, os.cpu_count() or 1))
    if requested is None:
        return cap
    if isinstance(requested, bool) or not isinstance(requested, numbers.Integral):
        raise SweepError(f"workers {requested!r}: a whole number of processes")
    if requested < 1:
        raise SweepError(f"workers {requested}: must be at least 1")
    return min(int(requested), cap)


def sweep(
    config: Any,
    grid: Mapping[str, Any],
    *,
    overrides: Any = None,
    workers: int | None = None,
    output: str | Path | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    zip_keys: Sequence[str] = (),
    force: bool = False,
    retry_failed: bool = False,
    max_runs: int = MAX_RUNS,
    progress: bool | Callable = True,
    accuracy: float | None = None,
) -> Sweep:
    """Run ``config`` over a grid of parameters, each run in its own process.

    A script that calls it needs no ``if __name__ == "__main__":`` guard: the workers are
    started without the script (they run plain configs), so its top level runs once.

    Parameters
    ----------
    config, overrides
        As :func:`configure` (the overrides apply to every run).
    grid : dict
        Dotted keys -> values: a list, one value, or an expression as on the command line
        (``"linspace(0.1, 1.4, 27)"``).
    workers : int, optional
        Processes of the local pool (default and limit: ``min(2, cores)``).
    output : str or Path, optional
        The sweep directory (default ``outputs/<config stem>-sweep``); an earlier sweep there
        is resumed: its finished runs are not run again.
    executor : {"local", "dask"}
        The local process pool, or a Dask cluster (``scheduler``: its address; default a
        local cluster).
    zip_keys : list of str
        Swept keys that advance together instead of in a product.
    force, retry_failed : bool
        Rerun every run / the runs that failed before.
    max_runs : int
        Refuse grids of more runs.
    progress : bool or callable
        A progress bar (a notebook's or a terminal's), or ``on_done(task, status, error)``.
    accuracy : float, optional
        ``time.accuracy`` for every run (see :func:`run`).

    Returns
    -------
    Sweep
        Also when interrupted (``Sweep.interrupted``): what finished is kept.
    """
    check_mapping("grid", grid)
    output = check_path("output", output)
    zip_keys = check_keys("zip_keys", zip_keys)
    force, retry_failed = check_flag("force", force), check_flag("retry_failed", retry_failed)
    max_runs = check_count("max_runs", max_runs, 1, 10**8)
    progress = check_progress("progress", progress)
    if not isinstance(executor, str) or executor not in ("local", "dask"):
        raise SweepError(f"executor {executor!r}: expected local or dask")
    if scheduler and executor != "dask":
        raise SweepError("scheduler: only with executor dask")
    from rodsim.sweeps import campaign  # deferred: see the imports
    from rodsim.sweeps.executors import connect_dask  # deferred: see the imports

    overrides = with_accuracy(overrides, accuracy)
    tasks, keys, out = plan_sweep(config, grid, overrides, zip_keys, max_runs, output)
    nworkers = local_workers(workers)
    todo, status = campaign.split_cached(tasks, out, force, retry_failed, _warn)
    dask = connect_dask(scheduler, nworkers) if executor == "dask" and todo else (None, None)
    bar, on_done = _progress(progress, len(todo))
    try:
        _, stop = campaign.run_planned(out, tasks, keys, todo, status, nworkers, dask, on_done)
    finally:
        if bar is not None:
            bar.close()
    return Sweep(out, interrupted=stop is not None)


def plan_sweep(config, grid, overrides=None, zip_keys=(), max_runs=MAX_RUNS, output=None):
    """``(tasks, swept keys, checked sweep directory)`` of a sweep, before anything runs."""
    from rodsim.sweeps import campaign  # deferred: see the imports

    strings, values = _split_overrides(overrides)
    raw, source, base = _source(config)
    values = {**parse_overrides(strings), **values}
    axes = grid if isinstance(grid, list) else campaign.axes_of_grid(grid, max_runs)
    tasks, keys = campaign.plan(raw, source, base, axes, zip_keys, max_runs, values, _warn)
    stem = Path(source).stem if source not in ("config", "<string>") else "sweep"
    out = check_sweep_dir(Path(output) if output is not None else Path("outputs") / f"{stem}-sweep")
    return tasks, keys, out


def _warn(text: str) -> None:
    print(text, file=sys.stderr)


def _progress(progress: bool | Callable | Reporter, total: int):
    """``(bar, on_done)`` of a sweep's progress.

    ``progress`` is True (a tqdm bar, a notebook's or a terminal's, whose postfix is the line
    of the last run finished, :func:`rodsim.sweeps.campaign.describe_row`, then the tally,
    :func:`rodsim.sweeps.campaign.tally_text`), False, a :class:`rodsim.sweeps.campaign.Reporter`
    (its
    ``on_run`` is given each run's ``results.csv`` row and line as a
    :class:`~rodsim.sweeps.campaign.Finished`, the cached runs' first) or a callable
    ``on_done(task, status, error)``.
    """
    from rodsim.sweeps.campaign import Finished, Reporter  # deferred: see the imports

    if isinstance(progress, Reporter) or callable(progress):
        return None, progress
    if not progress or not total:
        return None, None
    from tqdm.auto import tqdm  # deferred: tqdm.auto imports asyncio (0.1 s), a run none

    bar = tqdm(total=total, desc="runs")

    def on_run(done: Finished) -> None:
        bar.set_postfix_str(done.text, refresh=False)
        bar.update(1)

    return bar, Reporter(on_run, bar.set_postfix_str, show_cached=False)


# ----------------------------------------------------------------------------- ring, beam


@dataclass(repr=False)
class SteadyBranch:
    """A ring's branch of steady rolling waves in ``theta_I``: ``runs`` (one :class:`Run`
    per ``theta_I`` asked for), ``branch`` (every point the continuation took: theta_I, v,
    stability) and where steady rolling ends (``end_theta_I``, ``end_reason``)."""

    runs: list[Run]
    branch: pd.DataFrame
    wall_time: float

    @property
    def end_theta_I(self) -> float:
        return _number(self.runs[0].summary.get("end_theta_I")) if self.runs else math.nan

    @property
    def end_reason(self) -> str:
        return str(self.runs[0].summary.get("end_reason", "")) if self.runs else ""

    def _repr_html_(self) -> str:
        """A notebook's view: per theta_I asked for, the velocity and its error."""
        summaries = [
            {**r.summary_dict(), "theta_I": r.config["light"]["theta_I"]} for r in self.runs
        ]
        text = repr(self).removeprefix("<rodsim.SteadyBranch ").removesuffix(">")
        return branch_html(text, summaries)

    def __repr__(self) -> str:
        lam = self.runs[0].config["light"]["intensity"] if self.runs else math.nan
        return (
            f"<rodsim.SteadyBranch Lambda L = {lam:g}: {len(self.branch)} branch points, "
            f"{len(self.runs)} runs, ends at theta_I = {self.end_theta_I:.6g} "
            f"({self.end_reason or '-'})>"
        )


def steady(
    config: Any, overrides: Any = None, theta_I: float | Sequence[float] | None = None
) -> SteadyBranch:
    """The steady rolling of a ring, solved directly (``ring.method: steady``): one
    continuation in ``theta_I`` from 0 through every ``theta_I`` asked for (default: the
    config's) and on to where steady rolling ends.

    Returns
    -------
    SteadyBranch
    """
    strings, values = _split_overrides(overrides)
    values = {**parse_overrides(strings), **values, "ring.method": "steady"}
    thetas = [None] if theta_I is None else _as_list(theta_I)
    cfgs = []
    for th in thetas:
        point = values if th is None else {**values, "light.theta_I": th}
        cfgs.append(configure(config, point))
    if any(c["scene"] != "ring" for c in cfgs):
        raise ConfigError(["scene: steady needs a ring (scene: ring)"])
    from rodsim.bifurcation.steady_ring import solve_branch  # deferred: see the imports

    t0 = time.perf_counter()
    results = solve_branch(cfgs)
    wall = (time.perf_counter() - t0) / len(cfgs)
    runs = [Run.from_result(c, r, wall) for c, r in zip(cfgs, results, strict=True)]
    return SteadyBranch(runs, results[0]["branch"], wall * len(cfgs))


def _as_list(x: Any) -> list[float]:
    try:
        return [float(v) for v in x]
    except TypeError:
        return [float(x)]


ONSET_RESOLUTION = 1e-14
"""The smallest ``tol``, relative to ``max_intensity``: a few units of round-off of Lambda."""


def check_onset(cfg: dict, sign: int, max_intensity: float, tol: float, scan: int) -> None:
    """Raise :class:`ConfigError` on a config or a search the onset cannot use."""
    problems = []
    if cfg["scene"] != "clamped" or cfg["drive"] != "light":
        problems.append(
            f"scene: onset needs a clamped beam driven by light (scene: clamped, drive: light); "
            f"got scene {cfg['scene']}, drive {cfg['drive']}"
        )
    elif float(cfg["time"]["t_end"]) <= 0:
        problems.append(
            "time.t_end: onset needs a time run (t_end > 0) to see whether the beam snaps"
        )
    if sign not in (1, -1):
        problems.append(f"sign {sign!r}: must be +1 or -1")
    if not (math.isfinite(max_intensity) and 0 < max_intensity <= 1000):
        problems.append(f"--max {max_intensity:g}: must be in (0, 1000] (1/L)")
    elif not (math.isfinite(tol) and 0 < tol < max_intensity / 2):
        problems.append(f"--tol {tol:g}: must be > 0 and below half of --max")
    elif tol < ONSET_RESOLUTION * max_intensity:
        problems.append(
            f"--tol {tol:g}: below the floating-point resolution of Lambda up to --max "
            f"{max_intensity:g} (at least {ONSET_RESOLUTION * max_intensity:.3g})"
        )
    if not (isinstance(scan, int) and 1 <= scan <= 100):
        problems.append(f"--scan {scan}: must be from 1 to 100")
    if problems:
        raise ConfigError(problems)


def _finished(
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


def onset(
    config: Any,
    overrides: Any = None,
    *,
    sign: int = +1,
    max_intensity: float = 20.0,
    tol: float = 1e-3,
    scan: int = 8,
    output: str | Path | None = None,
    force: bool = False,
    progress: Callable[[dict], None] | None = None,
    accuracy: float | None = None,
) -> Run:
    """The ``|Lambda|`` at which the static beam of ``config`` starts to snap
    (:func:`rodsim.onset.find_onset`: a scan up to ``max_intensity``, then bisection to
    ``tol``).

    Returns
    -------
    Run
        Its ``headline`` is ``onset_intensity`` (1/L, signed), its error the bracket's
        half-width plus the time step's and the mesh's parts
        (:func:`rodsim.runs.snap_onset.onset_errors`); ``tables["onset"]`` lists the probes.
        With ``accuracy`` (``time.accuracy``), it is ``ok`` only within that relative error,
        and the search narrows to a third of it.
    """
    output, force = check_path("output", output), check_flag("force", force)
    sign = check_count("sign", sign, -1, 1)
    max_intensity = check_number("max_intensity", max_intensity, 0.0, 1000.0, lo_open=True)
    tol = check_number("tol", tol, 0.0, lo_open=True)
    scan = check_count("scan", scan, 1, 100)
    progress = check_callable("progress", progress)
    cfg = configure(config, with_accuracy(overrides, accuracy))
    check_onset(cfg, sign, max_intensity, tol, scan)
    options = {"sign": "+" if sign > 0 else "-", "max": max_intensity, "tol": tol, "scan": scan}
    target = check_run_dir(Path(output), cfg, force, options) if output is not None else None
    t0 = time.perf_counter()
    from rodsim.runs.snap_onset import (
        find_onset,
        onset_errors,
        onset_result,
    )  # deferred: see the imports

    acc = float(cfg["time"]["accuracy"])
    found = find_onset(cfg, sign, max_intensity, tol, scan, progress=progress)
    if acc > 0 and found.status == "ok" and found.error > acc * abs(found.intensity) / 3:
        # the search to a third of the accuracy asked for, from its bracket
        tol = acc * abs(found.intensity) / 3
        near = (abs(found.intensity), found.error)
        finer = find_onset(cfg, sign, max_intensity, tol, progress=progress, near=near)
        finer.probes = found.probes + finer.probes
        found = finer
    errors = None
    if found.status == "ok" and math.isfinite(found.intensity):
        errors = onset_errors(cfg, found, sign, max_intensity, tol, progress)
    result = onset_result(found, max_intensity, tol, errors, judged_by(cfg["time"])[1])
    return _finished(cfg, result, time.perf_counter() - t0, options, target, force)


# ----------------------------------------------------------------------------- boundaries


def parse_along(along: Any) -> tuple[str, list[float]]:
    """``(key, values)`` of ``along``: ``"KEY=EXPR"`` (as a sweep's axis), ``{key: values}``
    or ``(key, values)``."""
    if isinstance(along, str) and "=" in along:
        grid = dict([along.split("=", 1)])
    elif isinstance(along, Mapping) and len(along) == 1:
        grid = along
    elif isinstance(along, (tuple, list)) and len(along) == 2 and isinstance(along[0], str):
        grid = {along[0]: along[1]}
    else:
        raise ConfigError([f"along {along!r}: give KEY=EXPR, {{key: values}} or (key, values)"])
    from rodsim.sweeps.campaign import axes_of_grid  # deferred: see the imports

    try:
        key, values = axes_of_grid(grid)[0]
    except SweepError as err:
        raise ConfigError([f"along: {err}"]) from None
    try:
        return key, [float(v) for v in values]
    except (TypeError, ValueError):
        raise ConfigError([f"along {key}: the values must be numbers"]) from None


MAX_BOUNDARY_POINTS = 1000
"""The most values a boundary is traced along: each is one or two Newton solves of an
augmented system, some 0.05 to 0.5 s; a thousand is minutes already."""

MAX_BOUNDARY_NODES = 2001
"""The finest mesh a boundary is traced on: its augmented systems are solved dense, memory
``O(N^2)`` (about 100 MB at N = 2001; N = 20001 would need 10 GB); a finer answer is what
``--accuracy``'s extrapolation in the mesh gives."""


def _boundary_size(cfg: dict, values: Sequence[float]) -> list[str]:
    out = []
    if len(values) > MAX_BOUNDARY_POINTS:
        out.append(
            f"along: {len(values)} values; a boundary is traced along at most "
            f"{MAX_BOUNDARY_POINTS} (each point is a Newton solve)"
        )
    n = int(cfg["rod"]["nodes"])
    if n > MAX_BOUNDARY_NODES:
        out.append(
            f"rod.nodes: {n}; a boundary is traced on at most {MAX_BOUNDARY_NODES} nodes (its "
            "systems are solved dense, memory O(N^2)); --accuracy extrapolates in the mesh"
        )
    return out


def _curves_problems(ring: bool, curves: list[str]) -> list[str]:
    if ring:  # the ring has one curve: say so, not ignore what was asked
        asked = [c for c in curves if c not in ("end-of-rolling",)]
        if asked and list(curves) != list(BEAM_CURVES):
            return [f"curves {', '.join(asked)}: a ring's boundary has one curve, end-of-rolling"]
        return []
    if not curves:
        return [f"curves: none given; give {' and/or '.join(BEAM_CURVES)}"]
    return [
        f"curves {c!r}: expected {' or '.join(BEAM_CURVES)}" for c in curves if c not in BEAM_CURVES
    ]


def boundary_options(key: str, values, sign: int, curves, rtol: float) -> dict[str, Any]:
    """What shapes a boundary's result beside its config (kept in its directory's marker:
    a directory of another ``--along`` is another result)."""
    return {"along": f"{key}={list(values)}", "sign": sign, "curves": list(curves), "rtol": rtol}


def boundary(
    config: Any,
    overrides: Any = None,
    *,
    along: Any,
    sign: int = +1,
    curves: Sequence[str] = BEAM_CURVES,
    rtol: float = BOUNDARY_RTOL,
    max_intensity: float = 100.0,
    output: str | Path | None = None,
    force: bool = False,
    accuracy: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> Run:
    """Regime boundaries traced as curves (``rodsim boundary``;
    :mod:`rodsim.bifurcation.regime_boundary`).

    For a clamped beam: the ``onset`` (the config's arch stops being stable: it must snap)
    and ``return`` (the opposite arch, which it snaps into, stops being stable too: it snaps
    back and flaps) thresholds ``Lambda`` at each value of ``along``, each point one Newton
    solve of a minimally augmented system, with its error (Newton and mesh).  For a ring:
    the ``end-of-rolling`` curve ``theta_H`` along ``light.intensity``,
    each point the wave and its critical eigenvalue solved together
    (:mod:`rodsim.bifurcation.ring_boundary`).

    Parameters
    ----------
    config, overrides
        As :func:`configure`.
    along : str, dict or tuple
        The varied key and its values: ``"light.theta_I=linspace(0.1,1.4,27)"``,
        ``{"clamped.end_distance": [0.9, 0.95]}``.
    sign : {+1, -1}
        The sign of Lambda.
    curves : sequence of {"onset", "return"}
    rtol : float
        A point is ``ok`` when its error is below ``rtol |Lambda|``.  A config with
        ``time.accuracy`` (``rodsim boundary --accuracy``) replaces it by that accuracy, and
        the beam's points are then Richardson's extrapolants from three meshes
        (:func:`rodsim.stepping.mesh_error.extrapolate`, ``extrapolated`` in the table) where those
        are in the asymptotic range.
    max_intensity : float
        The largest ``|Lambda|`` the one-parameter continuation goes to (1/L).
    progress : callable, optional
        Told, as text, of each curve traced on each mesh (the beam's).

    Returns
    -------
    Run
        ``tables["boundary"]`` holds the points
        (:data:`rodsim.bifurcation.regime_boundary.BOUNDARY_COLUMNS`);
        ``summary`` how far each curve got and why it stopped.
    """
    from rodsim.bifurcation import regime_boundary, ring_boundary  # deferred: see the imports

    output, force = check_path("output", output), check_flag("force", force)
    curves = check_keys("curves", curves)
    progress = check_callable("progress", progress)
    sign = check_count("sign", sign, -1, 1)
    rtol = check_number("rtol", rtol, 0.0, 0.5, lo_open=True)
    max_intensity = check_number("max_intensity", max_intensity, 0.0, 1000.0, lo_open=True)
    cfg = configure(config, with_accuracy(overrides, accuracy))
    key, values = parse_along(along)
    ring = cfg["scene"] == "ring"
    problems = (ring_boundary.check_ring if ring else regime_boundary.check_beam)(cfg, key, values)
    problems += _boundary_size(cfg, values) + _curves_problems(ring, curves)
    if sign == 0:
        problems.append("sign 0: +1 or -1")
    if problems:
        raise ConfigError(problems)
    extrapolate = cfg["time"]["accuracy"] > 0  # asked for: rtol is the accuracy, and the
    if extrapolate:  # beam's points are extrapolated from three meshes (rodsim.stepping.mesh_error)
        rtol = float(cfg["time"]["accuracy"])
    options = boundary_options(key, values, sign, ["end-of-rolling"] if ring else curves, rtol)
    target = check_run_dir(Path(output), cfg, force, options) if output is not None else None
    t0 = time.perf_counter()
    if ring:
        result = ring_boundary.ring_result(cfg, key, values, rtol)
    else:
        result = regime_boundary.beam_result(
            cfg, key, values, sign, list(curves), max_intensity, rtol, extrapolate, progress
        )
    return _finished(cfg, result, time.perf_counter() - t0, options, target, force)
