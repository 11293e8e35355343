"""The Markdown tables of the `stickles bench --json` reports in docs/bench,
as the docs pages show them. A view names the table:

* `engines` (the default): one row per engine and batch, wall and kernel
  throughput (M stickle-frames/s), per CPU-second, the ratio to the fastest
  peer at that batch (by wall and by CPU-second, naming it) and, for the
  OpenCL engines, the share of the nominal peak (`limit` in the report);
* `summary`: one row per batch, the wall throughput of each OpenCL build and
  of the fastest peer, and the ratio of the first OpenCL build to that peer;
* `machine`: the CPU, its nominal peak and the factors it is made of, the
  OpenCL device, the Python packages;
* `devices`: one row per OpenCL engine (without its `@device`) and batch of a
  `--devices` report, the wall and kernel throughput on each device side by
  side, and the ratio of each later device's wall figure to the first's;
* `flops`: the kernel's flops per stickle-frame by section (the bench's flop
  model at the report's contacts), float32 and float64;
* `sweep`: one row per timed sweep (`--sweep`): wall, runs an hour,
  throughput, the kernel's and the host's shares and the host's parts. A file
  of several reports (`{"what": ..., "reports": [...]}`, each with its
  `round` and `side`) gives one row per report; `sweep:SIDE` keeps one side.

    python bench/bench_table.py docs/bench/REPORT.json [VIEW]   # stickles installed

tests/test_docs.py regenerates every table that a page marks with
`<!-- bench-table: bench/REPORT.json [VIEW] -->` and checks it is the page's.
"""

import json
import sys
from pathlib import Path

from stickles.benchmark.engines import AT
from stickles.benchmark.runner import fastest_peers
from stickles.grid import Column, Grid, markdown

COLUMNS = (
    Column("engine", "left"),
    *(
        Column(name)
        for name in (
            "batch",
            "frames timed",
            "wall M sf/s",
            "kernel M sf/s",
            "per CPU-s",
            "x fastest peer (wall)",
            "x fastest peer (CPU-s)",
            "of peak",
        )
    ),
)
# the host's parts of a sweep, as the report names them and as the table does
HOST_PARTS = {
    "genes": "genes",
    "store": "store",
    "ga": "GA",
    "launch": "launch",
    "other": "other",
}


def _peaks(report: dict) -> dict[tuple[str, int], float]:
    """(engine, batch) -> share of the nominal peak, where the report has it."""
    out = {}
    for name, e in report.get("limit", {}).get("engines", {}).items():
        for b in e.get("by_batch", []):
            out[name, b["batch"]] = b["of_peak"]
    return out


def engines(report: dict) -> str:
    """Every engine at every batch."""
    rows = report["results"]
    best = fastest_peers(rows, "cpu_msfps")
    peaks = _peaks(report)
    cells = []
    for r in rows:
        kernel = r.get("kernel_msfps", {}).get("median")
        wall_peer = ""
        if "ratio_to_fastest_peer" in r:
            wall_peer = f"{r['ratio_to_fastest_peer']:.3g} ({r['fastest_peer']})"
        cpu_peer = ""
        if r["batch"] in best:
            name, cpu = best[r["batch"]]
            cpu_peer = f"{r['cpu_msfps']['median'] / cpu:.3g} ({name})"
        peak = peaks.get((r["engine"], r["batch"]))
        cells.append(
            [
                r["engine"],
                str(r["batch"]),
                str(r["frames_timed"]),
                f"{r['msfps']['median']:.3g}",
                "" if kernel is None else f"{kernel:.3g}",
                f"{r['cpu_msfps']['median']:.3g}",
                wall_peer,
                cpu_peer,
                "" if peak is None else f"{100 * peak:.1f}%",
            ]
        )
    return markdown(Grid(COLUMNS, cells))


def summary(report: dict) -> str:
    """Wall M stickle-frames/s by batch: the OpenCL builds and the fastest peer."""
    rows = report["results"]
    opencl = list(dict.fromkeys(r["engine"] for r in rows if "kernel_msfps" in r))
    wall = {(r["engine"], r["batch"]): r["msfps"]["median"] for r in rows}
    best = fastest_peers(rows)
    columns = (
        Column("batch"),
        *(Column(e) for e in opencl),
        Column("fastest peer", "left"),
        Column("its wall M sf/s"),
        Column(f"{opencl[0]} / fastest peer"),
    )
    cells = []
    for batch in sorted({r["batch"] for r in rows}):
        here = [f"{wall[e, batch]:.3g}" if (e, batch) in wall else "" for e in opencl]
        peer, ratio = ["", ""], ""
        if batch in best:
            name, v = best[batch]
            peer = [name, f"{v:.3g}"]
            if (opencl[0], batch) in wall:
                ratio = f"{wall[opencl[0], batch] / v:.3g}x"
        cells.append([str(batch), *here, *peer, ratio])
    return markdown(Grid(columns, cells))


def machine(report: dict) -> str:
    """The machine and the workload the report was measured on."""
    m, peak, run = report["machine"], report["limit"]["peak"], report["settings"]
    f = {k: v["value"] for k, v in peak["factors"].items()}
    packages = ", ".join(
        f"{k} {m[k]}" for k in ("python", "numpy", "pyopencl", "numba") if k in m
    )
    load = report["load_average"]
    rows = {
        "CPU": f"{peak['cpu']}, {f['cores']} cores, {f['ghz']:.3g} GHz, "
        f"{f['simd_lanes_fp32']} fp32 lanes, {f['fma_units']} FMA pipes",
        "nominal peak": f"{peak['gflops_fp32']:.1f} GFLOP/s fp32, "
        f"{peak['gflops_fp64']:.1f} fp64",
        "OpenCL": _opencl(m),
        "Python": packages,
        "workload": f"`{run['body']}` body, `{run['world']}` world, NS {run['ns']}, "
        f"{run['frames']} frames, {run['genomes']}; medians of {run['repeat']}",
        "load average (1 min)": f"{load['before'][0]:.1f} before, "
        f"{load['after'][0]:.1f} after",
    }
    columns = (Column("", "left"), Column("", "left"))
    return markdown(Grid(columns, [[k, v] for k, v in rows.items()]))


def _opencl(m: dict) -> str:
    """The report's OpenCL device, or each device its engines ran on (a
    `--devices` report) with its platform's version."""
    seen = {
        f"{o['platform']}: {o['platform_version']}, driver {o['driver_version']}, "
        f"device `{o['device']}`": None
        for o in m.get("opencl", {}).values()
        if "platform" in o
    }
    if len(seen) < 2:
        return f"{m['platform_version']}, device `{m['device']}`"
    return "; ".join(seen)


def devices(report: dict) -> str:
    """The OpenCL engines of a `--devices` report, each device side by side."""
    rows = [r for r in report["results"] if AT in r["engine"]]
    on = list(dict.fromkeys(r["engine"].partition(AT)[2] for r in rows))
    by = {(*r["engine"].split(AT), r["batch"]): r for r in rows}
    engines = list(dict.fromkeys(r["engine"].partition(AT)[0] for r in rows))
    columns = (
        Column("engine", "left"),
        Column("batch"),
        *(Column(f"{d} {what}") for d in on for what in ("wall", "kernel")),
        *(Column(f"{d} / {on[0]} (wall)") for d in on[1:]),
    )
    cells = []
    for e in engines:
        for batch in sorted({b for (x, _, b) in by if x == e}):
            here = [by.get((e, d, batch)) for d in on]
            figures = [
                f"{r[k]['median']:.3g}" if r else ""
                for r in here
                for k in ("msfps", "kernel_msfps")
            ]
            first = here[0]["msfps"]["median"] if here[0] else None
            ratios = [
                f"{r['msfps']['median'] / first:.2f}x" if r and first else ""
                for r in here[1:]
            ]
            cells.append([e, str(batch), *figures, *ratios])
    return markdown(Grid(columns, cells))


def flops(report: dict) -> str:
    """The flop model's sections, float32 and float64 (exact builds)."""
    e = report["limit"]["engines"]
    f32, f64 = e["opencl-f32"]["flops"], e["opencl-f64"]["flops"]
    columns = (
        Column("section", "left"),
        Column("flops a stickle-frame, float32"),
        Column("float64"),
    )
    cells = [
        [f"**{s}**" if s == "total" else s, f"{v:.0f}", f"{f64[s]:.0f}"]
        for s, v in f32.items()
    ]
    return markdown(Grid(columns, cells))


def _sweep_cells(label: list[str], r: dict) -> list[str]:
    wall = r["wall_seconds"]
    spread = (
        f" ({wall['min']:.1f}-{wall['max']:.1f})" if wall["min"] < wall["max"] else ""
    )
    parts = [f"{r['host_parts'][k]['median']:.2f} s" for k in HOST_PARTS]
    return [
        *label,
        f"{r['runs']} x {r['generations']}",
        f"{wall['median']:.1f} s{spread}",
        f"{r['runs_per_hour']:,.0f}",
        f"{r['msfps']:.3g}",
        f"{100 * r['kernel_share']['median']:.1f}%",
        f"{100 * r['host_share']['median']:.1f}%",
        *parts,
    ]


def sweep(report: dict, side: str | None = None) -> str:
    """The timed sweeps of a `--sweep` report (or of a file of several)."""
    several = "reports" in report
    first = ["sweep"]
    if several:
        first = ["round" if side else "round, side", "sweep"]
    columns = (
        *(Column(n, "left") for n in first),
        Column("runs x generations", "left"),
        *(
            Column(n)
            for n in (
                "wall",
                "runs/h",
                "M sf/s",
                "kernel",
                "host",
                *HOST_PARTS.values(),
            )
        ),
    )
    cells = []
    for one in report["reports"] if several else [report]:
        if side is not None and one["side"] != side:
            continue
        label = []
        if several:
            label = [f"{one['round']}" + ("" if side else f", {one['side']}")]
        cells += [_sweep_cells([*label, r["sweep"]], r) for r in one["results"]]
    return markdown(Grid(columns, cells))


def table(report: dict, view: str = "engines") -> str:
    """The Markdown table of one view (header and rows, no trailing newline);
    of a bench/gpu_check.sh report, the view of its bench."""
    report = report.get("bench") or report
    name, _, side = view.partition(":")
    if name == "sweep":
        return sweep(report, side or None)
    views = {
        "engines": engines,
        "summary": summary,
        "machine": machine,
        "devices": devices,
        "flops": flops,
    }
    if name not in views or side:
        raise ValueError(f"no bench table view {view!r}")
    return views[name](report)


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit("usage: python bench/bench_table.py REPORT.json [VIEW]")
    print(table(json.loads(Path(sys.argv[1]).read_text()), *sys.argv[2:]))
