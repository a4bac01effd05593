"""rodsim: discrete elastic rod simulations of light-driven (photo-active LCN) strips.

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
* runs -- :mod:`~rodsim.config`, :mod:`~rodsim.runner`, :mod:`~rodsim.steady`,
  :mod:`~rodsim.onset`;
* files and sweeps -- :mod:`~rodsim.outputs`, :mod:`~rodsim.jobs`, :mod:`~rodsim.sweep`,
  :mod:`~rodsim.worker`, :mod:`~rodsim.warmup`, :mod:`~rodsim.plots`,
  :mod:`~rodsim.figures`;
* front doors -- this package and the command line, :mod:`rodsim.cli`.
"""

from rodsim.version import __version__

__all__ = ["__version__"]
