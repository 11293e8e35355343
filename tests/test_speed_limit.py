"""The joint speed limit (docs/physics.md §2): never exceeded, exactly the
literal physics when off, and runs stored before it existed resume as they ran.
"""

import dataclasses
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import random_genomes
from rich.console import Console

from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.inputs import actuator, follow, joint_angles, joint_targets
from stickles.evolve import resume
from stickles.results.store import open_store
from stickles.world import load_world

DATA = Path(__file__).parent / "data" / "pre-speed-limit"
PRECISIONS = ("float64", "float32")


def limited(name: str, speed: float, frames: int = 90):
    return dataclasses.replace(load_world(name), max_joint_speed=speed).with_frames(
        frames
    )


def _states(engine, job):
    """Every frame's state of `job`, from t = 0, one frame at a time."""
    state = engine.initial_state(job)
    out = [state]
    for _ in range(job.world.frames):
        state = engine.advance(job, state, 1)
        out.append(state)
    return out


@pytest.mark.parametrize("speed", [2.0, 8.0])
def test_no_joint_turns_faster_than_the_limit(engine, speed):
    """Per frame, every joint moves by at most max_joint_speed * dt (up to one
    rounding of the angle, |θ| <= π), on every engine, with amplitudes that
    pin joints at their limits and switch between them."""
    body = load_body("stickle")
    world = limited("rotating", speed, frames=40)
    g = random_genomes(np.random.default_rng(5), 6, body.n_dof, 15, 3.0)
    job = Job(g, body, world)
    theta = np.stack([s.theta for s in _states(engine, job)]).astype(np.float64)
    step = np.abs(np.diff(theta, axis=0))
    ulp = np.spacing(np.pi, dtype=np.dtype(engine.precision))
    assert step.max() <= speed * world.dt + ulp
    # the limit binds: some joint moves by the whole step in some frame
    assert step.max() >= speed * world.dt - ulp


@pytest.mark.parametrize("precision", PRECISIONS)
def test_limited_angles_stay_within_the_joint_range(precision):
    """A limited step stops at the target: no joint leaves [lo, hi]."""
    body = load_body("long-limbs")
    world = limited("torso-locked", 3.0, frames=300)
    g = random_genomes(np.random.default_rng(1), 20, body.n_dof, 4, 3.0)
    theta = joint_angles(g, body, world, precision).astype(np.float64)
    lo = np.radians([d.lo for d in body.dofs]).astype(np.dtype(precision))
    hi = np.radians([d.hi for d in body.dofs]).astype(np.dtype(precision))
    assert (theta >= lo).all() and (theta <= hi).all()


@pytest.mark.parametrize("precision", PRECISIONS)
def test_follow_reaches_a_near_target_exactly_and_steps_toward_a_far_one(
    precision,
):
    dt = np.dtype(precision).type
    lim = dt(0.1)
    theta = np.array([0.0, 0.0, 1.0, 1.0], dtype=dt)
    target = np.array([0.05, 0.5, 0.95, -1.0], dtype=dt)
    got = follow(theta, target, lim)
    want = np.array([0.05, 0.1, 0.95, 1 - 0.1], dtype=dt)
    assert got.dtype == dt and np.array_equal(got, want)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_unlimited_joints_are_exactly_the_controller(precision):
    """max_joint_speed = 0 makes the step infinite and every angle its target,
    bit for bit: the literal physics of every run stored before the limit."""
    body = load_body("stickle")
    world = limited("rotating", 0.0, frames=120)
    assert np.isinf(actuator(body, world, precision).lim).all()
    g = random_genomes(np.random.default_rng(2), 8, body.n_dof, 3, 3.0)
    targets = joint_targets(g, body, world, precision)
    assert np.array_equal(joint_angles(g, body, world, precision), targets)


def test_unlimited_engine_state_carries_the_targets(engine):
    body = load_body("asym-leg")
    world = limited("torso-locked-unlimited", 0.0, frames=20)
    g = random_genomes(np.random.default_rng(3), 5, body.n_dof, 2, 2.0)
    job = Job(g, body, world)
    targets = joint_targets(job.genomes, body, world, engine.precision)
    for s in _states(engine, job):
        assert np.array_equal(s.theta, targets[:, s.frame])


def test_limited_engine_state_is_the_followed_targets(engine):
    """The engines' angles are the host's `joint_angles`, frame by frame."""
    body = load_body("stickle")
    world = limited("rotating", 4.0, frames=30)
    g = random_genomes(np.random.default_rng(4), 5, body.n_dof, 3, 1.0)
    job = Job(g, body, world)
    want = joint_angles(job.genomes, body, world, engine.precision)
    for s in _states(engine, job):
        assert np.array_equal(s.theta, want[:, s.frame])


@pytest.mark.parametrize("name", ["rotating", "torso-locked"])
def test_zero_genome_stands_still_with_the_limit(engine, name):
    body = load_body("stickle")
    world = limited(name, 4.0, frames=60)
    job = Job(np.zeros((2, body.n_dof, 3, 2)), body, world, record=(0, 1))
    ev = engine.evaluate(job)
    assert (ev.fitness == 0).all()
    assert (ev.vertices == ev.vertices[:, :1]).all()


def test_the_shipped_worlds_limit_joints_and_the_literal_ones_do_not():
    for name in ("rotating", "torso-locked"):
        limited_world = load_world(name)
        literal = load_world(f"{name}-unlimited")
        assert limited_world.max_joint_speed > 0
        assert literal.max_joint_speed == 0
        assert (
            dataclasses.replace(
                literal, name=name, max_joint_speed=limited_world.max_joint_speed
            )
            == limited_world
        )


def test_a_world_refuses_a_negative_or_infinite_speed(tmp_path):
    from stickles.errors import StickleError

    for bad in ("-1.0", "inf", "nan"):
        path = tmp_path / "w.toml"
        path.write_text(f"max_joint_speed = {bad}\n")
        with pytest.raises(StickleError, match="max_joint_speed"):
            load_world(path)


@pytest.mark.parametrize("engine_name", ["numpy", "opencl"])
def test_a_run_stored_before_the_limit_resumes_as_it_ran(tmp_path, engine_name):
    """tests/data/pre-speed-limit holds runs interrupted after 2 of 5 generations
    by the code before the limit existed (their world tables have no
    max_joint_speed); resumed now, they give the bests their uninterrupted runs
    gave then, bit for bit."""
    if engine_name == "opencl":
        pytest.importorskip("pyopencl")
    want = json.loads((DATA / "bests.json").read_text())[engine_name]
    folder = tmp_path / "run"
    folder.mkdir()
    shutil.copy(DATA / f"{engine_name}.db", folder / "run.db")
    with open_store(folder) as store:
        run = store.run()
        assert "max_joint_speed" not in json.loads(run.config)["world"]
        assert len(store.generations(run.run_id)) == 2
    resume(folder, console=Console(file=io.StringIO()))
    with open_store(folder) as store:
        got = [g.best for g in store.generations(store.run().run_id)]
    assert got == want
