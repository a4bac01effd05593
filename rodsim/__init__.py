"""rodsim: discrete elastic rod simulations of light-driven (photo-active LCN) strips.

Library layout (numerics and scenes; no command-line code here).  Data flows one way:
config -> scene -> time loop -> records -> tables.

* :mod:`rodsim.conventions` -- units, signs and angle conventions, in one place;
* :mod:`rodsim.rod` -- the discrete rod: geometry, bending energy, gradient, Hessian;
* :mod:`rodsim.constraints` -- end position, ring closure, fixed angles;
* :mod:`rodsim.linalg` -- O(N) bordered tridiagonal (KKT) solves and inertia counts;
* :mod:`rodsim.equilibrium` -- constrained Newton solver;
* :mod:`rodsim.stability` -- reduced-Hessian eigenvalues (supplement, section B);
* :mod:`rodsim.light`, :mod:`rodsim.prescribed` -- what drives the natural curvature;
* :mod:`rodsim.dynamics` -- the quasi-static model (an equilibrium per evaluation);
* :mod:`rodsim.steppers`, :mod:`rodsim.timeloop` -- the schemes and the one time loop;
* :mod:`rodsim.scenes` -- the Scene protocol (``base``), the clamped beam, the ring;
* :mod:`rodsim.status` -- status and regime vocabularies;
* :mod:`rodsim.elastica`, :mod:`rodsim.theory` -- exact and analytic references;
* :mod:`rodsim.config`, :mod:`rodsim.runner`, :mod:`rodsim.accuracy` -- configs, runs and
  their error estimates;
* :mod:`rodsim.outputs`, :mod:`rodsim.sweep` -- files and sweeps.
"""

__version__ = "0.1.0"
