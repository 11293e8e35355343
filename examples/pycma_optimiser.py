"""CMA-ES from pycma (the `cma` package) driving stickles, its run stored as
ours are: `stickles show`, `replay`, `plot` and `export` read it.

pycma minimises, so it is told `problem.loss` (the metres, negated); it
starts where the paper's generation 0 draws (`problem.x0`) with the paper's
mutation spread (`problem.sigma0`), and each generation is one engine launch
of the whole population.

    python examples/pycma_optimiser.py --out runs/pycma
    stickles show runs/pycma

Each generation hands the recorder pycma's mean, step size and covariance
matrix as data, so a run that was stopped (Ctrl-C, a kill) or that is to go
further is continued from here, not by `stickles evolve --resume`:

    python examples/pycma_optimiser.py --out runs/pycma --resume --generations 20

(with the --population and --seed it was begun with). The continuation is
a CMA-ES started afresh at that distribution: pycma hands over its
evolution paths and random state only in a pickle, so it is not
bit-identical to a run never stopped.
"""

import argparse

import cma
import numpy as np

import stickles


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/pycma")
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--population", type=int, default=64)
    parser.add_argument("--frames", type=int, default=None)
    parser.add_argument("--engine", default="opencl", choices=("opencl", "numpy"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true", help="continue --out")
    args = parser.parse_args()

    problem = stickles.Problem(
        "stickle", "rotating", ns=3, frames=args.frames, engine=args.engine
    )
    options = {"popsize": args.population, "seed": args.seed + 1}  # 0: the clock
    settings = {**options, "sigma0": problem.sigma0}
    with stickles.Recorder(
        args.out,
        problem,
        optimiser="pycma",
        settings=settings,
        generations=args.generations,
        seed=args.seed,
        resume=args.resume,
    ) as rec:
        es = strategy(problem, rec, options)
        for _ in range(rec.generations, args.generations):
            X = np.array(es.ask())  # (population, problem.dim)
            loss = problem.loss(X)  # one launch for the whole population
            es.tell(list(X), list(loss))
            # metres, as evaluate gives them, and what continues the search
            stats = rec.generation(X, -loss, state=cma_state(es))
            print(f"generation {stats.gen}: best {stats.best:.3f} m")
    print(f"wrote {args.out}: stickles show {args.out}")


def cma_state(es: cma.CMAEvolutionStrategy) -> dict:
    """pycma's mean (dim,), step size and covariance matrix (dim, dim)."""
    return {"mean": es.mean, "sigma": es.sigma, "C": es.sm.C}


def strategy(
    problem: stickles.Problem, rec: stickles.Recorder, options: dict
) -> cma.CMAEvolutionStrategy:
    """A new CMA-ES where the paper's generation 0 draws, or, for a resumed
    run, one at the distribution its last generation stored (drawing from
    a seed of its own, not the first session's numbers again)."""
    if rec.generations == 0:
        start, sigma = problem.x0(rec.seed), problem.sigma0
        return cma.CMAEvolutionStrategy(start, sigma, {**options, "verbose": -9})
    s = rec.state
    if s is None:
        raise SystemExit(f"error: {rec.db}: its last generation holds no state")
    seed = options["seed"] + rec.generations
    es = cma.CMAEvolutionStrategy(
        s["mean"], s["sigma"], {**options, "seed": seed, "verbose": -9}
    )
    es.sm.C = s["C"]  # pycma's sampler takes the covariance matrix
    es.sm.update_now(-1)  # and decomposes it now
    return es


if __name__ == "__main__":
    main()
