"""The rod and its light, as pure functions on arrays: the discrete rod and its bending energy
(:mod:`~rodsim.mechanics.rod`), its constraints, the KKT linear algebra, equilibrium by
constrained Newton, stability on the constraints' tangent space, the light's absorption and
the prescribed programs of natural curvature; and the exact references: the elastica and the
analytic limits (:mod:`~rodsim.mechanics.elastica`, :mod:`~rodsim.mechanics.theory`).

Layer 1: imports from rodsim.core.
"""
