"""The scenes: the Scene protocol and run_scene (:mod:`rodsim.scenes.base`), the clamped beam
(:mod:`~rodsim.scenes.clamped`, with its snaps in :mod:`~rodsim.scenes.snap`) and the ring
(:mod:`~rodsim.scenes.ring`).

Importing this package imports every scene, and each registers itself with its config section
in :data:`rodsim.registry.SCENES`: a new scene is one file, and one name in the line below.
"""

from rodsim.scenes import clamped, ring  # noqa: F401 - each registers itself
