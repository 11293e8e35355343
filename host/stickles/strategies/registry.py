"""The strategies by name: `experiment.strategy` picks one for a run.

Each name's `Entry` is all the package knows of a strategy beyond its module:
where its class is, the experiment's table of its options, the stickles of its
generations, and how `stickles show` describes it. The command line's choices,
the experiment's check and the budget are built from `STRATEGIES`.

A name maps to where its class is, not to the class: a strategy's module, with
its library (cma, pyribs), is imported when a run makes that strategy, so that
a command which only reads a results file does not pay seconds of imports for
libraries it never calls.
"""

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import StickleError
from .base import Strategy
from .options import CMAES, GA, QD, External, OpenAIES


@dataclass(frozen=True)
class Entry:
    """A strategy: its class, by module (under stickles.strategies) and name;
    its options, the dataclass `options` that the experiment's field `key`
    holds (an experiment file's table); `populations(options)`, the stickles
    of its generation 0 and of every later one; `describe(options)`, its
    numbers in one line."""

    module: str
    name: str
    key: str
    options: type
    populations: Callable[[Any], tuple[int, int]]
    describe: Callable[[Any], str]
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


def _ga(o: GA) -> str:
    return (
        f"population {o.initial_population} then {o.children}, top {o.top_k}, "
        f"mutation {o.mutation:g}, diversity {o.diversity:g}, elite {o.elite}"
    )


def _cma_es(o: CMAES) -> str:
    return f"CMA-ES: population {o.population}, sigma0 {o.sigma0:g}"


def _openai_es(o: OpenAIES) -> str:
    return (
        f"OpenAI-ES: population {o.population}, sigma {o.sigma:g}, "
        f"{o.optimizer} learning rate {o.learning_rate:g}"
    )


def _qd(name: str) -> Callable[[QD], str]:
    def describe(o: QD) -> str:
        return (
            f"{name}: {o.emitters} emitters of {o.batch_size}, sigma "
            f"{o.sigma:g}, grid {o.x} x {o.y} ({o.x_bins} x {o.y_bins} cells over "
            f"[{o.x_min:g}, {o.x_max:g}] x [{o.y_min:g}, {o.y_max:g}])"
        )

    return describe


def _steady(o: CMAES | OpenAIES | QD) -> tuple[int, int]:
    return o.population, o.population


# each class takes a Setup; the first name is the default strategy
STRATEGIES: dict[str, Entry] = {
    "paper": Entry(
        "paper",
        "PaperStrategy",
        "ga",
        GA,
        lambda o: (o.initial_population, o.children),
        _ga,
        flock=True,
    ),
    "cma-es": Entry("cmaes", "CMAStrategy", "cma_es", CMAES, _steady, _cma_es),
    "openai-es": Entry(
        "openai_es", "OpenAIESStrategy", "openai_es", OpenAIES, _steady, _openai_es
    ),
    "map-elites": Entry(
        "qd",
        "MapElitesStrategy",
        "qd",
        QD,
        _steady,
        _qd("map-elites"),
        descriptors=True,
    ),
    "cma-me": Entry(
        "qd", "CMAMEStrategy", "qd", QD, _steady, _qd("cma-me"), descriptors=True
    ),
}

DEFAULT_STRATEGY = next(iter(STRATEGIES))


def _external(o: External) -> str:
    settings = ", ".join(f"{k}={v}" for k, v in o.settings.items())
    return f"{o.optimiser} (an outside optimiser): population {o.population}" + (
        f", {settings}" if settings else ""
    )


# a run that an outside optimiser drove, stored by stickles.Recorder: read as
# a strategy's run is, never run or resumed here (its optimiser's state is its
# own), so it is not among the strategies a run may name
EXTERNAL = "external"
EXTERNAL_ENTRY = Entry(
    "", "", "external", External, lambda o: (o.population, o.population), _external
)

# the strategies that keep an archive of elites (told the contact shares)
QD_STRATEGIES = tuple(n for n, e in STRATEGIES.items() if e.descriptors)


def entry(name: str) -> Entry:
    """The entry of a strategy's name, or of an outside optimiser's run
    (`EXTERNAL`)."""
    return EXTERNAL_ENTRY if name == EXTERNAL else STRATEGIES[name]


def strategy_options(exp) -> Any:
    """The options of an `Experiment`'s strategy (its table, e.g. `exp.ga`)."""
    return getattr(exp, entry(exp.strategy).key)


def describe(exp) -> str:
    """An `Experiment`'s strategy and its numbers, in one line.

    Args:
        exp (stickles.config.Experiment): The experiment (`Setup.experiment`).
    """
    return entry(exp.strategy).describe(strategy_options(exp))


def make_strategy(setup) -> Strategy:
    """The strategy of a `Setup`, for its body and controller size; an
    unknown name is one error naming the known ones.

    Args:
        setup (stickles.config.Setup): What `load_experiment` returns.
    """
    name = setup.experiment.strategy
    if name == EXTERNAL:
        raise StickleError(
            f"its strategy is {EXTERNAL!r}: {setup.experiment.external.optimiser} "
            "drove it outside stickles (stickles.Recorder stored it), and stickles "
            "cannot continue another optimiser's search"
        )
    if name not in STRATEGIES:
        raise StickleError(
            f"unknown strategy {name!r} (known: {', '.join(STRATEGIES)})"
        )
    return STRATEGIES[name].load()(setup)
