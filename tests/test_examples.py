"""The scripts in examples/ run, at small sizes, and do what they say."""

import csv
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import run_cli

from stickles.results.store import open_store

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str, *args: str, cwd: Path) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_every_example_is_tested():
    tested = {
        "own_body.py",
        "ask_tell_optimiser.py",
        "own_claim.py",
        "pycma_optimiser.py",
        "nevergrad_optimiser.py",
        "optuna_tuning.py",
        "pycma_cell.py",  # a sweep's cell: tests/test_outside_sweep.py
    }
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_own_body_evolves_a_biped(tmp_path):
    out = _run("own_body.py", "--generations", "2", "--frames", "60", cwd=tmp_path)
    lines = out.splitlines()
    assert len(lines) == 2 and all("of 32 bipeds with 4 joints" in s for s in lines)


@pytest.mark.parametrize("engine", ["numpy", "opencl"])
def test_ask_tell_optimiser_runs_on_the_engine(tmp_path, engine):
    out = _run(
        "ask_tell_optimiser.py",
        "--generations",
        "2",
        "--frames",
        "60",
        "--population",
        "16",
        "--engine",
        engine,
        cwd=tmp_path,
    )
    assert [s.split(":")[0] for s in out.splitlines()] == [
        "generation 0",
        "generation 1",
    ]


def test_own_claim_gets_a_verdict(tmp_path):
    _run(
        "own_claim.py",
        "--out",
        "oc",
        "--seeds",
        "3",
        "--generations",
        "2",
        "--frames",
        "60",
        "--engine",
        "numpy",
        cwd=tmp_path,
    )
    with open(tmp_path / "oc" / "report" / "claims.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows[0]["claim"] == "more-mutation-goes-further"
    assert rows[0]["verdict"] in ("reproduced", "refuted", "inconclusive")


def _small(engine: str) -> tuple[str, ...]:
    return (
        "--generations",
        "2",
        "--population",
        "8",
        "--frames",
        "30",
        "--engine",
        engine,
    )


@pytest.mark.parametrize("name", ["pycma_optimiser.py", "nevergrad_optimiser.py"])
@pytest.mark.parametrize("engine", ["numpy", "opencl"])
def test_an_outside_optimiser_runs_and_is_stored(tmp_path, name, engine):
    out = _run(name, "--out", "run", *_small(engine), cwd=tmp_path)
    lines = out.splitlines()
    assert [s.split(":")[0] for s in lines] == [
        "generation 0",
        "generation 1",
        "wrote run",
    ]
    seen = max(float(s.split("best ")[1].split(" m")[0]) for s in lines[:2])
    with open_store(tmp_path / "run") as store:
        info = store.run()
        assert info.status == "done" and info.engine == engine
        assert len(store.generations(info.run_id)) == 2
        assert round(store.best(info.run_id)[2], 3) == seen


def test_the_pycma_example_continues_its_run(tmp_path, capsys):
    _run("pycma_optimiser.py", "--out", "run", *_small("numpy"), cwd=tmp_path)
    small = _small("numpy")[2:]  # its population and world, 3 generations
    out = _run(
        "pycma_optimiser.py",
        "--out",
        "run",
        "--resume",
        "--generations",
        "3",
        *small,
        cwd=tmp_path,
    )
    assert [s.split(":")[0] for s in out.splitlines()] == ["generation 2", "wrote run"]
    with open_store(tmp_path / "run") as store:
        info = store.run()
        assert info.status == "done"
        assert [g.gen for g in store.generations(info.run_id)] == [0, 1, 2]
        assert [g for g, _ in store.provenance(info.run_id)] == [0, 2]
    code, out, err = run_cli(capsys, "show", tmp_path / "run")
    assert code == 0 and "3 of 3 generations" in out, err


def test_optuna_tunes_the_papers_ga(tmp_path):
    out = _run(
        "optuna_tuning.py",
        *("--trials", "3", "--batch", "2", "--generations", "2"),
        *("--frames", "30", "--engine", "numpy"),
        cwd=tmp_path,
    )
    lines = out.splitlines()
    assert lines[0].startswith(
        "trial 0: {'top_k': 4, 'mutation': 0.15, 'diversity': 0.15} -> best"
    )
    assert [s.split(":")[0] for s in lines] == ["trial 0", "trial 1", "trial 2", "best"]
