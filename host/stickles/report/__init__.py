"""Reading results: everything that looks at stored runs and sweeps, never runs one.

    cli       `stickles sweep status` and `stickles sweep report`
    sweep     progress, tables, figures, claims' verdicts and the index page
              of a sweep
    budgets   runs read against their budget in stickle evaluations
    cells     per-cell summaries over seeds (mean, 95% interval) and the grids
    views     the terminal and Markdown tables of grids and verdicts
    page      the report's self-contained index.html
    export    cells/runs/generations as CSV (and Parquet with pyarrow)
    runstats  per-run statistics of finished runs (scores, gait)
    gait      gait statistics of a run's best: contacts per body part
    compare   `stickles compare-strategies`: strategies side by side
    plot      `stickles plot`: Figure 7 of many stored runs or a sweep
    claims/   claims files, their tests and verdicts (see claims/__init__)
"""
