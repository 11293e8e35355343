"""Reading results: everything that looks at stored runs and sweeps, never runs one.
It stands on the claims (`stickles.claims`) and the per-run measures
(`stickles.measures`).

    cli       the commands: `stickles show`, `plot`, `export`,
              `compare-strategies`, `sweep status`, `sweep serve` and
              `sweep report`
    status    a sweep's progress: runs, generations, rate, ETA, the live
              writer (the `--json` format)
    serve     the live page of any results file (dashboard.html), its
              routes and `stickles serve`
    board     what the page is sent: runs-table rows by page, cells' bands,
              Figure 7's layout, the time per host
    live      the claims' verdicts on the live page, each once its cells
              are done
    results   any results file's runs, generations and cells as rows and
              pandas DataFrames
    sweep     the report: tables, figures, claims' verdicts and the index page
              of a sweep
    budgets   runs read against their budget in stickle evaluations
    archives  quality-diversity runs' archives per cell: coverage, QD score,
              gait families, merged heatmaps, the strategies compared
    cells     per-cell summaries over seeds (mean, 95% interval, the one
              interval text) and their grids (stickles.grid)
    views     the claims' verdicts as a grid and as text
    page      the report's self-contained index.html (grids as HTML)
    export    cells/runs/generations/claims as CSV (and Parquet with
              pyarrow), and `stickles export`
    compare   `stickles compare-strategies`: strategies side by side
    plot      `stickles plot`: Figure 7 of many stored runs or a sweep
    show      `stickles show`: a stored run in the terminal
"""
