"""The first evaluation's time with an empty PoCL cache and with a warm one.

    python bench/cache_bench.py [REPEATS]

Each repeat runs two fresh processes on one new cache folder (POCL_CACHE_DIR):
the first builds the kernel and caches it, the second loads the cached
binary. The script prints each process's time to its first evaluation and the
median ratio cold / warm (a ratio well above 3 says the cache works; the
test suite checks only that the second process rewrites no cached binary).
"""

import os
import statistics
import subprocess
import sys
import tempfile

SCRIPT = """
import time, numpy as np
from stickles.body import load_body
from stickles.world import load_world
from stickles.engines.base import Job
from stickles.engines.opencl import OpenCLEngine
e = OpenCLEngine("float32")
job = Job(np.zeros((2, 18, 2, 2)), load_body("stickle"),
          load_world("rotating").with_frames(3))
t = time.perf_counter(); e.evaluate(job); print(time.perf_counter() - t)
"""


def first_evaluation(cache: str) -> float:
    """Seconds of one new process's first evaluation with POCL_CACHE_DIR=cache."""
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        env=dict(os.environ, POCL_CACHE_DIR=cache),
        check=True,
        capture_output=True,
        text=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def main(repeats: int) -> None:
    ratios = []
    for i in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            cold = first_evaluation(cache)
            warm = first_evaluation(cache)
        ratios.append(cold / warm)
        print(
            f"repeat {i + 1}: cold {cold:.3f} s, warm {warm:.3f} s, "
            f"ratio {cold / warm:.1f}"
        )
    print(f"median ratio cold / warm: {statistics.median(ratios):.1f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
