"""The strategies by name: `experiment.strategy` picks one for a run.

A name maps to where its class is (`Entry`), not to the class: a strategy's
module, with its library (cma, pyribs), is imported when a run makes that
strategy, so that a command which only reads a results file does not pay
seconds of imports for libraries it never calls.
"""

import importlib
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import StickleError
from .base import Strategy


@dataclass(frozen=True)
class Entry:
    """A strategy's class, by module (under stickles.strategies) and name."""

    module: str
    name: str
    # keeps an archive of elites, told the contact shares: the class's own
    # `descriptors` (tests/test_strategies.py checks the two agree)
    descriptors: bool = False
    # steps as a flock: a sweep breeds many runs of it as one array
    # (stickles.sweep.flock); the others' runs step one by one (`Stepper`)
    flock: bool = False

    def load(self) -> Callable[..., Strategy]:
        """The class (importing its module and the module's library)."""
        return getattr(
            importlib.import_module(f".{self.module}", __package__), self.name
        )


# in the order of stickles.strategies.budget.STRATEGY_NAMES; each takes a Setup
STRATEGIES: dict[str, Entry] = {
    "paper": Entry("paper", "PaperStrategy", flock=True),
    "cma-es": Entry("cmaes", "CMAStrategy"),
    "openai-es": Entry("openai_es", "OpenAIESStrategy"),
    "map-elites": Entry("qd", "MapElitesStrategy", descriptors=True),
    "cma-me": Entry("qd", "CMAMEStrategy", descriptors=True),
}

# the strategies that keep an archive of elites (told the contact shares)
QD_STRATEGIES = tuple(n for n, e in STRATEGIES.items() if e.descriptors)


def make_strategy(setup) -> Strategy:
    """The strategy of a `Setup`, for its body and controller size; an
    unknown name is one error naming the known ones."""
    name = setup.experiment.strategy
    if name not in STRATEGIES:
        raise StickleError(
            f"unknown strategy {name!r} (known: {', '.join(STRATEGIES)})"
        )
    return STRATEGIES[name].load()(setup)
