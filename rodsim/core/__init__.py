"""The foundations, which import nothing of rodsim: the conventions (units, signs), statuses
and regimes, the registries of what a config can name, records and tables (and their CSV
without pandas), the strict YAML loader, the version and the provenance of a run, Brent's
roots.

Layer 0: imports nothing from rodsim.
"""
