"""One run's generation step, whatever its strategy: a lone run's
(stickles.evolve.Run) and a sweep's run of a strategy that does not step as a
flock (stickles.sweep.flock.Flock) take the same step.

    stepper = Stepper.start(setup)             # generation 0 of its seed
    genomes = stepper.ask()                    # (population, n_dof, ns, 2), checked
    step = stepper.tell(evaluation, seconds)   # the engine's Evaluation of them
    checkpoint = stepper.checkpoint(step)      # what continues the run after it
    stepper.advance(step)                      # on to the next generation

`tell` tells the strategy the evaluation (the contact shares with the
fitness, for a quality-diversity strategy, whose runs ask the engine for
them: `descriptors`), takes the archive step of such a strategy and builds
the generation's statistics; the stepper stays where it was until
`advance`, so a step that failed to be stored can be told again.
"""

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..body import Body
from ..engines.base import Evaluation
from ..engines.inputs import check_genomes
from ..errors import StickleError
from ..results.elites import ArchiveStep
from ..results.records import Checkpoint, GenerationStats
from .base import QualityDiversity, Strategy
from .registry import make_strategy


@dataclass(frozen=True)
class Step:
    """A generation told: its statistics, its genomes (population, n_dof,
    ns, 2) and fitness (population,), the strategy's state after it, and a
    quality-diversity strategy's archive step (None for the others)."""

    stats: GenerationStats
    genomes: np.ndarray
    fitness: np.ndarray
    state: Any
    archive: ArchiveStep | None


class Stepper:
    """One run of `generations` generations of a strategy, for a body, at a
    state of that strategy.

    Args:
        strategy: The run's strategy (`make_strategy`).
        state: Where the run is (`strategy.init(seed)`, or a restored state).
        body: The run's body (its genomes are checked against it).
        generations: The generations the run makes in all.
    """

    def __init__(self, strategy: Strategy, state: Any, body: Body, generations: int):
        self.strategy = strategy
        self.state = state
        self.body = body
        self.generations = generations
        # a quality-diversity strategy, told each stickle's contact shares
        # (the engine is asked for them) and keeping an archive
        self._qd = strategy if isinstance(strategy, QualityDiversity) else None
        self.descriptors = self._qd is not None
        self._pending: tuple[np.ndarray, float] | None = None

    @classmethod
    def start(cls, setup, checkpoint: Checkpoint | None = None) -> "Stepper":
        """A `Setup`'s run at generation 0 of its seed, or at `checkpoint`."""
        strategy = make_strategy(setup)
        exp = setup.experiment
        if checkpoint is None:
            state = strategy.init(exp.seed)
        else:
            state = strategy.restore(checkpoint)
        return cls(strategy, state, setup.body, exp.total_generations)

    @property
    def generation(self) -> int:
        """The generation that `ask` gives (= the number finished)."""
        return self.state.generation

    @property
    def done(self) -> bool:
        return self.generation >= self.generations

    def ask(self) -> np.ndarray:
        """The genomes of the current generation (population, n_dof, ns, 2)."""
        t0 = time.perf_counter()
        genomes = check_genomes(self.strategy.ask(self.state), self.body)
        self._pending = (genomes, time.perf_counter() - t0)
        return genomes

    def tell(self, evaluation: Evaluation, eval_seconds: float) -> Step:
        """The asked genomes' generation told its evaluation. The stepper is
        unchanged (`advance` moves it on); host_seconds of the generation: the
        time spent in `ask` and `tell`.

        Args:
            evaluation: The engine's fitness (population,), and shares (population,
                len(GROUPS)) where `descriptors`.
            eval_seconds: The run's seconds of the engine call.
        """
        if self._pending is None:
            raise StickleError("tell() needs a preceding ask()")
        t0 = time.perf_counter()
        genomes, ask_seconds = self._pending
        fitness = np.asarray(evaluation.fitness, dtype=np.float64)
        nxt = self.strategy.tell(self.state, evaluation)
        archive = None if self._qd is None else self._qd.archive_step(nxt)
        host = ask_seconds + (time.perf_counter() - t0)
        stats = GenerationStats.of(self.generation, fitness, eval_seconds, host)
        return Step(stats, genomes, fitness, nxt, archive)

    def checkpoint(self, step: Step | None = None) -> Checkpoint:
        """What resumes the run after `step`.

        Args:
            step: A `tell`'s step (None: where the stepper is).
        """
        return self.strategy.checkpoint(self.state if step is None else step.state)

    def advance(self, step: Step) -> None:
        """On to the generation after `step`.

        Args:
            step: This stepper's last `tell`.
        """
        self.state = step.state
        self._pending = None
