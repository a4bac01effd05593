"""Steady states, their branches, the flapping cycle and the boundaries where they end: the
ring's rolling wave (:mod:`~rodsim.bifurcation.travelling`) and its branch (``ring.method: steady``,
:mod:`~rodsim.bifurcation.steady_ring`), the arclength continuation with its folds and Hopf
points, the lit beam's rest state (:mod:`~rodsim.bifurcation.lit_state`), the augmented systems
of its fold and Hopf point (:mod:`~rodsim.bifurcation.lit_systems`) followed along a parameter
(:mod:`~rodsim.bifurcation.lit_boundary`), the regime boundaries as curves, and the flapping
cycle as the fixed point of its return map (:mod:`~rodsim.bifurcation.cycle_map`,
:mod:`~rodsim.bifurcation.cycle`).

Layer 5: imports from rodsim.core, mechanics, kernels, stepping and scenes.
"""
