"""The paper's program as a benchmark (`stickles bench --sweep paper`).

Each sweep runs as `stickles sweep run` runs it, start to end: the sweep file
read and expanded, every shard in lockstep on the sweep's engine, every run
written to a new results file. The first run of each sweep (kernel builds or
cache loads) is reported apart; `repeat` timed runs follow, sweep after
sweep, interleaved. The wall time splits into the kernel (its profiled
time) and the host: the GA, the gene coefficients, the rest of the engine
calls (transfers, first-launch compiles), kernel builds, the results file,
and the rest (the sweep file, setting up shards, progress).
"""

import io
import json
import os
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

from ..errors import StickleError
from .common import Progress
from .engines import summary

PARTS = ("ga", "genes", "launch", "build", "store", "other")
PART_NAMES = {  # table headers: the host's parts
    "ga": "GA",
    "genes": "genes",
    "launch": "launch",
    "build": "build",
    "store": "store",
    "other": "other",
}


def sweep_stickle_frames(sweep) -> int:
    """Stickle-frames the sweep's runs evaluate: every generation's stickles
    (stickles.strategies.budget), each for its world's frames."""
    from ..strategies.budget import evaluations

    total = 0
    for plan in sweep.runs:
        exp = plan.setup.experiment
        spent = evaluations(exp, exp.total_generations)
        total += int(spent[-1]) * plan.setup.world.frames if len(spent) else 0
    return total


def time_sweep(name: str, folder: Path) -> dict:
    """One run of the sweep `name` into a new results file in `folder`:
    seconds by kind of work (see the module doc)."""
    from rich.console import Console

    from ..sweep.driver import run_sweep
    from ..sweep.spec import load_sweep

    t0 = time.perf_counter()
    sweep = load_sweep(name)
    db = folder / f"{sweep.spec.name}-{len(list(folder.iterdir()))}.db"
    out = run_sweep(sweep, db, console=Console(file=io.StringIO()))
    wall = time.perf_counter() - t0
    t = out.timings
    parts = {
        "ga": t.ga,
        "genes": t.genes,
        "launch": t.transfer - t.genes,
        "build": t.build,
        "store": out.store_seconds,
    }
    parts["other"] = wall - t.kernel - sum(parts.values())
    return {"wall": wall, "kernel": t.kernel, **parts, "shards": out.shards}


def _result(name: str, first: dict, samples: list[dict]) -> dict:
    from ..sweep.spec import load_sweep

    sweep = load_sweep(name)
    runs = len(sweep.runs)
    walls = [s["wall"] for s in samples]
    host = [s["wall"] - s["kernel"] for s in samples]
    med = summary(walls)["median"]
    sf = sweep_stickle_frames(sweep)
    return {
        "sweep": sweep.spec.name,
        "sweep_id": sweep.sweep_id,
        "runs": runs,
        "generations": max(p.setup.experiment.total_generations for p in sweep.runs),
        "stickle_frames": sf,
        "shards": samples[0]["shards"],
        "first": first,
        "samples": samples,
        "wall_seconds": summary(walls),
        "runs_per_hour": 3600 * runs / med,
        "msfps": sf / med / 1e6,
        "kernel_seconds": summary(s["kernel"] for s in samples),
        "host_seconds": summary(host),
        "kernel_share": summary(s["kernel"] / s["wall"] for s in samples),
        "host_share": summary(
            h / s["wall"] for h, s in zip(host, samples, strict=True)
        ),
        "host_parts": {p: summary(s[p] for s in samples) for p in PARTS},
    }


def run_sweep_bench(
    sweeps: Iterable[str] = ("paper",),
    repeat: int = 3,
    json_path: str | Path | None = None,
    progress: Progress = None,
) -> dict:
    """Wall time, runs per hour, kernel and host shares of every sweep
    (medians over `repeat` runs after a first one); returns the report, also
    written to `json_path`."""
    say = progress or (lambda msg: None)
    names = list(sweeps)
    if repeat < 1 or not names:
        raise StickleError("bench --sweep needs a sweep name and --repeat >= 1")
    load_before = os.getloadavg()
    firsts: dict[str, dict] = {}
    samples: dict[str, list[dict]] = {n: [] for n in names}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for r in range(repeat + 1):
            for name in names:
                say(f"round {r}/{repeat}: sweep {name}")
                sample = time_sweep(name, folder)
                if r == 0:
                    firsts[name] = sample
                else:
                    samples[name].append(sample)
                for db in folder.iterdir():
                    db.unlink()
    report = {
        "machine": _machine(),
        "load_average": {"before": load_before, "after": os.getloadavg()},
        "settings": {"sweeps": names, "repeat": repeat},
        "results": [_result(n, firsts[n], samples[n]) for n in names],
    }
    if json_path:
        Path(json_path).write_text(json.dumps(report, indent=1))
    return report


def _machine() -> dict:
    from .machine import _cores, cpu_info

    out = {"cpu": cpu_info()["model"], "cores": _cores()[0]}
    try:
        from ..engines.opencl import select_device

        dev = select_device()
        out["device"] = dev.name.strip()
        out["platform_version"] = dev.platform.version
    except StickleError:
        pass
    return out


def sweep_table(report: dict, width: int = 80):
    """The rich table of a `run_sweep_bench` report (medians over repeats),
    fitted to `width` columns (stickles.grid): the host's parts go first."""
    from ..grid import Column, Grid, terminal_table

    columns = [
        Column("sweep", "left", key=True),
        Column("runs", key=True),
        Column("wall s"),
        Column("runs/h"),
        Column("kernel"),
        Column("host"),
    ]
    columns += [Column(PART_NAMES[p], drop=i + 1) for i, p in enumerate(PARTS)]
    rows = []
    for r in report["results"]:
        cells = [
            r["sweep"],
            str(r["runs"]),
            f"{r['wall_seconds']['median']:.2f}",
            f"{r['runs_per_hour']:.0f}",
            f"{100 * r['kernel_share']['median']:.1f}%",
            f"{100 * r['host_share']['median']:.1f}%",
        ]
        cells += [f"{r['host_parts'][p]['median']:.2f}" for p in PARTS]
        rows.append(cells)
    grid = Grid(
        tuple(columns),
        rows,
        "sweeps start to end (median over repeats; host parts in s)",
    )
    return terminal_table(grid, width)


def sweep_main(
    sweeps: Iterable[str],
    repeat: int = 3,
    json_path: str | Path | None = None,
    quiet: bool = False,
) -> dict:
    """`stickles bench --sweep`: run_sweep_bench with progress, then its table."""
    from rich.console import Console

    console = Console()
    progress = None if quiet else (lambda msg: console.print(msg, soft_wrap=True))
    report = run_sweep_bench(sweeps, repeat, json_path, progress)
    m = report["machine"]
    console.print(
        f"{m['cpu']} ({m['cores']} cores); {m.get('device', 'no OpenCL device')}; "
        f"load average before {report['load_average']['before'][0]:.2f}, after "
        f"{report['load_average']['after'][0]:.2f}"
    )
    console.print(sweep_table(report, console.width))
    for r in report["results"]:
        f = r["first"]
        w = r["wall_seconds"]
        console.print(
            f"{r['sweep']}: {r['runs']} runs, {r['generations']} generations, "
            f"{r['shards']} shards, {r['msfps']:.3g} M stickle-frames/s; wall "
            f"{w['min']:.2f}-{w['max']:.2f} s over {len(r['samples'])} runs; first "
            f"run {f['wall']:.2f} s (builds {f['build']:.2f} s)"
        )
    console.print(
        "host: all but the kernel's profiled time; GA: selection, crossover, "
        "mutation, statistics; genes: gene coefficients into the launch's "
        "layout; launch: the rest of the engine calls (transfers, first-launch "
        "compiles); build: kernel builds; store: the results file; other: the "
        "sweep file, shard setup, progress"
    )
    return report
