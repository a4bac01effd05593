"""Time stepping: the quasi-static model (one equilibrium per evaluation of ``d kappa0/dt``),
the schemes (:mod:`~rodsim.stepping.steppers`), the one time loop of every scene
(:mod:`~rodsim.stepping.timeloop`), and a run's error estimates: the beam's embedded global
error, the verdicts on the time step and the mesh part (:mod:`~rodsim.stepping.mesh_error`).

Layer 3: imports from rodsim.core, rodsim.mechanics and rodsim.kernels.
"""
