"""The best-by-generation plot (the paper's Figure 7) over many runs."""

import numpy as np
from matplotlib.collections import PolyCollection

from stickles.figures.figure7 import (
    best_by_generation_figure,
    plot_best_by_generation,
)


def runs():
    """(label, best by generation) of six made-up runs: three NS=3 seeds, two
    NS=2 seeds of different lengths, one NS=15."""
    rng = np.random.default_rng(0)

    def climb(n, rate):
        return np.maximum.accumulate(rate * np.arange(n) + rng.normal(0, 1, n))

    return [
        ("NS=3", climb(30, 1.0)),
        ("NS=15", climb(30, 0.3)),
        ("NS=3", climb(30, 1.1)),
        ("NS=2", climb(20, 0.8)),
        ("NS=3", climb(30, 0.9)),
        ("NS=2", climb(25, 0.7)),
    ]


def test_one_line_per_label_and_a_spread_where_runs_share_one():
    series = runs()
    ax = best_by_generation_figure(series).axes[0]
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == [
        "NS=3 (mean of 3, min-max shaded)",
        "NS=15",
        "NS=2 (mean of 2, min-max shaded)",
    ]
    ns3 = np.array([b for label, b in series if label == "NS=3"])
    assert np.allclose(lines[0].get_ydata(), ns3.mean(axis=0))
    assert np.allclose(lines[1].get_ydata(), series[1][1])
    # Past the end of the shorter NS=2 run the mean is the longer run alone.
    assert len(lines[2].get_ydata()) == 25
    assert np.allclose(lines[2].get_ydata()[20:], series[5][1][20:])
    spreads = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(spreads) == 2
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        line.get_label() for line in lines
    ]


def test_the_plot_is_written(tmp_path):
    out = plot_best_by_generation(runs(), tmp_path / "best.png")
    assert out.read_bytes().startswith(b"\x89PNG")
    svg = plot_best_by_generation(runs()[:1], tmp_path / "best.svg")
    assert b"<svg" in svg.read_bytes()[:400]
