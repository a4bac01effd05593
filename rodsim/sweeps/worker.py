"""The preloaded state of a sweep's worker server (``multiprocessing``'s forkserver).

Importing this module imports what a run needs and loads the compiled kernels (numba's JIT
kernels by :func:`rodsim.sweeps.warmup.warm`; the ahead-of-time ones need no warming), so that each
run forked from the server starts in milliseconds instead of importing numpy and pandas and
loading the kernels again.
"""

import os

from rodsim.core import provenance
from rodsim.kernels import aot, backend  # noqa: F401 - for the workers
from rodsim.sweeps import warmup

# numba's JIT kernels load (or compile) on their first call: call them all here, once; the
# kernels built ahead of time (rodsim.kernels.aot) load in a millisecond and need no warming
if os.environ.get(backend.ENV, "compiled") == "compiled" and aot.load() is None:
    warmup.warm()
provenance.git_commit()  # once, for every run forked from here
provenance.version_of("pandas")  # likewise, for meta.json
provenance.version_of("scipy")
