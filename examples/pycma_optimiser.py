"""CMA-ES from pycma (the `cma` package) driving stickles, its run stored as
ours are: `stickles show`, `replay`, `plot` and `export` read it.

pycma minimises, so it is told `problem.loss` (the metres, negated); it
starts where the paper's generation 0 draws (`problem.x0`) with the paper's
mutation spread (`problem.sigma0`), and each generation is one engine launch
of the whole population.

    python examples/pycma_optimiser.py --out runs/pycma
    stickles show runs/pycma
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
    args = parser.parse_args()

    problem = stickles.Problem(
        "stickle", "rotating", ns=3, frames=args.frames, engine=args.engine
    )
    options = {"popsize": args.population, "seed": args.seed + 1}  # 0: the clock
    es = cma.CMAEvolutionStrategy(
        problem.x0(args.seed), problem.sigma0, {**options, "verbose": -9}
    )
    settings = {**options, "sigma0": problem.sigma0}
    with stickles.Recorder(
        args.out,
        problem,
        optimiser="pycma",
        settings=settings,
        generations=args.generations,
        seed=args.seed,
    ) as rec:
        for _ in range(args.generations):
            X = np.array(es.ask())  # (population, problem.dim)
            loss = problem.loss(X)  # one launch for the whole population
            es.tell(list(X), list(loss))
            stats = rec.generation(X, -loss)  # metres, as evaluate gives them
            print(f"generation {stats.gen}: best {stats.best:.3f} m")
    print(f"wrote {args.out}: stickles show {args.out}")


if __name__ == "__main__":
    main()
