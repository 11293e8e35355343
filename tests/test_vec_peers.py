"""The batch-vectorised numba peer and the JAX peer (bench/peers/) against the
numpy reference: the same operations in the same order, so the same fitness
bits; and their names in the bench."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from stickles.benchmark import engines, output
from stickles.benchmark.engines import PEER_GROUP, PEERS, parse_engine, peer_engine
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.verify import random_genomes
from stickles.world import load_world

WORLDS = ["rotating", "torso-locked", "rotating-unlimited"]
# the peers are a package of their own: pip install ./bench/peers (.ci/run does)
NO_NUMBA = "numba-vec" not in engines.available_peers()
NO_JAX = "jax" not in engines.available_peers()
WHY = "the {} peer is not installed (pip install '.[bench]' ./bench/peers)"


def _job(body: str, world: str, batch: int, frames: int) -> Job:
    b = load_body(body)
    genomes = random_genomes(np.random.default_rng(5), batch, b, 3)
    return Job(genomes, b, load_world(world).with_frames(frames))


def _agree(engine, job: Job, precision: str) -> None:
    ref = ReferenceEngine(precision).evaluate(job).fitness
    got = engine.evaluate(job).fitness
    assert got.dtype == np.float64 and got.shape == ref.shape and (ref != 0).all()
    np.testing.assert_array_equal(got, ref)


@pytest.mark.skipif(NO_NUMBA, reason=WHY.format("numba-vec"))
@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", WORLDS)
def test_numba_vec_bit_identical(precision, world):
    # 70 stickles: one full block of 64 lanes and a partial one of 6
    peer = peer_engine("numba-vec")(precision)
    _agree(peer, _job("stickle", world, 70, 120), precision)


@pytest.mark.skipif(NO_NUMBA, reason=WHY.format("numba-vec"))
def test_numba_vec_other_body():
    peer = peer_engine("numba-vec")("float64")
    _agree(peer, _job("asym-leg", "rotating", 9, 90), "float64")


@pytest.mark.skipif(NO_JAX, reason=WHY.format("jax"))
@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", WORLDS)
def test_jax_bit_identical(precision, world):
    peer = peer_engine("jax")(precision)
    _agree(peer, _job("stickle", world, 12, 120), precision)


@pytest.mark.skipif(NO_JAX, reason=WHY.format("jax"))
def test_jax_other_body_and_recompiles_per_shape():
    peer = peer_engine("jax")("float64")
    _agree(peer, _job("asym-leg", "rotating", 5, 90), "float64")
    _agree(peer, _job("asym-leg", "rotating", 7, 60), "float64")
    assert len(peer._compiled) == 2


def test_peer_names_parse():
    assert parse_engine("numba-vec") == ("numba-vec", "float64")
    assert parse_engine("numba-vec-f32") == ("numba-vec", "float32")
    assert parse_engine("jax-f32") == ("jax", "float32")
    assert parse_engine("numba") == ("numba", "float64")
    with pytest.raises(StickleError, match="unknown bench engine 'jax-f16'"):
        parse_engine("jax-f16")


def test_the_peers_are_declared_in_their_entry_point_group():
    """bench/peers/pyproject.toml declares each peer of the bench, by its bench
    name, as a class its module defines."""
    root = Path(__file__).resolve().parents[1] / "bench" / "peers"
    table = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    declared = table["project"]["entry-points"][PEER_GROUP]
    assert tuple(declared) == PEERS
    for target in declared.values():
        module, cls = target.split(":")
        assert module in table["tool"]["setuptools"]["py-modules"]
        assert f"\nclass {cls}" in (root / f"{module}.py").read_text(encoding="utf-8")


def test_without_the_peers_installed_the_bench_says_so(monkeypatch, capsys):
    monkeypatch.setattr(engines, "entry_points", lambda group: [])
    engines.peer_engine.cache_clear()
    try:
        with pytest.raises(StickleError) as e:
            engines.peer_engine("numba")
    finally:
        engines.peer_engine.cache_clear()
    assert str(e.value) == (
        "the numba peer is not installed: pip install ./bench/peers in a source "
        "checkout (it is not in the stickles wheel)"
    )
    assert engines.peer_lines() == [
        "peers found: none",
        "peers missing: numba, numba-vec, jax (pip install '.[bench]' "
        "./bench/peers in a source checkout)",
    ]
    asked = []

    def run_bench(batches, frames, names, *args, **kwargs):
        asked.append(list(names))
        raise StickleError("stop")

    monkeypatch.setattr(output, "run_bench", run_bench)
    with pytest.raises(StickleError, match="stop"):
        output.main(batches=[32], quiet=True)
    assert asked == [["opencl-f32", "opencl-f64", "numpy"]]  # the default, no numba
    with pytest.raises(StickleError, match="stop"):
        output.main(batches=[32], engines=["numba"], quiet=True)
    assert asked[-1] == ["numba"]  # asked for by name: the bench's own error


@pytest.mark.skipif(NO_NUMBA, reason=WHY.format("numba-vec"))
def test_installed_peers_are_found():
    assert engines.available_peers()[:2] == ["numba", "numba-vec"]
    assert engines.peer_lines()[0].startswith("peers found: numba, numba-vec")
