"""Parameter sweeps: many runs of the paper's GA, in lockstep, into one store.

spec: the sweep file and its grid; lockstep: a shard's runs, one launch a
generation; store: the sweep's rows in a results file; driver: a sweep run
locally or on a Dask cluster (dask), resumable; report: progress, tables,
plots and exports; stats: the interval over seeds.
"""
