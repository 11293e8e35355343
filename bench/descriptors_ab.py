"""The cost of the gait descriptors: kernel time with them off and on, side
by side (ABAB) in one process.

    python bench/descriptors_ab.py PRECISION BATCH FRAMES ROUNDS [WORLD]

One engine evaluates the same paper-like job (the stickle, NS 3, WORLD:
rotating by default) alternately without and with `descriptors=True`,
ROUNDS times each after a first untimed pair (the builds); it prints the
median kernel seconds (wall time of the launch) and process CPU seconds of
each (the CPU time is steadier on a shared machine), the median of the
rounds' on/off ratios (each round's pair ran back to back, so a slow drift
of the machine's load cancels), and whether the fitness bits are equal.
VW=n in the environment sets the vector width.
"""

import os
import statistics
import sys
import time

from stickles.benchmark.engines import paper_genomes
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.opencl import OpenCLEngine
from stickles.world import load_world


def main(argv: list[str]) -> None:
    prec, batch, frames, rounds = argv[0], int(argv[1]), int(argv[2]), int(argv[3])
    world = load_world(argv[4] if len(argv) > 4 else "rotating").with_frames(frames)
    body = load_body("stickle")
    genomes = paper_genomes(batch, body, 3, 0)
    jobs = {on: Job(genomes, body, world, descriptors=on) for on in (False, True)}
    engine = OpenCLEngine(prec, vw=int(os.environ.get("VW", "0")) or None)
    kernel: dict[bool, list[float]] = {False: [], True: []}
    cpu: dict[bool, list[float]] = {False: [], True: []}
    fitness = {}
    for r in range(rounds + 1):
        for on, job in jobs.items():
            c0 = time.process_time()
            fitness[on] = engine.evaluate(job).fitness
            if r:
                cpu[on].append(time.process_time() - c0)
                kernel[on].append(engine.last_kernel_seconds)
    same = (fitness[False] == fitness[True]).all()
    print(
        f"{prec} VW {engine.vw} batch {batch} frames {frames} {world.name}, "
        f"medians of {rounds}; fitness bits equal: {bool(same)}"
    )
    for name, t in (("kernel", kernel), ("CPU", cpu)):
        off, on = statistics.median(t[False]), statistics.median(t[True])
        pairs = zip(t[False], t[True], strict=True)
        paired = statistics.median(b / a for a, b in pairs)
        print(
            f"  {name}: off {off:.4f} s, on {on:.4f} s, on/off {on / off:.4f}, "
            f"median of the rounds' on/off {paired:.4f}"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
