"""The one writer of a results file's tables: `Writer`, inside one
transaction of a `Store` (`Store.writing()`).

A lone run's generation (`Store.commit_generation`) is a batch of one; a
sweep's slice (stickles.sweep.store.write_slice) is a batch of many runs'
generations. Each `RunSlice` is written whole: its generations' statistics,
best genomes (and populations, where kept), a quality-diversity run's
archive steps, the checkpoint after them (or none, for a finished sweep
run), and the run's kernel and host second totals. Writing a generation
again replaces it.
"""

import json
import socket
import sqlite3
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import StickleError
from . import elites
from .elites import ArchiveStep
from .records import Checkpoint, GenerationStats
from .schema import STATUSES
from .values import now, to_blob


@dataclass(frozen=True)
class RunSlice:
    """Generations of one run to write (G of them): their statistics, their
    best genomes (G, n_dof, ns, 2), their populations ((genomes (n, n_dof,
    ns, 2), fitness (n,)) each) or None where not kept, a quality-diversity
    run's archive step of each (empty for another strategy), and the
    checkpoint after them (None: the run is finished and keeps none)."""

    run_id: str
    generations: Sequence[GenerationStats]
    best_genomes: Sequence[np.ndarray] | np.ndarray
    populations: Sequence[tuple[np.ndarray, np.ndarray]] | None
    archives: Sequence[ArchiveStep]
    checkpoint: Checkpoint | None


class Writer:
    """Writes into the results file `path`'s tables inside one open
    transaction of its connection `db`."""

    def __init__(self, db: sqlite3.Connection, path: Path):
        self.db, self.path = db, path

    def add_run(
        self,
        run_id: str,
        name: str,
        config: str,
        seed: int,
        engine: str,
        precision: str,
        sweep_id: str | None = None,
        again: bool = False,
    ) -> None:
        """A new run in status 'running' on this host; an existing run_id is
        refused, or, if `again`, marked 'running' unless it is done."""
        stamp, host = now(), socket.gethostname()
        sql = (
            "INSERT INTO runs (run_id, sweep_id, name, config, seed, status,"
            " created, updated, host, engine, precision)"
            " VALUES (?, ?, ?, ?, ?, 'running', ?, ?, ?, ?, ?)"
        )
        if again:
            sql += (
                " ON CONFLICT (run_id) DO UPDATE SET status = 'running',"
                " updated = excluded.updated WHERE status != 'done'"
            )
        row = (run_id, sweep_id, name, config, seed, stamp, stamp, host)
        try:
            self.db.execute(sql, row + (engine, precision))
        except sqlite3.IntegrityError:
            raise StickleError(f"{self.path}: run {run_id!r} already exists") from None

    def set_config(self, run_id: str, config: str) -> None:
        """Replace a run's stored configuration (an outside optimiser's run
        records its generations and population as they are told)."""
        self.db.execute("UPDATE runs SET config = ? WHERE run_id = ?", (config, run_id))

    def restart(self, run_id: str, next_gen: int) -> None:
        """Drop a run's generations and provenance from `next_gen` on (at 0,
        its checkpoint too: it starts afresh)."""
        self.db.execute(
            "DELETE FROM generations WHERE run_id = ? AND gen >= ?",
            (run_id, next_gen),
        )
        self.db.execute(
            "DELETE FROM provenance WHERE run_id = ? AND from_gen >= ?",
            (run_id, next_gen),
        )
        if next_gen == 0:
            self.db.execute("DELETE FROM checkpoints WHERE run_id = ?", (run_id,))
        self._totals([run_id])

    def write(self, slices: Sequence[RunSlice], host: str | None = None) -> None:
        """Each slice whole (see the module's doc); `host`: the machine that
        computed them, where it is not the one that created the runs."""
        self.db.executemany(
            "INSERT INTO generations (run_id, gen, best, mean, median, worst,"
            " best_index, eval_seconds, host_seconds)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)"
            " ON CONFLICT (run_id, gen) DO UPDATE SET best = excluded.best,"
            " mean = excluded.mean, median = excluded.median,"
            " worst = excluded.worst, best_index = excluded.best_index,"
            " eval_seconds = excluded.eval_seconds,"
            " host_seconds = excluded.host_seconds",
            [
                (s.run_id, g.gen, g.best, g.mean, g.median, g.worst, g.best_index)
                + (g.eval_seconds, g.host_seconds)
                for s in slices
                for g in s.generations
            ],
        )
        self.db.executemany(
            "INSERT INTO best_genomes (run_id, gen, shape, genome)"
            " VALUES (?, ?, ?, ?) ON CONFLICT (run_id, gen) DO UPDATE SET"
            " shape = excluded.shape, genome = excluded.genome",
            [
                (s.run_id, g.gen, *to_blob(genome))
                for s in slices
                for g, genome in zip(s.generations, s.best_genomes, strict=True)
            ],
        )
        self.db.executemany(
            "INSERT INTO populations (run_id, gen, shape, genomes, fitness)"
            " VALUES (?, ?, ?, ?, ?) ON CONFLICT (run_id, gen) DO UPDATE SET"
            " shape = excluded.shape, genomes = excluded.genomes,"
            " fitness = excluded.fitness",
            [
                (s.run_id, g.gen, *to_blob(genomes), to_blob(fitness)[1])
                for s in slices
                if s.populations is not None
                for g, (genomes, fitness) in zip(
                    s.generations, s.populations, strict=True
                )
            ],
        )
        for s in slices:
            if s.archives:
                for g, step in zip(s.generations, s.archives, strict=True):
                    elites.write_step(self.db, s.run_id, g.gen, step)
        self.db.executemany(
            "INSERT INTO checkpoints (run_id, next_gen, shape, population,"
            " strategy_state) VALUES (?, ?, ?, ?, ?) ON CONFLICT (run_id) DO UPDATE"
            " SET next_gen = excluded.next_gen, shape = excluded.shape,"
            " population = excluded.population,"
            " strategy_state = excluded.strategy_state",
            [
                (
                    s.run_id,
                    s.checkpoint.next_gen,
                    *to_blob(s.checkpoint.population),
                    json.dumps(s.checkpoint.strategy_state),
                )
                for s in slices
                if s.checkpoint is not None
            ],
        )
        self.db.executemany(
            "DELETE FROM checkpoints WHERE run_id = ?",
            [(s.run_id,) for s in slices if s.checkpoint is None],
        )
        if host is not None:
            self.db.executemany(
                "UPDATE runs SET host = ? WHERE run_id = ?",
                [(host, s.run_id) for s in slices],
            )
        self._totals([s.run_id for s in slices])

    def _totals(self, run_ids: Iterable[str]) -> None:
        """The runs' kernel and host second totals over their generations,
        and their time of update."""
        self.db.executemany(
            "UPDATE runs SET updated = ?2,"
            " kernel_seconds = (SELECT total(eval_seconds) FROM generations"
            "  WHERE run_id = ?1),"
            " host_seconds = (SELECT total(host_seconds) FROM generations"
            "  WHERE run_id = ?1) WHERE run_id = ?1",
            [(r, now()) for r in run_ids],
        )

    def provenance(self, sessions: Iterable[tuple[str, int, dict]]) -> None:
        """(run id, first generation, a dict from stickles.results.provenance.
        collect) of each session; the same session recorded again is
        replaced."""
        self.db.executemany(
            "INSERT INTO provenance (run_id, from_gen, info) VALUES (?, ?, ?)"
            " ON CONFLICT (run_id, from_gen) DO UPDATE SET info = excluded.info",
            [(r, g, json.dumps(info, sort_keys=True)) for r, g, info in sessions],
        )

    def set_status(
        self, run_ids: Iterable[str], status: str, if_running: bool = False
    ) -> None:
        """Mark runs 'running', 'done' or 'interrupted' (if `if_running`,
        only those now 'running')."""
        if status not in STATUSES:
            raise StickleError(f"unknown run status {status!r}")
        self.db.executemany(
            "UPDATE runs SET status = ?, updated = ? WHERE run_id = ?"
            + (" AND status = 'running'" if if_running else ""),
            [(status, now(), r) for r in run_ids],
        )

    def done_runs(self, sweep_id: str) -> set[str]:
        """The ids of the sweep's runs that are done, as this transaction
        sees them."""
        rows = self.db.execute(
            "SELECT run_id FROM runs WHERE sweep_id = ? AND status = 'done'",
            (sweep_id,),
        )
        return {r for (r,) in rows}

    def add_sweep(self, sweep_id: str, name: str, spec: str) -> str:
        """Record a sweep (spec: its resolved JSON) unless the file holds one
        of that name; returns the id of the file's sweep of that name."""
        row = self.db.execute(
            "SELECT sweep_id FROM sweeps WHERE name = ?", (name,)
        ).fetchone()
        if row is not None:
            return row[0]
        self.db.execute(
            "INSERT INTO sweeps (sweep_id, name, spec, created) VALUES (?, ?, ?, ?)",
            (sweep_id, name, spec, now()),
        )
        return sweep_id

    def add_sweep_runs(self, sweep_id: str, rows: Iterable[tuple]) -> None:
        """The `sweep_runs` rows of finished runs, each (run id, cell dict,
        worker, device, shard id, shard runs, wall seconds); a run that has
        one keeps it."""
        stamp = now()
        self.db.executemany(
            "INSERT INTO sweep_runs (run_id, sweep_id, cell, worker, device,"
            " shard_id, shard_runs, wall_seconds, finished)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (run_id) DO NOTHING",
            [
                (run_id, sweep_id, json.dumps(cell), *rest, stamp)
                for run_id, cell, *rest in rows
            ],
        )
