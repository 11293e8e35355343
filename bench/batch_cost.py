"""The cost of batching an outside optimiser's calls: `stickles.Problem`'s
`evaluate` on one batch of B candidates against B calls of one candidate
each, on a warm engine (the kernel built and the buffers allocated before
any timing). Each repeat times one call of B and then B calls of one, so
that both see the same load; prints the median over repeats of one call's
time and of a stickle's time each way, and their ratio.

    python bench/batch_cost.py --engine opencl --batch 64 --repeats 21
"""

import argparse
import statistics
import time

import numpy as np

import stickles


def _timed(call) -> float:
    t0 = time.perf_counter()
    call()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", default="opencl", choices=("opencl", "numpy"))
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--frames", type=int, default=None, help="the world's own")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    problem = stickles.Problem(frames=args.frames, engine=args.engine)
    rng = np.random.default_rng(0)
    X = problem.x0(0) + problem.sigma0 * rng.standard_normal((args.batch, problem.dim))
    problem.evaluate(X)  # warm: kernel build, buffers of both sizes
    problem.evaluate(X[:1])

    b = args.batch
    wholes, ones = [], []
    for _ in range(args.repeats):  # interleaved: both sizes see the same load
        wholes.append(_timed(lambda: problem.evaluate(X)))
        ones.extend(
            _timed(lambda i=i: problem.evaluate(X[i : i + 1])) for i in range(b)
        )
    whole, one = statistics.median(wholes), statistics.median(ones)
    print(
        f"{args.engine} ({problem.setup.experiment.precision}), "
        f"{problem.world.frames} frames, dim {problem.dim}, on "
        f"{getattr(problem.engine, 'device_name', args.engine)}:"
    )
    print(
        f"  batch {b}: {1e3 * whole:.2f} ms a call, {1e3 * whole / b:.3f} ms a stickle"
    )
    print(f"  batch 1: {1e3 * one:.2f} ms a call, {1e3 * one:.3f} ms a stickle")
    print(f"  {b} calls of 1 cost {b * one / whole:.1f}x one call of {b}")


if __name__ == "__main__":
    main()
