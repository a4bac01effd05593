"""Example configs shipped with rodsim (``rodsim init --list``); YAML files only."""
