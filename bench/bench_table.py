"""The Markdown table of a `stickles bench --json` report, as
docs/performance.md shows it: one row per engine and batch, wall and kernel
throughput (M stickle-frames/s), per CPU-second, the ratio to the fastest
peer at that batch (by wall and by CPU-second, naming it) and, for the
OpenCL engines, the share of the nominal peak (`limit` in the report).

    python bench/bench_table.py docs/bench/REPORT.json   # stickles installed

tests/test_docs.py regenerates every table that a page marks with
`<!-- bench-table: bench/REPORT.json -->` and checks it is the page's.
"""

import json
import sys
from pathlib import Path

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


def _peaks(report: dict) -> dict[tuple[str, int], float]:
    """(engine, batch) -> share of the nominal peak, where the report has it."""
    out = {}
    for name, e in report.get("limit", {}).get("engines", {}).items():
        for b in e.get("by_batch", []):
            out[name, b["batch"]] = b["of_peak"]
    return out


def table(report: dict) -> str:
    """The Markdown table (header and rows, no trailing newline)."""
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


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python bench/bench_table.py REPORT.json")
    print(table(json.loads(Path(sys.argv[1]).read_text())))
