"""The paper's GA (stickles.strategies.ga.PaperGA) behind the strategy interface.

Its checkpoint is what it always was: the population and the generator's
state. `tell` breeds with a copy of the state's generator, which draws the
same numbers, so the given state stays as it was and the run is unchanged.
"""

import copy

import numpy as np

from ..engines.base import Evaluation
from ..results.records import Checkpoint
from .base import generator_state, state_of
from .ga import GAState, PaperGA


class PaperStrategy:
    name = "paper"

    def __init__(self, setup):
        exp = setup.experiment
        self.ga = PaperGA(exp.ga, setup.body, exp.controller.ns)

    def init(self, seed: int) -> GAState:
        return self.ga.init(seed)

    def ask(self, state: GAState) -> np.ndarray:
        return self.ga.ask(state)

    def tell(self, state: GAState, evaluation: Evaluation) -> GAState:
        own = GAState(state.population, state.generation, copy.deepcopy(state.rng))
        return self.ga.tell(own, evaluation.fitness)

    def checkpoint(self, state: GAState) -> Checkpoint:
        rng = generator_state(state.rng)
        return Checkpoint(state.generation, state.population, rng)

    def restore(self, checkpoint: Checkpoint) -> GAState:
        cp = checkpoint
        state_of(cp, self.name, None)  # another strategy's: refused, naming it
        return GAState.from_state(
            {
                "population": cp.population,
                "generation": cp.next_gen,
                "rng": cp.strategy_state,
            }
        )
