"""Every figure of stickles, drawn with matplotlib (Agg, no display needed).

    figure7   the paper's Figure 7: best score by generation, one line per
              label (`stickles evolve`'s best-by-generation.png)
    facets    a sweep's faceted Figure 7: one panel per cell of the axes other
              than NS, one line per NS (mean over seeds, 95% band)
    summary   a sweep's final best per cell with 95% intervals, both measures
              (the last generation's best, the best so far)
    archive   a quality-diversity archive's heatmap, and its QD score and
              coverage by evaluations
    colours   one colour per value of the line axis, shared by the figures

The benchmark's throughput plot lives with the benchmark
(stickles.benchmark.plotting).
"""
