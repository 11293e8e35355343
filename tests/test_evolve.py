"""The driver: runs in a folder, interruption, exact resume."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import quiet

from stickles import evolve as driver
from stickles.config import load_experiment
from stickles.engines.base import Evaluation
from stickles.errors import StickleError
from stickles.evolve import Run, engine_for, evolve, resume
from stickles.results.store import Store, open_store


def short_setup(seed: int = 1, generations: int = 5, strategy: str = "paper"):
    setup = load_experiment(
        None,
        {
            "engine": "numpy",
            "generations": generations,
            "seed": seed,
            "ga.initial_population": 12,
            "ga.top_k": 3,
            "strategy": strategy,
            "openai_es.population": 12,
        },
    )
    return dataclasses.replace(setup, world=setup.world.with_frames(15))


def contents(folder):
    """Everything deterministic about a stored run: stats and populations."""
    with open_store(folder) as store:
        info = store.run()
        gens = store.generations(info.run_id)
        stats = [(g.gen, g.best, g.mean, g.median, g.worst, g.best_index) for g in gens]
        pops = [
            tuple(a.tobytes() for a in store.population(info.run_id, g.gen))
            for g in gens
        ]
        cp = store.checkpoint(info.run_id)
        return (
            info.status,
            info.config,
            stats,
            pops,
            cp.next_gen,
            cp.population.tobytes(),
            cp.strategy_state,
        )


class Stop(Exception):
    pass


def interrupt_after(gen: int, exc: type[BaseException] = KeyboardInterrupt):
    def on_generation(run_id, g, stats):
        if g == gen:
            raise exc

    return on_generation


def test_a_run_folder_holds_the_db_and_the_plot(tmp_path):
    console = quiet()
    folder = evolve(short_setup(), tmp_path / "run", console)
    assert (folder / "run.db").is_file()
    png = (folder / "best-by-generation.png").read_bytes()
    assert png.startswith(b"\x89PNG")
    text = console.file.getvalue()
    assert "gen 0  best" in text and "gen 4  best" in text
    assert re.search(r"gen 1  best .* eval \d+\.\d ms", text)
    assert "time over 5 generations: eval " in text and "host" in text
    assert "kernel" not in text  # the numpy engine has no kernel
    status, config, stats, pops, next_gen, *_ = contents(folder)
    assert status == "done" and len(stats) == 5 and next_gen == 5
    assert '"precision": "float64"' in config  # resolved from the engine


@pytest.mark.parametrize("k", [0, 2])
def test_resume_after_ctrl_c_equals_the_uninterrupted_run(tmp_path, k):
    whole = evolve(short_setup(), tmp_path / "whole", quiet())
    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        evolve(short_setup(), cut, quiet(), on_generation=interrupt_after(k))
    status, _, stats, *_ = contents(cut)
    assert status == "interrupted" and len(stats) == k + 1
    assert (cut / "best-by-generation.png").is_file()
    resume(cut, quiet())
    assert contents(cut) == contents(whole)


def test_resume_survives_two_interruptions_and_any_failure(tmp_path):
    whole = evolve(short_setup(seed=4), tmp_path / "whole", quiet())
    cut = tmp_path / "cut"
    with pytest.raises(Stop):
        evolve(
            short_setup(seed=4), cut, quiet(), on_generation=interrupt_after(0, Stop)
        )
    with pytest.raises(KeyboardInterrupt):
        resume(cut, quiet(), on_generation=interrupt_after(3))
    resume(cut, quiet())
    assert contents(cut) == contents(whole)


@pytest.mark.parametrize("strategy", ["paper", "openai-es"])
def test_ctrl_c_during_an_evaluation_keeps_the_finished_generations(
    tmp_path, monkeypatch, strategy
):
    """Ctrl-C inside the third engine call (generation 2's evaluation): the
    two finished generations are kept, and the resumed run equals the whole
    one, its strategy's state (the GA's generator, OpenAI-ES's mean and
    moments) restored from the checkpoint."""
    real = driver.get_engine

    class Flaky:
        calls = 0

        def __init__(self, *args, **options):
            self.engine = real(*args, **options)
            self.precision = self.engine.precision

        def evaluate(self, job):
            Flaky.calls += 1
            if Flaky.calls == 3:
                raise KeyboardInterrupt
            return self.engine.evaluate(job)

    monkeypatch.setattr(driver, "get_engine", Flaky)
    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        evolve(short_setup(strategy=strategy), cut, quiet())
    status, _, stats, *_ = contents(cut)
    assert status == "interrupted" and [s[0] for s in stats] == [0, 1]
    monkeypatch.setattr(driver, "get_engine", real)
    resume(cut, quiet())
    whole = evolve(short_setup(strategy=strategy), tmp_path / "w", quiet())
    assert contents(cut) == contents(whole)


def test_same_seed_same_run_different_seed_differs(tmp_path):
    a = contents(evolve(short_setup(seed=2), tmp_path / "a", quiet()))
    b = contents(evolve(short_setup(seed=2), tmp_path / "b", quiet()))
    c = contents(evolve(short_setup(seed=3), tmp_path / "c", quiet()))
    assert a == b
    assert a[2] != c[2] and a[3] != c[3]


def test_evolve_from_python_prints_nothing_unless_given_a_console(tmp_path, capsys):
    evolve(short_setup(generations=2), tmp_path / "run")
    assert capsys.readouterr() == ("", "")


def test_an_existing_run_folder_is_not_overwritten(tmp_path):
    folder = evolve(short_setup(generations=1), tmp_path / "run", quiet())
    before = (folder / "run.db").read_bytes()
    with pytest.raises(StickleError, match="already exists and is not empty: resume"):
        evolve(short_setup(generations=1), folder, quiet())
    assert (folder / "run.db").read_bytes() == before
    (tmp_path / "empty").mkdir()
    evolve(short_setup(generations=1), tmp_path / "empty", quiet())


def test_resuming_a_finished_run_changes_nothing(tmp_path):
    folder = evolve(short_setup(generations=2), tmp_path / "run", quiet())
    before = contents(folder)
    console = quiet()
    resume(folder, console)
    assert "all 2 generations are done" in console.file.getvalue()
    assert contents(folder) == before


def test_runs_step_in_lockstep_with_one_engine_call(tmp_path):
    """Two runs' populations evaluated together give what they give alone."""
    from stickles.engines import evaluate

    with Store(tmp_path / "sweep.db") as store:
        setups = [engine_for(short_setup(seed=s, generations=3))[0] for s in (5, 6)]
        runs = [
            Run.create(store, setup, f"s{setup.experiment.seed}", sweep_id="sw")
            for setup in setups
        ]
        for _ in range(3):
            genomes = [r.ask() for r in runs]
            setup = runs[0].setup
            f = evaluate(
                np.concatenate(genomes), setup.body, setup.world, engine="numpy"
            ).fitness
            runs[0].tell(Evaluation(f[: len(genomes[0])]), 0.0)
            runs[1].tell(Evaluation(f[len(genomes[0]) :]), 0.0)
        assert all(r.done for r in runs)
        together = [store.generations(r.run_id) for r in runs]
    for s, gens in zip((5, 6), together, strict=True):
        alone = evolve(short_setup(seed=s, generations=3), tmp_path / f"a{s}", quiet())
        with open_store(alone) as st:
            solo = st.generations(st.run().run_id)
        assert [g.best for g in gens] == [g.best for g in solo]


def test_the_docs_logger_example_runs_and_sees_every_stored_generation(
    tmp_path, monkeypatch, capsys
):
    """The Python API page's on_generation example, as written, in a scratch
    folder: one line per generation, with the best the store holds."""
    page = Path(__file__).parents[1] / "docs" / "python-api.md"
    text = page.read_text(encoding="utf-8")
    blocks = [b.split("```")[0] for b in text.split("```python\n")[1:]]
    [example] = [b for b in blocks if "on_generation=log" in b]
    monkeypatch.chdir(tmp_path)
    exec(compile(example, "README.md", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    with open_store(tmp_path / "runs" / "logged") as store:
        run = store.run()
        want = [
            f"{run.run_id[:8]} generation {g.gen}: best {g.best:.3f} m"
            for g in store.generations(run.run_id)
        ]
    assert lines == want and len(want) == 2
