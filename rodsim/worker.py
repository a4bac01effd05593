"""The preloaded state of a sweep's worker server (``multiprocessing``'s forkserver).

Importing this module imports what a run needs and loads the compiled kernels
(:func:`rodsim.backend.warm`), so that each run forked from the server starts in
milliseconds instead of importing numpy, pandas and numba and loading the kernels again.
"""

import os

from rodsim import backend, outputs, runner  # noqa: F401 - imported for the workers

if os.environ.get(backend.ENV, "compiled") == "compiled":
    backend.warm()
outputs._git_commit()  # once, for every run forked from here
