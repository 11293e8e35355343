"""A sweep's results file filled without simulating anything, through the
file's one writer (stickles.results.write): the live page's tests and its
bench (bench/dashboard_bench.py) watch it grow at the pace they choose.

Each run's best by generation is a seeded random walk upwards; its genomes
and checkpoints are zeros of shape (1, 1, 1, 2), so a replay of a synthetic
run is not meaningful (the page's links are, as routes).
"""

from pathlib import Path

import numpy as np

from stickles.results.lock import WriterLock
from stickles.results.records import Checkpoint, GenerationStats
from stickles.results.store import Store
from stickles.results.write import RunSlice
from stickles.sweep.spec import RunPlan, Sweep
from stickles.sweep.store import mark_running, register

ZEROS = np.zeros((1, 1, 1, 2))


class SyntheticSweep:
    """The writer of sweep `sweep` into results file `db` (it holds the
    file's lock until `close`, so its runs count as running)."""

    def __init__(self, db: Path, sweep: Sweep, seed: int = 0):
        self.sweep = sweep
        self.rng = np.random.default_rng(seed)
        self.lock: WriterLock | None = WriterLock(db).acquire()
        self.store = Store(db)
        register(self.store, sweep)
        self.written = {p.run_id: 0 for p in sweep.runs}
        self.level = {p.run_id: float(self.rng.uniform(0.1, 0.5)) for p in sweep.runs}

    def start(self, plans: list[RunPlan]) -> None:
        """Mark the runs running (their generations written so far go)."""
        mark_running(self.store, self.sweep.sweep_id, plans)
        self.written.update((p.run_id, 0) for p in plans)

    def grow(self, plans: list[RunPlan], gens: int, host: str | None = None) -> None:
        """Write up to `gens` more generations of each run in one
        transaction; a run reaching its last is done, with its sweep row."""
        slices, done = [], []
        for p in plans:
            first = self.written[p.run_id]
            total = p.setup.experiment.total_generations
            last = min(first + gens, total)
            stats = []
            for g in range(first, last):
                self.level[p.run_id] += float(self.rng.exponential(0.05))
                b = self.level[p.run_id]
                stats.append(
                    GenerationStats(g, b, 0.6 * b, 0.5 * b, 0.1 * b, 0, 0.05, 0.01)
                )
            self.written[p.run_id] = last
            cp = None if last == total else Checkpoint(last, ZEROS, {})
            slices.append(
                RunSlice(p.run_id, stats, [ZEROS[0]] * len(stats), None, [], cp)
            )
            if last == total:
                done.append(p)
        with self.store.writing() as w:
            w.write(slices, host=host)
            w.set_status([p.run_id for p in plans if p not in done], "running")
            w.set_status([p.run_id for p in done], "done")
            w.add_sweep_runs(
                self.sweep.sweep_id,
                ((p.run_id, p.cell, "synthetic", "none", "s0", 1, 1.0) for p in done),
            )

    def close(self) -> None:
        """Close the file and let go of its lock (again: nothing)."""
        if self.lock is not None:
            self.store.close()
            self.lock.release()
            self.lock = None
