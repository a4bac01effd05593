"""The compiled kernels (numba) and the backend that chooses them: the rod's Newton and its
linear algebra, geometry and light, the ring's contact, the beam's block of steps and a table's
CSV text, one module each (:mod:`~rodsim.kernels.jit` gathers them); their signatures, the
build ahead of time (``python -m rodsim.kernels.build``) and its loader
(:mod:`~rodsim.kernels.aot`); :mod:`~rodsim.kernels.backend`, the numpy reference or the
compiled kernels behind one interface.  Importing this package loads no numba.

Layer 2: imports from rodsim.core and rodsim.mechanics.
"""
