"""Running parameter sweeps: many runs in lockstep, into one store.

    spec      the sweep file and its grid of runs
    driver    a sweep run locally or on a Dask cluster, its progress written
              as it goes, resumable from every run's last written generation
    plan      its cells, runs, shards and estimated time, without running
    calibrate this device's pace for the estimate: one build and launches
              of a shard's size
    outside   the runs of a cell an outside optimiser drives
    lockstep  a shard's runs, one launch a generation, in slices
    flock     runs bred together as whole arrays, from generation 0 or
              their checkpoints
    packing   a flock's genomes packed into one launch
    dask      the Dask client and worker sides: a shard's slices
    address   a Dask scheduler's address, checked before anything connects
    preload   warms a Dask worker's imports
    store     a sweep's runs written into its results file (through
              stickles.results.write), its sweeps read back as specs
    resumed   a sweep's run finished by `stickles evolve --resume`
    cli       `stickles sweep run` and `stickles worker`

Reading a sweep's results (status, the live page, exports, report, claims)
is stickles.report's.
"""
