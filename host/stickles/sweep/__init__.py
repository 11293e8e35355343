"""Parameter sweeps: many runs of the paper's GA, in lockstep, into one store.

spec: the sweep file and its grid; lockstep: a shard's runs, one launch a
generation, in slices; store: the sweep's rows in a results file, written
as the runs go; driver: a sweep run locally or on a Dask cluster (dask),
resumable from every run's last written generation; status: progress,
rate and ETA; serve: the live page; results and export: the tables as
rows, DataFrames and files; report: tables, plots and claims; stats: the
interval over seeds.
"""
