"""A sweep's runs in a results file (stickles.results.store's schema, version 2; a
quality-diversity run's archive steps, stickles.results.elites, version 4).

The client is the only writer (it holds stickles.results.lock's lock). It
registers the sweep (`sweeps`: id, name, resolved spec), marks the runs it
starts 'running', and writes each slice of a shard's progress (every run's
generations since the last slice, their best genomes, and the checkpoint
that continues the run; for a run that finished, its `sweep_runs` row: cell,
where it ran, timings) in ONE transaction: a run already 'done' is skipped
inside that transaction, and the generations' primary key refuses a
duplicate, so a run is never written twice and always stands at one of its
generations with the checkpoint after it. The checkpoint is the one
`stickles evolve --resume` commits, so a sweep continues a run that
`evolve --resume` left, and the other way round.
"""

import json
import socket
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import StickleError
from ..results.blobs import to_blob
from ..results.elites import write_step
from ..results.store import Checkpoint, Store, finite_rows, json_object, now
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


def resume_points(store: Store, run_ids: list[str]) -> dict[str, Checkpoint]:
    """The checkpoints of those runs that have one (where each continues)."""
    out = {}
    for run_id in run_ids:
        cp = store.checkpoint(run_id)
        if cp is not None:
            out[run_id] = cp
    return out


def mark_running(
    store: Store,
    sweep_id: str,
    plans: list[RunPlan],
    starts: dict[str, Checkpoint] | None = None,
) -> None:
    """The runs as 'running' (created if new), in one transaction; a run
    not in `starts` (its checkpoint) starts afresh, so whatever generations
    it has go, and a resumed run keeps only those before its checkpoint."""
    stamp, host = now(), socket.gethostname()
    starts = starts or {}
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
            cp = starts.get(p.run_id)
            db.execute(
                "DELETE FROM generations WHERE run_id = ? AND gen >= ?",
                (p.run_id, 0 if cp is None else cp.next_gen),
            )
            db.execute(
                "DELETE FROM provenance WHERE run_id = ? AND from_gen >= ?",
                (p.run_id, 0 if cp is None else cp.next_gen),
            )
            if cp is None:
                db.execute("DELETE FROM checkpoints WHERE run_id = ?", (p.run_id,))
            db.execute(  # the time totals of the generations kept
                "UPDATE runs SET"
                " kernel_seconds = (SELECT total(eval_seconds) FROM generations"
                "  WHERE run_id = ?1),"
                " host_seconds = (SELECT total(host_seconds) FROM generations"
                "  WHERE run_id = ?1) WHERE run_id = ?1",
                (p.run_id,),
            )


def mark_interrupted(store: Store, run_ids: list[str]) -> None:
    """Runs that were started and not finished become 'interrupted'."""
    with store.transaction() as db:
        db.executemany(
            "UPDATE runs SET status = 'interrupted', updated = ?"
            " WHERE run_id = ? AND status = 'running'",
            [(now(), r) for r in run_ids],
        )


def write_slice(
    store: Store,
    sweep_id: str,
    plans: dict[str, RunPlan],
    shard: ShardResult,
    walls: dict[str, float],
    sessions: dict[str, str],
) -> list[str]:
    """A shard's generations since its last result, every run's with its
    checkpoint, in ONE transaction (so a run's file state is always one of
    its generations and the checkpoint after it); a run that the result
    finishes becomes 'done' with its `sweep_runs` row, and a run the file
    already has done is left as it is. walls: each run's wall seconds so
    far. sessions: the provenance (JSON) this call last recorded of each
    run; a run's generations from another (a resumed run, another worker)
    start a provenance row. Returns the ids of the runs finished."""
    stamp = now()
    info = json.dumps(shard.provenance, sort_keys=True)
    with store.transaction() as db:
        done = {
            r
            for (r,) in db.execute(
                "SELECT run_id FROM runs WHERE sweep_id = ? AND status = 'done'",
                (sweep_id,),
            )
        }
        runs = [r for r in shard.runs if r.run_id not in done]
        gens = [(r.run_id, g) for r in runs for g in r.generations]
        db.executemany(
            "INSERT INTO generations (run_id, gen, best, mean, median, worst,"
            " best_index, eval_seconds, host_seconds)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (i, g.gen, g.best, g.mean, g.median, g.worst, g.best_index)
                + (g.eval_seconds, g.host_seconds)
                for i, g in gens
            ],
        )
        db.executemany(
            "INSERT INTO best_genomes (run_id, gen, shape, genome) VALUES (?, ?, ?, ?)",
            [
                (r.run_id, g.gen, *to_blob(genome))
                for r in runs
                for g, genome in zip(r.generations, r.best_genomes, strict=True)
            ],
        )
        db.executemany(
            "INSERT INTO populations (run_id, gen, shape, genomes, fitness)"
            " VALUES (?, ?, ?, ?, ?)",
            [
                (r.run_id, g.gen, *to_blob(genomes), to_blob(fitness)[1])
                for r in runs
                if r.populations is not None
                for g, (genomes, fitness) in zip(
                    r.generations, r.populations, strict=True
                )
            ],
        )
        for r in runs:
            if r.archives:
                for g, step in zip(r.generations, r.archives, strict=True):
                    write_step(db, r.run_id, g.gen, step)
        db.executemany(
            "UPDATE runs SET status = ?, updated = ?, host = ?,"
            " kernel_seconds = kernel_seconds + ?, host_seconds = host_seconds + ?"
            " WHERE run_id = ?",
            [
                (
                    "done" if r.done else "running",
                    stamp,
                    shard.host,
                    sum(g.eval_seconds for g in r.generations),
                    sum(g.host_seconds for g in r.generations),
                    r.run_id,
                )
                for r in runs
            ],
        )
        db.executemany(
            "INSERT INTO checkpoints (run_id, next_gen, shape, population, rng)"
            " VALUES (?, ?, ?, ?, ?) ON CONFLICT (run_id) DO UPDATE SET"
            " next_gen = excluded.next_gen, shape = excluded.shape,"
            " population = excluded.population, rng = excluded.rng",
            [
                (
                    r.run_id,
                    r.checkpoint.next_gen,
                    *to_blob(r.checkpoint.population),
                    json.dumps(r.checkpoint.rng),
                )
                for r in runs
                if not r.done
            ],
        )
        starts = [
            (r.run_id, r.generations[0].gen, info)
            for r in runs
            if r.generations and sessions.get(r.run_id) != info
        ]
        db.executemany(
            "INSERT INTO provenance (run_id, from_gen, info) VALUES (?, ?, ?)"
            " ON CONFLICT (run_id, from_gen) DO UPDATE SET info = excluded.info",
            starts,
        )
        sessions.update((r, i) for r, _, i in starts)
        finished = [r.run_id for r in runs if r.done]
        db.executemany(
            "DELETE FROM checkpoints WHERE run_id = ?", [(i,) for i in finished]
        )
        db.executemany(
            "INSERT INTO sweep_runs (run_id, sweep_id, cell, worker, device,"
            " shard_id, shard_runs, wall_seconds, finished)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            [
                (
                    i,
                    sweep_id,
                    json.dumps(plans[i].cell),
                    shard.worker,
                    shard.device,
                    shard.shard_id,
                    len(shard.runs),
                    walls.get(i, 0.0),
                    stamp,
                )
                for i in finished
            ],
        )
    return finished


def run_statuses(store: Store, sweep_id: str) -> dict[str, str]:
    """Every run of the sweep in the file, by id: its status."""
    return dict(
        store.db.execute(
            "SELECT run_id, status FROM runs WHERE sweep_id = ?", (sweep_id,)
        ).fetchall()
    )


def generations_written(store: Store, sweep_id: str) -> int:
    """The generations the file holds of the sweep's runs."""
    return store.db.execute(
        "SELECT count(*) FROM generations g JOIN runs r ON r.run_id = g.run_id"
        " WHERE r.sweep_id = ?",
        (sweep_id,),
    ).fetchone()[0]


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


def run_work(store: Store, sweep_id: str) -> list[tuple]:
    """Per run with generations: (run id, host, engine, precision,
    generations written, the seconds they took: evaluation and host)."""
    return store.db.execute(
        "SELECT r.run_id, r.host, r.engine, r.precision, count(g.gen),"
        " total(g.eval_seconds + g.host_seconds) FROM runs r"
        " JOIN generations g ON g.run_id = r.run_id WHERE r.sweep_id = ?"
        " GROUP BY r.run_id",
        (sweep_id,),
    ).fetchall()


def written_cells(store: Store, sweep_id: str) -> dict[str, dict[str, Any]]:
    """The cells of the sweep's finished runs, by run id."""
    return {
        r: json_object(c, f"{store.path}: run {r}: its sweep cell")
        for r, c in store.db.execute(
            "SELECT run_id, cell FROM sweep_runs WHERE sweep_id = ?", (sweep_id,)
        )
    }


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


def run_configs(store: Store, sweep_id: str) -> dict[str, str]:
    """run_id -> stored config JSON of every run of the sweep."""
    return dict(
        store.db.execute(
            "SELECT run_id, config FROM runs WHERE sweep_id = ?", (sweep_id,)
        ).fetchall()
    )
