"""The results file: one SQLite file per run folder or sweep.

Modules: `store` (the schema, the `Store` with its reads and the lone run's
writes), `elites` (a quality-diversity run's archive tables), `blobs` (float64
arrays as checked blobs), `lock` (one writer per file) and `provenance` (what
produced each run: versions, platform, device).
"""
