"""Side-by-side CPU time of kernel source folders (an A/B of kernel changes).

    python bench/kernel_ab.py PRECISION BATCH FRAMES ROUNDS DIR_A DIR_B ...

Each folder holds a copy of kernels/. One process builds every folder's
program and evaluates the same paper-like job with each in turn, ROUNDS times
after a first untimed round; it prints per folder the fitness digest (equal
digests: the same bits), the median kernel throughput and the median
stickle-frames per CPU-second of the process, and the CPU-time ratio to the
first folder. VW=n in the environment sets the vector width; VW=8,16 runs
every folder at each width in turn (the ratio is then to the first folder at
the first width).
"""

import hashlib
import os
import statistics
import sys
import time
from pathlib import Path

import stickles.engines.opencl as ocl
from stickles.benchmark.engines import paper_genomes
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.world import load_world


def main(argv: list[str]) -> None:
    prec, batch, frames, rounds = argv[0], int(argv[1]), int(argv[2]), int(argv[3])
    dirs = [Path(d).resolve() for d in argv[4:]]
    body = load_body("stickle")
    job = Job(
        paper_genomes(batch, body, 3, 0),
        body,
        load_world("rotating").with_frames(frames),
    )
    widths = [int(w) for w in os.environ.get("VW", "0").split(",")]
    engines = {w: ocl.OpenCLEngine(prec, vw=w or None) for w in widths}
    runs = [(d, w) for w in widths for d in dirs]
    kernel: dict = {r: [] for r in runs}
    cpu: dict = {r: [] for r in runs}
    digest = {}
    for r in range(rounds + 1):
        for d, w in runs:
            ocl.kernels_dir = lambda d=d: d
            engine = engines[w]
            c0 = time.process_time()
            fitness = engine.evaluate(job).fitness
            c = time.process_time() - c0
            digest[d, w] = hashlib.sha1(fitness.tobytes()).hexdigest()[:12]
            if r:
                kernel[d, w].append(engine.last_kernel_seconds)
                cpu[d, w].append(c)
    sf = batch * frames / 1e6
    first = statistics.median(cpu[runs[0]])
    for d, w in runs:
        k, c = statistics.median(kernel[d, w]), statistics.median(cpu[d, w])
        print(
            f"{prec} VW {engines[w].vw} {d.name}: fitness {digest[d, w]}, kernel "
            f"{sf / k:.2f} M sf/s, {sf / c:.2f} M sf per CPU-s, "
            f"CPU-time ratio {first / c:.3f}"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
