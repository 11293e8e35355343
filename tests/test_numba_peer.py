"""The numba peer (bench/peers/stickles_peers/numba_peer.py) against the numpy
reference: the same operations in the same order, so the same fitness bits."""

import numpy as np
import pytest
from helpers import peer

from stickles.benchmark.verify import SHIPPED_WORLDS, random_genomes
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.world import load_world


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", SHIPPED_WORLDS)
@pytest.mark.parametrize("body", ["stickle", "asym-leg"])
def test_bit_identical_to_reference(precision, world, body):
    b = load_body(body)
    genomes = random_genomes(np.random.default_rng(3), 12, b, 3)
    job = Job(genomes, b, load_world(world).with_frames(120))
    ref = ReferenceEngine(precision).evaluate(job).fitness
    got = peer("numba", precision).evaluate(job).fitness
    assert got.dtype == np.float64 and (ref != 0).all()
    np.testing.assert_array_equal(got, ref)
