"""A sweep's runs in a results file (stickles.results.schema's tables; a
quality-diversity run's archive steps, stickles.results.elites), written
through the file's one writer (stickles.results.write).

The client is the only writer (it holds stickles.results.lock's lock). It
registers the sweep (`sweeps`: id, name, resolved spec), marks the runs it
starts 'running', and writes each slice of a shard's progress (every run's
generations since the last slice, their best genomes, and the checkpoint
that continues the run; for a run that finished, its `sweep_runs` row: cell,
where it ran, timings) in ONE transaction: a run already 'done' is skipped
inside that transaction, so a run is never written twice and always stands
at one of its generations with the checkpoint after it. The checkpoint is
the one `stickles evolve --resume` commits, so a sweep continues a run that
`evolve --resume` left, and the other way round. The sweep tables are read
back by stickles.results.sweeps.
"""

import json
from dataclasses import dataclass

from ..errors import StickleError
from ..results.records import Checkpoint
from ..results.store import Store
from ..results.sweeps import spec_text, sweep_rows
from ..results.write import RunSlice
from .lockstep import ShardResult
from .spec import RunPlan, Sweep, SweepSpec


def register(store: Store, sweep: Sweep) -> None:
    """Record the sweep, or check that the file's sweep of that name is this one."""
    spec = sweep.spec
    with store.writing() as w:
        found = w.add_sweep(sweep.sweep_id, spec.name, spec.to_json())
        if found != sweep.sweep_id:
            raise StickleError(
                f"{store.path}: holds sweep {spec.name!r} with other settings "
                f"(id {found}, this file's is {sweep.sweep_id}): give another "
                "--db, or the sweep another name"
            )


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
    starts = starts or {}
    with store.writing() as w:
        for p in plans:
            exp = p.setup.experiment
            assert exp.precision is not None  # filled in by the sweep's expand
            w.add_run(
                p.run_id,
                p.name,
                p.setup.to_json(),
                p.seed,
                exp.engine,
                exp.precision,
                sweep_id,
                again=True,
            )
            cp = starts.get(p.run_id)
            w.restart(p.run_id, 0 if cp is None else cp.next_gen)


def mark_interrupted(store: Store, run_ids: list[str]) -> None:
    """Runs that were started and not finished become 'interrupted'."""
    with store.writing() as w:
        w.set_status(run_ids, "interrupted", if_running=True)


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
    info = json.dumps(shard.provenance, sort_keys=True)
    with store.writing() as w:
        done = w.done_runs(sweep_id)
        runs = [r for r in shard.runs if r.run_id not in done]
        w.write(
            [
                RunSlice(
                    r.run_id,
                    r.generations,
                    r.best_genomes,
                    r.populations,
                    r.archives,
                    None if r.done else r.checkpoint,
                )
                for r in runs
            ],
            host=shard.host,
        )
        w.set_status([r.run_id for r in runs if not r.done], "running")
        new = [r for r in runs if r.generations and sessions.get(r.run_id) != info]
        w.provenance((r.run_id, r.generations[0].gen, shard.provenance) for r in new)
        sessions.update((r.run_id, info) for r in new)
        finished = [r.run_id for r in runs if r.done]
        w.set_status(finished, "done")
        w.add_sweep_runs(
            sweep_id,
            (
                (i, plans[i].cell, shard.worker, shard.device, shard.shard_id)
                + (len(shard.runs), walls.get(i, 0.0))
                for i in finished
            ),
        )
    return finished


@dataclass(frozen=True)
class SweepRecord:
    """A sweep as its results file holds it."""

    sweep_id: str
    name: str
    spec: SweepSpec
    created: str


def sweeps(store: Store) -> list[SweepRecord]:
    """The file's sweeps, oldest first."""
    return [
        SweepRecord(i, n, SweepSpec.from_json(s, f"{store.path}: sweep {n!r}"), c)
        for i, n, s, c in sweep_rows(store)
    ]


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
    text = spec_text(store, sweep_id)
    what = f"{store.path}: sweep {sweep_id}"
    return None if text is None else SweepSpec.from_json(text, what)


def add_resumed_run(
    store: Store, run_id: str, sweep_id: str, cell: dict, device: str, seconds: float
) -> None:
    """The `sweep_runs` row of a run finished by `evolve --resume`, unless it
    has one."""
    with store.writing() as w:
        row = (run_id, cell, "evolve --resume", device, "resume", 1, seconds)
        w.add_sweep_runs(sweep_id, [row])
