"""Per-run statistics of a sweep: how the run learned and how its final best
stickle moves.

From the stored best score of every generation:

    gen0_best     generation 0's best (the best of the random start)
    last_best     the final generation's best (the GA keeps no elite, so this
                  can be below an earlier generation's)
    best_so_far   the best of all generations
    half_gen      the first generation at which the best so far reached half
                  its final value (NaN when that value is not positive)
    early_gain    the best so far gained per generation over the first
                  EARLY generations: (best so far at generation EARLY -
                  generation 0's best) / EARLY, m per generation (over all of
                  them in a shorter run; NaN in a run of one generation)

From the final generation's best genome, re-simulated with recording on (the
run's own engine, precision, body and world; one engine call per group of
runs that share them and NS): the gait statistics of stickles.measures.gait,
its contact shares counted by the engine (`Job.descriptors`), its pelvis
steps from the recorded trajectory.

The gait statistics are computed in memory each time: a report reads its
results file and never writes it (1.5 s for the paper grid's runs on a
2-core CPU).
"""

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Setup
from ..engines import Job, get_engine
from ..results.store import Store
from .gait import GAIT_STATS, gait_of

PROGRESS_STATS = ("gen0_best", "last_best", "best_so_far", "half_gen", "early_gain")
RUN_STATS = PROGRESS_STATS + GAIT_STATS
CHUNK = 256  # genomes per engine call
EARLY = 10  # generations of early_gain (Figure 7's first ten)


def progress_stats(best: np.ndarray) -> dict[str, float]:
    """PROGRESS_STATS of one run from its best score by generation (G,)."""
    b = np.asarray(best, dtype=np.float64)
    so_far = np.maximum.accumulate(b)
    final = so_far[-1]
    half = float(np.argmax(so_far >= 0.5 * final)) if final > 0 else float("nan")
    early = min(EARLY, len(b) - 1)
    gain = (so_far[early] - b[0]) / early if early > 0 else float("nan")
    return {
        "gen0_best": float(b[0]),
        "last_best": float(b[-1]),
        "best_so_far": float(final),
        "half_gen": half,
        "early_gain": float(gain),
    }


@dataclass(frozen=True)
class RunStats:
    """One finished run: its grid cell, seed, and every statistic of RUN_STATS
    (NaN where unknown); resim_fitness is the re-simulated final best's score
    (equal to the stored one, values["last_best"], unless the physics changed
    since the run)."""

    run_id: str
    cell: dict[str, Any]
    seed: int
    values: dict[str, float]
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


def _todo(store: Store, run_id: str, gen: int, cache: dict) -> _Todo:
    """Generation `gen`'s best of a run, with the run's setup (equal bodies
    and worlds parsed once through `cache`)."""
    info = store.run(run_id)
    genome, _, _ = store.best_genome(run_id, gen)
    setup = Setup.from_json(info.config, f"{store.path}: run {run_id}", cache)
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
            options: dict[str, Any] = (
                {"device": device} if first.engine == "opencl" else {}
            )
            engines[spec] = get_engine(*spec, **options)
        body, world = first.setup.body, first.setup.world
        for lo in range(0, len(members), CHUNK):
            part = members[lo : lo + CHUNK]
            genomes = np.stack([t.genome for t in part])
            ev = engines[spec].evaluate(
                Job(genomes, body, world, tuple(range(len(part))), descriptors=True)
            )
            for i, t in enumerate(part):
                fit = float(ev.fitness[i])
                gait = gait_of(ev.vertices[i], ev.shares[i], fit, world.fps)
                out[t.run_id] = (fit, gait.values)
    return out


def run_stats(
    store: Store,
    runs: list,
    device: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[RunStats]:
    """Statistics of finished runs (stickles.results.records.StoredRun), in the
    order of `runs`. progress: called with the number of runs about to be
    re-simulated."""
    cache: dict = {}
    todo = [_todo(store, r.run_id, r.generations - 1, cache) for r in runs]
    if todo and progress is not None:
        progress(len(todo))
    found = simulate_gaits(todo, device) if todo else {}
    out = []
    for r in runs:
        fitness, gait = found[r.run_id]
        values = {**progress_stats(r.best), **gait}
        values = {k: float(values.get(k, np.nan)) for k in RUN_STATS}
        out.append(RunStats(r.run_id, r.cell, r.seed, values, fitness))
    return out
