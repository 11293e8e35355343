"""The strategies by name: `experiment.strategy` picks one for a run."""

from collections.abc import Callable

from ..errors import StickleError
from .base import Strategy
from .cmaes import CMAStrategy
from .openai_es import OpenAIESStrategy
from .paper import PaperStrategy

# in the order of stickles.strategies.budget.STRATEGY_NAMES; each takes a Setup
STRATEGIES: dict[str, Callable[..., Strategy]] = {
    "paper": PaperStrategy,
    "cma-es": CMAStrategy,
    "openai-es": OpenAIESStrategy,
}


def make_strategy(setup) -> Strategy:
    """The strategy of a `Setup`, for its body and controller size; an
    unknown name is one error naming the known ones."""
    name = setup.experiment.strategy
    if name not in STRATEGIES:
        raise StickleError(
            f"unknown strategy {name!r} (known: {', '.join(STRATEGIES)})"
        )
    return STRATEGIES[name](setup)
