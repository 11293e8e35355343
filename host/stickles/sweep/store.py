"""A sweep's runs in a results file (stickles.store's schema, version 2).

The client is the only writer (it holds stickles.writelock's lock). It
registers the sweep (`sweeps`: id, name, resolved spec), marks the runs it
starts 'running', and writes the finished runs of each shard (all their
generations, their best genomes, their `sweep_runs` rows: cell, where each
ran, timings) in ONE transaction: a run already 'done' is skipped inside that
transaction, and the generations' primary key refuses a duplicate, so a run
is never half written nor written twice. A run that `stickles evolve
--resume` left unfinished is written whole again.
"""

import json
import socket
import sqlite3
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import StickleError
from ..store import Store, finite_rows, json_object, now, to_blob
from .flock import RunResult
from .lockstep import ShardResult
from .spec import RunPlan, Sweep, SweepSpec


def register(store: Store, sweep: Sweep) -> None:
    """Record the sweep, or check that the file's sweep of that name is this one."""
    spec = sweep.spec
    with store.transaction() as db:
        row = db.execute(
            "SELECT sweep_id FROM sweeps WHERE name = ?", (spec.name,)
        ).fetchone()
        if row is None:
            db.execute(
                "INSERT INTO sweeps (sweep_id, name, spec, created)"
                " VALUES (?, ?, ?, ?)",
                (sweep.sweep_id, spec.name, spec.to_json(), now()),
            )
        elif row[0] != sweep.sweep_id:
            raise StickleError(
                f"{store.path}: holds sweep {spec.name!r} with other settings "
                f"(id {row[0]}, this file's is {sweep.sweep_id}): give another "
                "--db, or the sweep another name"
            )


def done_ids(store: Store, sweep_id: str) -> set[str]:
    """The run ids of the sweep's finished runs."""
    rows = store.db.execute(
        "SELECT run_id FROM runs WHERE sweep_id = ? AND status = 'done'", (sweep_id,)
    ).fetchall()
    return {r[0] for r in rows}


def mark_running(store: Store, sweep_id: str, plans: list[RunPlan]) -> None:
    """The runs as 'running' (created if new), in one transaction."""
    stamp, host = now(), socket.gethostname()
    with store.transaction() as db:
        for p in plans:
            exp = p.setup.experiment
            db.execute(
                "INSERT INTO runs (run_id, sweep_id, name, config, seed, status,"
                " created, updated, host, engine, precision)"
                " VALUES (?, ?, ?, ?, ?, 'running', ?, ?, ?, ?, ?)"
                " ON CONFLICT (run_id) DO UPDATE SET status = 'running',"
                " updated = excluded.updated WHERE status != 'done'",
                (
                    p.run_id,
                    sweep_id,
                    p.name,
                    p.setup.to_json(),
                    p.seed,
                    stamp,
                    stamp,
                    host,
                    exp.engine,
                    exp.precision,
                ),
            )


def mark_interrupted(store: Store, run_ids: list[str]) -> None:
    """Runs that were started and not finished become 'interrupted'."""
    with store.transaction() as db:
        db.executemany(
            "UPDATE runs SET status = 'interrupted', updated = ?"
            " WHERE run_id = ? AND status = 'running'",
            [(now(), r) for r in run_ids],
        )


def write_runs(
    store: Store, sweep_id: str, plans: list[RunPlan], shard: ShardResult
) -> int:
    """A shard's finished runs (plans: in the order of shard.runs) in ONE
    transaction; a run the file already has done is skipped. Returns the
    number written."""
    with store.transaction() as db:
        return sum(
            _write_run(db, sweep_id, plan, run, shard)
            for plan, run in zip(plans, shard.runs, strict=True)
        )


def _write_run(
    db: sqlite3.Connection,
    sweep_id: str,
    plan: RunPlan,
    run: RunResult,
    shard: ShardResult,
) -> bool:
    """One finished run inside the caller's transaction; False (and nothing
    written) if the file already has it done."""
    exp = plan.setup.experiment
    kernel = sum(g.eval_seconds for g in run.generations)
    host = sum(g.host_seconds for g in run.generations)
    stamp = now()
    row = db.execute(
        "SELECT status FROM runs WHERE run_id = ?", (plan.run_id,)
    ).fetchone()
    if row is not None and row[0] == "done":
        return False
    # generations that `evolve --resume` committed before it stopped
    db.execute("DELETE FROM generations WHERE run_id = ?", (plan.run_id,))
    db.execute("DELETE FROM checkpoints WHERE run_id = ?", (plan.run_id,))
    db.execute("DELETE FROM provenance WHERE run_id = ?", (plan.run_id,))
    db.execute(
        "INSERT INTO runs (run_id, sweep_id, name, config, seed, status, created,"
        " updated, host, engine, precision, kernel_seconds, host_seconds)"
        " VALUES (?, ?, ?, ?, ?, 'done', ?, ?, ?, ?, ?, ?, ?)"
        " ON CONFLICT (run_id) DO UPDATE SET status = 'done',"
        " updated = excluded.updated, host = excluded.host,"
        " kernel_seconds = excluded.kernel_seconds,"
        " host_seconds = excluded.host_seconds",
        (
            plan.run_id,
            sweep_id,
            plan.name,
            plan.setup.to_json(),
            plan.seed,
            stamp,
            stamp,
            shard.host,
            exp.engine,
            exp.precision,
            kernel,
            host,
        ),
    )
    db.executemany(
        "INSERT INTO generations (run_id, gen, best, mean, median, worst,"
        " best_index, eval_seconds, host_seconds)"
        " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        [
            (
                plan.run_id,
                g.gen,
                g.best,
                g.mean,
                g.median,
                g.worst,
                g.best_index,
                g.eval_seconds,
                g.host_seconds,
            )
            for g in run.generations
        ],
    )
    db.executemany(
        "INSERT INTO best_genomes (run_id, gen, shape, genome) VALUES (?, ?, ?, ?)",
        [
            (plan.run_id, g.gen, *to_blob(genome))
            for g, genome in zip(run.generations, run.best_genomes, strict=True)
        ],
    )
    if run.populations is not None:
        db.executemany(
            "INSERT INTO populations (run_id, gen, shape, genomes, fitness)"
            " VALUES (?, ?, ?, ?, ?)",
            [
                (plan.run_id, g.gen, *to_blob(genomes), to_blob(fitness)[1])
                for g, (genomes, fitness) in zip(
                    run.generations, run.populations, strict=True
                )
            ],
        )
    db.execute(
        "INSERT INTO provenance (run_id, from_gen, info) VALUES (?, 0, ?)",
        (plan.run_id, json.dumps(shard.provenance, sort_keys=True)),
    )
    db.execute(
        "INSERT INTO sweep_runs (run_id, sweep_id, cell, worker, device,"
        " shard_id, shard_runs, wall_seconds, finished)"
        " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (
            plan.run_id,
            sweep_id,
            json.dumps(plan.cell),
            shard.worker,
            shard.device,
            shard.shard_id,
            len(shard.runs),
            shard.timings.wall / len(shard.runs),
            stamp,
        ),
    )
    return True


@dataclass(frozen=True)
class SweepRecord:
    """A sweep as its results file holds it."""

    sweep_id: str
    name: str
    spec: SweepSpec
    created: str


def sweeps(store: Store) -> list[SweepRecord]:
    """The file's sweeps, oldest first."""
    rows = store.db.execute(
        "SELECT sweep_id, name, spec, created FROM sweeps ORDER BY created, rowid"
    ).fetchall()
    return [SweepRecord(i, n, SweepSpec.from_json(s), c) for i, n, s, c in rows]


def one_sweep(store: Store, name: str | None = None) -> SweepRecord:
    """The sweep called `name`, or the file's only sweep."""
    found = sweeps(store)
    if not found:
        raise StickleError(f"{store.path}: holds no sweep")
    chosen = [s for s in found if name in (None, s.name)]
    if len(chosen) != 1:
        names = ", ".join(s.name for s in found)
        what = f"no sweep {name!r}" if name is not None else f"{len(found)} sweeps"
        raise StickleError(
            f"{store.path}: holds {what} (sweeps: {names}); name one with --sweep"
        )
    return chosen[0]


def sweep_spec(store: Store, sweep_id: str) -> SweepSpec | None:
    """The spec of sweep `sweep_id`, or None when the file does not hold it."""
    row = store.db.execute(
        "SELECT spec FROM sweeps WHERE sweep_id = ?", (sweep_id,)
    ).fetchone()
    return None if row is None else SweepSpec.from_json(row[0])


def add_resumed_run(
    store: Store, run_id: str, sweep_id: str, cell: dict, device: str, seconds: float
) -> None:
    """The `sweep_runs` row of a run finished by `evolve --resume`, unless it
    has one."""
    with store.transaction() as db:
        db.execute(
            "INSERT INTO sweep_runs (run_id, sweep_id, cell, worker, device,"
            " shard_id, shard_runs, wall_seconds, finished)"
            " VALUES (?, ?, ?, 'evolve --resume', ?, 'resume', 1, ?, ?)"
            " ON CONFLICT (run_id) DO NOTHING",
            (run_id, sweep_id, json.dumps(cell), device, seconds, now()),
        )


@dataclass(frozen=True)
class DoneRun:
    """A finished run of a sweep: its cell, seed and (G, 4) statistics
    (best, mean, median, worst of each generation)."""

    run_id: str
    cell: dict[str, Any]
    seed: int
    stats: np.ndarray


def done_runs(store: Store, sweep_id: str) -> list[DoneRun]:
    """The sweep's finished runs, in the order they were written."""
    rows = store.db.execute(
        "SELECT r.run_id, s.cell, r.seed FROM runs r JOIN sweep_runs s"
        " ON r.run_id = s.run_id WHERE s.sweep_id = ? AND r.status = 'done'"
        " ORDER BY s.rowid",
        (sweep_id,),
    ).fetchall()
    gens: dict[str, list[tuple[float, ...]]] = {r[0]: [] for r in rows}
    for run_id, *values in store.db.execute(
        "SELECT g.run_id, g.best, g.mean, g.median, g.worst FROM generations g"
        " JOIN sweep_runs s ON g.run_id = s.run_id WHERE s.sweep_id = ?"
        " ORDER BY g.run_id, g.gen",
        (sweep_id,),
    ):
        if run_id in gens:
            gens[run_id].append(tuple(values))
    return [
        DoneRun(
            r,
            json_object(c, f"{store.path}: run {r}: its sweep cell"),
            s,
            finite_rows(gens[r], f"{store.path}: run {r}"),
        )
        for r, c, s in rows
    ]


def status_counts(store: Store, sweep_id: str) -> dict[str, int]:
    """status -> number of the sweep's runs in it."""
    return dict(
        store.db.execute(
            "SELECT status, count(*) FROM runs WHERE sweep_id = ? GROUP BY status",
            (sweep_id,),
        ).fetchall()
    )


def pace_totals(store: Store, sweep_id: str) -> tuple:
    """(mean wall seconds a run, workers, total kernel seconds, total host
    seconds, last finished) over the sweep's finished runs."""
    return store.db.execute(
        "SELECT avg(s.wall_seconds), count(DISTINCT s.worker),"
        " total(r.kernel_seconds), total(r.host_seconds), max(s.finished)"
        " FROM sweep_runs s JOIN runs r ON r.run_id = s.run_id"
        " WHERE s.sweep_id = ?",
        (sweep_id,),
    ).fetchone()


def run_configs(store: Store, sweep_id: str) -> dict[str, str]:
    """run_id -> stored config JSON of every run of the sweep."""
    return dict(
        store.db.execute(
            "SELECT run_id, config FROM runs WHERE sweep_id = ?", (sweep_id,)
        ).fetchall()
    )
