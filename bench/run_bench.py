"""Run the benchmarks from a checkout: `python bench/run_bench.py --help`."""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "host"))

from stickles import benchmark  # noqa: E402


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--batch", type=_ints, default=list(benchmark.BATCHES))
    p.add_argument("--frames", type=int, default=900)
    p.add_argument("--engines", default=",".join(benchmark.ENGINES))
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--ns", type=int, default=3)
    p.add_argument("--world", default="rotating")
    p.add_argument("--body", default="stickle")
    p.add_argument("--json", help="write the report here")
    p.add_argument("--plot", help="write the throughput plot (PNG) here")
    p.add_argument(
        "--scaling",
        metavar="JSON",
        help="instead: batch/frames/NS/contacts scaling and host overhead",
    )
    p.add_argument("--scaling-engine", default="opencl-f32")
    for name, kind in (("cores", int), ("simd-lanes", int), ("fma-units", int)):
        p.add_argument(f"--{name}", type=kind, help="override the peak's factor")
    p.add_argument("--ghz", type=float, help="override the peak's clock")
    a = p.parse_args(argv)
    peak = {
        k: getattr(a, k)
        for k in ("cores", "simd_lanes", "fma_units", "ghz")
        if getattr(a, k) is not None
    }
    if a.scaling:
        benchmark.scaling_main(a.scaling_engine, a.body, a.ns, json_path=a.scaling)
        return
    benchmark.main(
        a.batch,
        a.frames,
        a.engines.split(","),
        a.repeat,
        a.ns,
        a.world,
        a.body,
        a.json,
        a.plot,
        peak=peak,
    )


if __name__ == "__main__":
    main()
