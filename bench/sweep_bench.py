"""A sweep in lockstep against the same runs one after another (not a test).

    python bench/sweep_bench.py [--runs 64] [--generations 20] [--frames 900]

The runs are the paper's experiment (NS 3, the stickle in the rotating world,
64 then 32 stickles a generation, 15 s at 60 fps) with seeds 0, 1, 2, ...
They run once as a sweep (one shard: every generation of every run in one
launch, the results written to a sweep file) and once one after another, each
a lone `evolve` into its own run folder (as `stickles evolve` runs it), both
on the default OpenCL engine. Prints runs per hour of each, the lockstep wall
time by kind of work, and whether both give the same scores.
"""

import argparse
import io
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))

from rich.console import Console  # noqa: E402

from stickles.evolve import evolve  # noqa: E402
from stickles.store import open_store  # noqa: E402
from stickles.sweep.driver import run_sweep  # noqa: E402
from stickles.sweep.spec import parse_sweep  # noqa: E402


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def _bests(db: Path, run_id: str | None) -> list[float]:
    with open_store(db) as store:
        run = store.run(run_id)
        return [g.best for g in store.generations(run.run_id)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--generations", type=int, default=20)
    ap.add_argument("--frames", type=int, default=900)
    args = ap.parse_args()
    table = {"name": "bench", "base": "paper", "seeds": args.runs,
             "generations": args.generations, "frames": args.frames}
    sweep = parse_sweep(table, "bench", "bench")
    quiet = Console(file=io.StringIO())
    warm = parse_sweep({**table, "seeds": 1, "generations": 1, "frames": 2},
                       "warm-up", "warm")
    print(f"{args.runs} runs x {args.generations} generations, {args.frames} "
          f"frames; load average before: {_load()}")
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(warm, Path(tmp) / "warm.db", console=quiet)  # builds the kernel
        t0 = time.perf_counter()
        out = run_sweep(sweep, Path(tmp) / "sweep.db", console=quiet)
        lockstep = time.perf_counter() - t0
        t0 = time.perf_counter()
        for plan in sweep.runs:
            evolve(plan.setup, Path(tmp) / plan.run_id, quiet)
        alone = time.perf_counter() - t0
        same = all(_bests(Path(tmp) / "sweep.db", p.run_id)
                   == _bests(Path(tmp) / p.run_id, None) for p in sweep.runs)
        evals = hosts = 0.0
        for plan in sweep.runs:
            with open_store(Path(tmp) / plan.run_id) as store:
                info = store.run()
                evals, hosts = evals + info.kernel_seconds, hosts + info.host_seconds
    print(f"load average after: {_load()}")
    n = args.runs
    print(f"lockstep: {lockstep:7.1f} s  {3600 * n / lockstep:9.0f} runs/hour "
          f"({out.shards} shard, {args.generations} launches)")
    print(f"one by one: {alone:5.1f} s  {3600 * n / alone:9.0f} runs/hour "
          f"({n * args.generations} launches); lockstep is {alone / lockstep:.1f}x")
    t = out.timings
    parts = {"kernel (profiled)": t.kernel, "packing + transfers": t.transfer,
             "GA: ask/tell (selection, crossover, mutation)": t.ga,
             "kernel build/cache load": t.build, "store writes": out.store_seconds}
    parts["other (setup, progress)"] = lockstep - sum(parts.values())
    print("lockstep wall time by kind of work:")
    for name, seconds in parts.items():
        print(f"  {name:48s} {seconds:7.2f} s  {100 * seconds / lockstep:5.1f}%")
    print(f"one by one: engine calls {evals:.1f} s, GA {hosts:.1f} s, the rest "
          f"(store, plots, console) {alone - evals - hosts:.1f} s")
    print(f"same best scores in every generation of every run: {same}")


if __name__ == "__main__":
    main()
