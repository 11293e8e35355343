"""Gait statistics, per-run statistics and the sweep report: its files, the
cached re-simulations, a read-only results file, the faceted figures, and
index.html in a real browser."""

import csv
import io
import json
import sqlite3

import numpy as np
import pytest
from helpers import one_error, run_cli
from PIL import Image
from rich.console import Console
from scipy import stats

from stickles.body import load_body, parse_body
from stickles.config import Setup
from stickles.engines import evaluate
from stickles.figures.facets import band, facet_figure
from stickles.figures.summary import summary_figure
from stickles.measures.gait import (
    GAIT_STATS,
    gait_of,
    trajectory_shares,
    vertex_groups,
)
from stickles.measures.runstats import progress_stats, run_stats
from stickles.report import export
from stickles.report.results import INSTALL_ANALYSIS
from stickles.results.store import open_store
from stickles.results.sweeps import done_runs
from stickles.stats import Interval
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import load_sweep
from stickles.sweep.store import one_sweep

WORLD = """fps = 60
duration = 0.25
cushion = 0.02
period = 1.0
gravity = 9.81
rotation = {rotation}
"""


def test_vertex_groups_of_the_stickle():
    body = load_body("stickle")
    groups = dict(zip(body.vertex_names, vertex_groups(body), strict=True))
    assert groups == {
        "torso.start": "torso",
        "torso.end": "torso",
        "head.end": "head",
        "left_upper_arm.start": "torso",
        "left_upper_arm.end": "elbows",
        "left_lower_arm.end": "hands",
        "right_upper_arm.start": "torso",
        "right_upper_arm.end": "elbows",
        "right_lower_arm.end": "hands",
        "left_upper_leg.start": "torso",
        "left_upper_leg.end": "knees",
        "left_lower_leg.end": "feet",
        "right_upper_leg.start": "torso",
        "right_upper_leg.end": "knees",
        "right_lower_leg.end": "feet",
    }


def test_vertex_groups_follow_the_chains_of_any_body():
    """A three-bone arm: both inner joints are elbows, the last end a hand;
    a bone hanging off the forearm by an offset starts in the elbows group."""
    dof = {"axis": "y", "lo": -10, "neutral": 0, "hi": 10}
    table = {
        "bone": [
            {"name": "torso", "length": 0.6, "mass": 30.0, "direction": [0, 0, 1]},
            {
                "name": "upper",
                "parent": "torso",
                "length": 0.3,
                "mass": 2.0,
                "offset": [0, 0.2, 0],
                "direction": [0, 0, -1],
                "dof": [{"name": "a", "group": "left_arm", **dof}],
            },
            {
                "name": "fore",
                "parent": "upper",
                "length": 0.3,
                "mass": 2.0,
                "direction": [0, 0, -1],
                "dof": [{"name": "b", "group": "left_arm", **dof}],
            },
            {
                "name": "palm",
                "parent": "fore",
                "length": 0.1,
                "mass": 0.5,
                "direction": [0, 0, -1],
                "dof": [{"name": "c", "group": "left_arm", **dof}],
            },
            {
                "name": "leg",
                "parent": "torso",
                "attach": "start",
                "length": 0.9,
                "mass": 9.0,
                "direction": [0, 0, -1],
                "dof": [{"name": "d", "group": "left_leg", **dof}],
            },
            {
                "name": "spur",
                "parent": "fore",
                "attach": "start",
                "offset": [0.05, 0, 0],
                "length": 0.1,
                "mass": 0.1,
                "direction": [1, 0, 0],
                "dof": [{"name": "e", "group": "left_arm", **dof}],
            },
        ]
    }
    from pathlib import Path

    body = parse_body(table, Path("hand-made.toml"))
    groups = dict(zip(body.vertex_names, vertex_groups(body), strict=True))
    assert groups["upper.start"] == "torso"
    assert groups["upper.end"] == "elbows" and groups["fore.end"] == "elbows"
    assert groups["palm.end"] == "hands" and groups["spur.end"] == "hands"
    assert groups["spur.start"] == "elbows"  # hangs off the forearm's start
    assert groups["leg.end"] == "feet"  # a one-bone leg ends in a foot


def test_gait_of_a_hand_made_trajectory():
    body = load_body("stickle")
    names = list(body.vertex_names)
    frames = 10
    contacts = np.zeros((frames + 1, body.n_vertices), dtype=bool)
    contacts[0, names.index("head.end")] = True  # t = 0 is not counted
    contacts[1:4, names.index("left_upper_leg.end")] = True  # knees 3 of 10
    contacts[2:6, names.index("right_upper_leg.end")] = True  # knees 1..5: 5
    contacts[1:, names.index("left_lower_leg.end")] = True  # feet every frame
    contacts[7, names.index("right_lower_arm.end")] = True  # hands 1 frame
    contacts[7:9, names.index("left_upper_arm.end")] = True  # elbows 2 frames
    contacts[9, names.index("torso.start")] = True
    vertices = np.zeros((frames + 1, body.n_vertices, 3))
    steps = np.array([0.1] * 9 + [1.0])
    vertices[1:, 0, 0] = np.cumsum(steps)
    vertices[:, 0, 2] = 0.5  # height constant: only x moves
    shares = trajectory_shares(contacts, body)
    g = gait_of(vertices, shares, fitness=2.0, fps=60).values
    assert list(g) == list(GAIT_STATS)
    assert g["contact.knees"] == pytest.approx(0.5)
    assert g["contact.feet"] == 1.0 and g["contact.head"] == 0.0
    assert g["contact.hands"] == pytest.approx(0.1)
    assert g["contact.elbows"] == pytest.approx(0.2)
    assert g["contact.arms"] == pytest.approx(0.2)  # frame 7 has both
    assert g["contact.legs"] == 1.0 and g["contact.torso"] == pytest.approx(0.1)
    assert g["pelvis_step_median"] == pytest.approx(0.1)
    assert g["pelvis_step_p95"] == pytest.approx(0.1 + 0.55 * 0.9)  # linear
    assert g["pelvis_step_max"] == pytest.approx(1.0)
    assert g["mean_speed"] == pytest.approx(2.0 / (10 / 60))


def test_progress_statistics_of_a_run():
    s = progress_stats(np.array([1.0, 3.0, 2.0, 5.0, 4.0]))
    assert s == {
        "gen0_best": 1.0,
        "last_best": 4.0,
        "best_so_far": 5.0,
        "half_gen": 1.0,  # best so far 1, 3, 3, 5, 5: 3 >= 2.5
        "early_gain": 1.0,
    }  # (5 - 1) / 4: a run shorter than 10
    assert np.isnan(progress_stats(np.array([-2.0, -1.0]))["half_gen"])
    assert np.isnan(progress_stats(np.array([2.0]))["early_gain"])
    long = progress_stats(np.array([1.0, 0.0] + [2.0] * 9 + [6.0, 9.0]))
    assert long["early_gain"] == pytest.approx(0.1)  # generation 10 reads 2


def test_band_is_the_t_interval_of_each_generation():
    curves = [np.array([1.0, 2.0, 4.0]), np.array([2.0, 3.0]), np.array([3.0, 7.0])]
    mean, low, high = band(curves)
    assert mean.tolist() == [2.0, 4.0, 4.0]
    half = stats.t.ppf(0.975, 2) * 1.0 / np.sqrt(3)  # generation 0: sd 1, n 3
    assert high[0] - mean[0] == pytest.approx(half)
    assert low[2] == high[2] == 4.0  # one curve reaches generation 2


def test_the_summary_draws_the_intervals_it_is_given_and_skips_empty_cells():
    axes = (("controller.ns", (2, 3)), ("world", ("rotating", "locked")))
    given = {
        (2, "rotating"): Interval(3, 10.0, 8.0, 13.0),
        (3, "rotating"): Interval(1, 20.0, None, None),
        (2, "locked"): Interval(0, float("nan"), None, None),
        (3, "locked"): Interval(2, 5.0, 4.0, 6.0),
    }
    cells = [
        ({"controller.ns": ns, "world": w}, {"last_best": i, "best_so_far": i})
        for (ns, w), i in given.items()
    ]
    fig = summary_figure(axes, cells)
    top = fig.axes[0]
    drawn = []
    for line in top.get_lines():
        x, y = line.get_data()
        if line.get_marker() == "o":
            drawn += [(round(float(a), 3), float(b)) for a, b in zip(x, y, strict=True)]
    # x: the world's slot, shifted per NS (2 left, 3 right); the empty cell
    # (NS 2 in the locked world) has no point
    assert sorted(drawn) == [(-0.2, 10.0), (0.2, 20.0), (1.2, 5.0)]
    bars = [c for c in top.collections if c.get_segments()]
    spans = sorted(
        (round(float(seg[0][1]), 3), round(float(seg[1][1]), 3))
        for c in bars
        for seg in c.get_segments()
    )
    assert spans == [(4.0, 6.0), (8.0, 13.0), (20.0, 20.0)]


def test_facets_one_panel_per_cell_one_line_per_ns():
    axes = (
        ("controller.ns", (2, 3, 15)),
        ("world", ("rotating", "locked")),
        ("body", ("a", "b")),
    )
    rng = np.random.default_rng(0)
    curves = [
        ({"controller.ns": n, "world": w, "body": b}, rng.normal(0, 1, 5))
        for n in (2, 3, 15)
        for w in ("rotating", "locked")
        for b in ("a", "b")
        for _ in range(3)
    ]
    fig = facet_figure(axes, curves, "best")
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in panels] == [
        "rotating, a",
        "rotating, b",
        "locked, a",
        "locked, b",
    ]
    assert all(len(ax.get_lines()) == 3 for ax in panels)
    [legend] = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["NS = 2", "NS = 3", "NS = 15"]
    mine = [
        c
        for cell, c in curves
        if cell == {"controller.ns": 3, "world": "locked", "body": "b"}
    ]
    assert np.allclose(panels[3].get_lines()[1].get_ydata(), np.mean(mine, axis=0))


# -- the report on a tiny sweep -------------------------------------------------


@pytest.fixture(scope="module")
def sweep_db(tmp_path_factory):
    """NS 2 and 3 x two short worlds x 3 seeds (numpy engine, 15 frames)."""
    folder = tmp_path_factory.mktemp("report")
    worlds = []
    for name, rotation in (("rot", "true"), ("locked", "false")):
        path = folder / f"{name}.toml"
        path.write_text(WORLD.format(rotation=rotation))
        worlds.append(str(path))
    exp = folder / "exp.toml"
    exp.write_text(
        f"world = '{worlds[0]}'\nengine = 'numpy'\ngenerations = 3\n"
        "[ga]\ninitial_population = 8\ntop_k = 2\n"
    )
    sweep = folder / "tiny.toml"
    sweep.write_text(
        f"base = '{exp}'\nseeds = 3\n[axes]\n"
        f"'controller.ns' = [2, 3]\nworld = {worlds!r}\n"
    )
    claims = folder / "claims.toml"
    claims.write_text(
        '[[claim]]\nname = "learning"\nstatistic = "best_so_far"\n'
        'baseline = "gen0_best"\ntest = "paired-t"\ndirection = "greater"\n'
        'each = ["controller.ns", "world"]\n'
        '[[claim]]\nname = "feet"\nstatistic = "contact.feet"\ntest = "binomial"\n'
        f'at_least = 0.5\nshare = 0.5\ndirection = "greater"\n'
        f"where = {{ world = '{worlds[1]}' }}\n"
        '[[claim]]\nname = "legs"\nstatistic = "last_best"\ntest = "tost"\n'
        'margin = 1.0\na = { body = "asym-leg" }\nb = { body = "long-legs" }\n'
    )
    db = folder / "tiny.db"
    run_sweep(load_sweep(sweep), db, console=Console(file=io.StringIO()))
    return {"db": db, "claims": claims, "folder": folder}


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_damaged_generation_is_one_line_in_the_report_and_the_live_page(
    sweep_db, tmp_path, capsys
):
    """The sweep report and the live page's data read a generation row
    through the one check: the file, the run, the generation and the value."""
    from stickles.report.serve import Dashboard

    db = tmp_path / "damaged.db"
    db.write_bytes(sweep_db["db"].read_bytes())
    with sqlite3.connect(db) as c:
        (bad,) = c.execute("SELECT run_id FROM runs ORDER BY rowid").fetchone()
        c.execute(
            "UPDATE generations SET worst = 'x' WHERE run_id = ? AND gen = 1", (bad,)
        )
    needles = (str(db), f"run {bad!r}, generation 1", "its worst is 'x'")
    code, _, err = run_cli(capsys, "sweep", "report", db, "--out", tmp_path / "r")
    one_error(code, err, *needles)
    error = Dashboard(db).data()["error"]
    assert all(n in error for n in needles), error


def test_the_report_writes_page_tables_and_caches_the_gait(sweep_db, capsys):
    db, out = sweep_db["db"], sweep_db["folder"] / "out"
    code, text, err = run_cli(
        capsys,
        "sweep",
        "report",
        str(db),
        "--out",
        str(out),
        "--claims",
        str(sweep_db["claims"]),
    )
    assert code in (0, None), err
    assert "re-simulating the final best of 12 runs" in text
    assert "warning" not in text  # every re-simulation gives the stored score
    assert "last generation's best" in text and "best so far" in text
    for name in (
        "index.html",
        "figure7-best.png",
        "figure7-best-so-far.png",
        "summary.png",
        "cells.csv",
        "runs.csv",
        "generations.csv",
        "claims.csv",
    ):
        assert (out / name).is_file(), name
    runs = read_csv(out / "runs.csv")
    assert len(runs) == 12
    for r in runs:
        assert float(r["resimulated_fitness"]) == float(r["last_best"])
        assert float(r["best_so_far"]) >= float(r["last_best"])
        assert 0 <= float(r["contact.feet"]) <= 1
    with open_store(db) as s:
        gens = {r.run_id: s.generations(r.run_id) for r in s.runs()}
    assert {r["run_id"] for r in runs} == set(gens)
    for r in runs:
        assert float(r["last_best"]) == gens[r["run_id"]][-1].best
        assert float(r["gen0_best"]) == gens[r["run_id"]][0].best
    generations = read_csv(out / "generations.csv")
    assert len(generations) == 12 * 3
    for g in generations:  # every generation's scores as stored
        stored = gens[g["run_id"]][int(g["gen"])]
        assert [float(g[k]) for k in ("best", "mean", "median", "worst")] == [
            stored.best,
            stored.mean,
            stored.median,
            stored.worst,
        ]
        assert float(g["best_so_far"]) == max(
            x.best for x in gens[g["run_id"]][: int(g["gen"]) + 1]
        )
    cells = read_csv(out / "cells.csv")
    assert len(cells) == 4
    for c in cells:  # each cell's means over its runs' rows
        mine = [
            r
            for r in runs
            if (r["controller.ns"], r["world"]) == (c["controller.ns"], c["world"])
        ]
        assert int(c["seeds"]) == len(mine) == 3
        for stat in (
            "last_best",
            "best_so_far",
            "contact.knees",
            "contact.arms",
            "pelvis_step_p95",
            "mean_speed",
        ):
            values = [float(r[stat]) for r in mine]
            assert float(c[f"{stat}_mean"]) == pytest.approx(np.mean(values))
        assert float(c["pelvis_step_max_max"]) == max(
            float(r["pelvis_step_max"]) for r in mine
        )
    claims = {
        r["claim"]: r for r in read_csv(out / "claims.csv") if r["block"] == "all"
    }
    assert claims["legs"]["verdict"] == "not in this sweep"
    # the two testable claims rebuilt from runs.csv with scipy.stats
    diffs = {}
    for r in runs:
        cell = (r["controller.ns"], r["world"])
        diffs.setdefault(cell, []).append(
            float(r["best_so_far"]) - float(r["gen0_best"])
        )
    learning = [
        stats.ttest_1samp(d, 0, alternative=alt).pvalue
        for alt in ("greater", "less")
        for d in diffs.values()
    ]
    feet = [
        float(r["contact.feet"])
        for r in runs
        if r["world"] == str(sweep_db["folder"] / "locked.toml")
    ]
    hits = sum(f >= 0.5 for f in feet)
    p_feet = [
        stats.binomtest(hits, len(feet), 0.5, alternative=alt).pvalue
        for alt in ("greater", "less")
    ]
    p_learning = [max(learning[:4]), min(1.0, 4 * min(learning[4:]))]
    for name, (p_for, p_against) in (("learning", p_learning), ("feet", p_feet)):
        assert float(claims[name]["p"]) == pytest.approx(p_for, rel=1e-9)
        assert float(claims[name]["p_against"]) == pytest.approx(p_against, rel=1e-9)
    for kind in ("p", "p_against"):  # Holm over a family of two
        low, high = sorted((float(claims[n][kind]), n) for n in ("learning", "feet"))
        assert float(claims[low[1]][f"{kind}_holm"]) == pytest.approx(
            min(1.0, 2 * low[0])
        )
        assert float(claims[high[1]][f"{kind}_holm"]) == pytest.approx(
            min(1.0, max(2 * low[0], high[0]))
        )
    for c in (claims["learning"], claims["feet"]):
        expected = (
            "reproduced"
            if float(c["p_holm"]) < 0.05
            else "refuted"
            if float(c["p_against_holm"]) < 0.05
            else "inconclusive"
        )
        assert c["verdict"] == expected
    blocks = [r for r in read_csv(out / "claims.csv") if r["claim"] == "learning"]
    assert len(blocks) == 1 + 4  # the claim and its four cells
    html = (out / "index.html").read_text()
    assert html.count("data:image/png;base64,") == 3
    assert "http://" not in html and "https://" not in html
    before = db.read_bytes()
    code, text, _ = run_cli(capsys, "sweep", "report", str(db), "--out", str(out))
    assert code in (0, None) and db.read_bytes() == before  # read, never written


def test_plot_of_a_sweep_is_faceted(sweep_db, capsys, tmp_path):
    png = tmp_path / "facets.png"
    code, out, err = run_cli(capsys, "plot", str(sweep_db["db"]), "--out", str(png))
    assert code in (0, None), err
    assert "12 runs as 4 lines" in out
    with Image.open(png) as im:
        assert im.size[0] > im.size[1]  # two panels side by side


def test_without_pyarrow_the_report_and_export_give_the_same_hint(
    sweep_db, capsys, tmp_path, monkeypatch
):
    """Both name the one install command (INSTALL_ANALYSIS): the report
    writes CSV only and says how to get Parquet; export refuses a .parquet."""
    monkeypatch.setattr(export, "pyarrow_module", lambda: None)
    db = str(sweep_db["db"])
    code, out, err = run_cli(capsys, "sweep", "report", db, "--out", tmp_path / "r")
    assert code in (0, None), err
    assert f"wrote CSV only ({INSTALL_ANALYSIS} for Parquet)" in out
    assert INSTALL_ANALYSIS == "pip install 'stickles[analysis]'"
    assert not list((tmp_path / "r").glob("*.parquet"))
    code, _, err = run_cli(
        capsys, "export", db, "--table", "runs", "--out", tmp_path / "r.parquet"
    )
    one_error(code, err, f"writing Parquet needs pyarrow: {INSTALL_ANALYSIS}")
    page = (tmp_path / "r" / "index.html").read_text()
    assert "Best by stickle evaluations" not in page  # no budget: no section


def test_the_report_page_in_a_browser(sweep_db, browser, tmp_path, capsys):
    out = tmp_path / "page"
    code, _, err = run_cli(
        capsys,
        "sweep",
        "report",
        str(sweep_db["db"]),
        "--out",
        str(out),
        "--claims",
        str(sweep_db["claims"]),
    )
    assert code in (0, None), err
    page = browser.open((out / "index.html").resolve().as_uri(), (1280, 900))
    assert page.errors == []
    fetched = {u for u in page.requests if not u.startswith("data:image/png")}
    assert fetched == {(out / "index.html").resolve().as_uri()}
    sizes = page.evaluate(
        "Array.from(document.images).map(i => [i.complete, i.naturalWidth])"
    )
    assert len(sizes) == 3 and all(done and width > 300 for done, width in sizes)
    text = page.evaluate("document.body.innerText")
    for needle in (
        "Sweep tiny",
        "Claims (claims.toml)",
        "not in this sweep",
        "last generation's best",
        "best so far",
        "Figure 7 by cell",
        "Gait of each cell's final bests",
    ):
        assert needle in text, needle
    shot = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))
    assert shot.std() > 10  # not blank
    page.evaluate("document.images[0].scrollIntoView()")
    figure = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))
    assert (figure.min(axis=2) < 100).sum() > 1000  # a figure's ink on screen


def test_where_restricts_the_report_to_one_value_of_an_axis():
    from stickles.errors import StickleError
    from stickles.report.sweep import parse_where, restrict
    from stickles.results.records import RunInfo, StoredRun
    from stickles.sweep.spec import SweepSpec
    from stickles.sweep.store import SweepRecord

    spec = SweepSpec(
        name="s",
        axes=(("world.max_joint_speed", (0, 4.0)), ("world", ("rotating", "red"))),
    )
    record = SweepRecord("s-1", "s", spec, "now")

    def info(run_id: str) -> RunInfo:
        return RunInfo(run_id, "s-1", run_id, "{}", 0, "done", "", "", "", "", "", 0, 0)

    runs = [
        StoredRun(info(f"r{i}"), {"world.max_joint_speed": sp, "world": w}, None)
        for i, (sp, w) in enumerate(
            [(0, "rotating"), (0, "red"), (4.0, "rotating"), (4.0, "red")]
        )
    ]
    where = parse_where(["world.max_joint_speed=4", "world = rotating"])
    assert where == {"world.max_joint_speed": 4, "world": "rotating"}
    sub, kept = restrict(record, runs, where)
    assert [r.run_id for r in kept] == ["r2"]
    assert dict(sub.spec.axes) == {
        "world.max_joint_speed": (4.0,),
        "world": ("rotating",),
    }
    for bad, message in (
        (["speed=4"], "not an axis of sweep 's'"),
        (["world=blue"], "the axis holds 'rotating', 'red'"),
        (["world"], "--where takes KEY=VALUE"),
    ):
        with pytest.raises(StickleError, match=message):
            restrict(record, runs, parse_where(bad))


def test_the_command_line_reports_one_axis_value_on_the_shipped_claims(
    sweep_db, capsys, tmp_path
):
    """`sweep report --where controller.ns=3 --claims paper`: only NS 3's runs
    and cells, and every claim of configs/claims/paper.toml, those naming a
    body or world this sweep lacks not in it."""
    import tomllib

    from stickles.resources import configs_dir

    out = tmp_path / "ns3"
    code, text, err = run_cli(
        capsys,
        "sweep",
        "report",
        str(sweep_db["db"]),
        "--out",
        str(out),
        "--claims",
        "paper",
        "--where",
        "controller.ns=3",
    )
    assert code in (0, None), err
    assert "re-simulating the final best of 6 runs" in text
    runs = read_csv(out / "runs.csv")
    assert len(runs) == 6 and {r["controller.ns"] for r in runs} == {"3"}
    cells = read_csv(out / "cells.csv")
    assert sorted(c["world"] for c in cells) == sorted(
        str(sweep_db["folder"] / f"{w}.toml") for w in ("rot", "locked")
    )
    with open_store(sweep_db["db"]) as s:
        ns3 = {
            r.run_id
            for r in s.runs()
            if json.loads(r.config)["experiment"]["controller"]["ns"] == 3
        }
    assert {r["run_id"] for r in runs} == ns3
    paper = tomllib.loads((configs_dir() / "claims" / "paper.toml").read_text())
    rows = {r["claim"]: r for r in read_csv(out / "claims.csv") if r["block"] == "all"}
    assert list(rows) == [c["name"] for c in paper["claim"]]
    for c in paper["claim"]:  # the sweep has NS 3 only, the stickle, no world name
        groups = [c.get("where", {}), c.get("a", {}), c.get("b", {})]
        if any(
            k in ("body", "world") or v in (2, 15) for g in groups for k, v in g.items()
        ):
            assert rows[c["name"]]["verdict"] == "not in this sweep", c["name"]
    assert rows["learning"]["verdict"] != "not in this sweep"
    assert int(rows["learning"]["a_n"]) == 3  # one block: NS 3, one world


def test_run_statistics_take_the_engines_shares_with_the_same_values(sweep_db):
    """The report's contact shares, counted by the engine, are the numbers the
    recorded trajectory of each run's final best gives, bit for bit."""
    with open_store(sweep_db["db"]) as store:
        runs = done_runs(store, one_sweep(store, None).sweep_id)
        stats = {s.run_id: s for s in run_stats(store, runs)}
        for r in runs:
            info = store.run(r.run_id)
            setup = Setup.from_json(info.config, "run")
            genome, _, _ = store.best_genome(r.run_id, r.generations - 1)
            ev = evaluate(
                genome[None],
                setup.body,
                setup.world,
                info.engine,
                info.precision,
                record=(0,),
            )
            want = gait_of(
                ev.vertices[0],
                trajectory_shares(ev.contacts[0], setup.body),
                float(ev.fitness[0]),
                setup.world.fps,
            ).values
            got = stats[r.run_id].values
            assert {k: got[k] for k in want} == want
