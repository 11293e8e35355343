"""Your own optimiser driving the evaluator by ask/tell: a cross-entropy
method (sample a Gaussian, keep the elite, refit) over the stickle's
sum-of-sines genomes, every draw from one seeded numpy Generator. The
evaluator scores a whole population in one call (on the OpenCL kernel, or
`--engine numpy`), and the optimiser is told what it returns, as a stickles
strategy is (stickles.strategies.base).

    python examples/ask_tell_optimiser.py --generations 20
"""

import argparse

import numpy as np

from stickles.body import load_body
from stickles.engines import evaluate
from stickles.engines.base import Evaluation
from stickles.world import load_world


class CrossEntropy:
    """ask() -> genomes (population, n_dof, ns, 2); tell(evaluation): the
    evaluator's Evaluation of them (its fitness (population,))."""

    def __init__(
        self,
        shape: tuple[int, ...],
        population: int,
        elite: int,
        rng: np.random.Generator,
    ):
        self.mean = np.zeros(shape)
        self.sd = np.full(shape, 0.1)
        self.population, self.elite, self.rng = population, elite, rng
        self.samples = np.empty((0, *shape))

    def ask(self) -> np.ndarray:
        noise = self.rng.standard_normal((self.population, *self.mean.shape))
        self.samples = self.mean + self.sd * noise
        return self.samples

    def tell(self, evaluation: Evaluation) -> None:
        best = self.samples[np.argsort(evaluation.fitness)[::-1][: self.elite]]
        self.mean = best.mean(axis=0)
        self.sd = best.std(axis=0) + 1e-3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=20)
    parser.add_argument("--population", type=int, default=64)
    parser.add_argument("--frames", type=int, default=900)
    parser.add_argument("--engine", default="opencl", choices=("opencl", "numpy"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    body = load_body("stickle")
    world = load_world("rotating").with_frames(args.frames)
    ns = 3
    rng = np.random.default_rng(args.seed)
    optimiser = CrossEntropy(
        (body.n_dof, ns, 2), args.population, args.population // 8, rng
    )
    for generation in range(args.generations):
        genomes = optimiser.ask()
        genomes[..., 1] %= 1.0  # phases live in [0, 1)
        evaluation = evaluate(genomes, body, world, engine=args.engine)
        optimiser.tell(evaluation)
        fitness = evaluation.fitness
        print(
            f"generation {generation}: best {fitness.max():.3f} m, "
            f"mean {fitness.mean():.3f} m"
        )


if __name__ == "__main__":
    main()
