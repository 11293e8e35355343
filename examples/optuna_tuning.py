"""Optuna tuning the paper's GA (`PaperGA`): its `top_k`, `mutation` and
`diversity`, from the paper's (4, 0.15, 0.15) on, each trial a short GA run
scored by the best metres it reaches.

Trials are asked in batches (Optuna's ask/tell): the GA runs of a batch
step together, their populations evaluated in one engine launch a
generation, since the evaluator's cost is per launch more than per stickle.

    python examples/optuna_tuning.py --trials 32 --batch 8
"""

import argparse

import numpy as np
import optuna

import stickles
from stickles.strategies.ga import PaperGA
from stickles.strategies.options import GA


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=32)
    parser.add_argument("--batch", type=int, default=8, help="trials run together")
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--frames", type=int, default=None)
    parser.add_argument("--engine", default="opencl", choices=("opencl", "numpy"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    problem = stickles.Problem(
        "stickle", "rotating", ns=3, frames=args.frames, engine=args.engine
    )
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=args.seed)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    paper = GA()  # the first trial is the paper's own numbers, then around them
    study.enqueue_trial(
        {"top_k": paper.top_k, "mutation": paper.mutation, "diversity": paper.diversity}
    )
    while len(study.trials) < args.trials:
        n = min(args.batch, args.trials - len(study.trials))
        trials = [study.ask() for _ in range(n)]
        gas = [
            PaperGA(
                GA(
                    top_k=t.suggest_int("top_k", 2, 8),
                    mutation=t.suggest_float("mutation", 0.03, 0.4, log=True),
                    diversity=t.suggest_float("diversity", 0.03, 0.4, log=True),
                ),
                problem.body,
                problem.ns,
            )
            for t in trials
        ]
        states = [
            ga.init(args.seed + t.number) for ga, t in zip(gas, trials, strict=True)
        ]
        best = np.full(n, -np.inf)
        for _ in range(args.generations):
            genomes = [ga.ask(s) for ga, s in zip(gas, states, strict=True)]
            sizes = np.cumsum([len(g) for g in genomes])[:-1]
            # every trial's population in one launch
            metres = np.split(
                problem.evaluate(problem.flat(np.concatenate(genomes))), sizes
            )
            states = [
                ga.tell(s, m) for ga, s, m in zip(gas, states, metres, strict=True)
            ]
            best = np.maximum(best, [m.max() for m in metres])
        for t, b in zip(trials, best, strict=True):
            study.tell(t, float(b))
            print(f"trial {t.number}: {t.params} -> best {b:.3f} m")
    print(f"best: {study.best_params} -> {study.best_value:.3f} m")


if __name__ == "__main__":
    main()
