"""Units, sign and angle conventions of rodsim, in one place.

Every other module refers here instead of restating these rules.

Units
-----
* Lengths are in units of the strip length ``L`` (a config may set ``rod.length``; the
  library then works with that length directly, nothing is rescaled behind your back).
* Bending stiffness ``B`` (default 1) sets the unit of energy ``B / L`` and of force
  ``B / L**2``; moments are in ``B / L``.
* Time is in units of the natural-curvature relaxation time ``tau``.
* The light intensity ``Lambda`` is a curvature, in ``1 / L``.

Angles
------
* ``theta`` (segment angle) is measured counter-clockwise from the horizontal axis ``e1``,
  in radians.  Node positions follow from inextensibility,
  ``x_n = x_1 + sum_{i<n} h (cos theta^i, sin theta^i)`` (supplement, section A).
* The natural curvature ``kappa0`` is stored per joint as a *curvature* (1/L).  The energy
  uses the natural turning angle ``l_j * kappa0_j`` where ``l_j`` is the length attached to
  joint ``j``; see :mod:`rodsim.rod`.
* ``theta_I`` is the angle of the light from the downward vertical: ``theta_I = 0`` is light
  straight down, ``theta_I > 0`` tilts the propagation direction toward ``+e1``.  Mirroring
  ``theta_I -> -theta_I`` mirrors the motion (x -> -x, theta -> pi - theta).
* ``Lambda > 0``: a lit face contracts and the strip bends toward the light;
  ``Lambda < 0``: a lit face expands.

Forces
------
* A multiplier ``lam`` of a constraint ``c(theta) = 0`` enters the Lagrangian as
  ``E + lam . c``.  The physical reaction exerted by the constraint on the rod is ``-lam``:
  for an end-position constraint ``x_N - x_1 = target`` it is the force applied by the
  support on the last node, in ``B / L**2`` (so a compressed beam has ``force_x < 0``).
"""

from __future__ import annotations

DEFAULT_LENGTH: float = 1.0
"""Default strip length ``L``."""

DEFAULT_STIFFNESS: float = 1.0
"""Default bending stiffness ``B``."""
