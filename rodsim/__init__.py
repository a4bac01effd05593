"""rodsim: discrete elastic rod simulations of light-driven (photo-active LCN) strips.

From Python (the command line is a thin layer over these; see ``docs/tutorial.md``)::

    import rodsim
    r = rodsim.run("configs/default.yaml", {"light.intensity": -6})
    r.ok, r.headline, r.errors       # status, the scene's headline values and their errors
    r.timeseries                     # pandas DataFrames: timeseries, events, shapes
    r.save("outputs/mine")           # the files of `rodsim run -o outputs/mine`

* :func:`run` -- one run, with its error estimate (-> :class:`Run`);
* :func:`sweep` -- a grid of runs in parallel, cached and resumable (-> :class:`Sweep`);
* :func:`steady` -- a ring's branch of steady rolling waves (-> :class:`SteadyBranch`);
* :func:`onset` -- the light at which a beam starts to snap (-> :class:`Run`);
* :func:`boundary` -- regime boundaries traced as curves (-> :class:`Run`);
* :func:`load` -- a run or sweep directory read back;
* :func:`configure` -- a resolved config; :class:`ConfigError` for any invalid input;
  :func:`show`, :func:`schema`, :func:`examples`, :func:`init` -- what ``rodsim show``,
  ``schema`` and ``init`` print or write;
* :func:`plot`, :func:`figure`, :func:`animate`, :func:`savefig` -- figures of runs and
  sweeps that return the matplotlib figure (:mod:`rodsim.drawing`).

The library is built in layers, each importing only from those below it
(``docs/architecture.md``; ``tests/test_layers.py`` keeps them):

* foundations -- :mod:`~rodsim.conventions` (units, signs), :mod:`~rodsim.status`
  (statuses, regimes), :mod:`~rodsim.registry` (what a config can name),
  :mod:`~rodsim.records`, :mod:`~rodsim.safeyaml`, :mod:`~rodsim.version`;
* numerics -- :mod:`~rodsim.rod`, :mod:`~rodsim.constraints`, :mod:`~rodsim.linalg`,
  :mod:`~rodsim.stability`, :mod:`~rodsim.equilibrium`, :mod:`~rodsim.light`,
  :mod:`~rodsim.prescribed`, :mod:`~rodsim.kernels` and :mod:`~rodsim.backend`,
  :mod:`~rodsim.elastica` and :mod:`~rodsim.theory` (exact and analytic references);
* models -- :mod:`~rodsim.dynamics`, :mod:`~rodsim.steppers`, :mod:`~rodsim.timeloop`,
  :mod:`~rodsim.accuracy`, :mod:`~rodsim.ring_geometry`, :mod:`~rodsim.travelling`,
  :mod:`~rodsim.continuation`;
* scenes -- :mod:`rodsim.scenes` (the protocol, the clamped beam, the ring);
* runs -- :mod:`~rodsim.config`, :mod:`~rodsim.runner`, :mod:`~rodsim.steady_ring`,
  :mod:`~rodsim.snap_onset`, :mod:`~rodsim.schema_table`, :mod:`~rodsim.example_configs`;
* files and sweeps -- :mod:`~rodsim.outputs`, :mod:`~rodsim.jobs`, :mod:`~rodsim.campaign`,
  :mod:`~rodsim.executors`, :mod:`~rodsim.worker`, :mod:`~rodsim.warmup`, :mod:`~rodsim.plots`,
  :mod:`~rodsim.run_plots`, :mod:`~rodsim.sweep_plots`, :mod:`~rodsim.figures`;
* front doors -- :mod:`~rodsim.api` and :mod:`~rodsim.drawing` (re-exported here) and the
  command line,
  :mod:`rodsim.cli`.
"""

from rodsim.version import __version__

API = (
    *("run", "sweep", "steady", "onset", "load", "configure"),
    *("show", "schema", "examples", "init", "boundary"),
    *("Run", "Sweep", "SteadyBranch", "ConfigError", "OutputError", "SweepError"),
)
"""The names of :mod:`rodsim.api` this package offers, loaded on first use (the same as
``rodsim.api.__all__``: ``tests/test_api.py`` checks it)."""

DRAWING = (
    *("plot", "figure", "animate", "savefig", "FIGURES"),
    *("plot_timeseries", "plot_shape", "plot_wave", "plot_map", "plot_branches", "plot_vs"),
)
"""The names of :mod:`rodsim.drawing` (figures) this package offers, loaded on first use."""

__all__ = ["__version__", *API, *DRAWING]


def __getattr__(name: str):
    """The API, imported on first use: ``import rodsim`` (and ``rodsim --help``) stays fast,
    without numpy, scipy, pandas or the kernels."""
    if name in API:
        from rodsim import api  # deferred: see the docstring

        return getattr(api, name)
    if name in DRAWING:
        from rodsim import drawing  # deferred: see the docstring

        return getattr(drawing, name)
    raise AttributeError(f"module 'rodsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *API, *DRAWING})
