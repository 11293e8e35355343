"""A Nevergrad optimiser driving stickles in batches: with `num_workers` set
to the population, it is asked a whole generation before it is told any, so
that each generation is one engine launch (Nevergrad's `minimize` would call
the evaluator once per candidate, at many times the cost a stickle). Its run
is stored as ours are.

    python examples/nevergrad_optimiser.py --out runs/nevergrad
    stickles show runs/nevergrad
"""

import argparse

import nevergrad as ng
import numpy as np

import stickles


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/nevergrad")
    parser.add_argument("--optimizer", default="NGOpt")
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--population", type=int, default=64)
    parser.add_argument("--frames", type=int, default=None)
    parser.add_argument("--engine", default="opencl", choices=("opencl", "numpy"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    problem = stickles.Problem(
        "stickle", "rotating", ns=3, frames=args.frames, engine=args.engine
    )
    genes = ng.p.Array(init=problem.x0(args.seed)).set_mutation(sigma=problem.sigma0)
    genes.random_state = np.random.RandomState(args.seed)
    budget = args.generations * args.population
    optimizer = ng.optimizers.registry[args.optimizer](
        parametrization=genes, budget=budget, num_workers=args.population
    )
    settings = {
        "optimizer": args.optimizer,
        "budget": budget,
        "num_workers": args.population,
        "sigma": problem.sigma0,
    }
    with stickles.Recorder(
        args.out,
        problem,
        optimiser="nevergrad",
        settings=settings,
        generations=args.generations,
        seed=args.seed,
    ) as rec:
        for _ in range(args.generations):
            asked = [optimizer.ask() for _ in range(args.population)]
            X = np.stack([c.value for c in asked])  # (population, problem.dim)
            loss = problem.loss(X)  # one launch for the whole generation
            for candidate, value in zip(asked, loss, strict=True):
                optimizer.tell(candidate, float(value))
            stats = rec.generation(X, -loss)
            print(f"generation {stats.gen}: best {stats.best:.3f} m")
    print(f"wrote {args.out}: stickles show {args.out}")


if __name__ == "__main__":
    main()
