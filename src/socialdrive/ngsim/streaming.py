"""The streaming defaults of the NGSIM reader, in a module that imports nothing (no pandas).

The CLI reads :data:`DEFAULT_CHUNKSIZE` for its ``--chunksize`` default at start-up; the
reader, the store, the pipeline and the benchmark use the same constant.  (The package's
``__init__`` imports its submodules lazily, so ``import socialdrive.ngsim.streaming`` stays
light.)
"""

#: Rows per chunk: about 15 MB per copy of a parsed chunk (18 fields of 8 bytes).
DEFAULT_CHUNKSIZE = 100_000
