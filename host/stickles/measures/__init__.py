"""What is measured on finished runs: per-run statistics and gait, read from
stored runs (the reading side's ground, below the claims and the report).

    runstats  per-run statistics of finished runs (scores, gait)
    gait      gait statistics of a run's best: contacts per body part
    atlas     quality-diversity archives: gait families among the elites,
              the grid of best distances, QD score and coverage
"""
