"""The version of rodsim (stamped in every run's ``meta.json``)."""

__version__ = "0.1.0"
