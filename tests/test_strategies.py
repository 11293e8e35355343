"""Strategies: the interface's shapes and determinism, a known objective,
exact checkpoints, resume, budgets, mixed-strategy lockstep, bad options."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import quiet, run_cli

from stickles.config import Setup, load_experiment
from stickles.engines import default_precision
from stickles.engines.base import Evaluation, Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.evolve import evolve, resume
from stickles.limbs import GROUPS
from stickles.results.store import open_store
from stickles.strategies.budget import evaluations
from stickles.strategies.openai_es import centred_ranks
from stickles.strategies.options import GA
from stickles.strategies.registry import STRATEGIES, make_strategy
from stickles.sweep.lockstep import ShardSpec, fill_runs, run_shard
from stickles.sweep.spec import parse_sweep
from stickles.tomlio import to_table

SMALL = {  # 8 stickles a generation for every strategy (the paper's: 8, then 8)
    "ga.initial_population": 8,
    "ga.top_k": 2,
    "cma_es.population": 8,
    "openai_es.population": 8,
    "qd.batch_size": 2,
}
KNOWN = ", ".join(STRATEGIES)  # as errors list the registry's names


def setup_of(strategy: str, seed: int = 1, generations: int = 4, **more):
    setup = load_experiment(
        None,
        {
            "engine": "numpy",
            "strategy": strategy,
            "seed": seed,
            "generations": generations,
            "controller.ns": 2,
            **SMALL,
            **more,
        },
    )
    return dataclasses.replace(setup, world=setup.world.with_frames(12))


def scores(genomes: np.ndarray) -> np.ndarray:
    """A known objective (population,): amplitudes near 0.4, and phases near
    0.25 on the circle; the maximum, 0, at the target."""
    amp = np.sum((genomes[..., 0] - 0.4) ** 2, axis=(1, 2))
    phase = np.sum(1 - np.cos(2 * np.pi * (genomes[..., 1] - 0.25)), axis=(1, 2))
    return -(amp + 0.1 * phase)


def fake_shares(genomes: np.ndarray) -> np.ndarray:
    """Contact shares (population, len(GROUPS)) that follow the genes."""
    g = genomes.reshape(len(genomes), -1)
    return np.abs(np.sin(7 * g[:, : len(GROUPS)] + g[:, -1:]))


def told(strategy, state, fitness: np.ndarray):
    """`tell` of the fitness with contact shares of the genomes (which a
    quality-diversity strategy reads and the others leave)."""
    shares = fake_shares(strategy.ask(state))
    return strategy.tell(state, Evaluation(fitness, shares=shares))


def test_each_entry_holds_its_options_and_counts_its_generations():
    """An entry's `key` names the experiment's table of its `options`, and its
    `populations` are the stickles its strategy asks for: generation 0's,
    then every later one's."""
    for name, entry in STRATEGIES.items():
        setup = setup_of(name, **{"ga.initial_population": 12})
        assert isinstance(getattr(setup.experiment, entry.key), entry.options)
        first, later = entry.populations(getattr(setup.experiment, entry.key))
        strategy = make_strategy(setup)
        state = strategy.init(3)
        genomes = strategy.ask(state)
        assert len(genomes) == first, name
        assert len(strategy.ask(told(strategy, state, scores(genomes)))) == later
    assert STRATEGIES["paper"].populations(GA(12, top_k=2)) == (12, 8)


def test_each_entry_loads_the_strategy_it_names():
    for name, entry in STRATEGIES.items():
        cls = entry.load()
        assert cls.name == name
        assert getattr(cls, "descriptors", False) is entry.descriptors, name


def test_reading_commands_import_no_strategy_library():
    """`show`, `replay` and the rest import cma and pyribs only for a run
    that makes their strategy (seconds of imports otherwise)."""
    code = (
        "import sys, stickles.cli, stickles.report.show, stickles.evolve, "
        "stickles.replay, stickles.sweep.driver; "
        "print(sorted({'cma', 'ribs'} & set(sys.modules)))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == "[]"


def test_only_the_paper_ga_steps_as_a_flock_and_a_shard_groups_by_the_entry():
    """Runs of a strategy whose entry steps as a flock share one Flock (by
    flock_key); any other strategy's run is a flock of one, on its Stepper."""
    from stickles.sweep.lockstep import _flocks

    assert [n for n, e in STRATEGIES.items() if e.flock] == ["paper"]
    setups = [setup_of(n, seed=s) for s, n in enumerate(("paper", "cma-es"))]
    setups += [setup_of(n, seed=2 + s) for s, n in enumerate(("paper", "cma-me"))]
    ids = tuple(f"r{i}" for i in range(len(setups)))
    configs = tuple(s.to_json() for s in setups)
    flocks = _flocks(ShardSpec("groups", ids, configs, "numpy", "float64"))
    assert [f.run_ids for f in flocks] == [["r0", "r2"], ["r1"], ["r3"]]
    assert [f.stepper is None for f in flocks] == [True, False, False]
    assert [f.descriptors for f in flocks] == [False, False, True]


@pytest.mark.parametrize("name", list(STRATEGIES))
def test_the_stepper_stays_where_it_was_until_it_advances(name):
    """A step told twice is the same step (a failed commit tells it again);
    its statistics, checkpoint and archive step are the strategy's own."""
    from stickles.strategies.stepper import Stepper

    setup = setup_of(name)
    stepper = Stepper.start(setup)
    strategy = make_strategy(setup)
    state = strategy.init(setup.experiment.seed)
    assert stepper.descriptors is STRATEGIES[name].descriptors
    with pytest.raises(StickleError, match=r"tell\(\) needs a preceding ask\(\)"):
        stepper.tell(Evaluation(np.zeros(8)), 0.0)
    for gen in range(2):
        genomes = stepper.ask()
        assert genomes.tobytes() == strategy.ask(state).tobytes()
        ev = Evaluation(scores(genomes), shares=fake_shares(genomes))
        step, again = stepper.tell(ev, 0.5), stepper.tell(ev, 0.5)
        assert stepper.generation == gen and step.stats.gen == gen
        assert dataclasses.replace(step.stats, host_seconds=0) == dataclasses.replace(
            again.stats, host_seconds=0
        )
        assert step.stats.best == ev.fitness.max() and step.stats.eval_seconds == 0.5
        state = strategy.tell(state, ev)
        for s in (step, again):
            cp, want = stepper.checkpoint(s), strategy.checkpoint(state)
            assert cp.population.tobytes() == want.population.tobytes()
            assert json.dumps(cp.strategy_state) == json.dumps(want.strategy_state)
        assert (step.archive is not None) is stepper.descriptors
        stepper.advance(step)
        assert stepper.generation == gen + 1
        assert json.dumps(stepper.checkpoint().strategy_state) == json.dumps(
            want.strategy_state
        )


def test_an_unknown_strategy_is_named_with_the_known_ones():
    setup = setup_of("paper")
    exp = dataclasses.replace(setup.experiment, strategy="nelder-mead")
    with pytest.raises(StickleError) as e:
        make_strategy(dataclasses.replace(setup, experiment=exp))
    assert str(e.value) == (f"unknown strategy 'nelder-mead' (known: {KNOWN})")


@pytest.mark.parametrize("name", tuple(STRATEGIES))
def test_ask_and_tell_shapes_and_determinism(name):
    setup = setup_of(name)
    strategy = make_strategy(setup)
    a, b = strategy.init(7), strategy.init(7)
    other = strategy.init(8)
    n_dof = setup.body.n_dof
    for gen in range(3):
        ga, gb = strategy.ask(a), strategy.ask(b)
        assert ga.shape == (8, n_dof, 2, 2) and ga.tobytes() == gb.tobytes()
        assert ((0 <= ga[..., 1]) & (ga[..., 1] < 1)).all()
        assert a.generation == gen
        assert ga.tobytes() != strategy.ask(other).tobytes()
        before = strategy.checkpoint(a)
        nxt = told(strategy, a, scores(ga))
        # tell leaves the state it is given as it was: told again, the same
        assert strategy.ask(a).tobytes() == ga.tobytes()
        again = told(strategy, a, scores(ga))
        assert strategy.ask(again).tobytes() == strategy.ask(nxt).tobytes()
        assert json.dumps(strategy.checkpoint(a).strategy_state) == json.dumps(
            before.strategy_state
        )
        a, b = nxt, told(strategy, b, scores(gb))
        other = told(strategy, other, scores(strategy.ask(other)))
    with pytest.raises(StickleError, match=r"fitness must have shape \(8,\)"):
        told(strategy, a, np.zeros(7))
    with pytest.raises(StickleError, match="NaN"):
        told(strategy, a, np.full(8, np.nan))


def test_the_paper_strategy_breeds_as_the_paper_ga():
    from stickles.strategies.ga import PaperGA

    setup = setup_of("paper", **{"ga.initial_population": 12})
    exp = setup.experiment
    ga, strategy = PaperGA(exp.ga, setup.body, 2), make_strategy(setup)
    a, b = ga.init(3), strategy.init(3)
    for _ in range(4):
        f = scores(ga.ask(a))
        assert ga.ask(a).tobytes() == strategy.ask(b).tobytes()
        a, b = ga.tell(a, f), strategy.tell(b, Evaluation(f))
    assert a.rng.bit_generator.state == b.rng.bit_generator.state


@pytest.mark.parametrize("name", ["cma-es", "openai-es"])
def test_evolution_strategies_climb_a_known_objective(name):
    setup = setup_of(name, **{"cma_es.population": 16, "openai_es.population": 16})
    strategy = make_strategy(setup)
    state = strategy.init(0)
    first = scores(strategy.ask(state))
    for _ in range(60):
        state = strategy.tell(state, Evaluation(scores(strategy.ask(state))))
    last = scores(strategy.ask(state))
    # from about -9 at the random start to better than a fifth of that (the
    # samples keep their spread: OpenAI-ES's sigma is fixed)
    assert np.median(last) > 0.2 * np.median(first)
    assert last.max() > 0.2 * first.max()


@pytest.mark.parametrize("name", tuple(STRATEGIES))
def test_a_restored_checkpoint_has_the_same_future(name):
    strategy = make_strategy(setup_of(name))
    state = strategy.init(5)
    for _ in range(2):
        state = told(strategy, state, scores(strategy.ask(state)))
    cp = strategy.checkpoint(state)
    stored = json.loads(json.dumps(cp.strategy_state))  # as the file holds it
    cp = dataclasses.replace(cp, strategy_state=stored)
    restored = strategy.restore(cp)
    for _ in range(3):
        assert strategy.ask(restored).tobytes() == strategy.ask(state).tobytes()
        f = scores(strategy.ask(state))
        state, restored = told(strategy, state, f), told(strategy, restored, f)
    after = (
        json.dumps(strategy.checkpoint(s).strategy_state) for s in (state, restored)
    )
    assert next(after) == next(after)


def test_a_checkpoint_of_another_strategy_is_refused():
    cma = make_strategy(setup_of("cma-es"))
    cp = cma.checkpoint(cma.init(0))
    for name in ("paper", "openai-es"):
        with pytest.raises(StickleError, match="holds a 'cma-es' state"):
            make_strategy(setup_of(name)).restore(cp)
    paper = make_strategy(setup_of("paper"))
    with pytest.raises(StickleError, match="holds a 'paper' state"):
        cma.restore(paper.checkpoint(paper.init(0)))


def contents(folder):
    with open_store(folder) as store:
        info = store.run()
        gens = store.generations(info.run_id)
        cp = store.checkpoint(info.run_id)
        setup = Setup.from_json(info.config)
        elites = store.elites(
            info.run_id,
            len(GROUPS),
            (setup.body.n_dof, setup.experiment.controller.ns, 2),
            setup.experiment.qd.cells,
        )
        return (
            [a.tobytes() for a in dataclasses.astuple(elites)],
            [a.tobytes() for a in store.archive_stats(info.run_id)],
            info.status,
            [(g.gen, g.best, g.mean, g.median, g.worst, g.best_index) for g in gens],
            [store.population(info.run_id, g.gen)[0].tobytes() for g in gens],
            cp.next_gen,
            cp.population.tobytes(),
            json.dumps(cp.strategy_state, sort_keys=True),
        )


@pytest.mark.parametrize("name", tuple(STRATEGIES))
def test_resume_after_ctrl_c_equals_the_uninterrupted_run(tmp_path, name):
    whole = evolve(setup_of(name), tmp_path / "whole", quiet())

    def stop(run_id, gen, stats):
        if gen == 1:
            raise KeyboardInterrupt

    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        evolve(setup_of(name), cut, quiet(), on_generation=stop)
    assert len(contents(cut)[3]) == 2
    resume(cut, quiet())
    assert contents(cut) == contents(whole)
    assert contents(whole)[2] == "done" and len(contents(whole)[3]) == 4


def test_a_budget_stops_before_the_generation_that_would_exceed_it(tmp_path):
    # the paper's GA: 12, then 2 * 3^2 = 18 a generation: 12, 30, 48 <= 50 < 66
    setup = setup_of(
        "paper",
        evaluations=50,
        generations=1,
        **{"ga.initial_population": 12, "ga.top_k": 3},
    )
    exp = setup.experiment
    assert exp.total_generations == 3
    assert evaluations(exp, 3).tolist() == [12, 30, 48]
    folder = evolve(setup, tmp_path / "paper", quiet())
    with open_store(folder) as store:
        info = store.run()
        assert len(store.generations(info.run_id)) == 3
        sizes = [len(store.population(info.run_id, g)[1]) for g in range(3)]
    assert np.cumsum(sizes).tolist() == [12, 30, 48]
    es = setup_of("openai-es", evaluations=48).experiment  # 8 a generation
    assert (es.total_generations, evaluations(es, 6)[-1]) == (6, 48)
    # the strategies sweep: the paper's 30 generations, 31 of either ES
    for name, gens in (("paper", 30), ("cma-es", 31), ("openai-es", 31)):
        exp = load_experiment("paper", {"strategy": name, "evaluations": 992})
        assert exp.experiment.total_generations == gens
        assert evaluations(exp.experiment, gens)[-1] == 992


def test_a_mixed_strategy_shard_equals_each_run_alone(tmp_path):
    setups = [
        setup_of(name, seed=s, generations=3)
        for s, name in enumerate(tuple(STRATEGIES) + ("cma-es",))
    ]
    setups = [
        dataclasses.replace(
            s, experiment=dataclasses.replace(s.experiment, precision="float64")
        )
        for s in setups
    ]
    ids = tuple(f"r{i}" for i in range(len(setups)))
    spec = ShardSpec(
        "mixed",
        ids,
        tuple(s.to_json() for s in setups),
        "numpy",
        "float64",
        populations=True,
    )
    shard = run_shard(spec)
    assert shard.launches == 3
    for setup, result in zip(setups, shard.runs, strict=True):
        folder = evolve(setup, tmp_path / result.run_id, quiet())
        with open_store(folder) as store:
            info = store.run()
            alone = store.generations(info.run_id)
            pops = [store.population(info.run_id, g.gen) for g in alone]
            _, cells, qd = store.archive_stats(info.run_id)
        # a quality-diversity run's archive, generation by generation
        assert [(a.cells, a.qd_score) for a in result.archives] == list(
            zip(cells.tolist(), qd.tolist(), strict=True)
        )
        assert [
            dataclasses.replace(g, eval_seconds=0, host_seconds=0)
            for g in result.generations
        ] == [dataclasses.replace(g, eval_seconds=0, host_seconds=0) for g in alone]
        for (g1, f1), (g2, f2) in zip(result.populations, pops, strict=True):
            assert g1.tobytes() == g2.tobytes() and f1.tobytes() == f2.tobytes()


def test_a_shard_fills_with_any_strategys_population():
    table = {"base": {"strategy": "openai-es", "openai_es": {"population": 64}}}
    sweep = parse_sweep(table, "test", "t")
    assert fill_runs(sweep.runs[0]) == 4096 // 64


@pytest.mark.parametrize(
    "args, needles",
    [
        (
            ["--set", "strategy=cmaes"],
            [f"key 'strategy' must be one of {KNOWN}, got 'cmaes'"],
        ),
        (
            ["--strategy", "cmaes"],
            [
                "'--strategy'",
                "'cmaes' is not one of 'paper', 'cma-es', 'openai-es', "
                "'map-elites', 'cma-me'",
            ],
        ),
        (
            ["--strategy", "cma-es", "--evaluations", "8"],
            ["key 'evaluations' must be >= the 32 stickles of generation 0"],
        ),
        (
            ["--strategy", "cma-es", "--evaluations", str(10**15)],
            [
                "key 'evaluations' allows 31250000000000 generations; generations must "
                "be >= 1 and <= 1e+06"
            ],
        ),
        (
            ["--config", "{exp}"],
            ["[openai_es]: unknown key 'sigma0'", "known: learning_rate"],
        ),
        (["--config", "{exp2}"], ["[cma_es]: key 'sigma0' must be a finite number"]),
        (["--config", "{exp3}"], ["[openai_es]: key 'optimizer' must be one of"]),
        (["--config", "{exp4}"], ["[openai_es]: key 'population' must be even"]),
    ],
)
def test_bad_strategy_names_and_options_are_one_line(tmp_path, capsys, args, needles):
    files = {
        "exp": "strategy = 'openai-es'\n[openai_es]\nsigma0 = 0.1\n",
        "exp2": "[cma_es]\nsigma0 = -1\n",
        "exp3": "[openai_es]\noptimizer = 'rmsprop'\n",
        "exp4": "[openai_es]\npopulation = 31\n",
    }
    for key, text in files.items():
        (tmp_path / f"{key}.toml").write_text(text)
    args = [a.format(**{k: tmp_path / f"{k}.toml" for k in files}) for a in args]
    out = tmp_path / "run"
    code, _, err = run_cli(
        capsys, "evolve", "--engine", "numpy", "--out", str(out), *args
    )
    assert code == 2 and "Traceback" not in err
    [line] = err.strip().splitlines()
    assert line.startswith("error: ")
    for needle in needles:
        assert needle in line
    assert not out.exists()


def test_the_memory_check_counts_the_strategys_own_population():
    from stickles.limits import setup_work

    for strategy, key in (("cma-es", "cma_es"), ("openai-es", "openai_es")):
        setup = load_experiment(
            None, {"strategy": strategy, f"{key}.population": 200, "engine": "numpy"}
        )
        assert setup_work(setup).stickles == 200
    assert setup_work(load_experiment(None, {"engine": "numpy"})).stickles == 64


def test_a_bad_strategy_on_a_sweep_axis_is_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[axes]\nstrategy = ['paper', 'nes']\n")
    code, _, err = run_cli(
        capsys, "sweep", "run", str(path), "--db", str(tmp_path / "bad.db")
    )
    [line] = err.strip().splitlines()
    assert code == 2 and "axis 'strategy' value 'nes'" in line
    assert f"must be one of {KNOWN}" in line


def test_centred_ranks():
    r = centred_ranks(np.array([3.0, -1.0, 3.0, 10.0, 0.0]))
    assert r.tolist() == [0.0, -0.5, 0.25, 0.5, -0.25]  # the tie: lower index lower


def test_curves_against_evaluations_are_steps_over_the_union_of_counts():
    from stickles.figures.evaluations import at_evaluations, best_by_evaluations_figure

    evals = np.array([64, 96, 128])
    best = np.array([1.0, 2.0, 4.0])
    got = at_evaluations(evals, best, np.array([10, 64, 95, 96, 200]))
    assert np.array_equal(got, [np.nan, 1.0, 1.0, 2.0, 4.0], equal_nan=True)
    series = [
        ("paper", evals, best),
        ("cma-es", np.array([32, 64, 96, 128]), np.array([0.5, 1.5, 2.5, 3.5])),
        ("cma-es", np.array([32, 64, 96, 128]), np.array([1.5, 2.5, 3.5, 4.5])),
    ]
    ax = best_by_evaluations_figure(series, "t").axes[0]
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == [
        "paper",
        "cma-es (mean of 2, min-max shaded)",
    ]
    assert lines[0].get_xdata().tolist() == [64, 96, 128]
    assert lines[1].get_ydata().tolist() == [1.0, 2.0, 3.0, 4.0]
    assert ax.get_xlabel() == "stickle evaluations"


def test_plot_and_the_sweep_report_draw_against_evaluations(tmp_path, capsys):
    folders = []
    for name in ("paper", "openai-es"):
        setup = setup_of(name, generations=2, **{"openai_es.population": 4})
        folders.append(str(evolve(setup, tmp_path / name, quiet())))
    out = tmp_path / "by-evaluations.png"
    code, text, _ = run_cli(
        capsys, "plot", *folders, "--x", "evaluations", "--out", str(out)
    )
    assert code in (0, None) and out.read_bytes().startswith(b"\x89PNG")
    assert "strategy=paper" in text and "strategy=openai-es" in text
    code, _, err = run_cli(capsys, "plot", *folders, "--x", "seconds")
    assert code == 2 and "--x must be generation or evaluations" in err

    from stickles.report.sweep import sweep_report
    from stickles.sweep.driver import run_sweep

    table = {
        "base": to_table(setup_of("paper").experiment),
        "seeds": 2,
        "frames": 12,
        "axes": {"strategy": ["paper", "cma-es"], "evaluations": [24]},
    }
    sweep = parse_sweep(table, "test", "mixed")
    run_sweep(sweep, tmp_path / "mixed.db", console=quiet())
    files = sweep_report(tmp_path / "mixed.db", tmp_path / "report", console=quiet())
    names = {f.name for f in files}
    assert {
        "best-by-strategy-evaluations.png",
        "best-by-evaluations-evaluations.png",
    } <= names
    section = "Best by stickle evaluations"
    assert section in (tmp_path / "report" / "index.html").read_text()
    plain = parse_sweep({**table, "axes": {"controller.ns": [2, 3]}}, "test", "ns")
    run_sweep(plain, tmp_path / "ns.db", console=quiet())
    files = sweep_report(tmp_path / "ns.db", tmp_path / "ns", console=quiet())
    assert not [f for f in files if "evaluations" in f.name]
    assert section not in (tmp_path / "ns" / "index.html").read_text()


def test_the_comparison_of_a_sweeps_strategies(tmp_path):
    """compare-strategies' tables: each cell's intervals over its seeds and
    Welch tests Holm-adjusted over the family (stickles.stats), and
    each strategy's best run with its gait."""
    from scipy import stats

    from stickles.report.compare import best_runs, compare, markdown
    from stickles.stats import holm, interval
    from stickles.sweep.driver import run_sweep

    table = {
        "base": to_table(setup_of("paper").experiment),
        "seeds": 3,
        "frames": 12,
        "axes": {"strategy": ["paper", "cma-es"], "controller.ns": [2, 3]},
    }
    db = tmp_path / "compare.db"
    run_sweep(parse_sweep(table, "test", "cmp"), db, console=quiet())
    c = compare(db)
    assert set(c.cells) == {"controller.ns=2", "controller.ns=3"}
    finals = {(r.cell["controller.ns"], r.cell["strategy"]): [] for r in c.runs}
    for r in c.runs:
        finals[r.cell["controller.ns"], r.cell["strategy"]].append(r.best[-1])
    for (ns, strategy), f in finals.items():
        got = c.cells[f"controller.ns={ns}"][strategy]
        want = interval(f)
        assert (got.mean, got.low, got.high) == (want.mean, want.low, want.high)
    p = [
        stats.ttest_ind(
            finals[ns, "paper"], finals[ns, "cma-es"], equal_var=False
        ).pvalue
        for ns in (2, 3)
    ]
    assert [t.p for t in c.tests] == p
    assert [t.p_holm for t in c.tests] == holm(p)
    best = best_runs(db, c)
    assert set(best) == {"paper", "cma-es"}
    # the stickle's hands, knees and feet by name (docs/claims.md: the hand
    # ends the forearm, the knee the thigh, the foot the shin)
    ends = {"hands": "lower_arm", "knees": "upper_leg", "feet": "lower_leg"}
    for b in best.values():
        g, setup = b["gait"], b["setup"]
        with open_store(db) as store:
            last = store.generations(b["run_id"])[-1]
            genome, _ = store.genome(b["run_id"], last.gen, last.best_index)
        job = Job(genome[None], setup.body, setup.world, record=(0,))
        exp = setup.experiment  # the reference, bit-identical to the run's engine
        ev = ReferenceEngine(exp.precision or default_precision(exp.engine)).evaluate(
            job
        )
        assert g["fitness"] == b["final"] == ev.fitness[0]
        contacts, names = ev.contacts[0], setup.body.vertex_names
        total = contacts.sum()
        assert total > 0
        for group, bone in ends.items():
            cols = [names.index(f"{side}_{bone}.end") for side in ("left", "right")]
            assert g[group] == contacts[:, cols].sum() / total, group
        assert g["other"] == pytest.approx(1 - g["hands"] - g["knees"] - g["feet"])
        pelvis = ev.vertices[0][:, names.index("torso.start")]
        step = np.linalg.norm(np.diff(pelvis, axis=0), axis=1) * 1000.0
        assert g["pelvis_median_mm"] == np.median(step)
        assert g["pelvis_max_mm"] == step.max()
    text = markdown(c, best)
    assert "| controller.ns=2 | paper - cma-es |" in text


def test_compare_strategies_prints_the_stored_finals_and_replays_the_best(
    capsys, tmp_path
):
    """`stickles compare-strategies --replay`: the printed intervals (the
    report's interval text) and the Welch test recomputed from each run's
    stored last generation (scipy),
    and each strategy's replay page holding the sweep's best stickle, its
    trajectory a reference re-simulation of the stored genome."""
    from helpers import decode, page_data
    from scipy import stats

    from stickles.report.cells import fmt_interval
    from stickles.stats import Interval
    from stickles.sweep.driver import run_sweep

    table = {
        "base": to_table(setup_of("paper").experiment),
        "seeds": 2,
        "frames": 12,
        "axes": {"strategy": ["paper", "cma-es"]},
    }
    db = tmp_path / "compare.db"
    sweep = parse_sweep(table, "test", "cmp")
    run_sweep(sweep, db, console=quiet())
    code, out, err = run_cli(
        capsys, "compare-strategies", db, "--replay", tmp_path / "best"
    )
    assert code in (None, 0), err
    finals, best = {}, {}
    with open_store(db) as store:
        for plan in sweep.runs:
            last = store.generations(plan.run_id)[-1]
            strategy = plan.cell["strategy"]
            finals.setdefault(strategy, []).append(last.best)
            genome, _ = store.genome(plan.run_id, last.gen, last.best_index)
            if last.best > best.get(strategy, (-np.inf,))[0]:
                best[strategy] = (last.best, genome, plan.setup)

    def t_interval(v):  # scipy's Student t interval of the mean
        v = np.asarray(v, dtype=np.float64)
        lo, hi = stats.t.interval(0.95, v.size - 1, loc=v.mean(), scale=stats.sem(v))
        return v.mean(), lo, hi

    ci = [
        fmt_interval(Interval(len(finals[s]), *t_interval(finals[s])))
        for s in ("paper", "cma-es")
    ]
    assert f"| base | {ci[0]} | {ci[1]} |" in out.splitlines()
    p = stats.ttest_ind(finals["paper"], finals["cma-es"], equal_var=False).pvalue
    diff = np.mean(finals["paper"]) - np.mean(finals["cma-es"])
    assert f"| base | paper - cma-es | {diff:+.3f} | {p:.2g} | {p:.2g}" in out
    for strategy, (final, genome, setup) in best.items():
        page = tmp_path / "best" / f"best-{strategy}" / "replay.html"
        assert f"wrote {page}" in out
        (scene,) = page_data(page)["scenes"]
        assert scene["scores"] == [final]
        ev = ReferenceEngine(
            setup.experiment.precision or default_precision(setup.experiment.engine)
        ).evaluate(Job(genome[None], setup.body, setup.world, (0,)))
        assert ev.fitness[0] == final
        error = np.abs(decode(scene, setup.body.n_vertices) - ev.vertices).max()
        assert error <= max(scene["step_mm"]) / 2000 + 1e-9


def test_openai_es_with_sgd_takes_momentum_steps_up_the_gradient():
    """Two SGD steps recomputed by hand (Salimans et al.): centred ranks of
    the antithetic pairs' scores, g = sum (r+ - r-) eps / n, m = 0.9 m + 0.1 g,
    mean += learning rate * m; Adam's second moment stays unused."""
    from scipy.stats import rankdata

    setup = setup_of("openai-es", **{"openai_es.optimizer": "sgd"})
    es, o = make_strategy(setup), setup.experiment.openai_es
    assert o.optimizer == "sgd"
    state, m = es.init(3), 0.0
    for _ in range(2):
        pop = es.ask(state)
        half = state.eps.shape[0]
        x = np.concatenate(
            [state.mean + o.sigma * state.eps, state.mean - o.sigma * state.eps]
        )
        x = x.reshape(pop.shape)  # phases wrapped into [0, 1)
        assert (pop[..., 0] == x[..., 0]).all()
        np.testing.assert_allclose(pop[..., 1], np.mod(x[..., 1], 1.0), atol=1e-15)
        f = scores(pop)
        r = (rankdata(f, method="ordinal") - 1) / (f.size - 1) - 0.5
        g = ((r[:half] - r[half:])[:, None] * state.eps).sum(axis=0) / f.size
        m = 0.9 * m + 0.1 * g
        expected = state.mean + o.learning_rate * m
        state = es.tell(state, Evaluation(f))
        np.testing.assert_allclose(state.mean, expected, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(state.m, m, rtol=1e-12, atol=1e-15)
        assert not state.v.any()
