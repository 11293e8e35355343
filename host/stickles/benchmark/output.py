"""Tables, plots and the `stickles bench` entry points."""

from collections.abc import Iterable
from pathlib import Path

from rich.console import Console

from .. import terminal
from ..body import load_body
from ..grid import Column, Grid, terminal_table
from ..limits import Work, check_work
from .common import BATCHES, ENGINES
from .engines import peer_lines
from .runner import run_bench
from .scaling import run_scaling


def bench_table(report: dict, width: int = 120):
    """The rich table of a `run_bench` report, fitted to `width` columns:
    the spread and the per-CPU-second figure go first."""
    cores = report["machine"].get("cores") or 0
    columns = (
        Column("engine", "left", key=True),
        Column("batch", key=True),
        Column("frames", drop=1),
        Column("wall"),
        Column("spread", drop=4),
        Column("kernel"),
        Column("per CPU-s", short="CPU-s", drop=3),
        Column("x numpy"),
        Column("x fastest peer", short="x peer", drop=2),
    )
    rows = []
    for r in report["results"]:
        s = r["msfps"]
        kernel = r.get("kernel_msfps", {}).get("median")
        loaded = cores and r.get("load_before_max", 0) > cores / 2
        rows.append(
            [
                r["engine"],
                str(r["batch"]),
                str(r["frames_timed"]),
                f"{s['median']:.3g}" + ("*" if loaded else ""),
                f"{s['min']:.3g}-{s['max']:.3g}",
                "" if kernel is None else f"{kernel:.3g}",
                f"{r['cpu_msfps']['median']:.3g}",
                f"{r['ratio_to_numpy']:.1f}" if "ratio_to_numpy" in r else "",
                _peer_ratio(r),
            ]
        )
    grid = Grid(
        columns, rows, "M stickle-frames/s (median over repeats; spread min-max)"
    )
    return terminal_table(grid, width)


def devices_text(machine: dict) -> str:
    """The OpenCL devices a report's engines ran on, each with its platform
    and version, in the order of first use."""
    seen = [
        f"{o['device']} ({o['platform']}, {o['platform_version']})"
        for o in machine.get("opencl", {}).values()
    ]
    return ", ".join(dict.fromkeys(seen)) or "no OpenCL device"


def load_warning(report: dict) -> str | None:
    """A warning when the load average before some timed run exceeded half
    the cores (other work shared the CPU: those figures read low)."""
    cores = report["machine"].get("cores") or 0
    loaded = [r for r in report["results"] if r.get("load_before_max", 0) > cores / 2]
    if not cores or not loaded:
        return None
    worst = max(r["load_before_max"] for r in loaded)
    return (
        f"warning: the load average before a timed run exceeded half the {cores} "
        f"cores (up to {worst:.1f}) for {len(loaded)} of "
        f"{len(report['results'])} figures (marked *): other work shared the "
        "CPU, so they may read low and spread wide"
    )


def _peer_ratio(r: dict) -> str:
    """`x fastest peer` cell: the ratio and, for others, which peer it is."""
    if "ratio_to_fastest_peer" not in r:
        return ""
    cell = f"{r['ratio_to_fastest_peer']:.1f}"
    return cell if r["fastest_peer"] == r["engine"] else f"{cell} ({r['fastest_peer']})"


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
    devices: Iterable[str] = (),
) -> dict:
    """`stickles bench`: run_bench with progress, then the table and limit.

    peak: overrides of the nominal peak's factors, e.g. {"ghz": 3.0};
    devices: see `run_bench`."""
    b = load_body(body)
    check_work(
        Work(max(batches), frames, ns, b.n_dof, b.n_vertices),
        f"bench --batch {max(batches)} --frames {frames} --ns {ns}",
    )
    console = Console()
    bar = terminal.progress(console, quiet=quiet)
    task = bar.add_task("bench", total=None)

    def step(message: str, done: int, total: int) -> None:
        bar.update(task, description=message, completed=done, total=total)

    with bar:
        report = run_bench(
            batches,
            frames,
            engines,
            repeat,
            ns,
            world,
            body,
            json_path,
            plot_path,
            step,
            peak=peak,
            devices=devices,
        )
    m = report["machine"]
    console.print(
        f"{m['cpu']} ({m['cores']} cores); {devices_text(m)}; load average before "
        f"{report['load_average']['before'][0]:.2f}, after "
        f"{report['load_average']['after'][0]:.2f}"
    )
    console.print(bench_table(report, console.width))
    warning = load_warning(report)
    if warning:
        console.print(f"[yellow]{warning}[/yellow]", soft_wrap=True)
    slow = sorted(
        {r["engine"] for r in report["results"] if r["frames_timed"] < frames}
    )
    if slow:
        console.print(
            f"{', '.join(slow)}: timed on fewer frames (column 'frames'); the "
            "cost is linear in frames"
        )
    for name, why in report["missing"].items():
        console.print(f"not on this machine: {name} ({why})", soft_wrap=True)
    for line in peer_lines():
        console.print(line, soft_wrap=True, markup=False)
    for line in limit_lines(report):
        console.print(line)
    return report


def scaling_tables(report: dict, width: int | None = None) -> list:
    """Rich tables of a `run_scaling` report, fitted to `width` columns."""

    def grid(title, key, rows, extra=(), note=""):
        names = (key, "wall M/s", "kernel M/s", "per CPU-s", *extra)
        cells = [
            [str(r[key])]
            + [f"{r[k]:.3g}" for k in ("msfps", "kernel_msfps", "cpu_msfps")]
            + [_cell(r, c) for c in extra]
            for r in rows
        ]
        return Grid(tuple(Column(n) for n in names), cells, title, note=note)

    fr = report["frames"]
    frames = grid(
        "seconds against frames (batch 1024)",
        "frames",
        fr["rows"],
        note=f"kernel: {1e3 * fr['seconds_per_frame']:.3f} ms per frame, "
        f"intercept {1e3 * fr['intercept_seconds']:.1f} ms",
    )
    host = Grid(
        tuple(
            Column(n)
            for n in ("batch", "wall s", "kernel s", "GA s", "engine host s", "outside")
        ),
        [
            [
                str(h["batch"]),
                f"{h['wall_seconds']:.4f}",
                f"{h['kernel_seconds']:.4f}",
                f"{h['ga_seconds']:.4f}",
                f"{h['engine_host_seconds']:.4f}",
                f"{100 * h['outside_kernel']:.1f}%",
            ]
            for h in report["host_overhead"]
        ],
        "host overhead of a generation",
    )
    grids = [
        grid("throughput against batch size", "batch", report["batch"]),
        frames,
        grid("against NS (batch 4096)", "ns", report["ns"], ("flops", "gflops")),
        grid(
            "against contacts (batch 4096)",
            "case",
            report["contacts"],
            ("pairs", "falls", "flops", "gflops"),
        ),
        host,
    ]
    return [terminal_table(g, width) for g in grids]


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
    console = Console()
    progress = None if quiet else (lambda msg: console.log(msg))
    report = run_scaling(engine, body, ns, repeat, json_path, progress)
    for t in scaling_tables(report, console.width):
        console.print(t)
    return report
