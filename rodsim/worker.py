"""The preloaded state of a sweep's worker server (``multiprocessing``'s forkserver).

Importing this module imports what a run needs and loads the compiled kernels
(:func:`rodsim.warmup.warm`), so that each run forked from the server starts in milliseconds
instead of importing numpy, pandas and numba and loading the kernels again.
"""

import os

from rodsim import backend, jobs, outputs, warmup  # noqa: F401 - imported for the workers

if os.environ.get(backend.ENV, "compiled") == "compiled":
    warmup.warm()
outputs.git_commit()  # once, for every run forked from here
