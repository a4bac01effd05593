"""``python -m rodsim``: the command line (:mod:`rodsim.cli.entry`)."""

from rodsim.cli.entry import main

main()
