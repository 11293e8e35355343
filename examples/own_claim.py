"""Your own claim, tested on your own sweep: does the paper's mutation spread
(0.15) beat a smaller one (0.05)? A sweep over `ga.mutation`, a claims file
with one Welch test (docs/claims.md), and the report's verdict.

    python examples/own_claim.py --out runs/own-claim --seeds 10
"""

import argparse
from pathlib import Path

from rich.console import Console

from stickles.report.sweep import sweep_report
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import parse_sweep

CLAIMS = """\
alpha = 0.05

[[claim]]
name = "more-mutation-goes-further"
text = "A mutation spread of 0.15 ends further than one of 0.05"
statistic = "last_best"
test = "welch"
direction = "greater"
a = { "ga.mutation" = 0.15 }
b = { "ga.mutation" = 0.05 }
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/own-claim"))
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--generations", type=int, default=15)
    parser.add_argument("--frames", type=int, default=900)
    parser.add_argument("--engine", default="opencl", choices=("opencl", "numpy"))
    args = parser.parse_args()

    table = {
        "base": {"controller": {"ns": 2}, "engine": args.engine},
        "seeds": args.seeds,
        "generations": args.generations,
        "frames": args.frames,
        "axes": {"ga.mutation": [0.05, 0.15]},
    }
    sweep = parse_sweep(table, "examples/own_claim.py", "own-claim")
    args.out.mkdir(parents=True, exist_ok=True)
    claims = args.out / "claims.toml"
    claims.write_text(CLAIMS)
    console = Console()
    db = args.out / "own-claim.db"
    run_sweep(sweep, db, console=console)
    sweep_report(db, args.out / "report", console=console, claims=claims)


if __name__ == "__main__":
    main()
