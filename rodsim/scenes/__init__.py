"""The scenes: the Scene protocol and run_scene (:mod:`rodsim.scenes.base`), the clamped beam
(:mod:`~rodsim.scenes.clamped`, with its snaps in :mod:`~rodsim.scenes.snap`) and the ring
(:mod:`~rodsim.scenes.ring`).

Importing this package imports every scene, and each registers itself with its config section
in :data:`rodsim.core.registry.SCENES`: a new scene is one file, and one name in the line
below.  The ring's circle, centre of mass, contact with the ground and rolling are
:mod:`~rodsim.scenes.ring_contact`, shared with the steady wave; the beam's snap detection is
:mod:`~rodsim.scenes.snap`.

Layer 4: imports from rodsim.core, mechanics, kernels and stepping.
"""

from rodsim.scenes import clamped, ring  # noqa: F401 - each registers itself
