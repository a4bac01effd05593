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
* :func:`cycle` -- the flapping cycle solved as a periodic orbit, with its Floquet multipliers
  (-> :class:`Run`);
* :func:`load` -- a run or sweep directory read back;
* :func:`configure` -- a resolved config; :class:`ConfigError` for any invalid input;
  :func:`show`, :func:`schema`, :func:`examples`, :func:`init` -- what ``rodsim show``,
  ``schema`` and ``init`` print or write;
* :func:`plot`, :func:`figure`, :func:`animate`, :func:`savefig` -- figures of runs and
  sweeps that return the matplotlib figure (:mod:`rodsim.api.drawing`).

The library is its folders, each a layer that imports only from those below it
(``docs/architecture.md``; ``tests/test_layers.py`` reads the layers from the folders):

* :mod:`rodsim.core` -- conventions (units, signs), statuses, registries, records, tables;
* :mod:`rodsim.mechanics` -- the rod and its light, equilibrium, stability, exact references;
* :mod:`rodsim.kernels` -- the compiled kernels (numba) and the backend that chooses them;
* :mod:`rodsim.stepping` -- the quasi-static model, the schemes, the one time loop, the
  error estimates;
* :mod:`rodsim.scenes` -- the Scene protocol, the clamped beam and its snaps, the ring and its
  contact;
* :mod:`rodsim.bifurcation` -- steady states, their branches and the boundaries where they
  end;
* :mod:`rodsim.runs` -- a run from its config (rules, validation, resolution, the runner);
* :mod:`rodsim.files` -- what rodsim writes, and how (markers, atomic writes, CSV text);
* :mod:`rodsim.sweeps` -- a sweep: the grid, the campaign, the process pool and dask;
* :mod:`rodsim.plots` -- figures (matplotlib, optional) and a notebook's view;
* :mod:`rodsim.api` -- the functions above, one verb a module (re-exported here), beside the
  command line, :mod:`rodsim.cli`.
"""

from rodsim.core.version import __version__

API = (
    *("run", "sweep", "steady", "onset", "load", "configure"),
    *("show", "schema", "examples", "init", "boundary", "cycle"),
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
