"""How cost grows: batch, frames, NS, contacts; and host overhead."""

import json
import os
import time
from pathlib import Path

import numpy as np

from ..body import Body, load_body, parse_body
from ..engines.base import Job
from ..strategies.ga import PaperGA
from ..strategies.options import GA
from ..world import load_world
from .common import SAMPLE, Progress
from .engines import Bencher, make_bencher, paper_genomes
from .flops import flop_model, hull_statistics, hull_summary
from .machine import machine_info
from .runner import jsonable


def _throughput(bencher: Bencher, job: Job, repeat: int) -> dict:
    """Median wall and kernel seconds and M stickle-frames/s over `repeat`
    runs after one untimed run."""
    bencher.run(job)
    runs = [bencher.run(job) for _ in range(repeat)]
    wall = float(np.median([r[0] for r in runs]))
    cpu = float(np.median([r[3] for r in runs]))
    sf = job.batch * job.world.frames / 1e6
    out = {"wall_seconds": wall, "msfps": sf / wall, "cpu_msfps": sf / cpu}
    if runs[0][1] is not None:
        kernel = float(np.median([r[1] for r in runs]))
        out["kernel_seconds"] = kernel
        out["kernel_msfps"] = sf / kernel
    return out


def scaling_batch(bencher, body, world, ns, batches, repeat, say) -> list[dict]:
    """Throughput against batch size: where the device fills up."""
    rows = []
    for b in batches:
        say(f"batch {b}")
        job = Job(paper_genomes(b, body, ns, b), body, world)
        rows.append({"batch": b} | _throughput(bencher, job, repeat))
    return rows


def scaling_frames(bencher, body, world, ns, batch, frames, repeat, say):
    """Seconds against frames at one batch, with a least-squares line."""
    g = paper_genomes(batch, body, ns, 0)
    rows = []
    for f in frames:
        say(f"frames {f}")
        job = Job(g, body, world.with_frames(f))
        rows.append({"frames": f} | _throughput(bencher, job, repeat))
    key = "kernel_seconds" if "kernel_seconds" in rows[0] else "wall_seconds"
    slope, icpt = np.polyfit(frames, [r[key] for r in rows], 1)
    return {"rows": rows, "seconds_per_frame": slope, "intercept_seconds": icpt}


def scaling_ns(bencher, body, world, batch, values, repeat, say) -> list[dict]:
    """Throughput and modelled flops against NS (sines per joint)."""
    rows = []
    for ns in values:
        say(f"NS {ns}")
        job = Job(paper_genomes(batch, body, ns, ns), body, world)
        row = {"ns": ns} | _throughput(bencher, job, repeat)
        rows.append(row | _limit_of(bencher, job, row))
    return rows


def _limit_of(bencher, job, row) -> dict:
    """flops per stickle-frame (from a SAMPLE-stickle slice) and GFLOP/s."""
    if bencher.kind != "opencl":
        return {}
    sample = min(job.batch, -(-SAMPLE // bencher.engine.vw) * bencher.engine.vw)
    part = Job(job.genomes[:sample], job.body, job.world)
    stats = hull_statistics(bencher.engine, part) if job.world.rotation else {}
    rotation = job.world.rotation
    flops = flop_model(
        job.body, job.ns, bencher.precision, rotation, **hull_summary(stats)
    )
    gf = flops["total"] * row["kernel_msfps"] / 1e3
    return {"flops": flops["total"], "gflops": gf, "hull": stats}


def flat_body() -> Body:
    """The stickle lying on its back: every direction and offset turned by
    -90 degrees about y (z up becomes x forward), so that all 15 vertices lie
    on the ground at the neutral pose."""
    from ..resources import resolve_named
    from ..tomlio import read_toml

    path = resolve_named("bodies", "stickle")
    table = read_toml(path)
    for bone in table["bone"]:
        for key in ("direction", "offset"):
            if key in bone:
                x, y, z = bone[key]
                bone[key] = [z, y, -x]
    table["name"] = "flat"
    return parse_body(table, path)


def contact_cases(body: Body, ns: int, batch: int) -> list[tuple[str, Job]]:
    """Worlds and genomes from few to many contacts (docs/performance.md)."""
    rotating = load_world("rotating")
    locked = load_world("torso-locked")
    paper = paper_genomes(batch, body, ns, 0)
    zero = np.zeros_like(paper)
    wild = paper.copy()
    wild[..., 0] = np.random.default_rng(1).uniform(-1, 1, paper.shape[:3])
    flat = flat_body()
    return [
        ("torso-locked, paper genomes (no toppling)", Job(paper, body, locked)),
        ("rotating, zero genome (stands on 2 feet)", Job(zero, body, rotating)),
        ("rotating, paper genomes", Job(paper, body, rotating)),
        ("rotating, amplitudes in [-1, 1] (flailing)", Job(wild, body, rotating)),
        (
            "rotating, flat body (15 contacts, lies still)",
            Job(np.zeros((batch, flat.n_dof, ns, 2)), flat, rotating),
        ),
    ]


def scaling_contacts(bencher, body, ns, batch, repeat, say) -> list[dict]:
    """Throughput against the number of contacts (see contact_cases)."""
    rows = []
    for label, job in contact_cases(body, ns, batch):
        say(label)
        row = {"case": label} | _throughput(bencher, job, repeat)
        rows.append(row | _limit_of(bencher, job, row))
    return rows


def host_overhead(bencher, body, world, ns, batch, generations, say) -> dict:
    """Share of a generation's wall time outside the kernel.

    A generation evaluates `batch` stickles in one engine call: runs of the
    paper's GA (its defaults, stickles.strategies.options.GA: populations of
    32, the 2 x 4^2 children), bred all at once by `PaperGA.tell_many`, the
    step a sweep's flock takes, each run with its own generator. kernel
    seconds: the kernel's (OpenCL profiling), or the whole evaluation's on
    an engine that does not time its kernel.
    """
    params = GA()
    paper = PaperGA(params, body, ns)
    runs = max(1, batch // params.children)
    shape = (runs, params.children, body.n_dof, ns, 2)
    populations = paper_genomes(runs * params.children, body, ns, 0).reshape(shape)
    rngs = [np.random.default_rng(r) for r in range(runs)]
    walls, kernels, hosts = [], [], []
    for g in range(generations + 1):
        say(f"generation {g} of {batch}")
        t0 = time.perf_counter()
        job = Job(populations.reshape(-1, *shape[2:]), body, world)
        fitness = bencher.engine.evaluate(job).fitness.reshape(shape[:2])
        t1 = time.perf_counter()
        populations = paper.tell_many(populations, fitness, rngs)
        t2 = time.perf_counter()
        if g:
            walls.append(t2 - t0)
            timed = bencher.kind == "opencl"
            kernels.append(bencher.engine.last_kernel_seconds if timed else t1 - t0)
            hosts.append(t2 - t1)
    wall, kernel, ga_s = (float(np.median(x)) for x in (walls, kernels, hosts))
    return {
        "batch": runs * params.children,
        "runs": runs,
        "generations": generations,
        "wall_seconds": wall,
        "kernel_seconds": kernel,
        "ga_seconds": ga_s,
        "engine_host_seconds": wall - kernel - ga_s,
        "outside_kernel": (wall - kernel) / wall,
    }


def run_scaling(
    engine: str = "opencl-f32",
    body: str = "stickle",
    ns: int = 3,
    repeat: int = 3,
    json_path: str | Path | None = None,
    progress: Progress = None,
) -> dict:
    """All scaling measurements and the host overhead for one engine."""
    say = progress or (lambda msg: None)
    bd, world = load_body(body), load_world("rotating")
    bencher = make_bencher(engine, bd, world, ns)
    batches = tuple(2**k for k in range(15))
    report = {
        "engine": engine,
        "machine": machine_info([bencher]),
        "load_average_before": os.getloadavg(),
        "batch": scaling_batch(bencher, bd, world, ns, batches, repeat, say),
        "frames": scaling_frames(
            bencher, bd, world, ns, 1024, (60, 120, 300, 900, 1800, 3600), repeat, say
        ),
        "ns": scaling_ns(bencher, bd, world, 4096, (2, 3, 4, 15), repeat, say),
        "contacts": scaling_contacts(bencher, bd, ns, 4096, repeat, say),
        "host_overhead": [
            host_overhead(bencher, bd, world, ns, b, 5, say) for b in (32, 4096)
        ],
        "load_average_after": os.getloadavg(),
    }
    if json_path:
        Path(json_path).write_text(json.dumps(report, indent=1, default=jsonable))
    return report
