"""The batch-vectorised numba peer and the JAX peer (bench/peers/stickles_peers)
against the numpy reference: the same operations in the same order, so the
same fitness bits; and their names in the bench."""

import numpy as np
import pytest
from helpers import peer

from stickles.benchmark.engines import parse_engine
from stickles.benchmark.verify import random_genomes
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.world import load_world

WORLDS = ["rotating", "torso-locked", "rotating-unlimited", "torso-locked-torque"]
WORLDS += ["rotating-human"]


def _job(body: str, world: str, batch: int, frames: int) -> Job:
    b = load_body(body)
    genomes = random_genomes(np.random.default_rng(5), batch, b, 3)
    return Job(genomes, b, load_world(world).with_frames(frames))


def _agree(engine, job: Job, precision: str) -> None:
    ref = ReferenceEngine(precision).evaluate(job).fitness
    got = engine.evaluate(job).fitness
    assert got.dtype == np.float64 and got.shape == ref.shape and (ref != 0).all()
    np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", WORLDS)
def test_numba_vec_bit_identical(precision, world):
    # 70 stickles: one full block of 64 lanes and a partial one of 6
    engine = peer("numba-vec", precision)
    _agree(engine, _job("stickle", world, 70, 120), precision)


def test_numba_vec_other_body():
    engine = peer("numba-vec", "float64")
    _agree(engine, _job("asym-leg", "rotating", 9, 90), "float64")


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", WORLDS)
def test_jax_bit_identical(precision, world):
    engine = peer("jax", precision)
    _agree(engine, _job("stickle", world, 12, 120), precision)


def test_jax_other_body_and_recompiles_per_shape():
    engine = peer("jax", "float64")
    _agree(engine, _job("asym-leg", "rotating", 5, 90), "float64")
    _agree(engine, _job("asym-leg", "rotating", 7, 60), "float64")
    assert len(engine._compiled) == 2


def test_peer_names_parse():
    assert parse_engine("numba-vec") == ("numba-vec", "float64")
    assert parse_engine("numba-vec-f32") == ("numba-vec", "float32")
    assert parse_engine("jax-f32") == ("jax", "float32")
    assert parse_engine("numba") == ("numba", "float64")
    with pytest.raises(StickleError, match="unknown bench engine 'jax-f16'"):
        parse_engine("jax-f16")
