"""Your own body: a torso on two legs with hips and knees, built as a table in
Python (the same keys as a body file, docs/physics.md §1), checked, and
evolved with the paper's GA by ask/tell on the numpy engine.

    python examples/own_body.py --generations 10
"""

import argparse
from pathlib import Path

import numpy as np

from stickles.body import parse_body
from stickles.engines import evaluate
from stickles.strategies.ga import PaperGA
from stickles.strategies.options import GA
from stickles.world import load_world


def leg(side: str, y: float) -> list[dict]:
    """A thigh swinging at the hip and a shin bending at the knee."""
    group = f"{side}_leg"
    return [
        {
            "name": f"{side}_thigh",
            "parent": "torso",
            "attach": "start",
            "offset": [0, y, 0],
            "length": 0.45,
            "mass": 8.0,
            "direction": [0, 0, -1],
            "dof": [
                {
                    "name": f"{side}_hip",
                    "axis": "y",
                    "lo": -90,
                    "neutral": 0,
                    "hi": 45,
                    "group": group,
                }
            ],
        },
        {
            "name": f"{side}_shin",
            "parent": f"{side}_thigh",
            "length": 0.45,
            "mass": 4.0,
            "direction": [0, 0, -1],
            "dof": [
                {
                    "name": f"{side}_knee",
                    "axis": "y",
                    "lo": 0,
                    "neutral": 0,
                    "hi": 130,
                    "group": group,
                }
            ],
        },
    ]


TABLE = {
    "name": "biped",
    "bone": [
        {"name": "torso", "length": 0.6, "mass": 35.0, "direction": [0, 0, 1]},
        *leg("left", 0.1),
        *leg("right", -0.1),
    ],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    body = parse_body(TABLE, Path("biped (examples/own_body.py)"))
    world = load_world("rotating").with_frames(args.frames)
    ga = PaperGA(GA(initial_population=32, top_k=4), body, ns=2)
    state = ga.init(seed=args.seed)
    for generation in range(args.generations):
        genomes = ga.ask(state)  # (population, n_dof, ns, 2)
        fitness = evaluate(genomes, body, world, engine="numpy").fitness
        print(
            f"generation {generation}: best {np.max(fitness):.3f} m "
            f"of {len(fitness)} bipeds with {body.n_dof} joints"
        )
        state = ga.tell(state, fitness)


if __name__ == "__main__":
    main()
