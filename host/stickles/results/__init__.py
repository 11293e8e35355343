"""The results file: one SQLite file per run folder or sweep.

Modules: `records` (the rows as Python values, without SQLite), `schema`
(the tables and version upgrades), `write` (the one writer of the tables),
`store` (the `Store`: open, transactions and the reads), `sweeps` (the sweep
tables read back), `elites` (a quality-diversity run's archive tables),
`values` (float64 arrays as checked blobs, JSON objects, the generation-row
check, time stamps), `plain` (an outside optimiser's state as JSON-able data
and back), `lock` (one writing process per file) and `provenance`
(what produced each run: versions, platform, device).
"""
