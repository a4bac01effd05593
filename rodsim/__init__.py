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
  sweeps that return the matplotlib figure (:mod:`rodsim.api.drawing`).

The library is built in layers, each importing only from those below it
(``docs/architecture.md``; ``tests/test_layers.py`` keeps them):

* foundations -- :mod:`~rodsim.core.conventions` (units, signs), :mod:`~rodsim.core.status`
  (statuses, regimes), :mod:`~rodsim.core.registry` (what a config can name),
  :mod:`~rodsim.core.records`, :mod:`~rodsim.core.safeyaml`, :mod:`~rodsim.core.version`;
* numerics -- :mod:`~rodsim.mechanics.rod`, :mod:`~rodsim.mechanics.constraints`,
  :mod:`~rodsim.mechanics.linalg`,
  :mod:`~rodsim.mechanics.stability`, :mod:`~rodsim.mechanics.equilibrium`,
  :mod:`~rodsim.mechanics.light`,
  :mod:`~rodsim.mechanics.prescribed`, :mod:`~rodsim.kernels.jit` and
  :mod:`~rodsim.kernels.backend`,
  :mod:`~rodsim.mechanics.elastica` and :mod:`~rodsim.mechanics.theory` (exact and analytic
  references);
* models -- :mod:`~rodsim.stepping.dynamics`, :mod:`~rodsim.stepping.steppers`,
  :mod:`~rodsim.stepping.timeloop`,
  :mod:`~rodsim.stepping.accuracy`, :mod:`~rodsim.scenes.ring_contact`,
  :mod:`~rodsim.bifurcation.travelling`,
  :mod:`~rodsim.bifurcation.continuation`;
* scenes -- :mod:`rodsim.scenes` (the protocol, the clamped beam, the ring);
* runs -- :mod:`~rodsim.runs.config`, :mod:`~rodsim.runs.runner`,
  :mod:`~rodsim.bifurcation.steady_ring`,
  :mod:`~rodsim.runs.snap_onset`, :mod:`~rodsim.runs.schema_table`,
  :mod:`~rodsim.runs.example_configs`;
* files and sweeps -- :mod:`~rodsim.files.outputs`, :mod:`~rodsim.files.jobs`,
  :mod:`~rodsim.sweeps.campaign`,
  :mod:`~rodsim.sweeps.executors`, :mod:`~rodsim.sweeps.worker`, :mod:`~rodsim.sweeps.warmup`,
  :mod:`~rodsim.plots.common`,
  :mod:`~rodsim.plots.run_plots`, :mod:`~rodsim.plots.sweep_plots`, :mod:`~rodsim.plots.figures`;
* front doors -- :mod:`~rodsim.api` and :mod:`~rodsim.api.drawing` (re-exported here) and the
  command line,
  :mod:`rodsim.cli`.
"""

from rodsim.core.version import __version__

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
"""The names of :mod:`rodsim.api.drawing` (figures) this package offers, loaded on first use."""

__all__ = ["__version__", *API, *DRAWING]


def __getattr__(name: str):
    """The API, imported on first use: ``import rodsim`` (and ``rodsim --help``) stays fast,
    without numpy, scipy, pandas or the kernels."""
    if name in API:
        from rodsim import api  # deferred: see the docstring

        return getattr(api, name)
    if name in DRAWING:
        from rodsim.api import drawing  # deferred: see the docstring

        return getattr(drawing, name)
    raise AttributeError(f"module 'rodsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *API, *DRAWING})
