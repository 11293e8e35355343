"""The scripts in examples/ run, at small sizes, and do what they say."""

import csv
import subprocess
import sys
from pathlib import Path

import pytest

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
    tested = {"own_body.py", "ask_tell_optimiser.py", "own_claim.py"}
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
