"""A run from its config: the config's rules (defaults, types, limits;
:mod:`~rodsim.runs.config_rules`) and their resolution (:mod:`~rodsim.runs.config`), the
Python API's arguments checked where they enter, the schema's tables, the example configs,
the runner with its error estimate (time step and mesh), the settings that reach a requested
accuracy, and the flapping onset's search.

Layer 6: imports from the layers below (core to bifurcation).
"""
