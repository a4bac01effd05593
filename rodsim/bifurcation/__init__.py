"""Steady states, their branches and the boundaries where they end: the ring's rolling wave
(:mod:`~rodsim.bifurcation.travelling`) and its branch (``ring.method: steady``,
:mod:`~rodsim.bifurcation.steady_ring`), the arclength continuation with its folds and Hopf
points, the lit beam's rest state (:mod:`~rodsim.bifurcation.lit_state`), the augmented systems
of its fold and Hopf point (:mod:`~rodsim.bifurcation.lit_systems`) followed along a parameter
(:mod:`~rodsim.bifurcation.lit_boundary`), and the regime boundaries as curves.

Layer 5: imports from rodsim.core, mechanics, kernels, stepping and scenes.
"""
