"""``python -m rodsim``: the command line (:mod:`rodsim.cli.main`)."""

from rodsim.cli.main import main

main(prog_name="rodsim")
