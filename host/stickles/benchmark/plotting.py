"""The throughput plot: stickle-frames per second against batch size."""

from pathlib import Path

import numpy as np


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
