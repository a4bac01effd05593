"""rodsim: discrete elastic rod simulations of light-driven (photo-active LCN) strips.

Library layout (numerics and scenes; no command-line code here):

* :mod:`rodsim.conventions` -- units, signs and angle conventions, in one place;
* :mod:`rodsim.rod` -- the discrete rod: geometry, bending energy, gradient, Hessian;
* :mod:`rodsim.constraints` -- end position, ring closure, fixed angles;
* :mod:`rodsim.linalg` -- O(N) bordered tridiagonal (KKT) solves and inertia counts;
* :mod:`rodsim.equilibrium` -- constrained Newton solver;
* :mod:`rodsim.stability` -- reduced-Hessian eigenvalues (supplement, section B);
* :mod:`rodsim.elastica` -- exact elastica references;
* :mod:`rodsim.scenes` -- the clamped beam and the ring;
* :mod:`rodsim.config`, :mod:`rodsim.runner` -- configs and the run pipeline.
"""

__version__ = "0.1.0"
