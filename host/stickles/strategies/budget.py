"""Budgets in stickle evaluations: how many stickles each generation of a run
evaluates, how many generations a budget allows, and the evaluations spent.

A run with `evaluations` set (an experiment key) stops when its next
generation would exceed the budget, whatever `generations` says; without it,
after `generations` generations. Every strategy evaluates a fixed number of
stickles each generation after the first (its registry entry's
`populations`), so the counts follow from the configuration: nothing more
needs storing.
"""

import numpy as np

from .registry import entry, strategy_options


def first_population(exp) -> int:
    """Stickles of generation 0 of an `Experiment`."""
    return entry(exp.strategy).populations(strategy_options(exp))[0]


def steady_population(exp) -> int:
    """Stickles of every generation after the first."""
    return entry(exp.strategy).populations(strategy_options(exp))[1]


def planned_generations(exp) -> int:
    """The generations a run makes: `generations`, or as many as fit the
    `evaluations` budget (0 when not even generation 0 fits).

    Args:
        exp (stickles.config.Experiment): The experiment (`Setup.experiment`).
    """
    if exp.evaluations is None:
        return exp.generations
    first, later = first_population(exp), steady_population(exp)
    if exp.evaluations < first:
        return 0
    return 1 + (exp.evaluations - first) // later


def evaluations(exp, generations: int) -> np.ndarray:
    """Cumulative stickle evaluations (generations,) after each generation.

    Args:
        exp (stickles.config.Experiment): The experiment (`Setup.experiment`).
        generations: How many generations to count.
    """
    sizes = np.full(generations, steady_population(exp), dtype=np.int64)
    if generations:
        sizes[0] = first_population(exp)
    return np.cumsum(sizes)
