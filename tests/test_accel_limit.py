"""The second-order actuator and the per-joint-group speed limits (docs/physics.md
§2): bounds never exceeded, the first-order world unchanged bit for bit, every
engine identical, loaded velocities carried, and runs stored before the keys
existed resume as they ran.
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
from stickles.config import Experiment, resolve
from stickles.engines import opencl
from stickles.engines.base import Job
from stickles.engines.inputs import (
    actuator,
    follow,
    follow2,
    joint_angles,
    joint_targets,
)
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.evolve import resume
from stickles.results.store import open_store
from stickles.world import HUMAN_JOINT_SPEEDS, load_world, world_table

DATA = Path(__file__).parent / "data" / "pre-accel-limit"
PRECISIONS = ("float64", "float32")


def world(name: str = "rotating", frames: int = 60, **keys):
    return dataclasses.replace(load_world(name), **keys).with_frames(frames)


def _states(engine, job):
    state = engine.initial_state(job)
    out = [state]
    for _ in range(job.world.frames):
        state = engine.advance(job, state, 1)
        out.append(state)
    return out


@pytest.mark.parametrize("accel, speed", [(30.0, 0.0), (200.0, 8.0)])
def test_no_joint_accelerates_or_turns_faster_than_its_limits(engine, accel, speed):
    """Per frame the velocity changes by at most acc (or is zeroed at a joint
    limit), never exceeds lim, is the angle's change, and the angle stays in
    [lo, hi]; amplitudes that pin joints at their limits and switch fast."""
    body = load_body("stickle")
    w = world(frames=50, max_joint_accel=accel, max_joint_speed=speed)
    job = Job(random_genomes(np.random.default_rng(5), 6, body.n_dof, 15, 3.0), body, w)
    states = _states(engine, job)
    th = np.stack([s.theta for s in states]).astype(np.float64)
    om = np.stack([s.omega for s in states]).astype(np.float64)
    act = actuator(body, w, engine.precision)
    ulp = np.spacing(np.pi, dtype=np.dtype(engine.precision))
    acc = accel * w.dt * w.dt
    assert (om[0] == 0).all()
    dom = np.abs(np.diff(om, axis=0))
    at_limit = (th[1:] == act.lo.astype(np.float64)) | (
        th[1:] == act.hi.astype(np.float64)
    )
    assert (dom[~at_limit] <= acc + ulp).all()
    # at a limit the velocity is zeroed, or the angle arrived exactly there
    raw_th = np.stack([s.theta for s in states])
    raw_om = np.stack([s.omega for s in states])
    stopped = om[1:] == 0
    arrived = raw_th[:-1] + raw_om[1:] == raw_th[1:]  # in the working precision
    assert (stopped | arrived)[at_limit].all() and (at_limit & stopped).any()
    assert np.abs(om).max() <= (speed * w.dt if speed else np.inf) + ulp
    moved = np.diff(th, axis=0)
    free = ~at_limit
    assert np.allclose(moved[free], om[1:][free], rtol=0, atol=4 * ulp)
    assert (th >= act.lo - ulp).all() and (th <= act.hi + ulp).all()
    # the acceleration bound binds: some joint changes speed by the whole step
    assert dom[~at_limit].max() >= acc - ulp


@pytest.mark.parametrize("precision", PRECISIONS)
def test_a_joint_brakes_in_time_and_settles_on_its_target(precision):
    """From rest toward a fixed target the angle overshoots by at most one
    frame's motion, then lands on the target (to one rounding) and stays."""
    dt = np.dtype(precision).type
    acc, lim = dt(0.01), dt(np.inf)
    lo, hi = dt(-3), dt(3)
    th, om = np.array([dt(-1.0)]), np.array([dt(0)])
    target = np.array([dt(1.25)])
    path, speeds = [], []
    for _ in range(400):
        th, om = follow2(th, om, target, lim, lo, hi, acc, dt(2) * acc)
        path.append(float(th[0]))
        speeds.append(abs(float(om[0])))
    assert max(path) - 1.25 <= max(speeds)
    assert max(speeds) > 0.1  # it really moved fast
    assert abs(path[-1] - 1.25) <= np.spacing(dt(1.25)) and speeds[-1] == 0


@pytest.mark.parametrize("precision", PRECISIONS)
def test_without_an_accel_limit_the_actuator_is_first_order(precision):
    """max_joint_accel = 0 (and uniform speeds): the angles are today's
    first-order `follow` of the targets, bit for bit, and ω stays 0."""
    body = load_body("stickle")
    w = world(frames=90)
    act = actuator(body, w, precision)
    assert act.acc == 0 and not act.second_order
    g = random_genomes(np.random.default_rng(2), 8, body.n_dof, 3, 3.0)
    lim = np.dtype(precision).type(w.max_joint_speed * w.dt)
    targets = joint_targets(g, body, w, precision)
    want = [targets[:, 0]]
    for n in range(1, targets.shape[1]):
        want.append(follow(want[-1], targets[:, n], lim))
    assert np.array_equal(joint_angles(g, body, w, precision), np.stack(want, 1))


def test_engine_states_are_the_host_joint_angles_under_the_second_order(engine):
    body = load_body("asym-leg")
    w = world("torso-locked", frames=40, max_joint_accel=60.0, joint_speeds="human")
    job = Job(random_genomes(np.random.default_rng(4), 5, body.n_dof, 3, 1.0), body, w)
    want = joint_angles(job.genomes, body, w, engine.precision)
    for s in _states(engine, job):
        assert np.array_equal(s.theta, want[:, s.frame])


def test_human_joint_speeds_by_dof_name():
    """Each hip, knee, shoulder and elbow DOF gets its group's speed, the neck
    the world's max_joint_speed; uniform worlds give every DOF the same."""
    body = load_body("stickle")
    w = world(joint_speeds="human", max_joint_speed=5.0)
    speeds = {d.name: w.joint_speed(d.name) for d in body.dofs}
    assert speeds["left_knee"] == speeds["right_knee"] == HUMAN_JOINT_SPEEDS["knee"]
    assert speeds["right_hip_twist"] == HUMAN_JOINT_SPEEDS["hip"]
    assert speeds["left_shoulder_abd"] == HUMAN_JOINT_SPEEDS["shoulder"]
    assert speeds["left_elbow"] == HUMAN_JOINT_SPEEDS["elbow"]
    assert speeds["neck_pitch"] == speeds["neck_roll"] == 5.0
    assert len(set(speeds.values())) == 5
    uniform = world(max_joint_speed=5.0)
    assert {uniform.joint_speed(d.name) for d in body.dofs} == {5.0}


def test_human_joints_turn_no_faster_than_their_group(engine):
    body = load_body("stickle")
    w = world(frames=40, joint_speeds="human")
    job = Job(random_genomes(np.random.default_rng(6), 6, body.n_dof, 15, 3.0), body, w)
    th = np.stack([s.theta for s in _states(engine, job)]).astype(np.float64)
    step = np.abs(np.diff(th, axis=0)).max(axis=(0, 1))  # per DOF
    ulp = np.spacing(np.pi, dtype=np.dtype(engine.precision))
    want = np.array([w.joint_speed(d.name) * w.dt for d in body.dofs])
    assert (step <= want + ulp).all()
    assert np.isclose(step, want, rtol=0, atol=ulp).all()  # every limit binds


@pytest.mark.parametrize("precision", PRECISIONS)
def test_one_step_carries_the_loaded_velocities(precision):
    """A loaded state's velocities are where the second-order joints start
    from: velocities changed by hand give the reference's next frame."""
    body = load_body("stickle")
    w = world(max_joint_accel=90.0, frames=60)
    job = Job(random_genomes(np.random.default_rng(8), 9, body.n_dof, 3, 2.0), body, w)
    ref = ReferenceEngine(precision)
    state = ref.advance(job, ref.initial_state(job), 20)
    before = ref.advance(job, state, 1)
    state.omega = (state.omega * 0.5).astype(state.omega.dtype)
    a = ref.advance(job, state, 1)
    b = opencl.OpenCLEngine(precision).advance(job, state, 1)
    for q in ("p", "R", "w", "contact", "theta", "omega"):
        np.testing.assert_array_equal(getattr(b, q), getattr(a, q), err_msg=q)
    assert not np.array_equal(a.theta, before.theta)


def test_a_world_stores_the_new_keys_only_when_used():
    """At their defaults the new keys are left out of the stored table (the
    JSON, and so the run ids, of every world from before they existed)."""
    plain = world_table(load_world("rotating"))
    assert "max_joint_accel" not in plain and "joint_speeds" not in plain
    used = world_table(world(max_joint_accel=50.0, joint_speeds="human"))
    assert used["max_joint_accel"] == 50.0 and used["joint_speeds"] == "human"
    setup = resolve(Experiment())
    assert "max_joint_accel" not in json.loads(setup.to_json())["world"]


def test_bad_actuator_keys_are_refused(tmp_path):
    path = tmp_path / "w.toml"
    for text, key in (
        ("max_joint_accel = -1.0", "max_joint_accel"),
        ("max_joint_accel = inf", "max_joint_accel"),
        ("max_joint_accel = nan", "max_joint_accel"),
        ('joint_speeds = "robot"', "joint_speeds"),
        ("joint_speeds = 4", "joint_speeds"),
    ):
        path.write_text(text + "\n")
        with pytest.raises(StickleError, match=key) as e:
            load_world(path)
        assert "\n" not in str(e.value)
    path.write_text('joint_speeds = "robot"\n')
    with pytest.raises(StickleError, match="'uniform', 'human'"):
        load_world(path)


@pytest.mark.parametrize("engine_name", ["numpy", "opencl"])
def test_a_run_stored_before_the_accel_limit_resumes_as_it_ran(tmp_path, engine_name):
    """tests/data/pre-accel-limit holds runs in a 4 rad/s world interrupted
    after 2 of 5 generations by the code before max_joint_accel existed;
    resumed now, they give the bests their uninterrupted runs gave then."""
    if engine_name == "opencl":
        pytest.importorskip("pyopencl")
    want = json.loads((DATA / "bests.json").read_text())[engine_name]
    folder = tmp_path / "run"
    folder.mkdir()
    shutil.copy(DATA / f"{engine_name}.db", folder / "run.db")
    with open_store(folder) as store:
        run = store.run()
        stored = json.loads(run.config)["world"]
        assert "max_joint_accel" not in stored and stored["max_joint_speed"] == 4.0
        assert len(store.generations(run.run_id)) == 2
    resume(folder, console=Console(file=io.StringIO()))
    with open_store(folder) as store:
        got = [g.best for g in store.generations(store.run().run_id)]
    assert got == want
