"""Per-run statistics of a sweep: how the run learned and how its final best
stickle moves.

From the stored best score of every generation:

    gen0_best     generation 0's best (the best of the random start)
    last_best     the final generation's best (the GA keeps no elite, so this
                  can be below an earlier generation's)
    best_so_far   the best of all generations
    half_gen      the first generation at which the best so far reached half
                  its final value (NaN when that value is not positive)

From the final generation's best genome, re-simulated with recording on (the
run's own engine, precision, body and world; one engine call per group of
runs that share them and NS): the gait statistics of stickles.sweep.gait.

The gait statistics are kept in the results file's table `gait_stats`
(created on first use), so a second report re-simulates nothing; a file that
cannot be written (read-only) gets them computed in memory instead.
"""

import json
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Setup
from ..engines import Job, get_engine
from ..errors import StickleError
from ..store import Store
from .gait import GAIT_STATS, gait_of

PROGRESS_STATS = ("gen0_best", "last_best", "best_so_far", "half_gen")
RUN_STATS = PROGRESS_STATS + GAIT_STATS
GAIT_VERSION = 1  # bump when a gait statistic's definition changes
CHUNK = 256  # genomes per engine call

_CACHE = """CREATE TABLE IF NOT EXISTS gait_stats (
    run_id TEXT PRIMARY KEY REFERENCES runs (run_id) ON DELETE CASCADE,
    gen INTEGER NOT NULL,
    version INTEGER NOT NULL,
    fitness REAL NOT NULL,
    stats TEXT NOT NULL
)"""


def progress_stats(best: np.ndarray) -> dict[str, float]:
    """PROGRESS_STATS of one run from its best score by generation (G,)."""
    b = np.asarray(best, dtype=np.float64)
    so_far = np.maximum.accumulate(b)
    final = so_far[-1]
    half = float(np.argmax(so_far >= 0.5 * final)) if final > 0 else float("nan")
    return {
        "gen0_best": float(b[0]),
        "last_best": float(b[-1]),
        "best_so_far": float(final),
        "half_gen": half,
    }


@dataclass(frozen=True)
class RunStats:
    """One finished run: its grid cell, seed, and every statistic of RUN_STATS
    (NaN where unknown); resim_fitness is the re-simulated final best's score
    (equal to the stored one unless the physics changed since the run)."""

    run_id: str
    cell: dict[str, Any]
    seed: int
    values: dict[str, float]
    stored_best: float
    resim_fitness: float


@dataclass(frozen=True)
class _Todo:
    run_id: str
    gen: int
    genome: np.ndarray
    setup: Setup
    engine: str
    precision: str

    @property
    def key(self) -> tuple:
        return (
            json.dumps(self.setup.body_table, sort_keys=True),
            repr(self.setup.world),
            self.engine,
            self.precision,
            self.genome.shape,
        )


def _cached(store: Store) -> dict[str, tuple[int, float, dict[str, float]]]:
    exists = store.db.execute(
        "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'gait_stats'"
    ).fetchone()
    if exists is None:
        return {}
    rows = store.db.execute(
        "SELECT run_id, gen, fitness, stats FROM gait_stats WHERE version = ?",
        (GAIT_VERSION,),
    ).fetchall()
    return {r: (g, f, json.loads(s)) for r, g, f, s in rows}


def _todo(store: Store, run_id: str) -> _Todo:
    info = store.run(run_id)
    gen, index = store.db.execute(
        "SELECT gen, best_index FROM generations WHERE run_id = ?"
        " ORDER BY gen DESC LIMIT 1",
        (run_id,),
    ).fetchone()
    genome, _ = store.genome(run_id, gen, index)
    setup = Setup.from_json(info.config, f"{store.path}: run {run_id}")
    return _Todo(run_id, gen, genome, setup, info.engine, info.precision)


def simulate_gaits(
    todo: list[_Todo], device: str | None = None
) -> dict[str, tuple[float, dict[str, float]]]:
    """(re-simulated fitness, gait values) by run id; one engine call per
    CHUNK genomes of runs sharing body, world, engine, precision and NS."""
    groups: dict[tuple, list[_Todo]] = {}
    for t in todo:
        groups.setdefault(t.key, []).append(t)
    engines: dict[tuple[str, str], Any] = {}
    out = {}
    for members in groups.values():
        first = members[0]
        spec = (first.engine, first.precision)
        if spec not in engines:
            options = {"device": device} if first.engine == "opencl" else {}
            engines[spec] = get_engine(*spec, **options)
        body, world = first.setup.body, first.setup.world
        for lo in range(0, len(members), CHUNK):
            part = members[lo : lo + CHUNK]
            genomes = np.stack([t.genome for t in part])
            ev = engines[spec].evaluate(
                Job(genomes, body, world, tuple(range(len(part))))
            )
            for i, t in enumerate(part):
                fit = float(ev.fitness[i])
                gait = gait_of(ev.vertices[i], ev.contacts[i], fit, body, world.fps)
                out[t.run_id] = (fit, gait.values)
    return out


def _save(store: Store, todo: list[_Todo], found: dict) -> bool:
    """Write the new gait statistics; False where the file refuses writes."""
    try:
        with store.transaction() as db:
            db.execute(_CACHE)
            db.executemany(
                "INSERT OR REPLACE INTO gait_stats (run_id, gen, version, fitness,"
                " stats) VALUES (?, ?, ?, ?, ?)",
                [
                    (
                        t.run_id,
                        t.gen,
                        GAIT_VERSION,
                        found[t.run_id][0],
                        json.dumps(found[t.run_id][1]),
                    )
                    for t in todo
                ],
            )
    except (StickleError, sqlite3.Error):
        return False
    return True


def run_stats(
    store: Store,
    runs: list,
    device: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> tuple[list[RunStats], int, bool]:
    """Statistics of finished runs (stickles.sweep.report.DoneRun).

    Returns (stats in the order of `runs`, how many runs were re-simulated
    now, whether those were written to the file's cache). progress: called
    with the number of runs about to be re-simulated.
    """
    cached = _cached(store)
    todo = []
    for r in runs:
        last = len(r.stats) - 1
        if r.run_id not in cached or cached[r.run_id][0] != last:
            todo.append(_todo(store, r.run_id))
    if todo and progress is not None:
        progress(len(todo))
    found = simulate_gaits(todo, device) if todo else {}
    saved = _save(store, todo, found) if todo else True
    for t in todo:
        cached[t.run_id] = (t.gen, *found[t.run_id])
    out = []
    for r in runs:
        _, fitness, gait = cached[r.run_id]
        values = {**progress_stats(r.stats[:, 0]), **gait}
        values = {k: float(values.get(k, np.nan)) for k in RUN_STATS}
        out.append(
            RunStats(r.run_id, r.cell, r.seed, values, float(r.stats[-1, 0]), fitness)
        )
    return out, len(todo), saved
