"""pycma's CMA-ES as a sweep's cell: the entry point `run(problem, recorder)`
that `stickles sweep run` calls for each run of a cell whose strategy is
"external" (examples/pycma_vs_ga.toml names it as `external.entry`).

It runs the generations the cell plans (`recorder.planned`, from the sweep's
budget), `recorder.population` candidates each, every draw from the run's
seed, so a run cut short makes the same generations when the sweep is run
again:

    stickles sweep run examples/pycma_vs_ga.toml --db runs/pycma-vs-ga.db
"""

import cma
import numpy as np

import stickles


def run(problem: stickles.Problem, recorder: stickles.Recorder) -> None:
    """CMA-ES from the paper's generation 0 and mutation spread, minimising
    the negated metres, one engine launch a generation."""
    options = {"popsize": recorder.population, "seed": recorder.seed + 1}
    es = cma.CMAEvolutionStrategy(
        problem.x0(recorder.seed), problem.sigma0, {**options, "verbose": -9}
    )
    for _ in range(recorder.planned or 0):
        X = np.array(es.ask())  # (population, problem.dim)
        loss = problem.loss(X)
        es.tell(list(X), list(loss))
        recorder.generation(X, -loss)
