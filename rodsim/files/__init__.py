"""What rodsim writes: run and sweep directories, their markers and atomic writes
(:mod:`~rodsim.files.outputs`, :mod:`~rodsim.files.writing`), a job that runs a config and then
writes its directory (:mod:`~rodsim.files.jobs`), and a table's CSV text
(:mod:`~rodsim.files.table_text`).

Layer 7: imports from the layers below (core to runs).
"""
