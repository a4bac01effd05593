"""The rodsim command-line layer (installed as ``rodsim.cli``)."""
