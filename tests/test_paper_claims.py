"""The shipped configs/claims/paper.toml on a small stored sweep.

tests/data/paper-claims-runs.csv holds the per-run statistics of a sweep over
the paper's grid (NS 2, 3, 15 x both worlds x the five shipped bodies, 8 seeds
a cell: 240 runs), drawn once from a seeded generator with effects built in:
NS 2 ends higher and reaches half its best sooner than NS 15, NS 3 ends level
with NS 15 but later, long limbs go further than the stickle and so do chopped
ones, one long leg is level with two (but too spread over NS for the 25%
equivalence margin to be shown), torso-locked knees always touch, torso-locked
arms touch in half the runs, and rotating arms are used in exactly half; its
early_gain column (drawn later, seed 17) has NS 2 gaining twice NS 15's
0.5 m a generation and NS 3 level with NS 15.

The expected verdicts are rebuilt here from the stored numbers with scipy.stats
and the rules of docs/claims.md, independently of stickles.sweep.verdicts.

The same check runs on the two sweeps whose claims docs/results.md reports
(`stickles sweep run paper` and `paper-unlimited`, 400 runs each): their
reports' runs.csv and claims.csv are stored in docs/results/, and the claims
recomputed from the runs are the stored report's, to the last digit printed.
"""

import csv
import itertools
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from stickles.claims.parse import load_claims
from stickles.claims.verdicts import evaluate_claims
from stickles.measures.runstats import RUN_STATS, RunStats
from stickles.resources import configs_dir
from stickles.sweep.spec import SweepSpec, load_sweep

DATA = Path(__file__).parent / "data" / "paper-claims-runs.csv"
RESULTS = Path(__file__).parents[1] / "docs" / "results"
AXES = {
    "controller.ns": (2, 3, 15),
    "world": ("rotating", "torso-locked"),
    "body": ("stickle", "long-limbs", "short-limbs", "asym-leg", "long-legs"),
}
SPEC = SweepSpec(name="paper-claims", axes=tuple(AXES.items()), seeds=tuple(range(8)))
OPPOSITE = {"greater": "less", "less": "greater"}


def stored_rows(path: Path = DATA) -> list[dict]:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["controller.ns"] = int(r["controller.ns"])
        for k in RUN_STATS:
            if k in r:
                r[k] = float(r[k])
    return rows


def as_runs(rows: list[dict], axes: dict = AXES) -> list[RunStats]:
    runs = []
    for i, r in enumerate(rows):
        values = {k: float(r[k]) if k in r else math.nan for k in RUN_STATS}
        cell = {k: r[k] for k in axes}
        runs.append(RunStats(f"run-{i}", cell, int(r["seed"]), values, 0.0))
    return runs


def select(rows, *selectors) -> list[dict]:
    merged = {k: v for s in selectors for k, v in s.items()}
    return [
        r
        for r in rows
        if all(r[k] in (v if isinstance(v, list) else [v]) for k, v in merged.items())
    ]


def block_p(claim: dict, rows: list[dict]) -> tuple[float, float]:
    """(p for, p against) of one block's rows, straight from scipy.stats."""
    stat, d = claim["statistic"], claim.get("direction")
    test = claim["test"]
    if test in ("welch", "mann-whitney", "tost"):
        a = np.array([r[stat] for r in select(rows, claim["a"])])
        b = np.array([r[stat] for r in select(rows, claim["b"])])
        if test == "welch":

            def p(alt):
                return stats.ttest_ind(a, b, equal_var=False, alternative=alt).pvalue
        elif test == "mann-whitney":

            def p(alt):
                return stats.mannwhitneyu(a, b, alternative=alt).pvalue
        else:
            x, y, m = np.log(a), np.log(b), math.log(claim["ratio_margin"])

            def welch(u, alt):
                return stats.ttest_ind(u, y, equal_var=False, alternative=alt).pvalue

            return (
                max(welch(x + m, "greater"), welch(x - m, "less")),
                min(1.0, 2 * min(welch(x - m, "greater"), welch(x + m, "less"))),
            )
        return p(d), p(OPPOSITE[d])
    if test == "paired-t":
        diff = np.array([r[stat] - r[claim["baseline"]] for r in rows])
        return (
            stats.ttest_1samp(diff, 0, alternative=d).pvalue,
            stats.ttest_1samp(diff, 0, alternative=OPPOSITE[d]).pvalue,
        )
    values = np.array([r[stat] for r in rows])
    hits = int(
        (values >= claim["at_least"]).sum()
        if "at_least" in claim
        else (values <= claim["at_most"]).sum()
    )
    return (
        stats.binomtest(hits, len(values), claim["share"], alternative=d).pvalue,
        stats.binomtest(
            hits, len(values), claim["share"], alternative=OPPOSITE[d]
        ).pvalue,
    )


def holm(p: list[float]) -> list[float]:
    """Holm's step-down adjustment, written out from its definition."""
    m, order = len(p), sorted(range(len(p)), key=lambda i: p[i])
    adjusted = [0.0] * m
    for rank, i in enumerate(order):
        adjusted[i] = min(1.0, max((m - k) * p[order[k]] for k in range(rank + 1)))
    return adjusted


def expected_verdicts(
    rows: list[dict], axes: dict = AXES
) -> dict[str, tuple[float, float, str]]:
    table = tomllib.loads((configs_dir() / "claims" / "paper.toml").read_text())
    alpha, combined = table["alpha"], {}
    for claim in table["claim"]:
        scope = select(rows, claim.get("where", {}))
        each = claim.get("each", [])
        blocks = [
            dict(zip(each, combo, strict=True))
            for combo in itertools.product(*(axes[k] for k in each))
        ]
        ps = [block_p(claim, select(scope, block)) for block in blocks]
        combined[claim["name"]] = (
            max(p for p, _ in ps),
            min(1.0, len(ps) * min(q for _, q in ps)),
        )
    names = list(combined)
    p_for = holm([combined[n][0] for n in names])
    p_against = holm([combined[n][1] for n in names])
    out = {}
    for n, pf, pa in zip(names, p_for, p_against, strict=True):
        verdict = (
            "reproduced" if pf < alpha else "refuted" if pa < alpha else "inconclusive"
        )
        out[n] = (pf, pa, verdict)
    return out


def test_the_paper_claims_on_a_stored_sweep_give_the_known_verdicts():
    rows = stored_rows()
    assert len(rows) == 240
    results = evaluate_claims(load_claims("paper"), SPEC, as_runs(rows))
    expected = expected_verdicts(rows)
    assert [r.claim.name for r in results] == list(expected)
    for r in results:
        p_for, p_against, verdict = expected[r.claim.name]
        assert r.p_holm == pytest.approx(p_for, rel=1e-9, abs=1e-300), r.claim.name
        assert r.p_against_holm == pytest.approx(p_against, rel=1e-9, abs=1e-300)
        assert r.verdict == verdict, r.claim.name
    # the effects built into the stored data, as the data were drawn
    assert {r.claim.name: r.verdict for r in results} == {
        "learning": "reproduced",
        "ns2-ends-better": "reproduced",
        "ns3-ends-better": "inconclusive",
        "ns2-learns-faster": "reproduced",
        "ns3-learns-faster": "refuted",
        "long-limbs-faster": "reproduced",
        "short-limbs-slower": "refuted",
        "asym-leg-equivalent": "inconclusive",
        "torso-locked-knee-crawl": "reproduced",
        "torso-locked-arms-off": "refuted",
        "rotating-arm-use": "inconclusive",
        "ns2-learns-faster-absolute": "reproduced",
        "ns3-learns-faster-absolute": "inconclusive",
    }


def test_a_sweep_without_long_legs_leaves_the_equivalence_out_of_the_family():
    """Drop one body: its claim is not in this sweep, and Holm's family (and
    so every other adjusted p-value) shrinks by one."""
    rows = [r for r in stored_rows() if r["body"] != "long-legs"]
    axes = dict(AXES, body=AXES["body"][:-1])
    spec = SweepSpec(
        name="no-long-legs", axes=tuple(axes.items()), seeds=tuple(range(8))
    )
    results = {
        r.claim.name: r
        for r in evaluate_claims(load_claims("paper"), spec, as_runs(rows))
    }
    gone = results.pop("asym-leg-equivalent")
    assert gone.verdict == "not in this sweep"
    assert "body=long-legs (group b)" in gone.note
    family = sorted(results.values(), key=lambda r: r.p_for)
    assert family[0].p_holm == pytest.approx(min(1.0, 12 * family[0].p_for))


@pytest.mark.parametrize("sweep", ["paper", "paper-unlimited"])
def test_the_stored_sweeps_give_their_stored_claims_reports(sweep):
    """docs/results/SWEEP-runs.csv and SWEEP-claims.csv are a report's runs.csv
    and claims.csv: the claims of those runs, by stickles and by scipy, are the
    report's."""
    spec = load_sweep(sweep).spec
    grid = {k: v for k, v in spec.axes if k in AXES}
    rows = stored_rows(RESULTS / f"{sweep}-runs.csv")
    assert len(rows) == len(spec.cells()) * len(spec.seeds)
    with open(RESULTS / f"{sweep}-claims.csv") as f:
        stored = {r["claim"]: r for r in csv.DictReader(f) if r["block"] == "all"}
    results = evaluate_claims(load_claims("paper"), spec, as_runs(rows, grid))
    expected = expected_verdicts(rows, grid)
    assert [r.claim.name for r in results] == list(stored) == list(expected)
    for r in results:
        row, (p_for, p_against, verdict) = stored[r.claim.name], expected[r.claim.name]
        assert r.verdict == row["verdict"] == verdict, r.claim.name
        assert r.p_holm == pytest.approx(float(row["p_holm"]), rel=1e-9, abs=1e-300)
        assert r.p_holm == pytest.approx(p_for, rel=1e-9, abs=1e-300)
        assert r.p_against_holm == pytest.approx(
            float(row["p_against_holm"]), rel=1e-9, abs=1e-300
        )
        assert r.p_against_holm == pytest.approx(p_against, rel=1e-9, abs=1e-300)
        decisive = r.blocks[r.decisive].outcome
        assert decisive.effect_name == row["effect_name"], r.claim.name
        assert decisive.effect == pytest.approx(float(row["effect"]), rel=1e-12)
