"""A sweep in lockstep against the same runs one after another (not a test).

    python bench/sweep_bench.py [--runs 64] [--generations 20] [--frames 900]
                                [--repeat 3]

The runs are the paper's experiment (NS 3, the stickle in the rotating world,
64 then 32 stickles a generation, 15 s at 60 fps) with seeds 0, 1, 2, ...
They run once as a sweep (one shard: every generation of every run in one
launch, the results written to a sweep file) and once one after another, each
a lone `evolve` into its own run folder (as `stickles evolve` runs it), both
on the default OpenCL engine, alternately, `--repeat` times. Prints runs per
hour of the median of each, the median lockstep's wall time by kind of work,
and whether both give the same scores.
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
from stickles.results.store import open_store  # noqa: E402
from stickles.sweep.driver import run_sweep  # noqa: E402
from stickles.sweep.spec import parse_sweep  # noqa: E402


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def _bests(db: Path, run_id: str | None) -> list[float]:
    with open_store(db) as store:
        run = store.run(run_id)
        return [g.best for g in store.generations(run.run_id)]


def _lockstep(sweep, folder: Path) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = run_sweep(sweep, folder / "sweep.db", console=Console(file=io.StringIO()))
    return time.perf_counter() - t0, out


def _one_by_one(sweep, folder: Path) -> tuple[float, float, float]:
    """Wall time, and the runs' stored engine and GA seconds."""
    t0 = time.perf_counter()
    for plan in sweep.runs:
        evolve(plan.setup, folder / plan.run_id, Console(file=io.StringIO()))
    wall = time.perf_counter() - t0
    evals = ga = 0.0
    for plan in sweep.runs:
        with open_store(folder / plan.run_id) as store:
            info = store.run()
            evals, ga = evals + info.kernel_seconds, ga + info.host_seconds
    return wall, evals, ga


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--generations", type=int, default=20)
    ap.add_argument("--frames", type=int, default=900)
    ap.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="lockstep and one-by-one, alternately, this many times",
    )
    args = ap.parse_args()
    table = {
        "name": "bench",
        "base": "paper",
        "seeds": args.runs,
        "generations": args.generations,
        "frames": args.frames,
    }
    sweep = parse_sweep(table, "bench", "bench")
    warm = parse_sweep(
        {**table, "seeds": 1, "generations": 1, "frames": 2}, "warm-up", "warm"
    )
    n = args.runs
    print(
        f"{n} runs x {args.generations} generations, {args.frames} frames, "
        f"{args.repeat} repeats; load average before: {_load()}"
    )
    locks, alones = [], []
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(warm, Path(tmp) / "warm.db", console=Console(file=io.StringIO()))
        for i in range(args.repeat):
            folder = Path(tmp) / str(i)
            folder.mkdir()
            locks.append(_lockstep(sweep, folder))
            alones.append(_one_by_one(sweep, folder))
            print(
                f"  repeat {i}: lockstep {locks[-1][0]:6.1f} s, one by one "
                f"{alones[-1][0]:6.1f} s; load average {_load()}"
            )
        same = all(
            _bests(Path(tmp) / "0" / "sweep.db", p.run_id)
            == _bests(Path(tmp) / "0" / p.run_id, None)
            for p in sweep.runs
        )
    lockstep, out = sorted(locks, key=lambda x: x[0])[len(locks) // 2]
    alone, evals, ga = sorted(alones)[len(alones) // 2]
    print(
        f"median lockstep: {lockstep:6.1f} s  {3600 * n / lockstep:7.0f} runs/hour "
        f"({out.shards} shard, {args.generations} launches)"
    )
    print(
        f"median one by one: {alone:4.1f} s  {3600 * n / alone:7.0f} runs/hour "
        f"({n * args.generations} launches); lockstep is {alone / lockstep:.1f}x"
    )
    t = out.timings
    parts = {
        "kernel (profiled)": t.kernel,
        "gene coefficients, packing + transfers": t.transfer,
        "GA: ask/tell (selection, crossover, mutation)": t.ga,
        "kernel build/cache load": t.build,
        "store writes": out.store_seconds,
    }
    parts["other (setup, progress)"] = lockstep - sum(parts.values())
    print("median lockstep's wall time by kind of work:")
    for name, seconds in parts.items():
        print(f"  {name:48s} {seconds:7.2f} s  {100 * seconds / lockstep:5.1f}%")
    print(
        f"median one by one: engine calls {evals:.1f} s, GA {ga:.1f} s, the rest "
        f"(store, plots, console) {alone - evals - ga:.1f} s"
    )
    print(f"same best scores in every generation of every run: {same}")


if __name__ == "__main__":
    main()
