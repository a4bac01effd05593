"""Figures (matplotlib, optional: ``rodsim[plot]``): the common style and saving
(:mod:`~rodsim.plots.common`), a run's figures, a sweep's maps and curves, the documentation's
figures, and what a notebook shows of a result.

Layer 9: imports from the layers below (core to sweeps).
"""
