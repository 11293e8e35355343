"""Throughput of the engines (`stickles bench`) and the machine's limit.

* `run_bench`: stickle-frames per second for each engine and batch size, every
  engine measured interleaved in one process (for each repeat, for each batch,
  for each engine) so that their ratios hold on a noisy machine. The first run
  of each (engine, batch) and the build are excluded and reported apart.
* `flop_model`, `hull_statistics`, `nominal_peak`: the kernel's arithmetic per
  stickle-frame, counted from kernels/stickleworld.cl, against the CPU's
  nominal peak.
* `run_scaling`: cost against batch size, frames, NS and contacts, and the host
  overhead of a generation.
* `run_sweep_bench`: whole sweeps (the paper's grid) start to end: wall time,
  runs per hour, kernel and host shares.

Engine names (`engines.names_text`, built from stickles.engines.ENGINES and
`engines.PEERS`): each engine's, such as `opencl-f32` or `numpy` (its default
precision) and `numpy-f32`, and each peer's, such as `numba` (float64) and
`numba-f32`; `-fast` after the name of an engine that has a full-speed build
or of a peer is that build (fast math, FMAs; not bit-identical; the Taichi
peer has only `taichi-fast`, `taichi-f32-fast`), and `all` is every one of
them (`EVERY_ENGINE`) that this machine has. The
peers are a package of their own, bench/peers/ of a source checkout
(`pip install './bench/peers[all]'`), found through the `stickles.peers`
entry-point group (`engines.PEER_GROUP`, `engines.peer_status`); the wheel
alone benches opencl and numpy. Each result carries its ratio to numpy and to
the fastest peer, exact or full-speed, and that peer's name.

Modules: common (shared settings), engines (an engine or peer by bench name),
runner (`run_bench`), flops and machine (the arithmetic model and the CPU's
peak), scaling (`run_scaling`), sweeps (`run_sweep_bench`), output (tables and
the entry points), plotting (the throughput plot), verify (the kernel against
the reference), cli (the commands `stickles bench`, `verify` and `devices`).
"""

from .common import BATCHES, BUDGET, ENGINES, MIN_FRAMES
from .engines import (
    EVERY_ENGINE,
    frames_timed,
    make_bencher,
    paper_genomes,
    parse_engine,
)
from .flops import flop_model, hull_statistics, machine_limit
from .machine import nominal_peak
from .output import bench_table, limit_lines, main, scaling_main, scaling_tables
from .plotting import plot_throughput
from .runner import run_bench
from .scaling import contact_cases, flat_body, host_overhead, run_scaling
from .sweeps import run_sweep_bench, sweep_main, sweep_table

__all__ = [
    "BATCHES",
    "BUDGET",
    "ENGINES",
    "EVERY_ENGINE",
    "MIN_FRAMES",
    "bench_table",
    "contact_cases",
    "flat_body",
    "flop_model",
    "frames_timed",
    "host_overhead",
    "hull_statistics",
    "limit_lines",
    "machine_limit",
    "main",
    "make_bencher",
    "nominal_peak",
    "paper_genomes",
    "parse_engine",
    "plot_throughput",
    "run_bench",
    "run_scaling",
    "run_sweep_bench",
    "scaling_main",
    "scaling_tables",
    "sweep_main",
    "sweep_table",
]
