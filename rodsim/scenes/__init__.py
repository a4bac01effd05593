"""The scenes: the Scene protocol and run_scene (:mod:`rodsim.scenes.base`), the clamped beam
(:mod:`~rodsim.scenes.clamped`, with its snaps in :mod:`~rodsim.scenes.snap`) and the ring
(:mod:`~rodsim.scenes.ring`)."""
