"""Reading results: everything that looks at stored runs and sweeps, never runs one.
It stands on the claims (`stickles.claims`) and the per-run measures
(`stickles.measures`).

    cli       `stickles sweep status` and `stickles sweep report`
    sweep     progress, tables, figures, claims' verdicts and the index page
              of a sweep
    budgets   runs read against their budget in stickle evaluations
    cells     per-cell summaries over seeds (mean, 95% interval) and the grids
    views     the terminal and Markdown tables of grids and verdicts
    page      the report's self-contained index.html
    export    cells/runs/generations as CSV (and Parquet with pyarrow)
    compare   `stickles compare-strategies`: strategies side by side
    plot      `stickles plot`: Figure 7 of many stored runs or a sweep
"""
