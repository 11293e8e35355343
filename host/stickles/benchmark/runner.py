"""The interleaved throughput bench (`run_bench`)."""

import json
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..body import load_body
from ..engines.base import Job
from ..errors import StickleError
from ..world import load_world
from .common import BATCHES, BUDGET, ENGINES, MIN_FRAMES, Steps
from .engines import (
    AT,
    FAST,
    PEERS,
    Bencher,
    engine_names,
    frames_timed,
    make_bencher,
    on_devices,
    paper_genomes,
    parse_engine,
    peer_status,
    summary,
)
from .flops import machine_limit
from .machine import machine_info
from .plotting import plot_throughput


@dataclass
class _Cell:
    """Samples of one (engine, batch)."""

    frames: int
    first: float = 0.0
    wall: list[float] = field(default_factory=list)
    kernel: list[float] = field(default_factory=list)
    host: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    load: list[float] = field(default_factory=list)  # 1-min load before each


def steps_of(batches, engines, repeat) -> int:
    """The steps `run_bench` reports: the builds, a first (untimed) run and
    `repeat` timed rounds of every engine at every batch, the hull record."""
    return 2 + (repeat + 1) * len(list(batches)) * len(list(engines))


def _measure(benchers, batches, frames, repeat, body, world, ns, seed, step):
    """Interleaved timings: {(engine, batch): _Cell}; a first, untimed run of
    each, then timed rounds 1..repeat."""
    genomes = {b: paper_genomes(b, body, ns, seed + b) for b in batches}
    cells = {
        (e.name, b): _Cell(frames_timed(e.kind, b, frames))
        for e in benchers
        for b in batches
    }
    done = 1
    for r in range(repeat + 1):
        for b in batches:
            for e in benchers:
                cell = cells[e.name, b]
                job = Job(genomes[b], body, world.with_frames(cell.frames))
                what = "first run" if r == 0 else f"round {r}/{repeat}"
                step(f"{what}: {e.name} batch {b}", done)
                done += 1
                load = os.getloadavg()[0]
                wall, kernel, host, cpu = e.run(job)
                if r == 0:
                    cell.first = wall
                    continue
                cell.load.append(load)
                cell.wall.append(wall)
                cell.cpu.append(cpu)
                if kernel is not None:
                    cell.kernel.append(kernel)
                    cell.host.append(host)
    return cells


def _build(names, everything, body, world, ns) -> tuple[list[Bencher], dict]:
    """The engines built, and {name: why not} of those this machine lacks
    (only when `everything`: otherwise a missing engine is an error)."""
    benchers, missing = [], {}
    for name in names:
        try:
            benchers.append(make_bencher(name, body, world, ns))
        except StickleError as e:
            if not everything:
                raise
            missing[name] = str(e)
    if not benchers:
        raise StickleError("no engine of the bench could be built: " + str(missing))
    return benchers, missing


def _result(e: Bencher, batch: int, cell: _Cell) -> dict:
    sf = batch * cell.frames / 1e6
    out = {
        "engine": e.name,
        "precision": e.precision,
        "batch": batch,
        "frames_timed": cell.frames,
        "first_seconds": cell.first,
        "build_seconds": e.build_seconds,
        "wall_seconds": summary(cell.wall),
        "msfps": summary(sf / w for w in cell.wall),
        "cpu_msfps": summary(sf / c for c in cell.cpu),
        "load_before_max": max(cell.load),
    }
    if cell.kernel:
        out["kernel_seconds"] = summary(cell.kernel)
        out["host_seconds"] = summary(cell.host)
        out["kernel_msfps"] = summary(sf / k for k in cell.kernel)
    return out


def fastest_peers(results: list[dict], metric: str = "msfps") -> dict[int, tuple]:
    """{batch: (engine, median)} of the CPU peer with the highest median
    `metric` ("msfps": wall, "cpu_msfps": per CPU-second) at each batch: any
    of PEERS, exact or full-speed `-fast`, either precision."""
    fastest: dict[int, tuple[str, float]] = {}
    for r in results:
        kind = parse_engine(r["engine"].partition(AT)[0].removesuffix(FAST))[0]
        v = r[metric]["median"]
        if kind in PEERS and v > fastest.get(r["batch"], ("", 0.0))[1]:
            fastest[r["batch"]] = (r["engine"], v)
    return fastest


def _ratios(results: list[dict]) -> None:
    """Add each result's median-throughput ratio to numpy and to the fastest
    CPU peer at the same batch (`fastest_peers`), and that peer's name."""
    numpy = {
        r["batch"]: r["msfps"]["median"] for r in results if r["engine"] == "numpy"
    }
    fastest = fastest_peers(results)
    for r in results:
        if r["batch"] in numpy:
            r["ratio_to_numpy"] = r["msfps"]["median"] / numpy[r["batch"]]
        if r["batch"] in fastest:
            name, v = fastest[r["batch"]]
            r["fastest_peer"] = name
            r["ratio_to_fastest_peer"] = r["msfps"]["median"] / v


def run_bench(
    batches: Iterable[int] = BATCHES,
    frames: int = 900,
    engines: Iterable[str] = ENGINES,
    repeat: int = 5,
    ns: int = 3,
    world: str = "rotating",
    body: str = "stickle",
    json_path: str | Path | None = None,
    plot_path: str | Path | None = None,
    progress: Steps = None,
    seed: int = 0,
    peak: dict | None = None,
    devices: Iterable[str] = (),
) -> dict:
    """Throughput of every engine at every batch size; returns the report.

    The report (also written to `json_path`) holds the machine, the settings,
    per (engine, batch) the wall time, throughput in M stickle-frames/s
    (median, min, max, quartiles over `repeat` runs), for OpenCL the kernel's
    own time from its profiling events, and the machine's limit. peak:
    overrides of `nominal_peak`'s factors (cores, simd_lanes, fma_units, ghz).
    progress(message, steps done, steps in all) is called before each step.
    Each result's load_before_max: the highest 1-minute load average read
    before one of its timed runs. engines may name `all`: every engine and
    peer (`EVERY_ENGINE`); those this machine lacks (with `all` or the
    default engines) are left out and listed with the reason under the
    report's "missing"; "peers" says which peers this Python has. devices:
    --device values (or `all`, every platform present but the simulators)
    that each OpenCL engine runs on, named `engine@device` (`on_devices`),
    interleaved with the others; an engine on a device not present is one
    this machine lacks.
    """
    batches = [int(b) for b in batches]
    devices = list(devices)
    engines, everything = engine_names(engines)
    engines = on_devices(engines, devices)
    total = steps_of(batches, engines, repeat)

    def step(message: str, done: int) -> None:
        if progress is not None:
            progress(message, done, total)

    if repeat < 1 or frames < 1 or not batches or min(batches) < 1:
        raise StickleError("bench needs repeat >= 1, frames >= 1 and batches >= 1")
    bd, wd = load_body(body), load_world(world).with_frames(frames)
    load_before = os.getloadavg()
    step("building " + ", ".join(engines), 0)
    benchers, missing = _build(engines, everything, bd, wd, ns)
    engines = [e.name for e in benchers]
    total = steps_of(batches, engines, repeat)
    cells = _measure(benchers, batches, frames, repeat, bd, wd, ns, seed, step)
    results = [_result(e, b, cells[e.name, b]) for b in batches for e in benchers]
    _ratios(results)
    report = {
        "machine": machine_info(benchers),
        "load_average": {"before": load_before, "after": os.getloadavg()},
        "settings": {
            "batches": batches,
            "frames": frames,
            "engines": engines,
            "devices": devices,
            "repeat": repeat,
            "ns": ns,
            "world": world,
            "body": body,
            "seed": seed,
            "genomes": "amplitudes uniform [-0.15, 0.15], phases uniform [0, 1)",
            "frames_rule": f"numpy and the peers time at most {BUDGET} stickle-frames "
            f"per run (never under {MIN_FRAMES} frames); see frames_timed",
        },
        "results": results,
        "missing": missing,
        "peers": peer_status(),
    }
    step("machine limit: recording hull statistics", total - 1)
    report["limit"] = machine_limit(benchers, results, bd, wd, ns, seed, peak)
    if json_path:
        Path(json_path).write_text(json.dumps(report, indent=1, default=jsonable))
    if plot_path:
        plot_throughput(report, plot_path)
    return report


def jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON: {type(x)}")
