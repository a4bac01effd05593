"""Units, sign and angle conventions of rodsim, in one place.

Every other module refers here instead of restating these rules.

Units
-----
* Lengths are in one unit throughout, the unit ``rod.length`` is given in (``len`` in the
  schema).  With the default ``rod.length = 1`` that unit is the strip length ``L`` itself,
  and "in units of L" holds literally.  A config that sets ``rod.length: 20`` (a 20 mm
  strip, say) gives every length in that unit, mm -- ``clamped.end_distance``,
  ``light.width``, the positions, mid-heights and velocities it writes -- and ``Lambda`` in
  1/mm; nothing is rescaled behind your back.  The physics depends only on the
  dimensionless numbers :func:`dimensionless` returns (``Lambda L``, ``l_f / L``, ...):
  scaling every length by ``c`` and ``Lambda`` by ``1 / c`` scales the shapes by ``c`` and
  leaves every time (snap times, periods) as it was.
* Bending stiffness ``B`` (default 1) sets the unit of energy ``B / L`` and of force
  ``B / L**2``; moments are in ``B / L``.
* Time is in units of the natural-curvature relaxation time ``tau``.
* The light intensity ``Lambda`` is a curvature, in ``1 / len`` (``1 / L`` by default).

Angles
------
* ``theta`` (segment angle) is measured counter-clockwise from the horizontal axis ``e1``,
  in radians.  Node positions follow from inextensibility,
  ``x_n = x_1 + sum_{i<n} h (cos theta^i, sin theta^i)`` (supplement, section A).
* The natural curvature ``kappa0`` is stored per joint as a *curvature* (1/L).  The energy
  uses the natural turning angle ``l_j * kappa0_j`` where ``l_j`` is the length attached to
  joint ``j``; see :mod:`rodsim.mechanics.rod`.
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


def dimensionless(cfg: dict) -> dict[str, float]:
    """The dimensionless numbers a resolved config's physics depends on: ``Lambda L`` (the
    light's curvature times the strip's length) and, for the beam, ``l_f/L`` (its end
    distance over its length); for a gaussian lamp its ``width/L``.

    >>> dimensionless({"scene": "clamped", "rod": {"length": 2.0},
    ...     "light": {"intensity": 5.0, "profile": "uniform"},
    ...     "clamped": {"end_distance": 1.9}})
    {'Lambda L': 10.0, 'l_f/L': 0.95}
    """
    length = float(cfg["rod"]["length"])
    out = {}
    if cfg.get("drive", "light") == "light":
        out["Lambda L"] = float(cfg["light"]["intensity"]) * length
        if cfg["light"].get("profile") == "gaussian":
            out["width/L"] = float(cfg["light"]["width"]) / length
    if cfg["scene"] == "clamped":
        out["l_f/L"] = float(cfg["clamped"]["end_distance"]) / length
    return out
