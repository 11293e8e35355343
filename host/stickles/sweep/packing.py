"""A shard's engine calls: every flock's population in one launch.

On an engine that takes a layout (a PackedEngine: the OpenCL engine), the
launch's layout is built once for each set of job shapes (generation 0, then
the children's size) and reused by every later generation: only the genes
change, and they are written in place, each flock's in a few whole-array
operations (stickles.engines.layout.write_genes). Other engines get one Job per run.
A flock whose strategy is told the contact shares (`Flock.descriptors`) asks
for them (`Job.descriptors`).
"""

import time

import numpy as np

from ..engines.base import Job, ManyEngine, PackedEngine
from ..engines.layout import Packed, coef_lanes, pack, write_genes
from .flock import Flock


def _jobs(flock: Flock, genomes: np.ndarray | None = None) -> list[Job]:
    """One Job per run of the flock: its population, or `genomes` for all."""
    return [
        Job(
            flock.population[r] if genomes is None else genomes,
            s.body,
            s.world,
            descriptors=flock.descriptors,
        )
        for r, s in enumerate(flock.setups)
    ]


class ShardEngine:
    """An engine evaluating the flocks of a shard, a launch a generation."""

    def __init__(self, engine):
        self.engine = engine
        self.layouts = 0  # layouts built (the rest of the launches reused one)
        self.genes_seconds = 0.0  # writing genes and building layouts, in all
        self._key: tuple | None = None
        self._packed: Packed | None = None
        self._jobs: list[Job] = []

    def evaluate(self, flocks: list[Flock]) -> list[np.ndarray]:
        """Each flock's fitness (runs, n), float64."""
        return [f for f, _ in self.evaluate_all(flocks)]

    def evaluate_all(
        self, flocks: list[Flock]
    ) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """Each flock's fitness (runs, n) and, if it asked for them, contact
        shares (runs, n, len(GROUPS)), float64."""
        if not isinstance(self.engine, PackedEngine):
            jobs = [j for f in flocks for j in _jobs(f)]
            if isinstance(self.engine, ManyEngine):
                evs = self.engine.evaluate_many(jobs)
            else:
                evs = [self.engine.evaluate(j) for j in jobs]
        else:
            t0 = time.perf_counter()
            packed = self._layout(flocks)
            first = 0
            for f in flocks:
                runs, _, n_dof, ns, _ = f.population.shape
                block = coef_lanes(packed, first, runs, n_dof, ns)
                write_genes(block, f.population)
                first += runs
            self.genes_seconds += time.perf_counter() - t0
            evs = self.engine.evaluate_packed(packed, self._jobs)
        out, first = [], 0
        for f in flocks:
            runs = f.population.shape[0]
            mine = evs[first : first + runs]
            got = [e.shares for e in mine if e.shares is not None]
            shares = None  # None where the engine gave none: the strategy says
            if f.descriptors and len(got) == runs:
                shares = np.stack(got)
            out.append((np.stack([e.fitness for e in mine]), shares))
            first += runs
        return out

    def _layout(self, flocks: list[Flock]) -> Packed:
        """The layout of these flocks' jobs, built only when their shapes
        change (its genes are zeros until `write_genes`)."""
        key = tuple((id(f), f.population.shape, f.descriptors) for f in flocks)
        if key == self._key and self._packed is not None:
            return self._packed
        self._jobs = []
        for f in flocks:
            zeros = np.zeros(f.population.shape[1:])
            self._jobs += _jobs(f, zeros)
        eng = self.engine
        # the genes stay zero here: `evaluate_all` writes every flock's
        self._packed = pack(self._jobs, eng.precision, eng.vw, genes=False)
        self._key = key
        self.layouts += 1
        return self._packed
