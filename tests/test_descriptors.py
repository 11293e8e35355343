"""Gait descriptors from the engines (`Job.descriptors`, `Evaluation.shares`):
the contact shares of stickles.limbs counted during the rollout, the same
numbers as the gait statistics of the recorded trajectory, bit for bit, on
every engine (conftest.ENGINES), every vector width and in mixed launches."""

from pathlib import Path

import numpy as np
import pytest
from helpers import random_genomes, zero_job

from stickles.body import load_body, parse_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.limbs import GROUPS
from stickles.measures.gait import trajectory_shares
from stickles.world import load_world

PRECISIONS = ("float64", "float32")


def _dof(name, group):
    return {
        "name": name,
        "axis": "z",
        "lo": -10,
        "neutral": 0,
        "hi": 10,
        "group": group,
    }


def lying_body():
    """A stickle lying flat: torso, head and one arm along the ground, one
    thigh along the ground with its shin standing up (the foot in the air)."""
    bones = [
        {"name": "torso", "length": 0.6, "mass": 30.0, "direction": [1, 0, 0]},
        {
            "name": "head",
            "parent": "torso",
            "length": 0.2,
            "mass": 5.0,
            "direction": [1, 0, 0],
            "dof": [_dof("h", "head")],
        },
        {
            "name": "upper_arm",
            "parent": "torso",
            "offset": [0, 0.2, 0],
            "length": 0.3,
            "mass": 2.0,
            "direction": [0, 1, 0],
            "dof": [_dof("a1", "left_arm")],
        },
        {
            "name": "lower_arm",
            "parent": "upper_arm",
            "length": 0.3,
            "mass": 2.0,
            "direction": [0, 1, 0],
            "dof": [_dof("a2", "left_arm")],
        },
        {
            "name": "thigh",
            "parent": "torso",
            "attach": "start",
            "offset": [0, -0.1, 0],
            "length": 0.4,
            "mass": 8.0,
            "direction": [0, -1, 0],
            "dof": [_dof("l1", "left_leg")],
        },
        {
            "name": "shin",
            "parent": "thigh",
            "length": 0.4,
            "mass": 4.0,
            "direction": [0, 0, 1],
            "dof": [_dof("l2", "left_leg")],
        },
    ]
    return parse_body({"name": "lying", "bone": bones}, Path("lying.toml"))


def recorded_shares(ev, job):
    """The contact shares of every recorded stickle's trajectory."""
    return np.array([trajectory_shares(c, job.body) for c in ev.contacts])


def test_a_lying_stickle_counts_unions_not_sums(engine):
    """Torso, head, elbow and hand lie on the ground in every frame, the knee
    too, the foot never: arms and legs are each one union (1, not 2)."""
    body = lying_body()
    job = zero_job(body, load_world("torso-locked").with_frames(30))
    job = Job(job.genomes, body, job.world, descriptors=True)
    ev = engine.evaluate(job)
    want = {
        "hands": 1,
        "elbows": 1,
        "knees": 1,
        "feet": 0,
        "head": 1,
        "torso": 1,
        "arms": 1,
        "legs": 1,
    }
    assert ev.shares.shape == (1, len(GROUPS)) and ev.shares.dtype == np.float64
    assert dict(zip(GROUPS, ev.shares[0].tolist(), strict=True)) == want


def test_a_standing_stickle_touches_with_its_feet_only(engine):
    body = load_body("stickle")
    job = zero_job(body, load_world("rotating").with_frames(20))
    ev = engine.evaluate(Job(job.genomes, body, job.world, descriptors=True))
    got = dict(zip(GROUPS, ev.shares[0].tolist(), strict=True))
    assert got == {g: float(g in ("feet", "legs")) for g in GROUPS}


@pytest.mark.parametrize("world", ["rotating", "torso-locked"])
def test_shares_are_the_gait_statistics_of_the_trajectory(engine, world):
    """Random crawlers: the engine's shares equal the recorded trajectory's
    gait statistics exactly, and the fitness is unchanged by asking."""
    body = load_body("stickle")
    w = load_world(world).with_frames(120)
    g = random_genomes(np.random.default_rng(5), 6, body.n_dof, 2, 3.0)
    ev = engine.evaluate(Job(g, body, w, tuple(range(6)), descriptors=True))
    want = recorded_shares(ev, Job(g, body, w, tuple(range(6))))
    assert (ev.shares == want).all()
    assert len(np.unique(ev.shares, axis=0)) > 1  # the crawlers differ
    plain = engine.evaluate(Job(g, body, w))
    assert plain.shares is None
    assert (plain.fitness == ev.fitness).all()


def _opencl(precision, **options):
    try:
        from stickles.engines.opencl import OpenCLEngine

        return OpenCLEngine(precision, **options)
    except StickleError as e:
        pytest.skip(f"OpenCL engine unavailable: {e}")


def crawlers(body, world="rotating", n=11, seed=5, frames=120):
    g = random_genomes(np.random.default_rng(seed), n, body.n_dof, 2, 3.0)
    return Job(g, body, load_world(world).with_frames(frames), descriptors=True)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("vw", [1, 2, 4, 8, 16])
def test_every_vector_width_counts_the_reference_shares(precision, vw):
    """11 stickles: whole vectors and a padded one at every width."""
    job = crawlers(load_body("stickle"))
    want = ReferenceEngine(precision).evaluate(job)
    for specialise in (True, False):
        got = _opencl(precision, vw=vw, specialise=specialise).evaluate(job)
        assert (got.shares == want.shares).all()
        assert (got.fitness == want.fitness).all()


@pytest.mark.parametrize("precision", PRECISIONS)
def test_a_mixed_launch_gives_each_job_its_own_shares(precision):
    """Bodies, worlds and lengths mixed in one launch (the table-driven
    kernel); only the jobs that ask get shares, the rest the same fitness."""
    stickle = load_body("stickle")
    jobs = [
        crawlers(stickle, "rotating", 5, seed=1),
        Job(
            crawlers(stickle, "torso-locked", 9, seed=2).genomes,
            stickle,
            load_world("torso-locked").with_frames(120),
        ),
        crawlers(lying_body(), "rotating", 3, seed=3, frames=80),
        crawlers(load_body("long-limbs"), "rotating", 4, seed=4, frames=60),
    ]
    got = _opencl(precision).evaluate_many(jobs)
    for job, ev in zip(jobs, got, strict=True):
        want = ReferenceEngine(precision).evaluate(job)
        assert (ev.fitness == want.fitness).all()
        if job.descriptors:
            assert ev.shares.shape == (job.batch, len(GROUPS))
            assert (ev.shares == want.shares).all()
        else:
            assert ev.shares is None and want.shares is None
