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

One verb a module: :mod:`~rodsim.api.configs` (configure, show, schema, examples, init),
:mod:`~rodsim.api.runs` (run, :class:`Run`), :mod:`~rodsim.api.loading` (load),
:mod:`~rodsim.api.sweeps` (sweep, :class:`Sweep`), :mod:`~rodsim.api.branches` (steady,
:class:`SteadyBranch`), :mod:`~rodsim.api.onsets` (onset), :mod:`~rodsim.api.boundaries`
(boundary), :mod:`~rodsim.api.cycles` (cycle) and :mod:`~rodsim.api.drawing` (the figures:
plot, figure, animate, savefig).
A single run loads none of what only the other verbs need (the sweep's process pool, the
onset's search, the boundaries): those import it when called.

Layer 10 (the top, with the package's face and the command line): imports from every folder
below.
"""

from rodsim.api.boundaries import boundary
from rodsim.api.branches import SteadyBranch, steady
from rodsim.api.configs import configure, examples, init, schema, show
from rodsim.api.cycles import cycle
from rodsim.api.loading import load
from rodsim.api.onsets import onset
from rodsim.api.runs import Run, run
from rodsim.api.sweeps import Sweep, sweep
from rodsim.files.markers import OutputError
from rodsim.runs.config_rules import ConfigError
from rodsim.sweeps.grid import SweepError

__all__ = [
    "ConfigError",
    "boundary",
    "OutputError",
    "Run",
    "SteadyBranch",
    "Sweep",
    "SweepError",
    "configure",
    "cycle",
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
