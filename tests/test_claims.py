"""Claims as data: the file's validation (one error line each) and the
evaluator on hand-made per-run statistics with known answers."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from stickles.claims.parse import load_claims, parse_claims
from stickles.claims.verdicts import differences, evaluate_claims
from stickles.errors import StickleError
from stickles.measures.runstats import RUN_STATS, RunStats
from stickles.sweep.spec import SweepSpec

SPEC = SweepSpec(
    name="hand",
    axes=(("controller.ns", (2, 15)), ("world", ("rotating", "torso-locked"))),
    seeds=tuple(range(8)),
)


def run(ns: int, world: str, seed: int, **values: float) -> RunStats:
    full = {k: math.nan for k in RUN_STATS}
    full.update(values)
    return RunStats(
        f"{ns}-{world}-{seed}", {"controller.ns": ns, "world": world}, seed, full, 0.0
    )


def claims(text: str, path: Path | None = None):
    import tomllib

    return parse_claims(tomllib.loads(text), path or Path("test.toml"))


def one(text: str, runs: list[RunStats]):
    [result] = evaluate_claims(claims(text), SPEC, runs)
    return result


A = np.array([10.0, 12.0, 11.0, 13.0, 12.5, 11.5, 10.5, 12.0])
B = np.array([5.0, 6.5, 4.0, 7.0, 5.5, 6.0, 5.0, 4.5])


def two_groups(a=A, b=B, world="rotating") -> list[RunStats]:
    return [run(2, world, i, last_best=x) for i, x in enumerate(a)] + [
        run(15, world, i, last_best=x) for i, x in enumerate(b)
    ]


TWO = """[[claim]]
name = "c"
statistic = "last_best"
test = "{test}"
{extra}
a = {{ "controller.ns" = 2 }}
b = {{ "controller.ns" = 15 }}
where = {{ world = "rotating" }}
"""


def test_welch_matches_the_formula_and_gives_cohens_d():
    r = one(TWO.format(test="welch", extra='direction = "greater"'), two_groups())
    va, vb = A.var(ddof=1) / len(A), B.var(ddof=1) / len(B)
    t = (A.mean() - B.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (len(A) - 1) + vb**2 / (len(B) - 1))
    assert r.p_for == pytest.approx(stats.t.sf(t, df), rel=1e-9)
    assert r.p_against == pytest.approx(stats.t.cdf(t, df), rel=1e-6)
    pooled = math.sqrt((A.var(ddof=1) + B.var(ddof=1)) / 2)  # equal n
    block = r.blocks[0]
    assert block.outcome.effect == pytest.approx((A.mean() - B.mean()) / pooled)
    assert block.outcome.effect_name == "d"
    assert r.verdict == "reproduced" and r.p_holm == r.p_for  # a family of one
    a, b = block.groups
    half = stats.t.ppf(0.975, 7) * A.std(ddof=1) / math.sqrt(8)
    assert (a.n, a.mean, a.high) == (
        8,
        pytest.approx(A.mean()),
        pytest.approx(A.mean() + half),
    )
    assert b.mean == pytest.approx(B.mean())
    flipped = one(TWO.format(test="welch", extra='direction = "less"'), two_groups())
    assert flipped.verdict == "refuted"


def test_mann_whitney_of_separated_groups_is_exact():
    r = one(
        TWO.format(test="mann-whitney", extra='direction = "greater"'),
        two_groups(A[:5] + np.arange(5) / 10, B[:5] + np.arange(5) / 10),
    )
    # complete separation of 5 and 5 without ties (scipy's exact method): one
    # ordering of C(10, 5)
    assert r.p_for == pytest.approx(1 / math.comb(10, 5))
    assert r.blocks[0].outcome.effect == 1.0  # rank-biserial
    assert r.blocks[0].outcome.effect_name == "r_rb"
    assert r.verdict == "reproduced"


def test_tost_equivalent_different_and_undecided():
    rng = np.random.default_rng(1)
    base = 20 + rng.normal(0, 0.5, 8)
    same = 20 + rng.normal(0, 0.5, 8)
    text = TWO.format(test="tost", extra="ratio_margin = 1.25")
    r = one(text, two_groups(base, same))
    assert r.verdict == "reproduced"
    x, y, m = np.log(base), np.log(same), math.log(1.25)
    lower = stats.ttest_ind(x + m, y, equal_var=False, alternative="greater").pvalue
    upper = stats.ttest_ind(x - m, y, equal_var=False, alternative="less").pvalue
    assert r.p_for == pytest.approx(max(lower, upper))
    assert r.blocks[0].outcome.effect == pytest.approx(math.exp(x.mean() - y.mean()))
    far = one(text, two_groups(base, base * 2))  # a ratio of 2, margin 1.25
    assert far.verdict == "refuted"
    noisy = one(
        TWO.format(test="tost", extra="margin = 1.0"),
        two_groups(rng.normal(20, 10, 8), rng.normal(20, 10, 8)),
    )
    assert noisy.verdict == "inconclusive"
    negative = one(text, two_groups(base - 30, same))
    assert negative.verdict == "inconclusive" and "positive" in negative.note


PAIRED = """[[claim]]
name = "learning"
statistic = "last_best"
baseline = "gen0_best"
test = "{test}"
direction = "greater"
each = ["controller.ns", "world"]
"""


def learning_runs(gain_15_locked: float) -> list[RunStats]:
    rng = np.random.default_rng(2)
    out = []
    for ns in (2, 15):
        for world in ("rotating", "torso-locked"):
            gain = gain_15_locked if (ns, world) == (15, "torso-locked") else 5.0
            for seed in range(8):
                g0 = rng.uniform(1, 3)
                out.append(
                    run(
                        ns,
                        world,
                        seed,
                        gen0_best=g0,
                        last_best=g0 + gain + rng.normal(0, 1),
                    )
                )
    return out


def test_paired_t_must_hold_in_every_block():
    runs = learning_runs(5.0)
    r = one(PAIRED.format(test="paired-t"), runs)
    assert len(r.blocks) == 4 and r.verdict == "reproduced"
    ps = []
    for ns in (2, 15):
        for world in ("rotating", "torso-locked"):
            mine = [x for x in runs if x.cell == {"controller.ns": ns, "world": world}]
            d = np.array([x.values["last_best"] - x.values["gen0_best"] for x in mine])
            ps.append(stats.ttest_1samp(d, 0, alternative="greater").pvalue)
    assert r.p_for == pytest.approx(max(ps))  # intersection-union: the worst block
    assert r.blocks[r.decisive].outcome.effect_name == "d_z"
    # one cell does not learn: the claim is not reproduced, and it is refuted
    # when that cell gets worse
    assert one(PAIRED.format(test="paired-t"), learning_runs(0.0)).verdict == (
        "inconclusive"
    )
    worse = one(PAIRED.format(test="paired-t"), learning_runs(-5.0))
    assert worse.verdict == "refuted"
    assert worse.decisive == 3 and worse.blocks[3].block == {
        "controller.ns": 15,
        "world": "torso-locked",
    }


def test_wilcoxon_of_all_positive_differences_is_exact():
    r = one(PAIRED.format(test="wilcoxon"), learning_runs(5.0))
    # every difference positive, 8 pairs a block: p = 1 / 2**8 in each
    assert r.p_for == pytest.approx(1 / 2**8)
    assert r.blocks[0].outcome.effect == 1.0


BINOMIAL = """[[claim]]
name = "knees"
statistic = "contact.knees"
test = "binomial"
at_least = 0.05
share = 0.5
direction = "greater"
where = { world = "torso-locked" }
"""


def test_binomial_counts_runs_over_the_threshold():
    runs = [
        run(ns, "torso-locked", s, **{"contact.knees": 0.2})
        for ns in (2, 15)
        for s in range(5)
    ]
    runs[0].values["contact.knees"] = 0.01  # 9 of 10 count
    runs += [run(2, "rotating", s, **{"contact.knees": 0.0}) for s in range(5)]
    r = one(BINOMIAL, runs)
    assert r.p_for == pytest.approx(11 / 1024)  # P(X >= 9), X ~ B(10, 0.5)
    a = r.blocks[0].groups[0]
    assert (a.n, a.mean) == (10, 0.9)
    ci = stats.binomtest(9, 10).proportion_ci()
    assert (a.low, a.high) == (pytest.approx(ci.low), pytest.approx(ci.high))
    assert r.verdict == "reproduced"


def test_holm_over_the_file_and_groups_absent_from_the_sweep():
    text = (
        TWO.format(test="welch", extra='direction = "greater"')
        + TWO.format(test="welch", extra='direction = "greater"')
        .replace('"c"', '"noisy"')
        .replace('world = "rotating"', 'world = "torso-locked"')
        + TWO.format(test="welch", extra='direction = "greater"')
        .replace('"c"', '"absent"')
        .replace("15 }", "4 }")
    )
    rng = np.random.default_rng(3)
    runs = two_groups() + two_groups(
        rng.normal(0, 1, 8), rng.normal(0, 1, 8), "torso-locked"
    )
    clear, noisy, absent = evaluate_claims(claims(text), SPEC, runs)
    assert absent.verdict == "not in this sweep"
    assert absent.note == "no cell has world=rotating, controller.ns=4 (group b)"
    low, high = sorted((clear.p_for, noisy.p_for))
    assert clear.p_holm == pytest.approx(2 * clear.p_for)  # m = 2 claims
    assert noisy.p_holm == pytest.approx(max(2 * low, high))
    few = one(
        TWO.format(test="welch", extra='direction = "greater"'), two_groups(A[:1], B)
    )
    assert few.verdict == "inconclusive" and "fewer than 2" in few.note


def test_wilcoxon_refutes_a_claim_that_fails_in_one_block():
    """One cell gets worse in every pair: exact p against of 1 / 2**8 in that
    block, times its 4 blocks (Bonferroni)."""
    r = one(PAIRED.format(test="wilcoxon"), learning_runs(-5.0))
    assert r.p_against == pytest.approx(4 / 2**8)
    assert r.verdict == "refuted" and r.decisive == 3


def knee_runs() -> list[RunStats]:
    """11 torso-locked runs, 9 with knees down in >= 5% of frames (P(X >= 9)
    = 67/2048 = 0.033 for X ~ B(11, 0.5)), and 10 rotating runs, 4 of them."""
    runs = [
        run(ns, "torso-locked", s, **{"contact.knees": 0.2 if s > 0 else 0.0})
        for ns, seeds in ((2, 6), (15, 5))
        for s in range(seeds)
    ]
    return runs + [
        run(ns, "rotating", s, **{"contact.knees": 0.2 * (s % 2)})
        for ns in (2, 15)
        for s in range(5)
    ]


def test_alpha_and_holm_decide_a_verdict_near_the_bar():
    alone = one(BINOMIAL, knee_runs())
    assert alone.p_holm == pytest.approx(67 / 2048) and alone.verdict == "reproduced"
    strict = one("alpha = 0.01\n" + BINOMIAL, knee_runs())
    assert strict.p_holm == alone.p_holm and strict.verdict == "inconclusive"
    rotating = BINOMIAL.replace('"knees"', '"rotating-knees"', 1).replace(
        'world = "torso-locked"', 'world = "rotating"'
    )
    knees, other = evaluate_claims(claims(BINOMIAL + rotating), SPEC, knee_runs())
    assert other.p_for == pytest.approx(
        stats.binomtest(4, 10, 0.5, alternative="greater").pvalue
    )
    # a family of two: the smaller p-value doubled, past alpha
    assert knees.p_for == alone.p_for and knees.p_holm == pytest.approx(2 * 67 / 2048)
    assert knees.verdict == "inconclusive"


def test_the_paper_claims_file_loads():
    paper = load_claims("paper")
    names = [c.name for c in paper.claims]
    assert {
        "learning",
        "ns2-ends-better",
        "ns3-learns-faster",
        "long-limbs-faster",
        "short-limbs-slower",
        "asym-leg-equivalent",
        "torso-locked-knee-crawl",
        "torso-locked-arms-off",
        "rotating-arm-use",
    } <= set(names)
    by = {c.name: c for c in paper.claims}
    assert by["asym-leg-equivalent"].b == {"body": ("long-legs",)}
    assert by["learning"].each == ("controller.ns", "world", "body")


BAD = [
    (
        'a = { "controller.ns" = 0 }',
        "claim 'c': key 'a': 'controller.ns': unknown cell value 0",
    ),
    ('a = { "controller.ns" = [] }', "empty group"),
    ('a = { "controller.nss" = 2 }', "unknown key 'controller.nss'"),
    ("a = { world = 3 }", "unknown cell value 3"),
]


@pytest.mark.parametrize("group, needle", BAD)
def test_bad_groups_are_one_line(group, needle):
    text = TWO.format(test="welch", extra='direction = "greater"').replace(
        'a = { "controller.ns" = 2 }', group
    )
    with pytest.raises(StickleError) as e:
        claims(text)
    assert needle in str(e.value) and "test.toml" in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "change, needle",
    [
        (
            ('statistic = "last_best"', 'statistic = "speed"'),
            "key 'statistic': unknown statistic 'speed' (known: gen0_best",
        ),
        (
            ('test = "welch"', 'test = "anova"'),
            "key 'test': unknown test 'anova' (known: welch, mann-whitney, tost, "
            "paired-t, wilcoxon, binomial)",
        ),
        (('test = "welch"', 'test = ["welch"]'), "unknown test ['welch'] (known: "),
        (('test = "welch"', 'test = "tost"'), "key 'direction'"),
        (('b = { "controller.ns" = 15 }\n', ""), "key 'b': empty group"),
        (
            ('b = { "controller.ns" = 15 }', 'b = { "controller.ns" = 2 }'),
            "the same group as 'a'",
        ),
        (('name = "c"', 'name = "c"\ncolour = 1'), "unknown key 'colour'"),
        (('direction = "greater"', 'direction = "up"'), "'greater' or 'less'"),
    ],
)
def test_bad_claims_are_one_line(change, needle):
    text = TWO.format(test="welch", extra='direction = "greater"').replace(*change)
    with pytest.raises(StickleError) as e:
        claims(text)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_file_level_errors(tmp_path):
    with pytest.raises(StickleError, match="claim 'c': the name appears twice"):
        claims(2 * TWO.format(test="welch", extra='direction = "greater"'))
    with pytest.raises(StickleError, match="key 'alpha' must be in"):
        claims("alpha = 2\n" + TWO.format(test="welch", extra='direction = "less"'))
    with pytest.raises(StickleError, match="give \\[\\[claim\\]\\] tables"):
        claims("alpha = 0.05\n")
    with pytest.raises(StickleError, match="needs one of 'margin' and 'ratio_margin'"):
        claims(TWO.format(test="tost", extra=""))
    with pytest.raises(StickleError, match="key 'share' missing"):
        claims(BINOMIAL.replace("share = 0.5\n", ""))
    with pytest.raises(StickleError, match="takes one group, given by 'where'"):
        claims(BINOMIAL + 'a = { body = "stickle" }\n')
    with pytest.raises(StickleError, match="unknown claim 'nope'"):
        load_claims("nope")


def test_a_family_of_two_sided_differences_is_welch_and_holm():
    """compare-strategies' family: each pair's two-sided Welch p, as scipy
    gives it, and Holm's adjustment over the whole family."""
    rng = np.random.default_rng(3)
    family = [
        (rng.normal(5.0, 1.0, 6), rng.normal(5.0 + shift, 2.0, 8))
        for shift in (0.0, -0.5, 1.0, 3.0)
    ]
    got = differences(family)
    p = [stats.ttest_ind(a, b, equal_var=False).pvalue for a, b in family]
    assert [d.p for d in got] == [float(x) for x in p]  # to the last bit
    order = np.argsort(p)
    expected, running = [0.0] * 4, 0.0
    for i, j in enumerate(order):
        running = max(running, min(1.0, (4 - i) * p[j]))
        expected[j] = running
    assert [d.p_holm for d in got] == pytest.approx(expected)
    assert differences([]) == []
