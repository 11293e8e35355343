"""Claims about a sweep: the file that states them, the tests, the verdicts.

parse      the claims file (TOML), loaded and validated
inference  the statistical tests a claim may name (Welch, ...)
verdicts   claims evaluated on a sweep's runs, Holm-adjusted per family, and
           the grid cells each claim reads
"""
