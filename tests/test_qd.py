"""Quality-diversity search: the [qd] options, pyribs's state as plain data,
the archive in the results file (by evolve and by a sweep), the gait
families, `show` and `replay --elite` of an archive."""

import dataclasses
import json
import sqlite3

import numpy as np
import pytest
from helpers import quiet, run_cli
from test_strategies import fake_shares, scores, setup_of

from stickles.config import Setup
from stickles.engines.base import Evaluation
from stickles.errors import StickleError
from stickles.evolve import Run, evolve
from stickles.limbs import GROUPS
from stickles.measures import atlas
from stickles.replay.elites import choose
from stickles.results.elites import Elites
from stickles.results.schema import SCHEMA_VERSION
from stickles.results.store import Store, open_store
from stickles.strategies.options import QD
from stickles.strategies.qd import qd_score
from stickles.strategies.registry import QD_STRATEGIES, make_strategy
from stickles.strategies.ribsstate import from_plain, to_plain
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import parse_sweep


def test_the_qd_strategies_are_the_ones_told_the_shares():
    assert QD_STRATEGIES == ("map-elites", "cma-me")


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[qd]\nbins = 3\n", "[qd]: unknown key 'bins' (known: batch_size, emitters,"),
        ("[qd]\nx = 'elbow'\n", "key 'x' must be one of hands, elbows, knees, feet,"),
        ("[qd]\ny = 'knees'\n", "key 'y' must differ from x ('knees')"),
        ("[qd]\nx_bins = 0\n", "key 'x_bins' must be in 1 .. 1000, got 0"),
        ("[qd]\ny_min = 1.0\n", "key 'y_max' must be finite and > y_min (1.0)"),
        ("[qd]\nsigma = 0\n", "key 'sigma' must be a finite number > 0, got 0.0"),
    ],
)
def test_bad_qd_options_are_one_line(tmp_path, capsys, text, needle):
    (tmp_path / "exp.toml").write_text("strategy = 'cma-me'\n" + text)
    out = tmp_path / "run"
    code, _, err = run_cli(
        capsys,
        "evolve",
        "--engine",
        "numpy",
        "--config",
        str(tmp_path / "exp.toml"),
        "--out",
        str(out),
    )
    [line] = err.strip().splitlines()
    assert code == 2 and line.startswith("error: ") and needle in line, line
    assert not out.exists()


def test_the_grid_places_a_share_where_pyribs_does():
    from ribs.archives import GridArchive

    qd = QD(x_bins=50, x_max=0.5)
    archive = GridArchive(solution_dim=1, dims=(50, 20), ranges=[(0, 0.5), (0, 1)])
    shares = np.array([k / 900 for k in range(901)])
    pts = np.stack([shares, shares[::-1]], axis=1)
    cells = archive.index_of(pts)
    ix, iy = qd.grid_index(cells)
    assert ix.tolist() == [qd.bin_of("x", v) for v in shares]
    assert iy.tolist() == [qd.bin_of("y", v) for v in shares[::-1]]
    assert qd.bin_of("x", 45 / 900) == 5 and qd.bin_of("x", 44 / 900) == 4


def _told(strategy, n: int, seed: int = 2):
    state = strategy.init(seed)
    for _ in range(n):
        g = strategy.ask(state)
        state = strategy.tell(state, Evaluation(scores(g) + 3.0, shares=fake_shares(g)))
    return state


@pytest.mark.parametrize("name", QD_STRATEGIES)
def test_the_schedulers_state_comes_back_exactly_from_json(name):
    strategy = make_strategy(setup_of(name))
    state = _told(strategy, 4)
    data = json.loads(json.dumps(to_plain(state.scheduler)))
    fresh = strategy._scheduler(state.seeds, np.zeros((4, strategy.dim)))
    assert to_plain(fresh) != data
    from_plain(fresh, data)
    assert to_plain(fresh) == data
    # the archive's arrays are filled in place: the emitters still share it
    assert all(e.archive is fresh.archive for e in fresh.emitters)


@pytest.mark.parametrize(
    "damage, needle",
    [
        (lambda d: d.pop("._archive._epsilon"), "lacks ._archive._epsilon"),
        (lambda d: d.update({"._nothing": 1}), "holds ._nothing, which pyribs lacks"),
        (lambda d: d["._archive._epsilon"].update(dtype="<U4"), "not a stored array"),
        (lambda d: d["._archive._epsilon"].update(b64="AAAA"), "has 3 bytes"),
        (lambda d: d["._archive._rng"].update(t="pickle"), "kind 'pickle'"),
        (lambda d: d["._archive._rng"].update(state={"x": 1}), "not a generator"),
    ],
)
def test_a_damaged_scheduler_state_is_one_error(damage, needle):
    strategy = make_strategy(setup_of("cma-me"))
    state = _told(strategy, 2)
    cp = strategy.checkpoint(state)
    rng = json.loads(json.dumps(cp.strategy_state))
    damage(rng["scheduler"])
    with pytest.raises(StickleError, match="ribs 0.12") as e:
        strategy.restore(dataclasses.replace(cp, strategy_state=rng))
    assert needle in str(e.value)


def test_a_population_not_from_the_checkpoints_samples_is_refused():
    strategy = make_strategy(setup_of("map-elites"))
    cp = strategy.checkpoint(_told(strategy, 2))
    bad = dataclasses.replace(cp, population=cp.population + 0.5)
    with pytest.raises(StickleError, match="do not give its stored population"):
        strategy.restore(bad)


def test_shares_are_checked():
    strategy = make_strategy(setup_of("map-elites"))
    state = strategy.init(0)
    f = np.zeros(8)
    with pytest.raises(StickleError, match="needs each stickle's shares"):
        strategy.tell(state, Evaluation(f))
    with pytest.raises(StickleError, match=r"shares must have shape \(8, 8\)"):
        strategy.tell(state, Evaluation(f, shares=np.zeros((8, 3))))
    with pytest.raises(StickleError, match=r"in \[0, 1\]"):
        strategy.tell(state, Evaluation(f, shares=np.full((8, 8), 1.5)))


def test_every_elite_is_the_furthest_stickle_of_its_cell_and_the_qd_score_sums_them():
    setup = setup_of("map-elites", generations=6)
    strategy = make_strategy(setup)
    state = strategy.init(4)
    seen: dict[int, float] = {}
    qd = setup.experiment.qd
    for gen in range(6):
        g = strategy.ask(state)
        f, sh = scores(g) + 3.0 * (gen % 2), fake_shares(g)
        for fi, si in zip(f, sh, strict=True):
            c = qd.bin_of("x", si[GROUPS.index(qd.x)]) * qd.y_bins + qd.bin_of(
                "y", si[GROUPS.index(qd.y)]
            )
            seen[c] = max(seen.get(c, -np.inf), fi)
        state = strategy.tell(state, Evaluation(f, shares=sh))
        step = strategy.archive_step(state)
        e = strategy.elites(state)
        assert sorted(seen) == e.cells.tolist() and step.cells == len(seen)
        assert e.distances.tolist() == [seen[c] for c in e.cells]
        assert step.qd_score == sum(max(v, 0) for v in seen.values())
        assert (step.found.gens == gen).all() and set(step.found.cells) <= set(seen)
    assert qd_score(np.array([-1.0, 2.0, 0.5])) == 2.5


def _stored(folder):
    with open_store(folder) as store:
        info = store.run()
        setup = Setup.from_json(info.config)
        return (
            setup,
            atlas.run_archive(store, info.run_id, setup),
            store.archive_stats(info.run_id),
        )


@pytest.mark.parametrize("name", QD_STRATEGIES)
def test_the_stored_archive_is_the_strategys(tmp_path, name):
    setup = setup_of(name, generations=5)
    folder = evolve(setup, tmp_path / "run", quiet())
    _, stored, (gens, cells, score) = _stored(folder)
    with Store(folder / "run.db") as store:
        run = Run.open(store)
    final = run.stepper.strategy.elites(run.stepper.state)
    for a, b in zip(
        dataclasses.astuple(stored), dataclasses.astuple(final), strict=True
    ):
        assert a.tobytes() == b.tobytes()
    assert gens.tolist() == list(range(5)) and cells[-1] == len(final)
    assert score[-1] == qd_score(final.distances)
    assert (np.diff(cells) >= 0).all() and (np.diff(score) >= 0).all()
    # the engine's shares: every elite's shares are counts of its frames
    frames = setup.world.frames
    assert np.array_equal(stored.shares * frames, np.round(stored.shares * frames))


@pytest.fixture(scope="module")
def qd_sweep(tmp_path_factory):
    """A small sweep of both QD strategies and the paper's GA, 2 seeds."""
    table = {
        "base": {"engine": "numpy", "controller": {"ns": 2}, "qd": {"batch_size": 2}},
        "axes": {"strategy": ["map-elites", "cma-me", "paper"]},
        "seeds": [3, 4],
        "generations": 3,
        "frames": 12,
    }
    db = tmp_path_factory.mktemp("qd") / "qd.db"
    run_sweep(parse_sweep(table, "test", "qd"), db, console=quiet())
    return db


def test_a_sweeps_qd_runs_store_the_archives_a_lone_run_stores(qd_sweep, tmp_path):
    with open_store(qd_sweep) as store:
        runs = {
            Setup.from_json(r.config).experiment.strategy: r
            for r in store.runs()
            if r.seed == 3
        }
        swept = {
            n: (
                atlas.run_archive(store, r.run_id, Setup.from_json(r.config)),
                store.archive_stats(r.run_id),
            )
            for n, r in runs.items()
        }
    assert len(swept["paper"][0]) == 0 and len(swept["paper"][1][0]) == 0
    for name in QD_STRATEGIES:
        setup = Setup.from_json(runs[name].config)
        folder = evolve(setup, tmp_path / name, quiet())
        _, alone, stats = _stored(folder)
        archive, sweep_stats = swept[name]
        assert len(alone) > 0
        for a, b in zip(
            dataclasses.astuple(archive), dataclasses.astuple(alone), strict=True
        ):
            assert a.tobytes() == b.tobytes()
        for a, b in zip(sweep_stats, stats, strict=True):
            assert a.tobytes() == b.tobytes()


def _elites(cells, distances, shares) -> Elites:
    k = len(cells)
    return Elites(
        np.array(cells, np.int64),
        np.zeros(k, np.int64),
        np.array(distances, float),
        np.array(shares, float),
        np.zeros((k, 1, 1, 2)),
    )


def _shares(**touch) -> list[float]:
    return [touch.get(g, 0.0) for g in GROUPS]


def test_the_gait_families_follow_their_definitions():
    e = _elites(
        range(6),
        [1, 2, 3, 4, 5, 6],
        [
            _shares(knees=0.05, legs=0.05, feet=0.5),  # knee crawl
            _shares(knees=0.049, feet=0.9, legs=0.9),  # feet only
            _shares(hands=0.3, arms=0.3, torso=0.2),  # arm crawl
            _shares(hands=0.3, arms=0.3),  # wheelbarrow
            _shares(head=0.1, hands=0.1, arms=0.1, torso=0.5),  # head pull, arm
            _shares(elbows=0.2, arms=0.2, feet=0.1, legs=0.1),  # none
        ],
    )
    masks = atlas.family_masks(e.shares)
    assert {k: np.flatnonzero(v).tolist() for k, v in masks.items()} == {
        "knee crawl": [0],
        "arm crawl": [2, 4],
        "wheelbarrow": [3],
        "head pull": [4],
        "feet only": [1],
    }
    bests = atlas.family_bests(e)
    assert bests["arm crawl"] == atlas.FamilyBest(5.0, 4, 2)


def test_merged_archives_keep_each_cells_furthest_elite():
    a = _elites([1, 5], [1.0, 7.0], [_shares()] * 2)
    b = _elites([1, 3, 5], [2.0, 3.0, 7.0], [_shares(head=1)] * 3)
    m = atlas.merged([a, b])
    assert m.cells.tolist() == [1, 3, 5] and m.distances.tolist() == [2.0, 3.0, 7.0]
    assert m.shares[2, GROUPS.index("head")] == 0  # a tie: the first run's
    qd = QD(x_bins=2, y_bins=3)
    g = atlas.grid(m, qd)
    assert g.shape == (2, 3) and g[0, 1] == 2.0 and g[1, 2] == 7.0
    assert np.isnan(g).sum() == 3


def test_an_elite_is_chosen_by_nearest_cell_row_or_index():
    qd = QD(x_bins=4, y_bins=4)  # knees x arms, cells of 0.25
    e = _elites([0, 5, 6, 13], [1, 2, 3, 4], [_shares()] * 4)
    # cell 5 = (1, 1), centre (0.375, 0.375); 6 = (1, 2); 13 = (3, 1)
    assert choose("knees=0.3,arms=0.3", e, qd) == [1]
    assert choose("knees=0.9,arms=0.1", e, qd) == [3]
    assert choose("knees=0,arms=0", e, qd) == [0]
    assert choose("arms=0.3", e, qd) == [1, 3]  # the row iy = 1, along knees
    assert choose("knees=0.4", e, qd) == [1, 2]
    assert choose("13", e, qd) == [3]
    for spec, needle in (
        ("7", "cell 7 of the run's archive is empty"),
        ("feet=0.2", "DESCRIPTOR=SHARE pairs"),
        ("knees=x", "'x' is not a number"),
        ("arms=0.9", "that row of the archive is empty"),
    ):
        with pytest.raises(StickleError, match=needle):
            choose(spec, e, qd)


def test_show_and_replay_of_an_archive(tmp_path, capsys):
    folder = evolve(setup_of("cma-me", generations=3), tmp_path / "run", quiet())
    code, out, err = run_cli(
        capsys, "show", str(folder), "--heatmap", str(tmp_path / "map.png")
    )
    assert code == 0, err
    flat = " ".join(out.split())
    assert "archive:" in flat and "of 400 cells" in flat and "knee crawl:" in flat
    assert (tmp_path / "map.png").read_bytes()[:4] == b"\x89PNG"
    code, out, err = run_cli(
        capsys,
        "replay",
        str(folder),
        "--elite",
        "knees=0.5,arms=0.5",
        "--elite",
        "arms=0",
        "--out",
        str(tmp_path / "elites.html"),
    )
    assert code == 0 and "warning" not in out + err, err
    assert (tmp_path / "elites.html").stat().st_size > 1000
    paper = evolve(setup_of("paper", generations=1), tmp_path / "paper", quiet())
    for args in (
        ["show", str(paper), "--heatmap", str(tmp_path / "p.png")],
        ["replay", str(paper), "--elite", "1"],
    ):
        code, _, err = run_cli(capsys, *args)
        [line] = err.strip().splitlines()
        assert code == 2 and "a paper run, which keeps no archive" in line


def test_an_older_file_gets_the_archive_tables(tmp_path):
    folder = evolve(setup_of("paper", generations=1), tmp_path / "run", quiet())
    db = folder / "run.db"
    with sqlite3.connect(db) as c:
        c.execute("DROP TABLE elites")
        c.execute("DROP TABLE archive_stats")
        c.execute("PRAGMA user_version = 3")
    with open_store(db) as store:  # read-only: empty temporary tables
        assert store.archive_stats(store.run().run_id)[0].size == 0
    with sqlite3.connect(db) as c:
        assert c.execute("PRAGMA user_version").fetchone()[0] == 3
    with Store(db) as store:
        assert store.db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        assert store.archive_stats(store.run().run_id)[0].size == 0


def test_the_report_and_the_dashboard_show_the_archives(qd_sweep, tmp_path, capsys):
    import http.client
    import threading

    from stickles.report.serve import make_server

    code, out, err = run_cli(
        capsys, "sweep", "report", str(qd_sweep), "--out", str(tmp_path / "report")
    )
    assert code == 0, err
    flat = " ".join(out.split())
    assert "archives: coverage" in flat and "cma-me - map-elites" in flat
    names = sorted(p.name for p in (tmp_path / "report").glob("*.png"))
    assert "qd-by-evaluations.png" in names
    assert sum(n.startswith("archive-strategy-") for n in names) == 2
    server = make_server(qd_sweep, port=0)
    threading.Thread(target=server.serve_forever, daemon=True).start()

    def ask(path):
        conn = http.client.HTTPConnection(
            "127.0.0.1", server.server_address[1], timeout=60
        )
        conn.request("GET", path)
        reply = conn.getresponse()
        return reply.status, reply.read()

    try:
        status, body = ask("/data.json")
        assert status == 200
        assert json.loads(body)["archives"] == [
            "strategy=map-elites",
            "strategy=cma-me",
        ]
        for path in ("/qd.png", "/archive/0.png", "/archive/1.png"):
            status, body = ask(path)
            assert status == 200 and body.startswith(b"\x89PNG"), path
        assert ask("/archive/2.png")[0] == 404
        assert ask("/archive/x.png")[0] == 404
    finally:
        server.shutdown()


def test_the_qd_table_of_the_strategies_page_is_the_defaults():
    import re
    import tomllib
    from pathlib import Path

    from stickles.tomlio import to_table

    page = (Path(__file__).parents[1] / "docs" / "strategies.md").read_text()
    [block] = [b for b in re.findall(r"```toml\n(.*?)```", page, re.S) if "[qd]" in b]
    stated = tomllib.loads(block)["qd"]
    defaults = to_table(QD())
    assert set(stated) == set(defaults)
    for key, value in stated.items():
        assert value == pytest.approx(defaults[key], abs=1e-4), key


def _archive_rows(db):
    with open_store(db) as store:
        return (
            store.db.execute(
                "SELECT r.name, e.cell, e.gen, e.distance, e.shares, e.genome"
                " FROM elites e JOIN runs r ON r.run_id = e.run_id"
                " ORDER BY r.name, e.cell"
            ).fetchall(),
            store.db.execute(
                "SELECT r.name, a.gen, a.cells, a.qd_score FROM archive_stats a"
                " JOIN runs r ON r.run_id = a.run_id ORDER BY r.name, a.gen"
            ).fetchall(),
            store.db.execute(
                "SELECT r.name, g.gen, g.best, g.mean, g.best_index FROM generations g"
                " JOIN runs r ON r.run_id = g.run_id ORDER BY r.name, g.gen"
            ).fetchall(),
            sorted(r.status for r in store.runs()),
        )


def test_a_qd_sweep_cut_mid_run_resumes_to_the_uninterrupted_bits(
    tmp_path, monkeypatch
):
    """Both QD strategies in one shard, written every generation, Ctrl-C at
    the third write: the next run continues both from their checkpoints to
    the archives of the sweep never stopped."""
    from stickles.sweep import driver, lockstep

    table = {
        "base": {"engine": "numpy", "controller": {"ns": 2}, "qd": {"batch_size": 2}},
        "axes": {"strategy": ["map-elites", "cma-me"]},
        "seeds": [5],
        "generations": 6,
        "frames": 12,
    }
    sweep = parse_sweep(table, "test", "cut")
    whole = tmp_path / "whole.db"
    run_sweep(sweep, whole, console=quiet())
    real, written = driver.write_slice, []

    def interrupting(*args):
        if len(written) == 2:
            raise KeyboardInterrupt
        written.append(real(*args))
        return written[-1]

    cut = tmp_path / "cut.db"
    monkeypatch.setattr(driver, "write_slice", interrupting)
    monkeypatch.setattr(lockstep, "WRITE_SHARE", 1.0)  # a write every generation
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, cut, console=quiet(), flush_seconds=0.0)
    rows = _archive_rows(cut)
    assert rows[3] == ["interrupted", "interrupted"]
    assert 0 < len(rows[2]) < 12
    monkeypatch.setattr(driver, "write_slice", real)
    run_sweep(sweep, cut, console=quiet())
    assert _archive_rows(cut) == _archive_rows(whole)
    assert _archive_rows(whole)[3] == ["done", "done"]
