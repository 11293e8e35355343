"""The strategies by name: `experiment.strategy` picks one for a run."""

from .base import Strategy
from .cmaes import CMAStrategy
from .openai_es import OpenAIESStrategy
from .paper import PaperStrategy

STRATEGIES = {  # in the order of stickles.strategies.budget.STRATEGY_NAMES
    "paper": PaperStrategy,
    "cma-es": CMAStrategy,
    "openai-es": OpenAIESStrategy,
}


def make_strategy(setup) -> Strategy:
    """The strategy of a `Setup`, for its body and controller size (the name
    was checked when the experiment was built)."""
    return STRATEGIES[setup.experiment.strategy](setup)
