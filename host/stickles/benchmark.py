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

Engine names: `opencl-f32`, `opencl-f64`, `numpy` (float64), `numpy-f32`,
`numba` (float64), `numba-f32`. The numba peer lives in bench/peers/ of a source
checkout (numba is a bench extra).
"""

import functools
import importlib.util
import json
import os
import platform
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .body import Body, load_body, parse_body
from .engines.base import Job
from .errors import StickleError
from .numerics import SINCOS_TERMS
from .tables import body_tables
from .world import World, load_world

BATCHES = (32, 256, 1024, 4096, 16384)
ENGINES = ("opencl-f32", "opencl-f64", "numpy", "numba")
# Slow engines run fewer frames (their cost is linear in frames): at most this
# many stickle-frames per timed run, and never fewer than MIN_FRAMES frames.
BUDGET = {"numpy": 250_000, "numba": 4_000_000}
MIN_FRAMES = 30
PAPER_AMPLITUDE = 0.15  # paper: "initial diversity .15"
SAMPLE = 256  # stickles recorded for the hull statistics
# FMA units per core at the detected SIMD width, by CPU (an assumption).
FMA_NOTES = {
    "zen1": (
        1,
        "assumed for AMD family 17h model < 30h (Zen/Zen+): two 128-bit FMA "
        "pipes, one 256-bit FMA per cycle",
    ),
    "amd": (2, "assumed for AMD Zen 2 or later: two FMA pipes at full width"),
    "intel": (
        2,
        "assumed for Intel: two FMA ports at full width (one on some AVX-512 "
        "Silver/Bronze parts)",
    ),
    "other": (2, "unknown CPU: two FMA units assumed"),
}

Progress = Callable[[str], None] | None


# ---------------------------------------------------------------- engines


def parse_engine(name: str) -> tuple[str, str]:
    """(kind, precision) of an engine name such as `opencl-f32` or `numba`."""
    kind, _, suffix = name.partition("-")
    default = "float32" if kind == "opencl" else "float64"
    precision = {"": default, "f32": "float32", "f64": "float64"}.get(suffix)
    if kind not in ("opencl", "numpy", "numba") or precision is None:
        raise StickleError(
            f"unknown bench engine {name!r}: use opencl-f32, opencl-f64, numpy, "
            "numpy-f32, numba or numba-f32"
        )
    return kind, precision


FAST = "-fast"  # suffix of an opencl engine name: contraction, native sqrt


@functools.cache
def numba_peer():
    """The numba peer module (bench/peers/numba_peer.py of a source checkout)."""
    if importlib.util.find_spec("numba") is None:
        raise StickleError("numba is not importable: pip install 'stickles[bench]'")
    where = Path("bench") / "peers" / "numba_peer.py"
    found = [
        p / where
        for p in (Path(__file__).resolve().parents[2], Path.cwd())
        if (p / where).is_file()
    ]
    if not found:
        raise StickleError(
            "the numba peer ships in bench/peers/ of a source checkout, "
            "not in the wheel: run the bench from a checkout"
        )
    path = found[0]
    spec = importlib.util.spec_from_file_location("stickles_numba_peer", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@dataclass
class Bencher:
    """One engine under test; `run` times one evaluation."""

    name: str
    kind: str
    precision: str
    engine: object
    build_seconds: float = 0.0

    def run(self, job: Job) -> tuple[float, float | None, float | None, float]:
        """(wall, kernel, engine host, CPU) seconds of one evaluation; kernel
        and host (packing, transfers, launch) only for OpenCL; CPU: the
        process's user + system time over all its threads."""
        c0, t0 = cpu_seconds(), time.perf_counter()
        self.engine.evaluate(job)
        wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
        if self.kind != "opencl":
            return wall, None, None, cpu
        e = self.engine
        return wall, e.last_kernel_seconds, e.last_host_seconds, cpu


def cpu_seconds() -> float:
    """CPU seconds of this process, all threads (user + system)."""
    return time.process_time()


def make_bencher(name: str, body: Body, world: World, ns: int, **options) -> Bencher:
    """An engine by bench name, built (compiled) on a tiny job whose time is
    `build_seconds`. options: OpenCL `vw`, `local_size`, `device`."""
    fast = name.endswith(FAST)  # the fast-math build: what exactness costs
    kind, precision = parse_engine(name.removesuffix(FAST) if fast else name)
    if fast and kind != "opencl":
        raise StickleError(f"{name!r}: only the opencl engines have a {FAST} build")
    if kind == "opencl":
        from .engines.opencl import OpenCLEngine

        engine = OpenCLEngine(precision, fast_math=fast, **options)
    elif kind == "numpy":
        from .engines.reference import ReferenceEngine

        engine = ReferenceEngine(precision)
    else:
        engine = numba_peer().NumbaEngine(precision)
    bencher = Bencher(name, kind, precision, engine)
    tiny = Job(paper_genomes(2, body, ns, 0), body, world.with_frames(1))
    bencher.build_seconds = bencher.run(tiny)[0]
    return bencher


def paper_genomes(batch: int, body: Body, ns: int, seed: int) -> np.ndarray:
    """(batch, n_dof, ns, 2) paper-like genomes: amplitudes uniform in
    [-0.15, 0.15], phases uniform in [0, 1), from `default_rng(seed)`."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-PAPER_AMPLITUDE, PAPER_AMPLITUDE, (batch, body.n_dof, ns))
    phi = rng.uniform(0.0, 1.0, (batch, body.n_dof, ns))
    return np.stack([a, phi], axis=-1)


def frames_timed(kind: str, batch: int, frames: int) -> int:
    """Frames a timed run of `kind` simulates at `batch` (see BUDGET)."""
    if kind not in BUDGET:
        return frames
    return min(frames, max(MIN_FRAMES, BUDGET[kind] // batch))


def summary(values: Iterable[float]) -> dict[str, float]:
    """median, min, max, q1, q3 of `values`."""
    v = np.asarray(list(values), dtype=np.float64)
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": med, "min": v.min(), "max": v.max(), "q1": q1, "q3": q3}


# ---------------------------------------------------------------- the bench


@dataclass
class _Cell:
    """Samples of one (engine, batch)."""

    frames: int
    first: float = 0.0
    wall: list[float] = field(default_factory=list)
    kernel: list[float] = field(default_factory=list)
    host: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)


def _measure(benchers, batches, frames, repeat, body, world, ns, seed, say):
    """Interleaved timings: {(engine, batch): _Cell}; round 0 is the first run."""
    genomes = {b: paper_genomes(b, body, ns, seed + b) for b in batches}
    cells = {
        (e.name, b): _Cell(frames_timed(e.kind, b, frames))
        for e in benchers
        for b in batches
    }
    for r in range(repeat + 1):
        for b in batches:
            for e in benchers:
                cell = cells[e.name, b]
                job = Job(genomes[b], body, world.with_frames(cell.frames))
                say(f"round {r}/{repeat} batch {b} {e.name} ({cell.frames} frames)")
                wall, kernel, host, cpu = e.run(job)
                if r == 0:
                    cell.first = wall
                    continue
                cell.wall.append(wall)
                cell.cpu.append(cpu)
                if kernel is not None:
                    cell.kernel.append(kernel)
                    cell.host.append(host)
    return cells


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
    }
    if cell.kernel:
        out["kernel_seconds"] = summary(cell.kernel)
        out["host_seconds"] = summary(cell.host)
        out["kernel_msfps"] = summary(sf / k for k in cell.kernel)
    return out


def _ratios(results: list[dict]) -> None:
    """Add each result's median-throughput ratio to numpy at the same batch."""
    numpy = {
        r["batch"]: r["msfps"]["median"] for r in results if r["engine"] == "numpy"
    }
    for r in results:
        if r["batch"] in numpy:
            r["ratio_to_numpy"] = r["msfps"]["median"] / numpy[r["batch"]]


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
    progress: Progress = None,
    seed: int = 0,
    peak: dict | None = None,
) -> dict:
    """Throughput of every engine at every batch size; returns the report.

    The report (also written to `json_path`) holds the machine, the settings,
    per (engine, batch) the wall time, throughput in M stickle-frames/s
    (median, min, max, quartiles over `repeat` runs), for OpenCL the kernel's
    own time from its profiling events, and the machine's limit. peak:
    overrides of `nominal_peak`'s factors (cores, simd_lanes, fma_units, ghz).
    """
    say = progress or (lambda msg: None)
    batches, engines = [int(b) for b in batches], list(engines)
    if repeat < 1 or frames < 1 or not batches or min(batches) < 1:
        raise StickleError("bench needs repeat >= 1, frames >= 1 and batches >= 1")
    bd, wd = load_body(body), load_world(world).with_frames(frames)
    load_before = os.getloadavg()
    say("building " + ", ".join(engines))
    benchers = [make_bencher(n, bd, wd, ns) for n in engines]
    cells = _measure(benchers, batches, frames, repeat, bd, wd, ns, seed, say)
    results = [_result(e, b, cells[e.name, b]) for b in batches for e in benchers]
    _ratios(results)
    report = {
        "machine": machine_info(benchers),
        "load_average": {"before": load_before, "after": os.getloadavg()},
        "settings": {
            "batches": batches,
            "frames": frames,
            "engines": engines,
            "repeat": repeat,
            "ns": ns,
            "world": world,
            "body": body,
            "seed": seed,
            "genomes": "amplitudes uniform [-0.15, 0.15], phases uniform [0, 1)",
            "frames_rule": f"numpy and numba time at most {BUDGET} stickle-frames "
            f"per run (never under {MIN_FRAMES} frames); see frames_timed",
        },
        "results": results,
    }
    say("machine limit: recording hull statistics")
    report["limit"] = machine_limit(benchers, results, bd, wd, ns, seed, peak)
    if json_path:
        Path(json_path).write_text(json.dumps(report, indent=1, default=_jsonable))
    if plot_path:
        plot_throughput(report, plot_path)
    return report


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON: {type(x)}")


# ---------------------------------------------------------------- the machine


def cpu_info() -> dict:
    """Model, family/model numbers, flags and clock from /proc/cpuinfo."""
    info = {"model": platform.processor() or platform.machine(), "flags": set()}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return info
    first = text.split("\n\n")[0]
    fields = dict(
        (k.strip(), v.strip())
        for k, _, v in (line.partition(":") for line in first.splitlines())
    )
    info["model"] = fields.get("model name", info["model"])
    info["vendor"] = fields.get("vendor_id", "")
    info["family"] = int(fields.get("cpu family", "0") or 0)
    info["model_number"] = int(fields.get("model", "0") or 0)
    info["flags"] = set(fields.get("flags", "").split())
    if "cpu MHz" in fields:
        info["mhz"] = float(fields["cpu MHz"])
    return info


def _cores() -> tuple[int, str]:
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)), "os.sched_getaffinity"
    return os.cpu_count() or 1, "os.cpu_count"


def _fma_units(cpu: dict) -> tuple[int, str]:
    vendor, family = cpu.get("vendor", ""), cpu.get("family", 0)
    if vendor == "AuthenticAMD" and family == 0x17 and cpu["model_number"] < 0x30:
        return FMA_NOTES["zen1"]
    if vendor == "AuthenticAMD":
        return FMA_NOTES["amd"]
    if vendor == "GenuineIntel":
        return FMA_NOTES["intel"]
    return FMA_NOTES["other"]


def _clock_ghz(cpu: dict) -> tuple[float, str]:
    m = re.search(r"@\s*([\d.]+)\s*GHz", cpu["model"])
    if m:
        return float(m.group(1)), "the model string"
    if "mhz" in cpu:
        return cpu["mhz"] / 1000, '/proc/cpuinfo "cpu MHz"'
    return 2.0, "unknown: 2 GHz assumed"


def nominal_peak(
    cores: int | None = None,
    simd_lanes: int | None = None,
    fma_units: int | None = None,
    ghz: float | None = None,
) -> dict:
    """The CPU's nominal fp32 peak: cores x SIMD lanes x FMA units x 2 x clock.

    Each factor is detected (and says how) unless given; fp64 is half of fp32.
    """
    cpu = cpu_info()
    flags = cpu["flags"]
    detected_lanes = (
        (16, "cpuinfo flag avx512f: 512-bit")
        if "avx512f" in flags
        else (8, "cpuinfo flag avx2/avx: 256-bit")
        if "avx" in flags
        else (4, "no avx flag: 128-bit SSE")
    )
    factors = {
        "cores": (cores, "given") if cores else _cores(),
        "simd_lanes_fp32": (simd_lanes, "given") if simd_lanes else detected_lanes,
        "fma_units": (fma_units, "given") if fma_units else _fma_units(cpu),
        "ghz": (ghz, "given") if ghz else _clock_ghz(cpu),
    }
    v = {k: f[0] for k, f in factors.items()}
    fp32 = v["cores"] * v["simd_lanes_fp32"] * v["fma_units"] * 2 * v["ghz"]
    return {
        "cpu": cpu["model"],
        "factors": {k: {"value": v, "source": s} for k, (v, s) in factors.items()},
        "gflops_fp32": fp32,
        "gflops_fp64": fp32 / 2,
    }


def machine_info(benchers: list[Bencher]) -> dict:
    """Device, driver, PoCL and library versions, CPU model (JSON-able)."""
    out = {
        "cpu": cpu_info()["model"],
        "cores": _cores()[0],
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    for mod in ("numba", "pyopencl"):
        spec = importlib.util.find_spec(mod)
        if spec is not None:
            out[mod] = __import__(mod).__version__
    for e in benchers:
        if e.kind == "opencl":
            dev = e.engine.device
            out["device"] = dev.name.strip()
            out["driver_version"] = dev.driver_version
            out["platform_version"] = dev.platform.version
            out.setdefault("opencl", {})[e.name] = {
                "vw": e.engine.vw,
                "local_size": e.engine.local_size,
            }
    return out


# ---------------------------------------------------------------- flop count


def hull_statistics(engine, job: Job) -> dict:
    """Per chunk of `engine.vw` lanes and frame, from a run frame by frame:
    contact slots filled, slot pairs visited and whether any lane falls (the
    kernel's topple() compaction), and per lane the same for comparison.

    Contacts are those at the end of each frame (exact where nothing falls);
    a lane falls in frame n when its R changes. job.batch must be a multiple of
    engine.vw (no padding lanes).
    """
    vw = engine.vw
    state = engine.initial_state(job)
    slots, pairs, falls, lane_pairs, lane_falls = [], [], [], [], []
    for _ in range(job.world.frames):
        nxt = engine.advance(job, state, 1)
        fell = (nxt.R != state.R).any(axis=(1, 2)).reshape(-1, vw)
        c = nxt.contact.reshape(-1, vw, nxt.contact.shape[1])  # (chunk, lane, v)
        cnt = c.sum(axis=2)
        top = cnt.max(axis=1)
        slots.append(c.any(axis=1).sum(axis=1))
        pairs.append(top * (top + 1) / 2)
        falls.append(fell.any(axis=1))
        lane_pairs.append(cnt * (cnt + 1) / 2)
        lane_falls.append(fell)
        state = nxt
    return {
        "vw": vw,
        "sample": job.batch,
        "slots": float(np.mean(slots)),
        "pairs": float(np.mean(pairs)),
        "falls": float(np.mean(falls)),
        "lane_pairs": float(np.mean(lane_pairs)),
        "lane_falls": float(np.mean(lane_falls)),
    }


def flop_model(
    body: Body,
    ns: int,
    precision: str,
    rotation: bool,
    pairs: float = 0.0,
    slots: float = 0.0,
    falls: float = 0.0,
) -> dict[str, float]:
    """Floating-point operations (+ - * / sqrt) per stickle-frame of the kernel
    by section of kernels/stickleworld.cl, as vector instructions per chunk and
    frame (each lane of a vector op counts once).

    pairs, slots: hull slot pairs visited and slots filled per chunk-frame;
    falls: fraction of chunk-frames where some lane falls (hull_statistics).
    Compares, selects, min/max and negations are not counted.
    """
    t = body_tables(body, precision)
    nd, nb, nv = body.n_dof, len(t.parent), t.n_vertices
    m = SINCOS_TERMS[precision]
    sincos = 12 + 4 * m  # quadrant 3, reduction 4, z 1, sin 2(m-1)+3, cos 2m+3
    out = {
        "controller": nd * (4 * ns + 4),  # F: 2 mul 2 add per sine; theta 4
        "joint sincos": nd * sincos,
        "joint rotations": nd * 18,  # 3 rows x (4 mul, 2 add)
        "bone points": 18 * (nb + int(t.has_offset.sum())),  # 3 x (3 mul 3 add)
        "friction": 7 * nv + 4,
        "contacts": nv,
        "remember": 3 * nv,
    }
    if rotation:
        out |= {
            "centre of mass": 9 * nb + 2 * nv,
            "hull scan": 16 * pairs + slots,  # per pair: 7 mul, 8 add/sub, 1 div
            "balance test": 6 + 5 * slots,
            "fall": falls * (97 + 4 * m + 15 * nv),
            "contacts again": nv,
        }
    out["total"] = sum(out.values())
    return out


def machine_limit(benchers, results, body, world, ns, seed, peak=None) -> dict:
    """Flops per stickle-frame of each OpenCL engine, GFLOP/s at each batch
    (kernel time) and the fraction of the nominal peak of its precision
    (peak: overrides of nominal_peak's factors)."""
    peak = nominal_peak(**(peak or {}))
    out = {"peak": peak, "engines": {}}
    for e in benchers:
        if e.kind != "opencl":
            continue
        sample = -(-SAMPLE // e.engine.vw) * e.engine.vw
        job = Job(paper_genomes(sample, body, ns, seed), body, world)
        stats = hull_statistics(e.engine, job) if world.rotation else {}
        model = flop_model(body, ns, e.precision, world.rotation, **_hull(stats))
        top = peak["gflops_fp32" if e.precision == "float32" else "gflops_fp64"]
        rows = []
        for r in results:
            if r["engine"] == e.name:
                gf = model["total"] * r["kernel_msfps"]["median"] / 1e3
                rows.append({"batch": r["batch"], "gflops": gf, "of_peak": gf / top})
        out["engines"][e.name] = {"hull": stats, "flops": model, "by_batch": rows}
    return out


def _hull(stats: dict) -> dict:
    return {k: stats.get(k, 0.0) for k in ("pairs", "slots", "falls")}


# ---------------------------------------------------------------- scaling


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
    flops = flop_model(job.body, job.ns, bencher.precision, rotation, **_hull(stats))
    gf = flops["total"] * row["kernel_msfps"] / 1e3
    return {"flops": flops["total"], "gflops": gf, "hull": stats}


def flat_body() -> Body:
    """The stickle lying on its back: every direction and offset turned by
    -90 degrees about y (z up becomes x forward), so that all 15 vertices lie
    on the ground at the neutral pose."""
    from .resources import resolve_named
    from .tomlio import read_toml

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

    A generation evaluates `batch` stickles (populations of 32, the paper's
    2 x 4^2 children) and, where `stickles.ga` exists, selects, breeds and
    mutates each population for the next; without it only the engine's share
    (packing, transfers, launch) is measured.
    """
    ga = _ga_module()
    rng = np.random.default_rng(0)
    genomes = paper_genomes(batch, body, ns, 0)
    walls, kernels, hosts = [], [], []
    for g in range(generations + 1):
        say(f"generation {g} of {batch}")
        t0 = time.perf_counter()
        fitness = bencher.engine.evaluate(Job(genomes, body, world)).fitness
        t1 = time.perf_counter()
        if ga is not None:
            genomes = _next_generation(ga, genomes, fitness, body, rng)
        t2 = time.perf_counter()
        if g:
            walls.append(t2 - t0)
            kernels.append(bencher.engine.last_kernel_seconds)
            hosts.append(t2 - t1)
    wall, kernel, ga_s = (float(np.median(x)) for x in (walls, kernels, hosts))
    return {
        "batch": batch,
        "generations": generations,
        "ga": ga is not None,
        "wall_seconds": wall,
        "kernel_seconds": kernel,
        "ga_seconds": ga_s,
        "engine_host_seconds": wall - kernel - ga_s,
        "outside_kernel": (wall - kernel) / wall,
    }


def _ga_module():
    """stickles.ga when it exists with select, breed and mutate, else None."""
    if importlib.util.find_spec("stickles.ga") is None:
        return None
    ga = importlib.import_module("stickles.ga")
    if all(hasattr(ga, f) for f in ("select", "breed", "mutate")):
        return ga
    return None


def _next_generation(ga, genomes, fitness, body, rng, population=32, top_k=4):
    """The paper's step for every population of 32: the best 4 breed 32
    children, every child mutated by 0.15."""
    out = np.empty_like(genomes)
    for p0 in range(0, genomes.shape[0], population):
        pop = genomes[p0 : p0 + population]
        parents = pop[ga.select(fitness[p0 : p0 + population], top_k)]
        children = ga.mutate(ga.breed(parents, body), rng, PAPER_AMPLITUDE)
        out[p0 : p0 + population] = children[: pop.shape[0]]
    return out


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
        Path(json_path).write_text(json.dumps(report, indent=1, default=_jsonable))
    return report


# ---------------------------------------------------------------- output


def plot_throughput(report: dict, path: str | Path) -> None:
    """Median throughput (wall) against batch size, log-log, one line per
    engine, min-max bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name in report["settings"]["engines"]:
        rows = [r for r in report["results"] if r["engine"] == name]
        x = [r["batch"] for r in rows]
        y = np.array([r["msfps"]["median"] for r in rows])
        lo = y - np.array([r["msfps"]["min"] for r in rows])
        hi = np.array([r["msfps"]["max"] for r in rows]) - y
        ax.errorbar(x, y, yerr=[lo, hi], marker="o", capsize=3, label=name)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("batch (stickles per launch)")
    ax.set_ylabel("M stickle-frames / s (wall, median)")
    m = report["machine"]
    ax.set_title(f"{m['cpu']}, {m['cores']} cores", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def bench_table(report: dict):
    """The rich table of a `run_bench` report."""
    from rich.table import Table

    table = Table(title="M stickle-frames/s (median over repeats; spread min-max)")
    cols = ("engine", "batch", "frames", "wall", "spread", "kernel", "per CPU-s")
    for col in (*cols, "x numpy"):
        table.add_column(col, justify="left" if col == "engine" else "right")
    for r in report["results"]:
        s = r["msfps"]
        kernel = r.get("kernel_msfps", {}).get("median")
        table.add_row(
            r["engine"],
            str(r["batch"]),
            str(r["frames_timed"]),
            f"{s['median']:.3g}",
            f"{s['min']:.3g}-{s['max']:.3g}",
            "" if kernel is None else f"{kernel:.3g}",
            f"{r['cpu_msfps']['median']:.3g}",
            f"{r['ratio_to_numpy']:.1f}" if "ratio_to_numpy" in r else "",
        )
    return table


def limit_lines(report: dict) -> list[str]:
    """The machine-limit summary of a `run_bench` report, line by line."""
    lim = report["limit"]
    peak = lim["peak"]
    lines = [
        f"nominal peak {peak['gflops_fp32']:.1f} GFLOP/s fp32 "
        f"({peak['gflops_fp64']:.1f} fp64) = "
        + " x ".join(
            f"{k} {v['value']:g} ({v['source']})" for k, v in peak["factors"].items()
        )
        + " x 2 (FMA)"
    ]
    for name, e in lim["engines"].items():
        h = e["hull"]
        hull = (
            f"; hull per chunk-frame: {h['pairs']:.1f} pairs, {h['slots']:.1f} "
            f"slots, falls {h['falls']:.2f} (VW {h['vw']})"
            if h
            else ""
        )
        lines.append(f"{name}: {e['flops']['total']:.0f} flops/stickle-frame{hull}")
        for row in e["by_batch"]:
            lines.append(
                f"  batch {row['batch']}: {row['gflops']:.2f} GFLOP/s, "
                f"{100 * row['of_peak']:.1f}% of nominal peak"
            )
    return lines


def main(
    batches: Iterable[int] = BATCHES,
    frames: int = 900,
    engines: Iterable[str] = ENGINES,
    repeat: int = 5,
    ns: int = 3,
    world: str = "rotating",
    body: str = "stickle",
    json_path: str | Path | None = None,
    plot_path: str | Path | None = None,
    quiet: bool = False,
    peak: dict | None = None,
) -> dict:
    """`stickles bench`: run_bench with progress, then the table and limit.

    peak: overrides of the nominal peak's factors, e.g. {"ghz": 3.0}."""
    from rich.console import Console

    console = Console()
    progress = None if quiet else (lambda msg: console.log(msg))
    report = run_bench(
        batches, frames, engines, repeat, ns, world, body, json_path, plot_path,
        progress, peak=peak,
    )  # fmt: skip
    m = report["machine"]
    console.print(
        f"{m['cpu']} ({m['cores']} cores); {m.get('device', 'no OpenCL device')} "
        f"{m.get('platform_version', '')}; load average before "
        f"{report['load_average']['before'][0]:.2f}, after "
        f"{report['load_average']['after'][0]:.2f}"
    )
    console.print(bench_table(report))
    slow = sorted(
        {r["engine"] for r in report["results"] if r["frames_timed"] < frames}
    )
    if slow:
        console.print(
            f"{', '.join(slow)}: timed on fewer frames (column 'frames'); the "
            "cost is linear in frames"
        )
    for line in limit_lines(report):
        console.print(line)
    return report


def scaling_tables(report: dict) -> list:
    """Rich tables of a `run_scaling` report."""
    from rich.table import Table

    def table(title, key, rows, extra=()):
        t = Table(title=title)
        for col in (key, "wall M/s", "kernel M/s", "per CPU-s", *extra):
            t.add_column(col, justify="right")
        for r in rows:
            cells = [str(r[key])] + [
                f"{r[k]:.3g}" for k in ("msfps", "kernel_msfps", "cpu_msfps")
            ]
            cells += [_cell(r, c) for c in extra]
            t.add_row(*cells)
        return t

    fr = report["frames"]
    frames = table("seconds against frames (batch 1024)", "frames", fr["rows"])
    frames.caption = (
        f"kernel: {1e3 * fr['seconds_per_frame']:.3f} ms per frame, "
        f"intercept {1e3 * fr['intercept_seconds']:.1f} ms"
    )
    host = Table(title="host overhead of a generation")
    for col in ("batch", "wall s", "kernel s", "GA s", "engine host s", "outside"):
        host.add_column(col, justify="right")
    for h in report["host_overhead"]:
        host.add_row(
            str(h["batch"]),
            f"{h['wall_seconds']:.4f}",
            f"{h['kernel_seconds']:.4f}",
            f"{h['ga_seconds']:.4f}" if h["ga"] else "no stickles.ga",
            f"{h['engine_host_seconds']:.4f}",
            f"{100 * h['outside_kernel']:.1f}%",
        )
    return [
        table("throughput against batch size", "batch", report["batch"]),
        frames,
        table("against NS (batch 4096)", "ns", report["ns"], ("flops", "gflops")),
        table(
            "against contacts (batch 4096)",
            "case",
            report["contacts"],
            ("pairs", "falls", "flops", "gflops"),
        ),
        host,
    ]


def _cell(row: dict, col: str) -> str:
    if col in ("pairs", "falls"):
        value = row.get("hull", {}).get(col)
    else:
        value = row.get(col)
    return "" if value is None else f"{value:.3g}"


def scaling_main(
    engine: str = "opencl-f32",
    body: str = "stickle",
    ns: int = 3,
    repeat: int = 3,
    json_path: str | Path | None = None,
    quiet: bool = False,
) -> dict:
    """run_scaling with progress, then its tables."""
    from rich.console import Console

    console = Console()
    progress = None if quiet else (lambda msg: console.log(msg))
    report = run_scaling(engine, body, ns, repeat, json_path, progress)
    for t in scaling_tables(report):
        console.print(t)
    return report
