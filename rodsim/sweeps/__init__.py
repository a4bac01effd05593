"""A sweep of many runs: the grid's expressions (``KEY=linspace(...)``), the campaign as a
whole (plan, reuse, run, tables), the process pool and dask (:mod:`~rodsim.sweeps.executors`),
and the workers that load the kernels once.

Layer 8: imports from the layers below (core to files).
"""
